//! Replay: a run recorded by the real loop (real clock, real UDP, real log writer) is
//! re-run from its log bit for bit; a changed value in the recording is found at its tick;
//! a what-if replay on other gains differs, writes a log, and that log replays too.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use link::{Command, CommandFlags, Mode};
use rcs::config::{BUILTIN_ARM_TOML, BUILTIN_RCS_TOML, RcsConfig};
use rcs::loopback::{LoopbackOcu, moving_command};
use rcs::replay::{
    Quantity, Recording, ReplayError, ReplayPlant, verify, verify_from_sensors, what_if_logged,
};
use rcs::run::{RunOptions, plant_from_config, prepare};

/// The shipped configuration with `edits` applied to its text (the log stores the text,
/// so the control settings must come from it for a replay to rebuild them).
fn config(dir: &std::path::Path, edits: &[(&str, &str)]) -> RcsConfig {
    // A busy shared machine must not fault the link in the middle of the recording.
    let mut text = BUILTIN_RCS_TOML
        .replace("stale_ms = 100", "stale_ms = 300")
        .replace("max_command_delay_ms = 100", "max_command_delay_ms = 300")
        .replace("lost_ms = 500", "lost_ms = 2000");
    for (a, b) in edits {
        assert!(text.contains(a), "{a}");
        text = text.replace(a, b);
    }
    let mut cfg = RcsConfig::from_strs(&text, BUILTIN_ARM_TOML).expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.log.dir = dir.join("logs");
    cfg.loop_.baseline_s = 0.0;
    cfg.loop_.status_interval_s = 0.5;
    assert!(cfg.control_path_matches_text());
    cfg
}

/// Records a run: arm, move in two modes, e-stop, re-arm, move again; returns its log.
fn record(dir: &std::path::Path) -> std::path::PathBuf {
    let cfg = config(dir, &[]);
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
        ocu.send_hello([9; 16], 1).expect("hello");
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
    let released = moving_command(3, false);
    let rearm = Command {
        flags: CommandFlags {
            rearm: true,
            ..CommandFlags::default()
        },
        ..released
    };
    let wrap = Command {
        mode: Mode::WrapAndPull,
        stick_x: 0.7,
        stick_y: -0.4,
        wrapping_sections: 0b110,
        ..moving_command(3, true)
    };
    let estop = Command {
        flags: CommandFlags {
            estop: true,
            ..CommandFlags::default()
        },
        ..released
    };
    send_for(rearm, Duration::from_millis(200));
    send_for(moving_command(3, true), Duration::from_millis(600));
    send_for(wrap, Duration::from_millis(600));
    send_for(estop, Duration::from_millis(200));
    send_for(released, Duration::from_millis(100));
    send_for(rearm, Duration::from_millis(200));
    send_for(moving_command(3, true), Duration::from_millis(400));
    let summary = handle.stop_and_join().expect("join");
    summary.log_path.expect("logged")
}

#[test]
fn a_recorded_run_replays_bit_for_bit_and_a_changed_value_is_found() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = record(dir.path());
    let rec = Recording::read(&path).expect("readable");
    assert!(rec.complete, "finished log");
    assert!(rec.config_matches_text);
    assert_eq!(rec.first_gap, None, "no record dropped");
    assert!(rec.ticks.len() > 500, "{} ticks", rec.ticks.len());
    let commands = rec
        .ticks
        .iter()
        .filter(|t| t.input.command.is_some())
        .count();
    assert!(commands > 50, "{commands} ticks with a command");
    for state in ["moving", "fault"] {
        assert!(
            rec.ticks.iter().any(|t| t.state == state),
            "the run reached {state}"
        );
    }

    let v = verify(&rec).expect("replays");
    assert_eq!(v.plant, ReplayPlant::Emulated);
    assert_eq!(v.divergence, None);
    assert_eq!(v.ticks, rec.ticks.len());
    // On the logged sensor readings instead of the emulator (as for a hardware run).
    let v = verify_from_sensors(&rec).expect("replays");
    assert_eq!(v.plant, ReplayPlant::RecordedSensors);
    assert_eq!(v.divergence, None);
    assert_eq!(v.ticks, rec.ticks.len());
    assert_eq!(rec.initial_readings.len(), 9);

    // One ULP in one logged valve command is found, at its tick.
    let k = rec.ticks.len() / 2;
    let mut changed = rec.clone();
    let x = &mut changed.ticks[k].valve_commands[4];
    *x = f64::from_bits(x.to_bits() + 1);
    let d = verify(&changed)
        .expect("replays")
        .divergence
        .expect("found");
    assert_eq!(
        (d.tick, d.quantity, d.index),
        (changed.ticks[k].tick, Quantity::ValveCommand, 4)
    );

    // A changed sensor reading changes that tick's measured shape, on the sensor replay.
    let mut changed = rec.clone();
    changed.ticks[k].readings[7].length_m += 1e-6;
    let d = verify_from_sensors(&changed)
        .expect("replays")
        .divergence
        .expect("found");
    assert_eq!(d.tick, changed.ticks[k].tick, "{d}");
    assert_eq!(d.index, 2, "{d}");

    // A different operator input while moving changes the setpoint from that tick on
    // (past the estimate's settling: motion waits for it, docs/sensing.md §6a).
    let settle_ns = (RcsConfig::builtin().expect("valid").estimator.settle_ms * 1e6) as u64;
    let settled_ns = rec.ticks[0].now_ns + settle_ns + 20_000_000;
    let j = rec
        .ticks
        .iter()
        .position(|t| {
            t.state == "moving"
                && t.now_ns > settled_ns
                && t.input.command.is_some_and(|c| c.flags.enable)
        })
        .expect("a moving command");
    let mut changed = rec.clone();
    if let Some(c) = &mut changed.ticks[j].input.command {
        c.stick_x = -c.stick_x - 0.25;
    }
    let d = verify(&changed)
        .expect("replays")
        .divergence
        .expect("found");
    assert!(d.tick >= changed.ticks[j].tick, "{d}");
    assert!(d.tick <= changed.ticks[j].tick + 1, "{d}");
}

