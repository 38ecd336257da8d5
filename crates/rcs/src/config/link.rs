//! The operator link as configured: `[link]` (bind address, key file, telemetry rate)
//! and `[watchdog]` (stale and lost timeouts, the command delay bound and the clock drift
//! it tolerates).

use std::net::SocketAddr;
use std::path::PathBuf;

use config_error::{Ctx, opt_in, opt_int};
use toml::Spanned;

use super::ConfigError;
use super::raw::{RawLink, RawWatchdog};

/// The operator link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    /// UDP address to bind.
    pub bind: SocketAddr,
    /// Key file; `None` = the link crate's default path.
    pub key_file: Option<PathBuf>,
    /// Make a key file on first run if there is none.
    pub create_key_if_missing: bool,
    /// Telemetry rate (Hz) to the operator.
    pub telemetry_rate_hz: f64,
}

/// Watchdog timeouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WatchdogConfig {
    /// No command for this long → hold (ms).
    pub stale_ms: f64,
    /// No command for this long → fault (ms).
    pub lost_ms: f64,
    /// An authentic command that arrived more than this much later than the session's
    /// best one-way delay (link's `DelayMonitor`) is dropped as stale (ms). Default:
    /// `stale_ms`.
    pub max_command_delay_ms: f64,
    /// Clock drift between OCU and RCS tolerated by the delay check (ppm): the best-delay
    /// floor rises by this much of elapsed time.
    pub clock_drift_ppm: u32,
}

impl WatchdogConfig {
    /// The watchdog of the shipped config: stale 100 ms, lost 500 ms, delay bound 100 ms,
    /// drift 200 ppm.
    pub const DEFAULT: Self = Self {
        stale_ms: 100.0,
        lost_ms: 500.0,
        max_command_delay_ms: 100.0,
        clock_drift_ppm: link::DelayMonitor::DEFAULT_DRIFT_ALLOWANCE_PPM,
    };

    /// The delay bound in µs.
    #[must_use]
    pub fn max_command_delay_us(&self) -> u64 {
        (self.max_command_delay_ms * 1e3).round() as u64
    }
}

/// `[link]`; the telemetry rate may not exceed the loop rate `rate_hz`.
pub(super) fn validate_link(
    ctx: Ctx<'_>,
    k: &RawLink,
    rate_hz: f64,
) -> Result<LinkConfig, ConfigError> {
    let bind = match &k.bind {
        None => SocketAddr::from(([127, 0, 0, 1], 47800)),
        Some(b) => b.get_ref().parse().map_err(|e| {
            ctx.at(
                "link.bind",
                b.span(),
                format!("not an address:port ({e}), e.g. \"127.0.0.1:47800\""),
            )
        })?,
    };
    let key_file = k
        .key_file
        .as_ref()
        .map(|p| PathBuf::from(p.get_ref()))
        .filter(|p| !p.as_os_str().is_empty());
    let telemetry_rate_hz = opt_in(
        ctx,
        "link.telemetry_rate_hz",
        k.telemetry_rate_hz.as_ref(),
        50.0,
        0.1,
        rate_hz,
    )?;
    Ok(LinkConfig {
        bind,
        key_file,
        create_key_if_missing: k.create_key_if_missing.unwrap_or(true),
        telemetry_rate_hz,
    })
}

/// `[watchdog]`: `lost_ms` must exceed `stale_ms`; the delay bound defaults to `stale_ms`.
pub(super) fn validate_watchdog(
    ctx: Ctx<'_>,
    w: &RawWatchdog,
) -> Result<WatchdogConfig, ConfigError> {
    let stale_ms = opt_in(
        ctx,
        "watchdog.stale_ms",
        w.stale_ms.as_ref(),
        100.0,
        1.0,
        10_000.0,
    )?;
    let lost_ms = opt_in(
        ctx,
        "watchdog.lost_ms",
        w.lost_ms.as_ref(),
        500.0,
        1.0,
        60_000.0,
    )?;
    if lost_ms <= stale_ms {
        let span = w.lost_ms.as_ref().map_or(0..0, Spanned::span);
        return Err(ctx.at(
            "watchdog.lost_ms",
            span,
            format!("must be greater than stale_ms ({stale_ms})"),
        ));
    }
    let max_command_delay_ms = opt_in(
        ctx,
        "watchdog.max_command_delay_ms",
        w.max_command_delay_ms.as_ref(),
        stale_ms,
        1.0,
        60_000.0,
    )?;
    let clock_drift_ppm = opt_int(
        ctx,
        "watchdog.clock_drift_ppm",
        w.clock_drift_ppm.as_ref(),
        i64::from(link::DelayMonitor::DEFAULT_DRIFT_ALLOWANCE_PPM),
        0,
        10_000,
    )? as u32;
    Ok(WatchdogConfig {
        stale_ms,
        lost_ms,
        max_command_delay_ms,
        clock_drift_ppm,
    })
}
