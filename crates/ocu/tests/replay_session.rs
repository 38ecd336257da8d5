//! `ocu replay`: a scripted session (raw pad axes and buttons through the mapping, logical
//! events, a re-arm pulse) is recorded against a real RCS (library loop, emulated plant) on
//! loopback, then replayed — by the library and by the `ocu` binary — under the config it
//! ran with (every command identical) and under a changed mapping (the first difference is
//! found, named, and the binary exits 4).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use ocu::app::{RunOptions, run};
use ocu::config::OcuConfig;
use ocu::replay::{ReplayOutcome, replay};
use ocu::time::SystemClock;

const SCRIPT: &str = "\
0.00 rearm
0.60 pad_button left_shoulder down
0.70 pad_axis left_stick_x 0.5
0.80 pad_axis left_stick_y 0.3
0.95 pad_axis left_stick_x -0.35
1.10 pad_axis left_stick_x 0.02
1.10 pad_axis left_stick_y 0.0
1.20 pad_button dpad_up down
1.25 pad_button dpad_up up
1.30 stick 0 1
1.45 stick 0 0
1.50 pad_button left_shoulder up
1.70 end
";

/// Records the session once for all tests here; returns its OCU log.
fn recorded() -> &'static Path {
    static LOG: OnceLock<PathBuf> = OnceLock::new();
    LOG.get_or_init(|| {
        // Kept for the whole test process: the log lives in it.
        let dir = Box::leak(Box::new(tempfile::tempdir().expect("tempdir")));
        let key_path = dir.path().join("link.key");
        let mut rcs_cfg = rcs::config::RcsConfig::builtin().expect("builtin rcs config");
        rcs_cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
        rcs_cfg.link.key_file = Some(key_path.clone());
        rcs_cfg.link.create_key_if_missing = true;
        rcs_cfg.log.dir = dir.path().join("rcs-logs");
        let plant = rcs::run::plant_from_config(&rcs_cfg).expect("plant");
        let prepared = rcs::run::prepare(rcs_cfg, plant).expect("rcs prepare");
        let rcs_addr = prepared.local_addr();
        let handle = prepared
            .spawn(
                Arc::new(AtomicBool::new(false)),
                rcs::run::RunOptions {
                    duration: Some(Duration::from_secs(60)),
                },
            )
            .expect("rcs spawn");
        let script = dir.path().join("session.txt");
        std::fs::write(&script, SCRIPT).expect("script");
        let opts = RunOptions {
            config: OcuConfig {
                rcs_address: rcs_addr,
                bind_address: "127.0.0.1:0".parse().expect("addr"),
                key_file: Some(key_path),
                log_folder: dir.path().join("ocu-logs"),
                ..OcuConfig::default()
            },
            config_path: "<built-in config/ocu.toml>".to_string(),
            script: Some(script),
            headless: true,
            no_gamepad: true,
            no_log: false,
            duration: None,
            connect_timeout: Some(Duration::from_secs(20)),
        };
        let summary = run(
            &opts,
            &SystemClock::new(),
            &Arc::new(AtomicBool::new(false)),
        )
        .expect("ocu run");
        handle.stop_and_join().expect("rcs join");
        assert_eq!(summary.log_dropped, 0, "the log must be whole for a replay");
        summary.log_path.expect("ocu log")
    })
}

/// The shipped config with one text replaced (which must be there).
fn changed_config(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    assert!(ocu::config::DEFAULT_CONFIG_TOML.contains(from), "{from}");
    let p = dir.join(name);
    std::fs::write(&p, ocu::config::DEFAULT_CONFIG_TOML.replace(from, to)).expect("config");
    p
}

#[test]
fn a_recorded_session_replays_identically() {
    let log = recorded();
    let session = ocu::session::read(log).expect("read session");
    assert!(session.run.script);
    assert!(
        session.run.mono_origin_ns.is_some(),
        "the OCU clock is placed on CLOCK_MONOTONIC"
    );
    let cfg = OcuConfig::parse(&session.run.config_toml, Path::new("logged")).expect("config");
    match replay(&session, &cfg) {
        ReplayOutcome::Identical { commands, inputs } => {
            // 1.7 s of heartbeats at 50 Hz plus the changes; every script event plus the stop.
            assert!(commands > 60, "{commands} commands");
            assert!(inputs >= 13, "{inputs} inputs");
        }
        ReplayOutcome::Differs(d) => panic!("replay differs from the session: {d}"),
    }
    // The session moved the stick through the mapping (so the mapping test below tests
    // something): some command carries the deadzone-shaped pad x of 0.5.
    assert!(
        session
            .commands()
            .any(|c| c.enable && c.stick_x > 0.3 && c.stick_x < 0.5),
        "no command carries the shaped pad stick"
    );

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ocu"))
        .arg("replay")
        .arg(log)
        .output()
        .expect("run ocu replay");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(stdout.contains("commands identical"), "{stdout}");
}

#[test]
fn a_changed_mapping_is_detected() {
    let log = recorded();
    let session = ocu::session::read(log).expect("read session");
    let dir = tempfile::tempdir().expect("tempdir");

    // Inverted x: the first command after the pad's x moved differs in stick_x.
    let inverted = changed_config(
        dir.path(),
        "inv.toml",
        "invert_x = false",
        "invert_x = true",
    );
    let cfg = OcuConfig::load(&inverted).expect("config");
    let ReplayOutcome::Differs(d) = replay(&session, &cfg) else {
        panic!("an inverted x axis went unnoticed");
    };
    assert_eq!(d.fields.len(), 1, "{d}");
    assert_eq!(d.fields[0].field, "stick_x", "{d}");
    assert!(d.sent_at_us > 0);

    // A wider deadzone changes the magnitude, not the sign.
    let wide = changed_config(dir.path(), "wide.toml", "deadzone = 0.1", "deadzone = 0.3");
    let cfg = OcuConfig::load(&wide).expect("config");
    assert!(matches!(replay(&session, &cfg), ReplayOutcome::Differs(_)));

    // The binary reports it and exits 4.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ocu"))
        .arg("replay")
        .arg(log)
        .arg("--config")
        .arg(&inverted)
        .output()
        .expect("run ocu replay");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{out:?}");
    assert!(stderr.contains("stick_x: logged"), "{stderr}");
}
