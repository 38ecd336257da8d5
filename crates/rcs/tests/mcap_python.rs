//! An RCS run log read by independent tools from PyPI (`mcap` + `mcap-protobuf-support`),
//! decoding from the schemas stored in the file, must give what the Rust reader gives (per
//! topic counts; arm records bit for bit). In a venv under the target folder; skipped,
//! saying so, only when PyPI cannot be reached; any other failure fails.

use std::path::Path;
use std::process::Command;

#[path = "tools/idle_run.rs"]
mod idle_run;
#[path = "tools/pyvenv.rs"]
mod pyvenv;

#[test]
fn python_mcap_decodes_the_log_from_its_own_schemas() {
    let Some(py) = pyvenv::venv_python(
        "pyvenv-mcap",
        "mcap, mcap_protobuf",
        &["mcap==1.6.0", "mcap-protobuf-support==0.6.0"],
        "the log (PyPI mcap)",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let log = idle_run::record_idle_run(dir.path());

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
