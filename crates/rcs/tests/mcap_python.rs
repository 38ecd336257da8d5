//! An RCS run log read by independent tools from PyPI (`mcap` + `mcap-protobuf-support`),
//! decoding from the schemas stored in the file, must give what the Rust reader gives (per
//! topic counts; arm records bit for bit). In a venv under the target folder; skipped,
//! saying so, only when PyPI cannot be reached; any other failure fails.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use rcs::config::RcsConfig;
use rcs::run::{RunOptions, plant_from_config, prepare};

/// The venv's python, or `None` (said why) when PyPI cannot be reached.
fn venv_python() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pyvenv-mcap");
    let py = dir.join("bin/python");
    if !py.exists() {
        let ok = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&dir)
            .status()
            .expect("python3 must be installed (Debian: python3-venv)");
        assert!(ok.success(), "python3 -m venv failed");
    }
    let have = Command::new(&py)
        .args(["-c", "import mcap, mcap_protobuf"])
        .output()
        .expect("venv python");
    if have.status.success() {
        return Some(py);
    }
    let out = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--disable-pip-version-check",
            "mcap==1.6.0",
            "mcap-protobuf-support==0.6.0",
        ])
        .output()
        .expect("pip");
    if out.status.success() {
        return Some(py);
    }
    let err = String::from_utf8_lossy(&out.stderr);
    let unreachable = [
        "Could not find a version",
        "No matching distribution",
        "Failed to establish",
        "Temporary failure in name resolution",
        "Network is unreachable",
        "ConnectTimeout",
        "ReadTimeout",
    ];
    if unreachable.iter().any(|m| err.contains(m)) {
        eprintln!("SKIPPED: PyPI cannot be reached, the log is not checked with mcap:\n{err}");
        return None;
    }
    panic!("pip install mcap mcap-protobuf-support failed:\n{err}");
}

#[test]
fn python_mcap_decodes_the_log_from_its_own_schemas() {
    let Some(py) = venv_python() else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.dir = dir.path().join("logs");
    cfg.loop_.baseline_s = 0.0;
    let plant = plant_from_config(&cfg).expect("plant");
    let prepared = prepare(cfg, plant).expect("prepare");
    let handle = prepared
        .spawn(
            Arc::new(AtomicBool::new(false)),
            RunOptions {
                duration: Some(Duration::from_millis(1500)),
            },
        )
        .expect("spawn");
    let log = handle.log_path.clone().expect("logging");
    handle.join().expect("run");

    let back = runlog::read_back(&log).expect("readable");
    let counts: serde_json::Map<String, serde_json::Value> = rcs::logrec::channels()
        .iter()
        .filter(|(t, _)| back.count(t) > 0)
        .map(|(t, _)| ((*t).to_owned(), back.count(t).into()))
        .collect();
    let arms = logschema::read_topic::<logschema::rcs::Arm>(&log).expect("arm");
    assert!(arms.len() > 100);
    let expect = serde_json::json!({
        "counts": counts,
        "sections": 3,
        "arms": arms.iter().map(|a| serde_json::json!({
            "log_time_ns": a.log_time_ns,
            "measured_curvature_per_m": a.message.measured_curvature_per_m,
            "valve_commands": a.message.valve_commands,
        })).collect::<Vec<_>>(),
    });
    let expect_path = dir.path().join("expect.json");
    std::fs::write(&expect_path, expect.to_string()).expect("write");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/check_mcap_protobuf.py");
    let out = Command::new(&py)
        .arg(script)
        .arg(&log)
        .arg(&expect_path)
        .output()
        .expect("run the checker");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(out.status.success(), "{text}");
}
