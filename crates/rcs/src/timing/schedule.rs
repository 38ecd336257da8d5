//! Absolute deadlines: deadline `k` is `start + k·period`, never "now + period", so the
//! loop does not drift. After a stall the scheduler does **not** fire the missed ticks
//! in a burst: it skips to the first deadline after the wake-up, and counts the skipped
//! ones as overruns. The dt handed to the control path is the measured time since the
//! previous tick, bounded to `max_dt_periods` periods, so motion never jumps.

use super::clock::Timestamp;

/// Timing of one tick, as measured when the loop woke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickTiming {
    /// The deadline this tick was scheduled for.
    pub deadline: Timestamp,
    /// Wake-up minus deadline (ns).
    pub wake_latency_ns: u64,
    /// Time since the previous tick's wake-up (ns); the period for the first tick.
    pub period_ns: u64,
    /// Deadlines skipped because the loop woke too late for them.
    pub missed: u64,
    /// Time step for the control path (ns): `period_ns` bounded to `max_dt_periods`.
    pub dt_ns: u64,
}

impl TickTiming {
    /// `dt_ns` in seconds.
    #[must_use]
    pub fn dt_s(&self) -> f64 {
        self.dt_ns as f64 * 1e-9
    }
}

/// Deadline bookkeeping of a fixed-rate loop.
#[derive(Debug, Clone)]
pub struct Scheduler {
    period_ns: u64,
    max_dt_ns: u64,
    next: Timestamp,
    last_wake: Option<Timestamp>,
    overruns: u64,
}

impl Scheduler {
    /// The first deadline is `start + period`. `period_ns` must be > 0 (1 is used
    /// otherwise).
    #[must_use]
    pub fn new(start: Timestamp, period_ns: u64, max_dt_periods: f64) -> Self {
        let period_ns = period_ns.max(1);
        let max_dt_ns = (period_ns as f64 * max_dt_periods.max(1.0)) as u64;
        Self {
            period_ns,
            max_dt_ns,
            next: start.plus_nanos(period_ns),
            last_wake: None,
            overruns: 0,
        }
    }

    /// The period (ns).
    #[must_use]
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// When the loop should wake next.
    #[must_use]
    pub fn deadline(&self) -> Timestamp {
        self.next
    }

    /// Deadlines skipped so far.
    #[must_use]
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// The loop woke at `now` for the current deadline: measures, and moves the deadline
    /// to the first one after `now` (skipping, and counting, any that have passed).
    pub fn on_wake(&mut self, now: Timestamp) -> TickTiming {
        let deadline = self.next;
        let late = now.as_nanos().saturating_sub(deadline.as_nanos());
        let missed = late / self.period_ns;
        self.overruns += missed;
        self.next = deadline.plus_nanos((missed + 1).saturating_mul(self.period_ns));
        let period_ns = self.last_wake.map_or(self.period_ns, |w| {
            now.as_nanos().saturating_sub(w.as_nanos())
        });
        self.last_wake = Some(now);
        TickTiming {
            deadline,
            wake_latency_ns: late,
            period_ns,
            missed,
            dt_ns: period_ns.min(self.max_dt_ns),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timing::{Clock, MockClock};
    use proptest::prelude::*;

    const P: u64 = 2_000_000;

    #[test]
    fn no_drift_with_constant_latency() {
        let c = MockClock::new(1_000);
        c.set_wake_latency_ns(300_000);
        let mut s = Scheduler::new(c.now(), P, 2.0);
        for k in 1..=1000u64 {
            c.sleep_until(s.deadline());
            let t = s.on_wake(c.now());
            assert_eq!(
                t.deadline.as_nanos(),
                1_000 + k * P,
                "deadlines are absolute"
            );
            assert_eq!(t.wake_latency_ns, 300_000);
            assert_eq!(t.missed, 0);
        }
        assert_eq!(s.overruns(), 0);
    }

    #[test]
    fn stall_skips_without_burst_and_bounds_dt() {
        let c = MockClock::new(0);
        let mut s = Scheduler::new(c.now(), P, 2.0);
        c.sleep_until(s.deadline());
        s.on_wake(c.now());
        c.stall_next_sleep_ns(31_000_000); // a 31 ms stall
        c.sleep_until(s.deadline());
        let t = s.on_wake(c.now());
        assert_eq!(t.missed, 15);
        assert_eq!(t.dt_ns, 2 * P, "dt bounded to 2 periods");
        assert!(t.period_ns > 30_000_000);
        // The next deadline is in the future: no catch-up burst.
        assert!(s.deadline() > c.now());
        assert!(s.deadline().as_nanos() - c.now().as_nanos() <= P);
        c.sleep_until(s.deadline());
        let t2 = s.on_wake(c.now());
        assert_eq!((t2.missed, t2.wake_latency_ns), (0, 0));
        assert_eq!(t2.deadline.as_nanos() % P, 0, "still on the original grid");
        assert_eq!(s.overruns(), 15);
    }

    proptest! {
        #[test]
        fn deadlines_stay_on_grid_and_ahead(lates in proptest::collection::vec(0u64..40_000_000, 1..200)) {
            let c = MockClock::new(0);
            let mut s = Scheduler::new(c.now(), P, 2.0);
            let mut missed_total = 0;
            for l in lates {
                c.stall_next_sleep_ns(l);
                c.sleep_until(s.deadline());
                let t = s.on_wake(c.now());
                missed_total += t.missed;
                prop_assert!(t.dt_ns <= 2 * P);
                prop_assert!(s.deadline() > c.now());
                prop_assert_eq!(s.deadline().as_nanos() % P, 0);
                prop_assert_eq!(t.missed, t.wake_latency_ns / P);
            }
            prop_assert_eq!(s.overruns(), missed_total);
        }
    }
}
