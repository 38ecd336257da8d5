//! The real `rcs` binary: bad configs refused with file, key and line before anything
//! starts; SIGINT finishes the MCAP file; SIGKILL leaves it readable up to its last flush.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use rcs::config::{BUILTIN_ARM_TOML, BUILTIN_RCS_TOML};

struct Setup {
    dir: tempfile::TempDir,
}

impl Setup {
    /// A config folder with the shipped files, edited by `rcs_edit` / `arm_edit`
    /// (replace pairs), listening on an ephemeral port, logging and keeping its key
    /// inside the temp folder.
    fn new(rcs_edit: &[(&str, &str)], arm_edit: &[(&str, &str)]) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut rcs = BUILTIN_RCS_TOML
            .replace("bind = \"127.0.0.1:47800\"", "bind = \"127.0.0.1:0\"")
            .replace("baseline_s = 1.0", "baseline_s = 0.2")
            .replace("status_interval_s = 2.0", "status_interval_s = 0.5");
        let key = dir.path().join("link.key");
        let logs = dir.path().join("logs");
        rcs = rcs.replace(
            "key_file = \"\"",
            &format!("key_file = \"{}\"", key.display()),
        );
        rcs = rcs.replace("dir = \"logs\"", &format!("dir = \"{}\"", logs.display()));
        for (a, b) in rcs_edit {
            assert!(rcs.contains(a), "edit target {a:?} not in rcs.toml");
            rcs = rcs.replace(a, b);
        }
        let mut arm = BUILTIN_ARM_TOML.to_string();
        for (a, b) in arm_edit {
            assert!(arm.contains(a), "edit target {a:?} not in octarm-v.toml");
            arm = arm.replacen(a, b, 1);
        }
        std::fs::write(dir.path().join("rcs.toml"), rcs).expect("write");
        std::fs::write(dir.path().join("octarm-v.toml"), arm).expect("write");
        Self { dir }
    }
    fn config(&self) -> PathBuf {
        self.dir.path().join("rcs.toml")
    }
    fn logs(&self) -> PathBuf {
        self.dir.path().join("logs")
    }
    fn output(&self, extra: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_rcs"))
            .arg("--config")
            .arg(self.config())
            .args(extra)
            .stdin(Stdio::null())
            .output()
            .expect("run rcs")
    }
    fn spawn(&self) -> Child {
        Command::new(env!("CARGO_BIN_EXE_rcs"))
            .arg("--config")
            .arg(self.config())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn rcs")
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .expect("needle in text")
        + 1
}

