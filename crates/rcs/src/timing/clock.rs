//! Time as a newtype and the clock behind a trait, so timing logic runs on a
//! [`MockClock`] in tests and on CLOCK_MONOTONIC ([`MonotonicClock`]) in the RCS.

use core::cell::Cell;
use core::time::Duration;

/// A point on a monotonic clock, in nanoseconds since the clock's arbitrary epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp(u64);

impl Timestamp {
    /// From nanoseconds.
    #[must_use]
    pub const fn from_nanos(ns: u64) -> Self {
        Self(ns)
    }

    /// Nanoseconds since the epoch.
    #[must_use]
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// `self − earlier`, zero if `earlier` is later.
    #[must_use]
    pub fn saturating_since(self, earlier: Self) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    /// `self + ns`, saturating.
    #[must_use]
    pub fn plus_nanos(self, ns: u64) -> Self {
        Self(self.0.saturating_add(ns))
    }
}

/// A monotonic clock that can sleep until an absolute time.
pub trait Clock {
    /// The present.
    fn now(&self) -> Timestamp;
    /// Sleeps until `t` (returns at once if `t` has passed).
    fn sleep_until(&self, t: Timestamp);
    /// Busy-waits on the clock until `t` (the last part of a hybrid wait).
    fn spin_until(&self, t: Timestamp) {
        while self.now() < t {
            core::hint::spin_loop();
        }
    }
}

/// CLOCK_MONOTONIC, with absolute `clock_nanosleep(TIMER_ABSTIME)` so that sleeping
/// never accumulates drift.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now(&self) -> Timestamp {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        Timestamp(
            (ts.tv_sec as u64)
                .saturating_mul(1_000_000_000)
                .saturating_add(ts.tv_nsec as u64),
        )
    }

    fn sleep_until(&self, t: Timestamp) {
        let ts = libc::timespec {
            tv_sec: (t.0 / 1_000_000_000) as libc::time_t,
            tv_nsec: (t.0 % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    core::ptr::null_mut(),
                )
            };
            if rc != libc::EINTR {
                break;
            }
        }
    }
}

/// A clock for tests: time moves only when told to (or when slept on), and every
/// sleep can be made to wake late by a set latency, or by a one-off stall.
#[derive(Debug, Default)]
pub struct MockClock {
    now: Cell<u64>,
    wake_latency: Cell<u64>,
    stall_once: Cell<u64>,
}

impl MockClock {
    /// A mock clock at `start_ns`.
    #[must_use]
    pub fn new(start_ns: u64) -> Self {
        Self {
            now: Cell::new(start_ns),
            ..Self::default()
        }
    }

    /// Moves time forward by `ns`.
    pub fn advance_ns(&self, ns: u64) {
        self.now.set(self.now.get().saturating_add(ns));
    }

    /// Every sleep wakes `ns` after its deadline.
    pub fn set_wake_latency_ns(&self, ns: u64) {
        self.wake_latency.set(ns);
    }

    /// The next sleep wakes `ns` late (a scheduling stall), once.
    pub fn stall_next_sleep_ns(&self, ns: u64) {
        self.stall_once.set(ns);
    }
}

impl Clock for MockClock {
    fn now(&self) -> Timestamp {
        Timestamp(self.now.get())
    }

    fn sleep_until(&self, t: Timestamp) {
        let late = self.wake_latency.get() + self.stall_once.replace(0);
        self.now.set(self.now.get().max(t.0.saturating_add(late)));
    }

    /// Spinning reaches `t` exactly (time moves by itself while spinning).
    fn spin_until(&self, t: Timestamp) {
        self.now.set(self.now.get().max(t.0));
    }
}
