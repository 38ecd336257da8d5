//! Crash safety: a run that is SIGKILLed (a real child process) or simply never finished
//! (`mem::forget`) leaves a file readable up to its last flush, by `runlog::read_back` and by
//! the mcap crate's own `MessageStream`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use runlog::{Record, RunLogBuilder};

#[derive(Clone, Copy)]
struct Tick {
    i: u64,
    pressures_kpa: [f64; 9],
}

impl Record for Tick {
    fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        serde_json::to_writer(
            out,
            &serde_json::json!({"i": self.i, "pressures_kpa": self.pressures_kpa}),
        )
    }
}

const BEFORE: u64 = 500;
const AFTER: u64 = 100;
const CHILD_ENV: &str = "RUNLOG_CRASH_CHILD_DIR";

fn wait_for(what: &str, mut ok: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !ok() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Writes `BEFORE` ticks, waits for a time-based flush to cover them, writes `AFTER` more
/// and returns the live log (for the caller to kill or forget).
fn write_then_wait_for_flush(path: &Path, marker_dir: Option<&Path>) -> runlog::RunLog<Tick> {
    let mut b = RunLogBuilder::<Tick>::create_file(path)
        .expect("create")
        .flush_interval(Duration::from_millis(100));
    let ch = b
        .register_json("/rcs/tick", "octarm.Tick", r#"{"type":"object"}"#)
        .expect("register");
    let empty = b
        .register_json("/rcs/fault", "octarm.Fault", "{}")
        .expect("register");
    let _ = empty;
    let log = b.start().expect("start");
    let tx = log.sender();
    for i in 0..BEFORE {
        assert!(tx.send(
            ch,
            i,
            Tick {
                i,
                pressures_kpa: [101.3; 9]
            }
        ));
    }
    wait_for("a flush covering the first batch", || {
        log.stats().flushed >= BEFORE
    });
    if let Some(d) = marker_dir {
        std::fs::write(d.join("flushed"), b"").expect("marker");
    }
    for i in BEFORE..BEFORE + AFTER {
        assert!(tx.send(
            ch,
            i,
            Tick {
                i,
                pressures_kpa: [101.3; 9]
            }
        ));
    }
    log
}

fn check_unfinished(path: &Path) {
    let rb = runlog::read_back(path).expect("read_back");
    assert!(!rb.complete);
    assert!(rb.stopped_by.is_some());
    // Every channel is there, also one that never had a message.
    assert!(rb.channels.contains_key("/rcs/fault"));
    assert!(rb.channels.contains_key(runlog::STATS_TOPIC));
    let n = rb.count("/rcs/tick");
    assert!((BEFORE..=BEFORE + AFTER).contains(&n), "{n} ticks survived");
    // What survived is a gap-free prefix.
    let msgs = runlog::read_topic(path, "/rcs/tick").expect("read_topic");
    for (k, m) in msgs.iter().enumerate() {
        assert_eq!(m.sequence as usize, k + 1);
        assert_eq!(m.log_time_ns, k as u64);
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
        assert_eq!(v["i"], k as u64);
    }
    // The mcap crate's streaming reader reads the same messages, then reports the torn end.
    let bytes = std::fs::read(path).expect("read");
    let mut streamed = 0;
    let mut ended_in_error = false;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        match m {
            Ok(m) if m.channel.topic == "/rcs/tick" => streamed += 1,
            Ok(_) => {}
            Err(_) => {
                ended_in_error = true;
                break;
            }
        }
    }
    assert_eq!(streamed, n);
    assert!(ended_in_error);
}

/// Child side of `sigkill_loses_at_most_the_last_flush` (does nothing in a normal run).
#[test]
fn crash_child() {
    let Some(dir) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let dir = PathBuf::from(dir);
    let log = write_then_wait_for_flush(&dir.join("run.mcap"), Some(&dir));
    std::fs::write(dir.join("ready"), b"").expect("marker");
    // Keep the run alive (writer thread running, file unfinished) until killed.
    loop {
        std::thread::sleep(Duration::from_secs(1));
        let _ = log.stats();
    }
}

#[test]
fn sigkill_loses_at_most_the_last_flush() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args(["--exact", "crash_child", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, dir.path())
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("spawn child");
    let ready = dir.path().join("ready");
    let deadline = Instant::now() + Duration::from_secs(60);
    while !ready.exists() {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("child exited early: {status}");
        }
        assert!(Instant::now() < deadline, "child never got ready");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("SIGKILL"); // std's kill is SIGKILL on Unix
    let status = child.wait().expect("wait");
    assert!(!status.success());
    check_unfinished(&dir.path().join("run.mcap"));
}

#[test]
fn never_finished_file_is_readable_up_to_its_last_flush() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("forgot.mcap");
    let log = write_then_wait_for_flush(&path, None);
    // Neither finish nor drop: the summary and footer are never written. The writer thread
    // lives on (and keeps flushing), so the count may grow, never shrink.
    std::mem::forget(log);
    check_unfinished(&path);
}