#[test]
fn bad_arm_value_names_file_key_and_line_and_exits_before_the_plant() {
    // Second section: length_min_m above length_max_m.
    let s = Setup::new(&[], &[("length_min_m = 0.25", "length_min_m = 0.36")]);
    let out = s.output(&[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let arm = std::fs::read_to_string(s.dir.path().join("octarm-v.toml")).expect("read");
    let line = line_of(&arm, "length_min_m = 0.36");
    assert!(err.contains(&format!("octarm-v.toml:{line}:")), "{err}");
    assert!(err.contains("section[1].length_min_m"), "{err}");
    assert!(err.contains("greater than length_max_m"), "{err}");
    assert!(!s.logs().exists(), "nothing started: no log folder");
    assert!(
        !s.dir.path().join("link.key").exists(),
        "nothing started: no key made"
    );
}

#[test]
fn bad_rcs_values_name_key_and_line() {
    for (edit, key) in [
        (
            ("stale_ms = 100", "stale_ms = \"soon\""),
            "watchdog.stale_ms",
        ),
        (
            ("estop_action = \"hold\"", "estop_action = \"panic\""),
            "safety.estop_action",
        ),
        (("rate_hz = 500", "rate_hz = 0"), "loop.rate_hz"),
        (
            ("kp_per_m = 20.0", "kp_per_m = 20.0\nkp_typo = 1"),
            "controller.kp_typo",
        ),
    ] {
        let s = Setup::new(&[edit], &[]);
        let out = s.output(&[]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        let text = std::fs::read_to_string(s.config()).expect("read");
        let needle = edit.1.lines().last().expect("line");
        let line = line_of(&text, needle);
        assert!(err.contains(&format!("rcs.toml:{line}:")), "{key}: {err}");
        assert!(err.contains(key), "{key}: {err}");
    }
}

#[test]
fn socketcan_plant_without_its_interface_is_a_clear_error() {
    // The interface does not exist here (the host kernel has no CAN; the real-kernel
    // tests of scripts/hil run the plant on vcan): refused before anything is driven or
    // logged, naming the interface and how to bring it up.
    let s = Setup::new(
        &[
            ("kind = \"emulated\"", "kind = \"socketcan\""),
            ("interface = \"vcan0\"", "interface = \"octarmnone0\""),
        ],
        &[],
    );
    let out = s.output(&[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("CAN interface octarmnone0"), "{err}");
    assert!(err.contains("ip link"), "{err}");
    assert!(!s.logs().exists());
    // `--check` leaves the bus alone (opening it would start the valve nodes): the same
    // configuration checks fine and says so.
    let out = s.output(&["--check"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("SocketCAN on octarmnone0 (not opened by --check"),
        "{text}"
    );
}

fn only_log(dir: &Path) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("log folder exists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(
        files[0]
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("rcs-"))
    );
    files[0].clone()
}

fn wait_for_flushed_log(dir: &Path) -> PathBuf {
    // Wait until the log holds arm records and at least one timing window (i.e. the loop
    // ran ~0.5 s and a flush happened), up to 20 s on a busy machine.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        std::thread::sleep(Duration::from_millis(300));
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if let Ok(back) = runlog::read_back(e.path())
                    && back.count("/rcs/arm") > 100
                    && back.count("/rcs/timing") > 0
                {
                    return e.path();
                }
            }
        }
        assert!(Instant::now() < deadline, "no flushed log appeared");
    }
}

#[test]
fn sigkilled_run_is_readable_up_to_its_last_flush() {
    let s = Setup::new(&[], &[]);
    let mut child = s.spawn();
    let path = wait_for_flushed_log(&s.logs());
    std::thread::sleep(Duration::from_millis(700));
    let before_kill = runlog::read_back(&path)
        .expect("readable while running")
        .count("/rcs/arm");
    child.kill().expect("SIGKILL");
    child.wait().expect("reaped");
    let back = runlog::read_back(&path).expect("readable after SIGKILL");
    assert!(!back.complete, "no footer after SIGKILL");
    assert!(back.count("/rcs/arm") >= before_kill);
    for topic in ["/rcs/arm", "/rcs/timing", "/tf", "/arm/scene"] {
        assert!(back.count(topic) > 0, "{topic}: {:?}", back.channels);
    }
    assert_eq!(only_log(&s.logs()), path);

    // `rcs replay` re-runs it up to its last flush, bit for bit.
    let out = Command::new(env!("CARGO_BIN_EXE_rcs"))
        .arg("replay")
        .arg(&path)
        .output()
        .expect("rcs replay");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("log cut short"), "{text}");
    assert!(text.contains("identical bit for bit"), "{text}");
}

#[test]
fn replay_of_a_file_that_is_not_a_log_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bogus = dir.path().join("not-a-log.mcap");
    std::fs::write(&bogus, b"hello").expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_rcs"))
        .arg("replay")
        .arg(&bogus)
        .output()
        .expect("rcs replay");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not-a-log.mcap"), "{err}");
}

