//! How the loop thread runs: `[loop]` (control rate, dt bound, start-up baseline, status
//! interval, the wait mode and its spin) and `[realtime]` (SCHED_FIFO priority, CPU pinning,
//! mlockall; each attempted and refused with a warning).

use config_error::{Ctx, opt_in, opt_int};

use super::ConfigError;
use super::raw::{RawLoop, RawRealtime};
use crate::timing::WaitMode;

/// Loop timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Upper bound of the dt handed to the synergy, in periods.
    pub max_dt_periods: f64,
    /// Length (s) of the bare sleep-until baseline measured at start-up (0 = off).
    pub baseline_s: f64,
    /// Interval (s) of the status line.
    pub status_interval_s: f64,
    /// How the loop waits for its deadlines (`loop.wait`, `loop.spin_us`).
    pub wait: WaitMode,
}

impl LoopConfig {
    /// The period (ns).
    #[must_use]
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }
}

/// Optional real-time settings; each is attempted and refused with a warning.
#[derive(Debug, Clone, PartialEq)]
pub struct RealtimeConfig {
    /// SCHED_FIFO priority 1..=99 for the loop thread; `None` = normal scheduling.
    pub sched_fifo_priority: Option<i32>,
    /// CPUs to pin the loop thread to (empty = no pinning).
    pub cpu_affinity: Vec<usize>,
    /// Lock all memory (mlockall).
    pub mlockall: bool,
}

/// `[loop]`: rate, dt bound, baseline, status interval and wait mode.
pub(super) fn validate_loop(ctx: Ctx<'_>, l: &RawLoop) -> Result<LoopConfig, ConfigError> {
    let rate_hz = opt_in(
        ctx,
        "loop.rate_hz",
        l.rate_hz.as_ref(),
        500.0,
        1.0,
        10_000.0,
    )?;
    Ok(LoopConfig {
        rate_hz,
        max_dt_periods: opt_in(
            ctx,
            "loop.max_dt_periods",
            l.max_dt_periods.as_ref(),
            2.0,
            1.0,
            100.0,
        )?,
        baseline_s: opt_in(
            ctx,
            "loop.baseline_s",
            l.baseline_s.as_ref(),
            1.0,
            0.0,
            60.0,
        )?,
        status_interval_s: opt_in(
            ctx,
            "loop.status_interval_s",
            l.status_interval_s.as_ref(),
            2.0,
            0.1,
            3600.0,
        )?,
        wait: wait_mode(ctx, l, rate_hz)?,
    })
}

/// `loop.wait` ("sleep" or "hybrid") and `loop.spin_us` (hybrid only, below one period).
fn wait_mode(ctx: Ctx<'_>, l: &RawLoop, rate_hz: f64) -> Result<WaitMode, ConfigError> {
    let hybrid = match &l.wait {
        None => false,
        Some(w) => match w.get_ref().as_str() {
            "sleep" => false,
            "hybrid" => true,
            other => {
                return Err(ctx.at(
                    "loop.wait",
                    w.span(),
                    format!("must be \"sleep\" or \"hybrid\", got \"{other}\""),
                ));
            }
        },
    };
    if !hybrid {
        if let Some(s) = &l.spin_us {
            return Err(ctx.at(
                "loop.spin_us",
                s.span(),
                "is only used with loop.wait = \"hybrid\"".to_string(),
            ));
        }
        return Ok(WaitMode::Sleep);
    }
    let period_us = 1e6 / rate_hz;
    let spin_us = opt_in(
        ctx,
        "loop.spin_us",
        l.spin_us.as_ref(),
        DEFAULT_SPIN_US.min(0.5 * period_us),
        1.0,
        period_us,
    )?;
    Ok(WaitMode::Hybrid {
        spin_ns: (spin_us * 1000.0).round() as u64,
    })
}

/// Default `loop.spin_us` of the hybrid wait: above the p99 wake latency of a plain
/// sleep on the machines measured (`docs/performance.md`), capped at half a period.
pub const DEFAULT_SPIN_US: f64 = 200.0;

/// `[realtime]`: priority, CPU affinity and mlockall.
pub(super) fn validate_realtime(
    ctx: Ctx<'_>,
    r: &RawRealtime,
) -> Result<RealtimeConfig, ConfigError> {
    let prio = opt_int(
        ctx,
        "realtime.sched_fifo_priority",
        r.sched_fifo_priority.as_ref(),
        0,
        0,
        99,
    )? as i32;
    let mut cpu_affinity = Vec::new();
    if let Some(list) = &r.cpu_affinity {
        for &cpu in list.get_ref() {
            if !(0..1024).contains(&cpu) {
                return Err(ctx.at(
                    "realtime.cpu_affinity",
                    list.span(),
                    format!("CPU {cpu} is not within 0..1024"),
                ));
            }
            cpu_affinity.push(cpu as usize);
        }
    }
    Ok(RealtimeConfig {
        sched_fifo_priority: (prio > 0).then_some(prio),
        cpu_affinity,
        mlockall: r.mlockall.unwrap_or(false),
    })
}
