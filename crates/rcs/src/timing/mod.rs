//! Loop timing: a clock behind a trait ([`clock`]), absolute deadlines without drift or
//! catch-up bursts ([`schedule`]), and allocation-free statistics ([`stats`]).

pub mod clock;
pub mod schedule;
pub mod stats;
pub mod wait;

pub use clock::{Clock, MockClock, MonotonicClock, Timestamp};
pub use schedule::{Scheduler, TickTiming};
pub use stats::{Histogram, LoopStats, StatsSnapshot};
pub use wait::{WaitMode, Waited};

/// Runs a bare sleep-until loop for `duration_ns` at `period_ns` and returns the wake
/// latency histogram: what the machine gives a loop that does nothing (the cyclictest
/// idea), to set beside the control loop's own wake latency.
pub fn measure_baseline<C: Clock>(clock: &C, period_ns: u64, duration_ns: u64) -> Histogram {
    let mut h = Histogram::new();
    let start = clock.now();
    let mut sched = Scheduler::new(start, period_ns, 2.0);
    while clock.now().saturating_since(start).as_nanos() < u128::from(duration_ns) {
        clock.sleep_until(sched.deadline());
        let t = sched.on_wake(clock.now());
        h.record_ns(t.wake_latency_ns);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn baseline_on_a_mock_clock_counts_ticks() {
        let c = MockClock::new(0);
        c.set_wake_latency_ns(3_000);
        let h = measure_baseline(&c, 2_000_000, 100_000_000);
        assert!((49..=51).contains(&h.count()), "{}", h.count());
        assert_eq!(h.quantile_us(0.5), 3);
    }
}
