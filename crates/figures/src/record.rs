//! Recording a run to draw: the real RCS loop (emulated plant, the built-in copy of
//! `config/rcs.toml`, an arm file of your choice) and the real OCU replaying a script
//! headless (the built-in copy of `config/ocu.toml`), in one process on loopback — the
//! same library code the `rcs` and `ocu` binaries run, with an ephemeral port and a
//! throw-away key, so recordings do not depend on a free port, a key file or a gamepad.
//!
//! It runs in real time (a 14 s script takes about 15 s); the RCS log is the result.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The arm file or the built-in RCS configuration was refused.
    #[error("RCS configuration: {0}")]
    Config(#[from] rcs::config::ConfigError),
    /// The RCS could not start or stopped with an error.
    #[error("RCS: {0}")]
    Rcs(#[from] rcs::run::RunError),
    /// The OCU refused the script or failed.
    #[error("OCU: {0}")]
    Ocu(#[from] ocu::app::AppError),
    /// The RCS faulted during the script, so the log does not show the synergy.
    #[error("the RCS faulted during {script}: {fault:?} (the log is at {log})")]
    Faulted {
        /// The script.
        script: String,
        /// The fault.
        fault: link::FaultReason,
        /// The log written anyway.
        log: String,
    },
    /// The RCS wrote no log.
    #[error("the RCS wrote no log")]
    NoLog,
    /// Creating the log folder or the temporary key folder failed.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

/// Runs `script` (OCU script format, `docs/ocu-script.md`) against a fresh RCS driving the
/// arm of `arm_file` (the built-in three-section arm if `None`), writing the RCS log into
/// `log_dir`; returns the log's path.
///
/// # Errors
/// [`RecordError`]: a refused arm file or script, a failed start, or an RCS fault during the
/// run.
pub fn record(
    arm_file: Option<&Path>,
    script: &Path,
    log_dir: &Path,
) -> Result<PathBuf, RecordError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| RecordError::Io { path, source }
    };
    std::fs::create_dir_all(log_dir).map_err(io(log_dir))?;
    let key_dir = std::env::temp_dir().join(format!("octarm-figures-{}", std::process::id()));
    std::fs::create_dir_all(&key_dir).map_err(io(&key_dir))?;
    let key_path = key_dir.join("link.key");
    let result = record_with_key(arm_file, script, log_dir, &key_path);
    let _ = std::fs::remove_dir_all(&key_dir);
    result
}

fn record_with_key(
    arm_file: Option<&Path>,
    script: &Path,
    log_dir: &Path,
    key_path: &Path,
) -> Result<PathBuf, RecordError> {
    let mut cfg = rcs::config::RcsConfig::builtin()?;
    if let Some(a) = arm_file {
        cfg.arm = rcs::config::ArmConfig::load(a)?;
        cfg.arm_source = a.to_path_buf();
    }
    cfg.link.bind = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    cfg.link.key_file = Some(key_path.to_path_buf());
    cfg.link.create_key_if_missing = true;
    cfg.log.dir = log_dir.to_path_buf();
    let plant = rcs::run::plant_from_config(&cfg)?;
    let prepared = rcs::run::prepare(cfg, plant)?;
    let rcs_addr = prepared.local_addr();
    let rcs_stop = Arc::new(AtomicBool::new(false));
    // A bound in case the OCU never ends; it is stopped as soon as the script is done.
    let handle = prepared.spawn(
        Arc::clone(&rcs_stop),
        rcs::run::RunOptions {
            duration: Some(Duration::from_secs(3600)),
        },
    )?;
    let log = handle.log_path.clone();
    let opts = ocu::app::RunOptions {
        config: ocu::config::OcuConfig {
            rcs_address: rcs_addr,
            bind_address: std::net::SocketAddr::from(([127, 0, 0, 1], 0)),
            key_file: Some(key_path.to_path_buf()),
            ..ocu::config::OcuConfig::default()
        },
        config_path: "<built-in>".to_owned(),
        script: Some(script.to_path_buf()),
        headless: true,
        no_gamepad: true,
        no_log: true,
        duration: None,
        connect_timeout: Some(Duration::from_secs(20)),
    };
    let ocu_stop = Arc::new(AtomicBool::new(false));
    let summary = ocu::app::run(&opts, &ocu::time::SystemClock::new(), &ocu_stop);
    // Stop the RCS whatever the OCU did, then report the first failure.
    let rcs_result = handle.stop_and_join();
    let summary = summary?;
    rcs_result?;
    let log = log.ok_or(RecordError::NoLog)?;
    if let Some(fault) = summary.rcs_fault {
        return Err(RecordError::Faulted {
            script: script.display().to_string(),
            fault,
            log: log.display().to_string(),
        });
    }
    Ok(log)
}
