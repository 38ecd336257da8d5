//! systemd readiness and watchdog (the `sd_notify` protocol, `docs/deploy.md` section 4),
//! kept off the loop thread.
//!
//! The loop thread only bumps an atomic tick counter ([`LoopProgress::bump`]: one relaxed
//! add, no allocation, no system call). A notifier thread ([`Notifier`]) reads the counter
//! every half watchdog period and, through the `sd-notify` crate, sends to `$NOTIFY_SOCKET`:
//! - `READY=1` once, when the counter first moves (the loop has run a tick, after the
//!   start-up baseline and the plant's take-over);
//! - `WATCHDOG=1` at each check at which the counter moved since the previous check, and
//!   nothing while it stands still: a hung loop stops the pings, and systemd restarts the
//!   RCS after `WatchdogSec=`;
//! - `STOPPING=1` once, when the stop flag is set (SIGTERM, SIGINT) or the run ends.
//!
//! What to send at each check is decided by the pure [`PingGate`].

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use sd_notify::NotifyState;

/// The loop's tick counter, shared with the notifier thread.
#[derive(Debug, Clone, Default)]
pub struct LoopProgress(Arc<AtomicU64>);

impl LoopProgress {
    /// A counter at 0.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// One tick done (called by the loop thread; a relaxed atomic add, never blocks).
    pub fn bump(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }

    /// Ticks done so far.
    #[must_use]
    pub fn ticks(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// One message of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// `READY=1`.
    Ready,
    /// `WATCHDOG=1`.
    Watchdog,
    /// `STOPPING=1`.
    Stopping,
}

/// What to send at each check, from the tick count and the stop flag alone.
///
/// Rules: nothing after `Stopping`; `Stopping` once, as soon as `stopping` is seen; `Ready`
/// once, at the first check that sees a tick count above 0; after `Ready`, `Watchdog` at a
/// check whose tick count differs from the previous check's, if the watchdog is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PingGate {
    watchdog: bool,
    ready: bool,
    stopped: bool,
    last_ticks: u64,
}

impl PingGate {
    /// A gate before the loop's first tick; `watchdog`: whether systemd asked for pings.
    #[must_use]
    pub fn new(watchdog: bool) -> Self {
        Self {
            watchdog,
            ready: false,
            stopped: false,
            last_ticks: 0,
        }
    }

    /// The message to send at a check that reads `ticks` and the stop flag `stopping`.
    pub fn check(&mut self, ticks: u64, stopping: bool) -> Option<Message> {
        if self.stopped {
            return None;
        }
        if stopping {
            self.stopped = true;
            return Some(Message::Stopping);
        }
        let moved = ticks != self.last_ticks;
        self.last_ticks = ticks;
        if !self.ready {
            if ticks > 0 {
                self.ready = true;
                return Some(Message::Ready);
            }
            return None;
        }
        (self.watchdog && moved).then_some(Message::Watchdog)
    }

    /// Whether `Stopping` has been decided.
    #[must_use]
    pub fn stopped(&self) -> bool {
        self.stopped
    }
}

/// How often the notifier looks at the counter when systemd asked for no watchdog (to send
/// `READY=1` soon after the first tick, and `STOPPING=1`).
const CHECK_WITHOUT_WATCHDOG: Duration = Duration::from_millis(50);

/// The notifier thread (`rcs-notify`).
#[derive(Debug)]
pub struct Notifier {
    thread: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
    checks: Arc<AtomicU64>,
}

impl Notifier {
    /// Starts the notifier if the RCS runs under a service manager (`$NOTIFY_SOCKET` set);
    /// the watchdog is on if `$WATCHDOG_USEC` is set (and `$WATCHDOG_PID`, if set, is this
    /// process). `stop` is the RCS's stop flag: `STOPPING=1` goes out when it is set.
    ///
    /// # Errors
    /// The thread could not be started.
    pub fn from_env(progress: LoopProgress, stop: Arc<AtomicBool>) -> io::Result<Option<Self>> {
        if std::env::var_os("NOTIFY_SOCKET").is_none() {
            return Ok(None);
        }
        Self::start(progress, stop, sd_notify::watchdog_enabled()).map(Some)
    }

