//! Monotonic time as a newtype, and the clock trait the binary's loop reads.
//!
//! The pure cores ([`crate::operator`], [`crate::script`]) take a [`MonoTime`] as an argument
//! and never read a clock; only the application loop does, through [`Clock`], so tests can
//! drive everything with a [`ManualClock`].

use core::time::Duration;
use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A point on the OCU's monotonic clock, in microseconds since the clock's origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize)]
pub struct MonoTime {
    micros: u64,
}

impl MonoTime {
    /// The clock's origin.
    pub const ZERO: MonoTime = MonoTime { micros: 0 };

    /// From microseconds since the origin.
    #[must_use]
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// From seconds since the origin (negative or non-finite → origin; saturating).
    #[must_use]
    pub fn from_secs_f64(secs: f64) -> Self {
        if secs.is_finite() && secs > 0.0 {
            // `as` saturates for out-of-range floats.
            Self::from_micros((secs * 1e6).round() as u64)
        } else {
            Self::ZERO
        }
    }

    /// Microseconds since the origin.
    #[must_use]
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// Time elapsed since `earlier` (zero if `earlier` is later).
    #[must_use]
    pub fn saturating_since(self, earlier: MonoTime) -> Duration {
        Duration::from_micros(self.micros.saturating_sub(earlier.micros))
    }

    /// This time plus `d` (saturating).
    #[must_use]
    pub fn saturating_add(self, d: Duration) -> MonoTime {
        let add = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        MonoTime::from_micros(self.micros.saturating_add(add))
    }
}

/// Where the application loop gets the time from.
pub trait Clock: Send + Sync {
    /// The current monotonic time. It stops while the host is suspended (Linux
    /// `CLOCK_MONOTONIC`, as Rust's `Instant`), as the link's `sent_at_us` stamps do.
    fn now(&self) -> MonoTime;

    /// How long the host has been suspended since the clock's origin, as far as the clock
    /// can tell (`CLOCK_BOOTTIME − CLOCK_MONOTONIC` on Linux; zero where unknown). A jump
    /// means the host slept: the RCS's clock ran on, so every command of the current
    /// session now looks late to it (docs/protocol.md §7) and a new session is needed.
    fn suspended(&self) -> Duration {
        Duration::ZERO
    }

    /// `t` on the host's system-wide `CLOCK_MONOTONIC`, ns (`None` for clocks that are not
    /// tied to it). Logged beside the OCU's own times so that its log can be joined with the
    /// RCS's, whose times are `CLOCK_MONOTONIC` too (one machine: latency measurement).
    fn mono_ns(&self, t: MonoTime) -> Option<u64> {
        let _ = t;
        None
    }
}

/// Notices a host suspend from [`Clock::suspended`] jumps (pure, time passed in).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SuspendWatch {
    threshold: Duration,
    last: Option<Duration>,
}

impl SuspendWatch {
    /// Jumps larger than this are a suspend (smaller ones are clock read noise).
    pub const DEFAULT_THRESHOLD: Duration = Duration::from_millis(50);

    /// A watch with the default threshold.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            threshold: Self::DEFAULT_THRESHOLD,
            last: None,
        }
    }

    /// Feed the clock's current [`Clock::suspended`]; returns how long the host slept if it
    /// did since the previous call.
    pub fn observe(&mut self, suspended: Duration) -> Option<Duration> {
        let jump = self.last.map(|l| suspended.saturating_sub(l));
        self.last = Some(suspended);
        jump.filter(|j| *j > self.threshold)
    }
}

impl Default for SuspendWatch {
    fn default() -> Self {
        Self::new()
    }
}

/// The real monotonic clock, with its origin at construction.
#[derive(Debug, Clone)]
pub struct SystemClock {
    origin: std::time::Instant,
    origin_mono_ns: Option<u64>,
    suspended_at_origin: Duration,
}

impl SystemClock {
    /// A clock whose origin is now.
    #[must_use]
    pub fn new() -> Self {
        let origin = std::time::Instant::now();
        // Rust's `Instant` is CLOCK_MONOTONIC on Linux; read right after it, the two
        // origins differ by well under the microsecond the OCU's times are counted in.
        let origin_mono_ns = monotonic_ns();
        Self {
            origin,
            origin_mono_ns,
            suspended_at_origin: boot_minus_monotonic(),
        }
    }
}

/// `CLOCK_MONOTONIC` now, ns (Linux; `None` elsewhere or if it cannot be read).
fn monotonic_ns() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; clock_gettime only writes it.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        (rc == 0).then(|| {
            u64::try_from(ts.tv_sec)
                .unwrap_or(0)
                .saturating_mul(1_000_000_000)
                .saturating_add(u64::try_from(ts.tv_nsec).unwrap_or(0))
        })
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