#[test]
fn sigint_finishes_the_log_cleanly() {
    let s = Setup::new(&[], &[]);
    let mut child = s.spawn();
    let path = wait_for_flushed_log(&s.logs());
    // SAFETY: plain kill(2) on our own child's pid.
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(rc, 0);
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        assert!(Instant::now() < deadline, "rcs did not stop on SIGINT");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    let back = runlog::read_back(&path).expect("readable");
    assert!(back.complete, "summary and footer written");
    for (topic, _) in rcs::logrec::channels() {
        assert!(back.channels.contains_key(topic), "{topic} registered");
    }
    let timing = logschema::read_topic::<logschema::rcs::Timing>(&path).expect("timing");
    let kinds: Vec<String> = timing.into_iter().map(|m| m.message.kind).collect();
    assert!(kinds.iter().any(|k| k == "baseline"), "{kinds:?}");
    assert!(kinds.iter().any(|k| k == "run"), "{kinds:?}");

    // The log carries what a reader needs without the config files: both files' text,
    // the arm's limits, and setpoints in full precision.
    let config = logschema::read_topic::<logschema::rcs::Config>(&path).expect("config");
    assert_eq!(config.len(), 1);
    let c = &config[0].message;
    let rcs_text = std::fs::read_to_string(s.config()).expect("config text");
    assert_eq!(c.rcs_toml, rcs_text);
    assert!(c.arm_toml.contains("[[section]]"));
    let sections = &c.arm.as_ref().expect("arm limits").sections;
    assert_eq!(sections.len(), 3);
    let arm = rcs::config::RcsConfig::load(&s.config())
        .expect("config")
        .arm;
    for (j, sc) in sections.iter().zip(&arm.sections) {
        let r = sc.geometry.length_limits();
        assert_eq!(j.length_min_m, r.min_m);
        assert_eq!(j.length_max_m, r.max_m);
        assert!(j.max_curvature_per_m_at_mid_length > 0.0);
    }
    let arm_recs = logschema::read_topic::<logschema::rcs::Arm>(&path).expect("arm");
    let v = &arm_recs[0].message;
    let values: Vec<f64> = v
        .setpoint_length_m
        .iter()
        .chain(&v.setpoint_curvature_per_m)
        .chain(&v.length_setpoints_m)
        .copied()
        .collect();
    assert!(
        values.iter().any(|x| f64::from(*x as f32) != *x),
        "setpoints are written in full precision: {values:?}"
    );
}

#[test]
fn arm_override_selects_another_arm_file() {
    let setup = Setup::new(&[], &[]);
    let six = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/six-section.toml");
    let out = setup.output(&["--arm", six.to_str().expect("utf-8 path"), "--check"]);
    let text =
        String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("6 sections, 18 valves"), "{text}");

    let missing = setup.output(&["--arm", "/nonexistent/arm.toml", "--check"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/arm.toml"));
}

/// `--duration-s` outside (0, 1e9] or not a number is a usage error (exit 2, a message
/// naming the option), never a panic in the float-to-`Duration` conversion (it was exit
/// 101 for 1e20).
#[test]
fn extreme_durations_are_refused_with_a_clear_message() {
    let s = Setup::new(&[], &[]);
    for bad in ["1e20", "inf", "NaN", "-1", "0", "1e10", "soon"] {
        let out = s.output(&["--no-log", &format!("--duration-s={bad}")]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--duration-s"), "{bad}: {err}");
        assert!(!err.contains("panicked"), "{bad}: {err}");
    }
    let out = s.output(&["--no-log", "--duration-s", "0.3"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `--check` validates and says what a run would create, but writes nothing: no key, no
/// log, no log folder.
#[test]
fn check_writes_nothing_and_says_what_a_run_would_create() {
    let setup = Setup::new(&[], &[]);
    let before: Vec<_> = std::fs::read_dir(setup.dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    let out = setup.output(&["--check"]);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("a run would create it"), "{text}");
    assert!(text.contains("a run would write"), "{text}");
    assert!(text.contains("nothing was written"), "{text}");
    let after: Vec<_> = std::fs::read_dir(setup.dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(before, after, "--check created files");
    assert!(!setup.logs().exists());
}
