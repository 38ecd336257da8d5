//! A Python venv under the test target folder with pinned PyPI packages, for the tests
//! that check what we ship with independent tools (included by those tests with `mod`).

use std::path::PathBuf;
use std::process::Command;

/// The python of venv `name` once `import {imports}` works, installing `packages` if
/// needed; `None` (said why, as SKIPPED) only when PyPI cannot be reached.
pub fn venv_python(name: &str, imports: &str, packages: &[&str], what: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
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
        .args(["-c", &format!("import {imports}")])
        .output()
        .expect("venv python");
    if have.status.success() {
        return Some(py);
    }
    let out = Command::new(&py)
        .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
        .args(packages)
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
        eprintln!("SKIPPED: PyPI cannot be reached, {what} not checked:\n{err}");
        return None;
    }
    panic!("pip install {} failed:\n{err}", packages.join(" "));
}