    /// Starts the notifier thread; `watchdog`: systemd's watchdog timeout (pings every half
    /// of it), or `None` for readiness and stopping only.
    ///
    /// # Errors
    /// The thread could not be started.
    pub fn start(
        progress: LoopProgress,
        stop: Arc<AtomicBool>,
        watchdog: Option<Duration>,
    ) -> io::Result<Self> {
        let interval = watchdog.map_or(CHECK_WITHOUT_WATCHDOG, |w| {
            (w / 2).max(Duration::from_millis(1))
        });
        let own_stop = Arc::new(AtomicBool::new(false));
        let checks = Arc::new(AtomicU64::new(0));
        let thread = {
            let (own_stop, checks) = (Arc::clone(&own_stop), Arc::clone(&checks));
            std::thread::Builder::new()
                .name("rcs-notify".into())
                .spawn(move || {
                    let mut gate = PingGate::new(watchdog.is_some());
                    loop {
                        let done = own_stop.load(Ordering::SeqCst);
                        let stopping = done || stop.load(Ordering::SeqCst);
                        if let Some(m) = gate.check(progress.ticks(), stopping) {
                            send(m);
                        }
                        checks.fetch_add(1, Ordering::SeqCst);
                        if done || gate.stopped() {
                            return;
                        }
                        std::thread::park_timeout(interval);
                    }
                })?
        };
        Ok(Self {
            thread: Some(thread),
            stop: own_stop,
            checks,
        })
    }

    /// Checks done so far (for tests: a check that has finished has sent its message).
    #[must_use]
    pub fn checks(&self) -> u64 {
        self.checks.load(Ordering::SeqCst)
    }

    /// Sends `STOPPING=1` (unless sent already) and ends the thread.
    pub fn finish(mut self) {
        self.shut_down();
    }

    fn shut_down(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}

impl Drop for Notifier {
    fn drop(&mut self) {
        self.shut_down();
    }
}

/// One message to `$NOTIFY_SOCKET`; a failure is logged (systemd then restarts or times
/// out the unit, which is the right outcome for an RCS it cannot hear).
fn send(m: Message) {
    let result = match m {
        Message::Ready => sd_notify::notify(&[
            NotifyState::Ready,
            NotifyState::Status("control loop running"),
        ]),
        Message::Watchdog => sd_notify::notify(&[NotifyState::Watchdog]),
        Message::Stopping => sd_notify::notify(&[NotifyState::Stopping]),
    };
    if let Err(e) = result {
        tracing::warn!("sd_notify {m:?} failed: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn ready_on_first_tick_then_pings_only_on_progress_then_stopping() {
        let mut g = PingGate::new(true);
        assert_eq!(g.check(0, false), None, "no tick yet: not ready");
        assert_eq!(g.check(0, false), None);
        assert_eq!(g.check(3, false), Some(Message::Ready));
        assert_eq!(g.check(3, false), None, "stalled: no ping");
        assert_eq!(g.check(9, false), Some(Message::Watchdog));
        assert_eq!(g.check(9, false), None);
        assert_eq!(g.check(10, true), Some(Message::Stopping));
        assert_eq!(g.check(20, false), None, "nothing after stopping");
        assert_eq!(g.check(30, true), None, "stopping only once");
    }

    #[test]
    fn without_watchdog_only_ready_and_stopping() {
        let mut g = PingGate::new(false);
        assert_eq!(g.check(1, false), Some(Message::Ready));
        assert_eq!(g.check(2, false), None);
        assert_eq!(g.check(2, true), Some(Message::Stopping));
    }

    #[test]
    fn stop_before_the_first_tick_sends_stopping_and_never_ready() {
        let mut g = PingGate::new(true);
        assert_eq!(g.check(0, true), Some(Message::Stopping));
        assert_eq!(g.check(5, false), None);
    }

    proptest! {
        /// Over any sequence of checks: at most one Ready, before every Watchdog; at most
        /// one Stopping, after which nothing; a Watchdog only at a check whose count moved.
        #[test]
        fn protocol_order_holds(steps in proptest::collection::vec((0u64..4, any::<bool>(), 0u8..20), 0..80)) {
            let mut g = PingGate::new(true);
            let (mut ticks, mut prev) = (0u64, 0u64);
            let (mut ready, mut stopped) = (false, false);
            for (inc, stop_flag, p) in steps {
                ticks += inc;
                let stopping = stop_flag && p == 0;
                let m = g.check(ticks, stopping);
                prop_assert!(!stopped || m.is_none(), "a message after Stopping");
                match m {
                    Some(Message::Ready) => { prop_assert!(!ready); ready = true; }
                    Some(Message::Watchdog) => {
                        prop_assert!(ready, "a ping before Ready");
                        prop_assert_ne!(ticks, prev, "a ping without progress");
                    }
                    Some(Message::Stopping) => stopped = true,
                    None => {}
                }
                prev = ticks;
            }
        }
    }
}
