//! A short idle run of the real loop (shipped configuration, emulated plant, link on a free
//! loopback port, no baseline) recorded to an MCAP log: the input of the log tests
//! (`log_integrity.rs`, `mcap_python.rs`).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use rcs::config::RcsConfig;
use rcs::run::{RunOptions, plant_from_config, prepare};

/// Runs the loop idle for 1.5 s with its key and log under `dir`; returns the log's path.
pub fn record_idle_run(dir: &Path) -> PathBuf {
    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.log.dir = dir.join("logs");
    cfg.loop_.baseline_s = 0.0;
    let plant = plant_from_config(&cfg).expect("plant");
    let handle = prepare(cfg, plant)
        .expect("prepare")
        .spawn(
            Arc::new(AtomicBool::new(false)),
            RunOptions {
                duration: Some(Duration::from_millis(1500)),
            },
        )
        .expect("spawn");
    let log = handle.log_path.clone().expect("logging");
    handle.join().expect("run");
    log
}