/// `CLOCK_BOOTTIME − CLOCK_MONOTONIC`: the time this host has spent suspended since boot
/// (Linux; zero elsewhere or if a clock cannot be read).
fn boot_minus_monotonic() -> Duration {
    #[cfg(target_os = "linux")]
    {
        let read = |id: libc::clockid_t| {
            let mut ts = libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            };
            // SAFETY: `ts` is a valid, writable timespec; clock_gettime only writes it.
            let rc = unsafe { libc::clock_gettime(id, &mut ts) };
            (rc == 0).then(|| {
                Duration::new(
                    u64::try_from(ts.tv_sec).unwrap_or(0),
                    u32::try_from(ts.tv_nsec).unwrap_or(0),
                )
            })
        };
        match (read(libc::CLOCK_BOOTTIME), read(libc::CLOCK_MONOTONIC)) {
            (Some(b), Some(m)) => b.saturating_sub(m),
            _ => Duration::ZERO,
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        Duration::ZERO
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for SystemClock {
    fn now(&self) -> MonoTime {
        let us = self.origin.elapsed().as_micros();
        MonoTime::from_micros(u64::try_from(us).unwrap_or(u64::MAX))
    }

    fn suspended(&self) -> Duration {
        boot_minus_monotonic().saturating_sub(self.suspended_at_origin)
    }

    fn mono_ns(&self, t: MonoTime) -> Option<u64> {
        self.origin_mono_ns
            .map(|o| o.saturating_add(t.as_micros().saturating_mul(1000)))
    }
}

/// A clock advanced by hand (tests).
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    micros: Arc<AtomicU64>,
    suspended_micros: Arc<AtomicU64>,
}

impl ManualClock {
    /// A manual clock at the origin.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Move the clock forward by `d`.
    pub fn advance(&self, d: Duration) {
        let add = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        self.micros.fetch_add(add, Ordering::SeqCst);
    }

    /// Set the clock to `t`.
    pub fn set(&self, t: MonoTime) {
        self.micros.store(t.as_micros(), Ordering::SeqCst);
    }

    /// Simulate a host suspend of `d`: [`Clock::now`] does not move (as a real monotonic
    /// clock), [`Clock::suspended`] grows by `d`.
    pub fn suspend(&self, d: Duration) {
        let add = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        self.suspended_micros.fetch_add(add, Ordering::SeqCst);
    }
}

impl Clock for ManualClock {
    fn now(&self) -> MonoTime {
        MonoTime::from_micros(self.micros.load(Ordering::SeqCst))
    }

    fn suspended(&self) -> Duration {
        Duration::from_micros(self.suspended_micros.load(Ordering::SeqCst))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn since_saturates_and_add_saturates() {
        let a = MonoTime::from_micros(10);
        let b = MonoTime::from_micros(25);
        assert_eq!(b.saturating_since(a), Duration::from_micros(15));
        assert_eq!(a.saturating_since(b), Duration::ZERO);
        assert_eq!(
            MonoTime::from_micros(u64::MAX - 1).saturating_add(Duration::from_secs(1)),
            MonoTime::from_micros(u64::MAX)
        );
        assert_eq!(MonoTime::from_secs_f64(-1.0), MonoTime::ZERO);
        assert_eq!(MonoTime::from_secs_f64(f64::NAN), MonoTime::ZERO);
        assert_eq!(MonoTime::from_secs_f64(1.5).as_micros(), 1_500_000);
    }

    #[test]
    fn suspend_watch_reports_jumps_only() {
        let c = ManualClock::new();
        let mut w = SuspendWatch::new();
        assert_eq!(
            w.observe(c.suspended()),
            None,
            "first reading sets the base"
        );
        c.advance(Duration::from_secs(1));
        assert_eq!(w.observe(c.suspended()), None);
        c.suspend(Duration::from_millis(20));
        assert_eq!(w.observe(c.suspended()), None, "below the threshold");
        c.suspend(Duration::from_secs(10));
        assert_eq!(w.observe(c.suspended()), Some(Duration::from_secs(10)));
        assert_eq!(w.observe(c.suspended()), None, "reported once");
        assert_eq!(
            c.now().as_micros(),
            1_000_000,
            "the monotonic clock stood still"
        );
    }

    #[test]
    fn system_clock_reports_no_suspend_while_awake() {
        let c = SystemClock::new();
        assert!(c.suspended() < Duration::from_secs(1));
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn system_clock_maps_onto_clock_monotonic() {
        let c = SystemClock::new();
        let before = monotonic_ns().unwrap();
        let t = c.now();
        let after = monotonic_ns().unwrap();
        let m = c.mono_ns(t).unwrap();
        // µs resolution: the mapped time may sit up to 1 µs before the first reading.
        assert!(
            m + 1_000 >= before && m <= after + 1_000,
            "{before} <= {m} <= {after}"
        );
    }

    #[test]
    fn manual_clock_advances() {
        let c = ManualClock::new();
        c.advance(Duration::from_millis(3));
        assert_eq!(c.now().as_micros(), 3000);
    }
}
