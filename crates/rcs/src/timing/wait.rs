//! How the loop waits for its next deadline (`loop.wait` in `config/rcs.toml`):
//!
//! - [`WaitMode::Sleep`]: one absolute `clock_nanosleep` to the deadline. Costs no CPU;
//!   wakes as late as the kernel's timer slack and scheduler make it (about 60–100 µs at
//!   the median on the VMs measured in `docs/performance.md`).
//! - [`WaitMode::Hybrid`]: sleep until `spin_ns` before the deadline, then spin on the
//!   clock until it passes. Wakes within a clock read of the deadline whenever the sleep
//!   returned within `spin_ns`; costs up to `spin_ns` of CPU per period (reported as
//!   [`Waited::spun_ns`]). A sleep that returns later than the deadline is not made worse.
//!
//! Spinning goes through [`Clock::spin_until`], so the mock clock of the tests never
//! loops.

use super::clock::{Clock, Timestamp};

/// The wait strategy of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaitMode {
    /// Sleep until the deadline.
    #[default]
    Sleep,
    /// Sleep until `spin_ns` before the deadline, then spin on the clock.
    Hybrid {
        /// How long before the deadline to stop sleeping (ns).
        spin_ns: u64,
    },
}

/// What one wait did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Waited {
    /// Time spent spinning (ns): the CPU the hybrid wait costs on top of the tick.
    pub spun_ns: u64,
}

impl WaitMode {
    /// Waits on `clock` until `deadline` (returns at once if it has passed).
    pub fn wait_until<C: Clock>(self, clock: &C, deadline: Timestamp) -> Waited {
        match self {
            Self::Sleep => {
                clock.sleep_until(deadline);
                Waited::default()
            }
            Self::Hybrid { spin_ns } => {
                let wake = Timestamp::from_nanos(deadline.as_nanos().saturating_sub(spin_ns));
                if clock.now() < wake {
                    clock.sleep_until(wake);
                }
                let from = clock.now();
                if from >= deadline {
                    return Waited::default();
                }
                clock.spin_until(deadline);
                Waited {
                    spun_ns: clock.now().as_nanos().saturating_sub(from.as_nanos()),
                }
            }
        }
    }

    /// A short name for banners and reports.
    #[must_use]
    pub fn describe(self) -> String {
        match self {
            Self::Sleep => "sleep".into(),
            Self::Hybrid { spin_ns } => format!("hybrid (spin last {} us)", spin_ns / 1000),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::MockClock;

    #[test]
    fn sleep_wakes_as_late_as_the_clock_makes_it() {
        let c = MockClock::new(0);
        c.set_wake_latency_ns(80_000);
        let w = WaitMode::Sleep.wait_until(&c, Timestamp::from_nanos(1_000_000));
        assert_eq!(c.now().as_nanos(), 1_080_000);
        assert_eq!(w.spun_ns, 0);
    }

    #[test]
    fn hybrid_absorbs_a_sleep_latency_shorter_than_its_spin() {
        let c = MockClock::new(0);
        c.set_wake_latency_ns(80_000);
        let mode = WaitMode::Hybrid { spin_ns: 150_000 };
        let w = mode.wait_until(&c, Timestamp::from_nanos(1_000_000));
        // Slept until 850 µs, woke at 930 µs, spun to the deadline.
        assert_eq!(c.now().as_nanos(), 1_000_000);
        assert_eq!(w.spun_ns, 70_000);
    }

    #[test]
    fn hybrid_does_not_spin_after_a_late_wake() {
        let c = MockClock::new(0);
        c.set_wake_latency_ns(200_000);
        let mode = WaitMode::Hybrid { spin_ns: 150_000 };
        let w = mode.wait_until(&c, Timestamp::from_nanos(1_000_000));
        assert_eq!(c.now().as_nanos(), 1_050_000);
        assert_eq!(w.spun_ns, 0);
    }

    #[test]
    fn hybrid_with_the_deadline_inside_the_spin_window_only_spins() {
        let c = MockClock::new(950_000);
        c.set_wake_latency_ns(1_000_000); // a sleep would wake far too late
        let mode = WaitMode::Hybrid { spin_ns: 150_000 };
        let w = mode.wait_until(&c, Timestamp::from_nanos(1_000_000));
        assert_eq!(c.now().as_nanos(), 1_000_000);
        assert_eq!(w.spun_ns, 50_000);
        // A passed deadline returns at once.
        let w = mode.wait_until(&c, Timestamp::from_nanos(10));
        assert_eq!((c.now().as_nanos(), w.spun_ns), (1_000_000, 0));
    }
}
