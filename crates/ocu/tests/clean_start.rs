//! A clean start counts nothing as rejected, whichever program starts first and however
//! long the other waits (issue: every OCU start used to report `1 rejected
//! (nonce_mismatch)`). Real RCS library loop (with its 1 s start-up baseline, during
//! which Hellos queue up) and real OCU application loop on loopback.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use ocu::app::{RunOptions, run};
use ocu::config::OcuConfig;
use ocu::time::SystemClock;

/// A loopback port that was free a moment ago (the RCS binds it later).
fn free_port() -> SocketAddr {
    let s = UdpSocket::bind("127.0.0.1:0").expect("bind");
    s.local_addr().expect("addr")
}

fn start_rcs(dir: &std::path::Path, addr: SocketAddr) -> rcs::run::RcsHandle {
    let mut cfg = rcs::config::RcsConfig::builtin().expect("builtin rcs config");
    cfg.link.bind = addr;
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.link.create_key_if_missing = true;
    cfg.log.enabled = false;
    let plant = rcs::run::plant_from_config(&cfg).expect("plant");
    let prepared = rcs::run::prepare(cfg, plant).expect("rcs prepare");
    prepared
        .spawn(
            Arc::new(AtomicBool::new(false)),
            rcs::run::RunOptions {
                duration: Some(Duration::from_secs(30)),
            },
        )
        .expect("rcs spawn")
}

fn ocu_opts(dir: &std::path::Path, rcs: SocketAddr) -> RunOptions {
    let script = dir.join("short.txt");
    std::fs::write(&script, "0.00 enable up\n1.00 end\n").expect("script");
    RunOptions {
        config_path: "<test>".to_string(),
        config: OcuConfig {
            rcs_address: rcs,
            bind_address: "127.0.0.1:0".parse().expect("addr"),
            key_file: Some(dir.join("link.key")),
            ..OcuConfig::default()
        },
        script: Some(script),
        headless: true,
        no_gamepad: true,
        no_log: true,
        duration: None,
        connect_timeout: Some(Duration::from_secs(15)),
    }
}

#[test]
fn rcs_first_then_ocu_at_once_or_later_rejects_nothing() {
    for delay_ms in [0u64, 1500] {
        let dir = tempfile::tempdir().expect("tempdir");
        let addr = free_port();
        let handle = start_rcs(dir.path(), addr);
        std::thread::sleep(Duration::from_millis(delay_ms));
        let stop = Arc::new(AtomicBool::new(false));
        // A --duration-s far beyond the script's end: the earlier of the two ends the run.
        let opts = RunOptions {
            duration: Some(Duration::from_secs(600)),
            ..ocu_opts(dir.path(), addr)
        };
        let started = std::time::Instant::now();
        let s = run(&opts, &SystemClock::new(), &stop).expect("ocu");
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "the script's end did not end the run"
        );
        let r = handle.stop_and_join().expect("rcs");
        assert!(s.telemetry_received > 0, "{s}");
        assert_eq!(s.rejected, 0, "OCU after {delay_ms} ms: {s}");
        assert_eq!(r.rejected_total, 0, "RCS: {:?}", r.rejects);
    }
}

#[test]
fn ocu_first_then_rcs_later_rejects_nothing() {
    for delay_ms in [300u64, 1700] {
        let dir = tempfile::tempdir().expect("tempdir");
        // The key must exist before the OCU starts: make it as the RCS would.
        let key = dir.path().join("link.key");
        link::keyfile::load_or_create(&key, [7; 32]).expect("key");
        let addr = free_port();
        let opts = ocu_opts(dir.path(), addr);
        let ocu = std::thread::spawn(move || {
            let stop = Arc::new(AtomicBool::new(false));
            run(&opts, &SystemClock::new(), &stop)
        });
        std::thread::sleep(Duration::from_millis(delay_ms));
        let handle = start_rcs(dir.path(), addr);
        let s = ocu.join().expect("ocu thread").expect("ocu");
        let r = handle.stop_and_join().expect("rcs");
        assert!(s.telemetry_received > 0, "{s}");
        assert_eq!(s.rejected, 0, "RCS after {delay_ms} ms: {s}");
        assert_eq!(r.rejected_total, 0, "RCS: {:?}", r.rejects);
    }
}
