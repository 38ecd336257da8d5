//! A bad key file or a bad mapping is refused with a clear message (through the binary, so
//! the operator sees exactly this).

use std::os::unix::fs::PermissionsExt;
use std::process::Command;

fn ocu() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ocu"))
}

#[test]
fn group_readable_key_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("link.key");
    std::fs::write(&key, "00".repeat(32)).unwrap();
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
    let out = ocu()
        .args(["--check", "--headless", "--key-file"])
        .arg(&key)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("0644") && err.contains("chmod 600"), "{err}");
    // The same file with 0600 is accepted.
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    let out = ocu()
        .args(["--check", "--headless", "--key-file"])
        .arg(&key)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn missing_key_file_says_where_it_comes_from() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("nope.key");
    let out = ocu()
        .args(["--check", "--headless", "--key-file"])
        .arg(&key)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("nope.key") && err.contains("start the RCS once"),
        "{err}"
    );
}

#[test]
fn bad_mapping_names_file_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("ocu.toml");
    std::fs::write(
        &cfg,
        "[gamepad]\ndeadzone = 0.1\n\n[buttons]\nestop = \"big_red\"\n",
    )
    .unwrap();
    let out = ocu()
        .arg("--check")
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("{}:5:", cfg.display())), "{err}");
    assert!(
        err.contains("buttons.estop") && err.contains("big_red"),
        "{err}"
    );
}

#[test]
fn bad_script_names_line() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("link.key");
    std::fs::write(&key, "00".repeat(32)).unwrap();
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "0 enable down\n1 stick 0 2\n").unwrap();
    let out = ocu()
        .args(["--headless", "--no-log", "--key-file"])
        .arg(&key)
        .arg("--script")
        .arg(&script)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("line 2") && err.contains("out of range"),
        "{err}"
    );
}

#[test]
fn shipped_scripts_parse() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/scripts");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let text = std::fs::read_to_string(&p).unwrap();
        ocu::script::Script::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        n += 1;
    }
    assert!(n >= 1);
}

#[test]
fn shipped_scripts_parse_rearm_first_and_end() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/scripts");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        ocu::script::Script::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let first = text
            .lines()
            .map(|l| l.split('#').next().unwrap_or("").trim())
            .find(|l| !l.is_empty())
            .unwrap_or("");
        assert_eq!(
            first,
            "0.00 rearm",
            "{}: start with a re-arm",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 4, "Fig. 3, 4a, 4b and 5 scripts expected, found {n}");
}

#[test]
fn help_documents_exit_status_and_environment() {
    let out = ocu().arg("--help").output().unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    for want in [
        "--script",
        "--headless",
        "--no-gamepad",
        "--rcs",
        "--key-file",
        "--log-dir",
        "--no-log",
        "--duration-s",
        "--connect-timeout-s",
        "--check",
        "OCTARM_KEY_FILE",
        "Exit status",
        "3  a script run ended",
    ] {
        assert!(s.contains(want), "--help lacks {want:?}\n{s}");
    }
}

/// `--check` validates config, key and script, says what a run would write, and writes
/// nothing (no log folder, no log).
#[test]
fn check_writes_nothing_and_checks_the_script() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("link.key");
    std::fs::write(&key, "00".repeat(32)).unwrap();
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "0.0 enable down\n1.5 end\n").unwrap();
    let logs = dir.path().join("logs");
    let out = ocu()
        .args(["--check", "--headless", "--key-file"])
        .arg(&key)
        .arg("--script")
        .arg(&script)
        .arg("--log-dir")
        .arg(&logs)
        .current_dir(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("ends at 1.50 s"), "{text}");
    assert!(text.contains("a run would write"), "{text}");
    assert!(text.contains("nothing was written"), "{text}");
    assert!(!logs.exists(), "--check made the log folder");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}
