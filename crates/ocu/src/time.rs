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
    /// The current monotonic time.
    fn now(&self) -> MonoTime;
}

/// The real monotonic clock, with its origin at construction.
#[derive(Debug, Clone)]
pub struct SystemClock {
    origin: std::time::Instant,
}

impl SystemClock {
    /// A clock whose origin is now.
    #[must_use]
    pub fn new() -> Self {
        Self {
            origin: std::time::Instant::now(),
        }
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
}

/// A clock advanced by hand (tests).
#[derive(Debug, Clone, Default)]
pub struct ManualClock {
    micros: Arc<AtomicU64>,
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
}

impl Clock for ManualClock {
    fn now(&self) -> MonoTime {
        MonoTime::from_micros(self.micros.load(Ordering::SeqCst))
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
    fn manual_clock_advances() {
        let c = ManualClock::new();
        c.advance(Duration::from_millis(3));
        assert_eq!(c.now().as_micros(), 3000);
    }
}
