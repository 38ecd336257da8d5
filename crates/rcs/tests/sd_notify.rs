//! The systemd notify protocol against a fake `$NOTIFY_SOCKET` (docs/deploy.md section 4):
//! the real loop ([`rcs::run::run_loop`] on the emulated plant) with the `rcs-notify`
//! thread started from the environment, as `rcs` does under systemd. `READY=1` arrives,
//! then `WATCHDOG=1` while the loop ticks; while the loop is stalled (its clock's sleep
//! held by the test: a stall hook) no `WATCHDOG=1` comes; pings resume when it runs
//! again; `STOPPING=1` comes once at the stop.
//!
//! Behaviour only, never timing: the test waits for the notifier's own check count (a
//! finished check has sent its datagram), and its receive timeouts are generous upper
//! bounds that only a dead notifier would hit.
//!
//! One test in this binary: it sets `NOTIFY_SOCKET` and `WATCHDOG_USEC` for the process.

use std::io::ErrorKind;
use std::os::unix::net::UnixDatagram;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use rcs::config::RcsConfig;
use rcs::notify::{LoopProgress, Notifier};
use rcs::run::{RunOptions, plant_from_config, prepare, run_loop};
use rcs::timing::{Clock, MonotonicClock, Timestamp};

/// The real clock, whose sleep blocks while the test holds the gate closed.
struct GatedClock {
    open: Arc<AtomicBool>,
    parked: Arc<AtomicBool>,
}

impl Clock for GatedClock {
    fn now(&self) -> Timestamp {
        MonotonicClock.now()
    }

    fn sleep_until(&self, t: Timestamp) {
        if !self.open.load(Ordering::SeqCst) {
            self.parked.store(true, Ordering::SeqCst);
            while !self.open.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(1));
            }
            self.parked.store(false, Ordering::SeqCst);
        }
        MonotonicClock.sleep_until(t);
    }
}

/// The next datagram as text (blocking, with the socket's generous timeout).
fn recv(sock: &UnixDatagram) -> String {
    let mut buf = [0u8; 512];
    let n = sock.recv(&mut buf).expect("a notify datagram");
    String::from_utf8_lossy(&buf[..n]).into_owned()
}

/// Waits (without a deadline on real time) until `cond` holds.
fn wait_for(what: &str, cond: impl Fn() -> bool) {
    for _ in 0..60_000 {
        if cond() {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("gave up waiting for {what}");
}

/// Every datagram queued now.
fn drain(sock: &UnixDatagram) -> Vec<String> {
    sock.set_nonblocking(true).expect("nonblocking");
    let mut out = Vec::new();
    let mut buf = [0u8; 512];
    loop {
        match sock.recv(&mut buf) {
            Ok(n) => out.push(String::from_utf8_lossy(&buf[..n]).into_owned()),
            Err(e) if e.kind() == ErrorKind::WouldBlock => break,
            Err(e) => panic!("recv: {e}"),
        }
    }
    sock.set_nonblocking(false).expect("blocking");
    out
}

#[test]
fn ready_then_pings_while_ticking_none_while_stalled_then_stopping() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sock_path = dir.path().join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).expect("bind the fake notify socket");
    sock.set_read_timeout(Some(Duration::from_secs(20)))
        .expect("timeout");
    // SAFETY: the only test of this binary, before it starts any thread that reads the
    // environment.
    unsafe {
        std::env::set_var("NOTIFY_SOCKET", &sock_path);
        // 100 ms: the notifier checks every 50 ms.
        std::env::set_var("WATCHDOG_USEC", "100000");
        std::env::remove_var("WATCHDOG_PID");
    }

    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.enabled = false;
    cfg.loop_.baseline_s = 0.0;
    let plant = plant_from_config(&cfg).expect("plant");
    let progress = LoopProgress::new();
    let prepared = prepare(cfg, plant)
        .expect("prepare")
        .with_progress(progress.clone());

    let stop = Arc::new(AtomicBool::new(false));
    let notifier = Notifier::from_env(progress.clone(), Arc::clone(&stop))
        .expect("thread")
        .expect("NOTIFY_SOCKET is set");
    let open = Arc::new(AtomicBool::new(true));
    let parked = Arc::new(AtomicBool::new(false));
    let lp = {
        let (open, parked, stop) = (Arc::clone(&open), Arc::clone(&parked), Arc::clone(&stop));
        std::thread::spawn(move || {
            let clock = GatedClock { open, parked };
            run_loop(prepared, &clock, &stop, &RunOptions::default(), |_| {})
        })
    };

    assert_eq!(recv(&sock), "READY=1\nSTATUS=control loop running\n");
    assert!(
        progress.ticks() > 0,
        "READY=1 only after the loop's first tick"
    );
    for _ in 0..3 {
        assert_eq!(recv(&sock), "WATCHDOG=1\n", "pings while the loop ticks");
    }

    // Stall the loop in its wait; the first check after the stall may still see the last
    // tick's progress, so drain after two checks, then watch ten more.
    open.store(false, Ordering::SeqCst);
    wait_for("the loop to stall", || parked.load(Ordering::SeqCst));
    let stalled_at = progress.ticks();
    let c0 = notifier.checks();
    wait_for("two checks", || notifier.checks() >= c0 + 2);
    drain(&sock);
    wait_for("ten more checks", || notifier.checks() >= c0 + 12);
    assert_eq!(progress.ticks(), stalled_at, "the loop did stall");
    assert_eq!(
        drain(&sock),
        Vec::<String>::new(),
        "no WATCHDOG=1 while the loop is stalled"
    );

    open.store(true, Ordering::SeqCst);
    assert_eq!(recv(&sock), "WATCHDOG=1\n", "pings resume with the loop");

    stop.store(true, Ordering::SeqCst);
    let summary = lp.join().expect("loop thread").expect("run");
    assert!(summary.stats.ticks > 0);
    // The stop flag alone makes the notifier send STOPPING=1 (pings may come before it).
    loop {
        let m = recv(&sock);
        if m == "STOPPING=1\n" {
            break;
        }
        assert_eq!(m, "WATCHDOG=1\n");
    }
    notifier.finish();
    assert_eq!(
        drain(&sock),
        Vec::<String>::new(),
        "nothing after STOPPING=1"
    );
}