#[test]
fn what_if_on_other_gains_differs_writes_a_log_and_that_log_replays() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = record(dir.path());
    let rec = Recording::read(&path).expect("readable");

    let mut edited = config(dir.path(), &[]);
    edited.controller.kp_per_m *= 0.25;
    let e = what_if_logged(&rec, &edited).expect_err("edited in code");
    assert!(
        matches!(
            e,
            rcs::replay::WhatIfError::Replay(ReplayError::NotFromText)
        ),
        "{e}"
    );

    let mut other = config(dir.path(), &[("kp_per_m = 20.0", "kp_per_m = 5.0")]);
    other.log.dir = dir.path().join("what-if");
    let run = what_if_logged(&rec, &other).expect("what-if");
    let (a, b) = (&run.what_if.logged, &run.what_if.replayed);
    assert_eq!(a.ticks, rec.ticks.len() as u64);
    assert_eq!(b.ticks, a.ticks);
    assert!(a.moving_s > 0.5, "{}", a.moving_s);
    assert!(
        b.rms_curvature_error_per_m() > a.rms_curvature_error_per_m(),
        "softer gains track worse: {} vs {}",
        b.rms_curvature_error_per_m(),
        a.rms_curvature_error_per_m()
    );
    let table = rcs::replay::RunSummary::side_by_side(a, "logged", b, "what-if");
    assert!(table.contains("RMS curvature error"), "{table}");

    let new_log = run.log_path.expect("what-if log");
    let replayed = Recording::read(&new_log).expect("what-if log readable");
    assert_eq!(replayed.ticks.len(), rec.ticks.len(), "nothing dropped");
    let v = verify(&replayed).expect("the what-if log replays");
    assert_eq!(v.divergence, None);
    // A full log: the 3D view's transforms and scene, the commands, each marked replayed.
    let back = runlog::read_back(&new_log).expect("read");
    assert!(back.complete);
    let scenes = back.count("/arm/scene");
    assert!(
        scenes > 10 && back.count("/tf") == scenes,
        "{scenes} scenes"
    );
    let commands = logschema::read_topic::<logschema::rcs::Command>(&new_log).expect("cmd");
    let applied = rec
        .ticks
        .iter()
        .filter(|t| t.input.command.is_some())
        .count();
    assert_eq!(
        commands.len(),
        applied,
        "one command record per applied command"
    );
    assert!(
        commands
            .iter()
            .all(|c| c.message.replayed && c.message.from == "replay")
    );
    let arms = logschema::read_topic::<logschema::rcs::Arm>(&new_log).expect("arm");
    assert!(
        arms.iter()
            .all(|a| a.message.replayed && a.message.wake_latency_us == 0)
    );
    let live = logschema::read_topic::<logschema::rcs::Arm>(&path).expect("arm");
    assert!(
        live.iter().all(|a| !a.message.replayed),
        "a live log is not marked"
    );

    // Another section count is refused, naming both.
    let mut six = config(dir.path(), &[]);
    six.arm = rcs::config::ArmConfig::load("../../config/six-section.toml".as_ref()).expect("arm");
    let e = what_if_logged(&rec, &six).expect_err("6 vs 3 sections");
    assert!(
        matches!(
            e,
            rcs::replay::WhatIfError::Replay(ReplayError::SectionCount {
                logged: 3,
                other: 6
            })
        ),
        "{e}"
    );
}
