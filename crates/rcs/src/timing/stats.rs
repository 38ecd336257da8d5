//! Allocation-free loop statistics: fixed-size histograms (1 µs bins to 2 ms, 100 µs
//! bins to 102 ms, one overflow bin) for period, wake latency and work time, kept both
//! for the current window (reset at every status line) and for the whole run.

/// Bins of 1 µs below this (µs).
const FINE_LIMIT_US: u64 = 2_000;
/// Width of the coarse bins (µs).
const COARSE_US: u64 = 100;
/// Number of coarse bins (to 102 ms).
const COARSE_BINS: usize = 1_000;
const BINS: usize = FINE_LIMIT_US as usize + COARSE_BINS + 1;

/// A fixed-size histogram of durations in microseconds.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Box<[u32; BINS]>,
    count: u64,
    max_us: u64,
    sum_us: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// An empty histogram (allocates its bins once, here).
    #[must_use]
    pub fn new() -> Self {
        Self {
            bins: Box::new([0; BINS]),
            count: 0,
            max_us: 0,
            sum_us: 0,
        }
    }

    fn bin(us: u64) -> usize {
        if us < FINE_LIMIT_US {
            us as usize
        } else {
            (FINE_LIMIT_US as usize + ((us - FINE_LIMIT_US) / COARSE_US) as usize).min(BINS - 1)
        }
    }

    /// Lower edge (µs) of bin `i`.
    fn bin_floor_us(i: usize) -> u64 {
        if i < FINE_LIMIT_US as usize {
            i as u64
        } else {
            FINE_LIMIT_US + (i as u64 - FINE_LIMIT_US) * COARSE_US
        }
    }

    /// Records a duration in nanoseconds.
    pub fn record_ns(&mut self, ns: u64) {
        let us = ns / 1_000;
        let b = &mut self.bins[Self::bin(us)];
        *b = b.saturating_add(1);
        self.count += 1;
        self.max_us = self.max_us.max(us);
        self.sum_us = self.sum_us.saturating_add(us);
    }

    /// Number of samples.
    #[must_use]
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Largest sample (µs, exact).
    #[must_use]
    pub fn max_us(&self) -> u64 {
        self.max_us
    }

    /// Mean (µs).
    #[must_use]
    pub fn mean_us(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_us as f64 / self.count as f64
        }
    }

    /// The `q` quantile (0..=1) in µs: the lower edge of the bin holding it (exact to
    /// 1 µs below 2 ms, to 100 µs above), never above the maximum. 0 when empty.
    #[must_use]
    pub fn quantile_us(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return Self::bin_floor_us(i).min(self.max_us);
            }
        }
        self.max_us
    }

    /// Empties the histogram (no allocation).
    pub fn clear(&mut self) {
        self.bins.fill(0);
        self.count = 0;
        self.max_us = 0;
        self.sum_us = 0;
    }
}

/// Summary figures (µs) of one window or of the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StatsSnapshot {
    /// Ticks in the window.
    pub ticks: u64,
    /// Achieved rate (Hz) from the mean period.
    pub rate_hz: f64,
    /// Period median (µs).
    pub period_p50_us: u64,
    /// Period 99th percentile (µs).
    pub period_p99_us: u64,
    /// Longest period (µs).
    pub period_max_us: u64,
    /// Wake latency median (µs).
    pub wake_p50_us: u64,
    /// Wake latency 99th percentile (µs).
    pub wake_p99_us: u64,
    /// Longest wake latency (µs).
    pub wake_max_us: u64,
    /// Work (tick body) 99th percentile (µs).
    pub work_p99_us: u64,
    /// Longest work (µs).
    pub work_max_us: u64,
    /// Skipped deadlines in the window.
    pub overruns: u64,
}

/// Window and whole-run statistics of the loop.
#[derive(Debug, Clone, Default)]
pub struct LoopStats {
    period: Histogram,
    wake: Histogram,
    work: Histogram,
    overruns: u64,
    run_period: Histogram,
    run_wake: Histogram,
    run_work: Histogram,
    run_overruns: u64,
    last_window: StatsSnapshot,
}

