//! The Cosserat-rod plant in the RCS: the shipped `config/rod.toml` is valid and a bad
//! `[plant.rod]` or `[[disc]]` value is named with its key and line; its valves are the
//! emulator's bit for bit; a moving run recorded by the real loop on it replays bit for
//! bit on a fresh rod plant.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use link::{Command, CommandFlags, Mode};
use rcs::config::{PlantConfig, RcsConfig};
use rcs::loopback::{LoopbackOcu, moving_command};
use rcs::plant::Plant;
use rcs::plant::emulated::EmulatedPlant;
use rcs::plant::rod::RodPlant;
use rcs::replay::{Recording, ReplayPlant, verify};
use rcs::run::{RunOptions, plant_from_config, prepare};

const ROD_TOML: &str = include_str!("../../../config/rod.toml");
const ARM_TOML: &str = include_str!("../../../config/octarm-v-objects.toml");

fn err(rcs: &str, arm: &str) -> config_error::ConfigError {
    RcsConfig::from_strs(rcs, arm).expect_err("must be refused")
}

#[test]
fn shipped_rod_config_is_valid_and_bad_values_are_named() {
    let c = RcsConfig::from_strs(ROD_TOML, ARM_TOML).expect("valid");
    let PlantConfig::Rod(r) = c.plant else {
        panic!("rod plant")
    };
    assert_eq!(r.elements_per_section, 8);
    assert_eq!(c.arm.discs.len(), 2);
    assert_eq!(c.arm.disc_bodies[0].mass_kg, Some(0.5));
    assert_eq!(c.arm.disc_bodies[0].friction, 0.3);
    assert_eq!(c.arm.disc_bodies[1].mass_kg, None);

    let line_of = |text: &str, needle: &str| {
        text.lines()
            .position(|l| l.starts_with(needle))
            .expect("line")
            + 1
    };
    let bad = ROD_TOML.replace("youngs_modulus_pa = 1.0e7", "youngs_modulus_pa = -1.0");
    let e = err(&bad, ARM_TOML);
    assert_eq!(e.key(), Some("plant.rod.youngs_modulus_pa"));
    assert_eq!(e.line(), Some(line_of(&bad, "youngs_modulus_pa")));

    let bad = ROD_TOML.replace("[0.0, -9.80665, 0.0]", "[0.0, -9.80665]");
    assert_eq!(
        err(&bad, ARM_TOML).key(),
        Some("plant.rod.gravity_m_per_s2")
    );

    let bad = ROD_TOML.replace("elements_per_section = 8", "elements_per_section = 0");
    assert_eq!(
        err(&bad, ARM_TOML).key(),
        Some("plant.rod.elements_per_section")
    );

    let bad = ROD_TOML.replace(
        "stability_fraction = 0.5",
        "stability_fraction = 0.5\ntypo = 1",
    );
    assert!(
        err(&bad, ARM_TOML)
            .key()
            .is_some_and(|k| k.contains("typo"))
    );

    // So stiff that a 2 ms tick would need more than 2000 sub-steps.
    let bad = ROD_TOML
        .replace("youngs_modulus_pa = 1.0e7", "youngs_modulus_pa = 1.0e11")
        .replace("density_kg_per_m3 = 1000.0", "density_kg_per_m3 = 1.0");
    let e = err(&bad, ARM_TOML);
    assert_eq!(e.key(), Some("plant.rod.youngs_modulus_pa"));
    assert!(e.to_string().contains("sub-steps per loop period"), "{e}");

    let bad = ARM_TOML.replace("mass_kg = 0.5", "mass_kg = 0.0");
    let e = err(ROD_TOML, &bad);
    assert_eq!(e.key(), Some("disc[0].mass_kg"));
    assert_eq!(e.line(), Some(line_of(&bad, "mass_kg")));
    let bad = ARM_TOML.replace("friction = 0.3", "friction = -0.3");
    assert_eq!(err(ROD_TOML, &bad).key(), Some("disc[0].friction"));
}

#[test]
fn rod_plant_valves_are_the_emulators_bit_for_bit() {
    let c = RcsConfig::from_strs(ROD_TOML, ARM_TOML).expect("valid");
    let PlantConfig::Rod(r) = c.plant else {
        panic!("rod plant")
    };
    let mut rod = RodPlant::new(&c.arm, &r).expect("rod plant");
    let mut emu = EmulatedPlant::new(&c.arm, r.emulated);
    for k in 0..400 {
        let u: Vec<f64> = (0..9)
            .map(|i| ((k * (i + 1)) as f64 * 0.013).sin().abs())
            .collect();
        rod.write_valves(&u).expect("write");
        emu.write_valves(&u).expect("write");
        let dt = if k % 50 == 7 { 0.0131 } else { 0.002 };
        rod.advance(dt);
        emu.advance(dt);
        let a: Vec<f64> = rod.arm().pressures_kpa().to_vec();
        let b: Vec<f64> = emu.true_pressures_kpa().collect();
        assert_eq!(a, b, "tick {k}");
    }
}

/// Records a moving run on the rod plant through the real loop; returns its log.
fn record(dir: &std::path::Path) -> std::path::PathBuf {
    let text = ROD_TOML
        .replace("stale_ms = 100", "stale_ms = 300")
        .replace("max_command_delay_ms = 100", "max_command_delay_ms = 300")
        .replace("lost_ms = 500", "lost_ms = 2000");
    let mut cfg = RcsConfig::from_strs(&text, ARM_TOML).expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.log.dir = dir.join("logs");
    cfg.loop_.baseline_s = 0.0;
    let plant = plant_from_config(&cfg).expect("plant");
    let prepared = prepare(cfg, plant).expect("prepare");
    let key = link::keyfile::load(&prepared.key().path).expect("key");
    let addr = prepared.local_addr();
    let handle = prepared
        .spawn(Arc::new(AtomicBool::new(false)), RunOptions::default())
        .expect("spawn");
    let mut ocu = LoopbackOcu::new(&key, addr).expect("socket");
    let t0 = Instant::now();
    let deadline = t0 + Duration::from_secs(10);
    while !ocu.poll() {
        assert!(Instant::now() < deadline, "no Welcome");
        ocu.send_hello([7; 16], 1).expect("hello");
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut send_for = |c: Command, d: Duration| {
        let end = Instant::now() + d;
        while Instant::now() < end {
            let mut c = c;
            c.sent_at_us = t0.elapsed().as_micros() as u64 + 1;
            ocu.send(&mut c).expect("send");
            ocu.poll();
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    let rearm = Command {
        flags: CommandFlags {
            rearm: true,
            ..CommandFlags::default()
        },
        ..moving_command(3, false)
    };
    let wrap = Command {
        mode: Mode::WrapAndPull,
        stick_x: 0.7,
        stick_y: -0.4,
        wrapping_sections: 0b110,
        ..moving_command(3, true)
    };
    send_for(rearm, Duration::from_millis(200));
    send_for(moving_command(3, true), Duration::from_millis(800));
    send_for(wrap, Duration::from_millis(800));
    let summary = handle.stop_and_join().expect("join");
    summary.log_path.expect("logged")
}

#[test]
fn a_moving_run_on_the_rod_plant_replays_bit_for_bit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rec = Recording::read(&record(dir.path())).expect("readable");
    assert!(rec.complete && rec.config_matches_text);
    assert!(
        rec.ticks.iter().any(|t| t.state == "moving"),
        "the run moved"
    );
    let v = verify(&rec).expect("replays");
    assert_eq!(v.plant, ReplayPlant::Rod);
    assert_eq!(v.divergence, None);
    assert_eq!(v.ticks, rec.ticks.len());
}
