//! The Cosserat-rod plant in the RCS: the shipped `config/rod.toml` is valid and a bad
//! `[plant.rod]` or `[[disc]]` value is named with its key and line; its valves are the
//! emulator's bit for bit; the core judges contact where the plant has pushed a free disc
//! (and where the arm file puts it on the emulator); a moving run recorded by the real
//! loop on it logs the discs every tick and the physics at the scene rate, and replays bit
//! for bit on a fresh rod plant and on its recorded readings; a what-if on another rod
//! configuration runs, and its log replays.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use link::{Command, CommandFlags, Mode};
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::loopback::{LoopbackOcu, moving_command};
use rcs::plant::Plant;
use rcs::plant::emulated::EmulatedPlant;
use rcs::plant::rod::RodPlant;
use rcs::replay::{Recording, ReplayPlant, verify, verify_from_sensors, what_if_logged};
use rcs::run::{RunOptions, plant_from_config, prepare};
use rcs::timing::Timestamp;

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

/// The shipped objects arm with its free disc moved to `x_m` (right of the arm).
fn arm_with_free_disc_at(x_m: f64) -> String {
    ARM_TOML.replacen("centre_x_m = 0.25", &format!("centre_x_m = {x_m}"), 1)
}

#[test]
fn the_core_judges_contact_where_the_plant_has_moved_the_disc() {
    // The free disc overlaps the straight arm: the rod pushes it away at once.
    let arm = arm_with_free_disc_at(0.1);
    let cfg = RcsConfig::from_strs(ROD_TOML, &arm).expect("valid");
    let PlantConfig::Rod(r) = cfg.plant else {
        panic!("rod plant")
    };
    let mut core = Core::new(&cfg, RodPlant::new(&cfg.arm, &r).expect("rod")).expect("core");
    for k in 1..=250u64 {
        core.tick(Timestamp::from_nanos(k * 2_000_000), 0.002, 0.002, None);
    }
    assert!(core.objects_moved());
    let plant_disc = core.plant().arm().rod().discs()[0];
    let seen = core.discs()[0];
    assert!(
        seen.centre_x_m > 0.1 + 0.01,
        "pushed to the right: {}",
        seen.centre_x_m
    );
    assert_eq!(
        (seen.centre_x_m.to_bits(), seen.centre_z_m.to_bits()),
        (plant_disc.x_m.to_bits(), plant_disc.z_m.to_bits()),
        "the core sees the plant's position"
    );
    // The fixed post stays where the arm file puts it.
    assert_eq!(
        (core.discs()[1].centre_x_m, core.discs()[1].centre_z_m),
        (-0.32, 0.5)
    );
    // The physics: the rod's nodes, both discs, the push on the free one.
    let mut snap = rcs::plant::physics::PhysicsSnapshot::default();
    assert!(core.plant().physics(&mut snap));
    assert_eq!(snap.centre_line().len(), 3 * 8 + 1);
    assert_eq!(snap.discs().len(), 2);
    assert!(snap.discs()[0].free && !snap.discs()[1].free);
    // The emulator knows nothing of objects: the arm file's positions stand.
    let emu_cfg = RcsConfig::from_strs(
        &ROD_TOML.replace("kind = \"rod\"", "kind = \"emulated\""),
        &arm,
    )
    .expect("valid");
    let PlantConfig::Emulated(e) = emu_cfg.plant else {
        panic!("emulated")
    };
    let mut emu = Core::new(&emu_cfg, EmulatedPlant::new(&emu_cfg.arm, e)).expect("core");
    let mut snap = rcs::plant::physics::PhysicsSnapshot::default();
    assert!(!emu.plant().physics(&mut snap));
    for k in 1..=10u64 {
        emu.tick(Timestamp::from_nanos(k * 2_000_000), 0.002, 0.002, None);
    }
    assert!(!emu.objects_moved());
    assert_eq!(emu.discs()[0].centre_x_m, 0.1);
}

/// Records a moving run on the rod plant through the real loop; returns its log.
fn record(dir: &std::path::Path) -> std::path::PathBuf {
    let arm = arm_with_free_disc_at(0.15);
    let text = ROD_TOML
        .replace("stale_ms = 100", "stale_ms = 300")
        .replace("max_command_delay_ms = 100", "max_command_delay_ms = 300")
        .replace("lost_ms = 500", "lost_ms = 2000")
        // Readings on every tick, so the run also replays on its own recorded readings.
        .replace(
            "scene_rate_hz = 30",
            "scene_rate_hz = 30\nreadings_every_tick = true",
        );
    let mut cfg = RcsConfig::from_strs(&text, &arm).expect("valid");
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
    // The free disc's position is logged every tick, and it was pushed.
    assert!(rec.ticks.iter().all(|t| t.objects.is_some()));
    let first = rec.ticks[0].objects.as_ref().expect("objects")[0];
    let last = rec
        .ticks
        .last()
        .and_then(|t| t.objects.as_ref())
        .expect("objects")[0];
    assert!(last[0] > first[0], "pushed: {first:?} -> {last:?}");
    // Replayed on its own readings (and logged disc positions), bit for bit too.
    let s = verify_from_sensors(&rec).expect("replays");
    assert_eq!(
        (s.plant, s.divergence),
        (ReplayPlant::RecordedSensors, None)
    );
    // The physics at the scene rate (30 Hz at 500 Hz: every 17th tick).
    let log = &rec.path;
    let phys = logschema::read_topic::<logschema::rcs::Physics>(log).expect("physics");
    let expect = rec.ticks.len() / 17;
    assert!(
        phys.len() + 1 >= expect && phys.len() <= expect + 1,
        "{} records for {} ticks",
        phys.len(),
        rec.ticks.len()
    );
    let p = &phys.last().expect("one").message;
    assert_eq!(p.centre_line_x_m.len(), 25);
    assert_eq!(p.discs.len(), 2);
    assert!(p.discs[0].free);
    // What-if on another rod configuration (other gains): it runs, writes a log that
    // replays bit for bit on a fresh rod plant.
    let other_text = ROD_TOML
        .replace("kp_per_m = 20.0", "kp_per_m = 10.0")
        .replace(
            "dir = \"logs\"",
            &format!("dir = {:?}", log.parent().expect("dir")),
        );
    let arm = arm_with_free_disc_at(0.15);
    let other = RcsConfig::from_strs(&other_text, &arm).expect("valid");
    let run = what_if_logged(&rec, &other).expect("what-if on the rod");
    assert_eq!(run.what_if.replayed.ticks, rec.ticks.len() as u64);
    let wrec = Recording::read(&run.log_path.expect("a what-if log")).expect("readable");
    assert!(wrec.ticks.iter().all(|t| t.objects.is_some()));
    let w = verify(&wrec).expect("replays");
    assert_eq!((w.plant, w.divergence), (ReplayPlant::Rod, None));
}