impl LoopStats {
    /// Empty statistics.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Records one tick's wake-up figures.
    pub fn record_wake(&mut self, period_ns: u64, wake_latency_ns: u64, missed: u64) {
        self.period.record_ns(period_ns);
        self.wake.record_ns(wake_latency_ns);
        self.run_period.record_ns(period_ns);
        self.run_wake.record_ns(wake_latency_ns);
        self.overruns += missed;
        self.run_overruns += missed;
    }

    /// Records one tick's work time.
    pub fn record_work(&mut self, work_ns: u64) {
        self.work.record_ns(work_ns);
        self.run_work.record_ns(work_ns);
    }

    fn snap(
        period: &Histogram,
        wake: &Histogram,
        work: &Histogram,
        overruns: u64,
    ) -> StatsSnapshot {
        let mean = period.mean_us();
        StatsSnapshot {
            ticks: period.count(),
            rate_hz: if mean > 0.0 { 1e6 / mean } else { 0.0 },
            period_p50_us: period.quantile_us(0.5),
            period_p99_us: period.quantile_us(0.99),
            period_max_us: period.max_us(),
            wake_p50_us: wake.quantile_us(0.5),
            wake_p99_us: wake.quantile_us(0.99),
            wake_max_us: wake.max_us(),
            work_p99_us: work.quantile_us(0.99),
            work_max_us: work.max_us(),
            overruns,
        }
    }

    /// The current (open) window.
    #[must_use]
    pub fn window(&self) -> StatsSnapshot {
        Self::snap(&self.period, &self.wake, &self.work, self.overruns)
    }

    /// Closes the window: returns it, keeps it as [`LoopStats::last_window`], empties.
    pub fn close_window(&mut self) -> StatsSnapshot {
        let s = self.window();
        self.last_window = s;
        self.period.clear();
        self.wake.clear();
        self.work.clear();
        self.overruns = 0;
        s
    }

    /// The last closed window, or the open one if none was closed yet.
    #[must_use]
    pub fn last_window(&self) -> StatsSnapshot {
        if self.last_window.ticks == 0 {
            self.window()
        } else {
            self.last_window
        }
    }

    /// The whole run's wake latency histogram.
    #[must_use]
    pub fn run_wake(&self) -> &Histogram {
        &self.run_wake
    }

    /// The whole run's period histogram.
    #[must_use]
    pub fn run_period(&self) -> &Histogram {
        &self.run_period
    }

    /// The whole run.
    #[must_use]
    pub fn run(&self) -> StatsSnapshot {
        Self::snap(
            &self.run_period,
            &self.run_wake,
            &self.run_work,
            self.run_overruns,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles() {
        let mut h = Histogram::new();
        assert_eq!(h.quantile_us(0.99), 0);
        for us in 1..=100u64 {
            h.record_ns(us * 1_000);
        }
        assert_eq!(h.quantile_us(0.5), 50);
        assert_eq!(h.quantile_us(0.99), 99);
        assert_eq!(h.max_us(), 100);
        h.record_ns(50_000_000);
        assert_eq!(h.max_us(), 50_000);
        assert_eq!(h.quantile_us(1.0), 50_000);
        h.record_ns(u64::MAX);
        assert!(h.quantile_us(1.0) <= h.max_us());
        h.clear();
        assert_eq!(h.count(), 0);
    }

    #[test]
    fn windows() {
        let mut s = LoopStats::new();
        for _ in 0..10 {
            s.record_wake(2_000_000, 10_000, 0);
            s.record_work(50_000);
        }
        s.record_wake(40_000_000, 38_000_000, 19);
        let w = s.close_window();
        assert_eq!((w.ticks, w.overruns, w.period_max_us), (11, 19, 40_000));
        assert_eq!(w.period_p50_us, 2_000);
        assert_eq!(s.window().ticks, 0);
        assert_eq!(s.last_window(), w);
        assert_eq!(s.run().overruns, 19);
    }
}
