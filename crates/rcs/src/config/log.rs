//! `[log]`: whether and where the run log is written, the capacity of the channel to its
//! writer thread, and the rate of the Foxglove scene records.

use std::path::PathBuf;

use config_error::{Ctx, opt_in, opt_int};

use super::ConfigError;
use super::raw::RawLog;

/// Run log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogConfig {
    /// Write a log at all.
    pub enabled: bool,
    /// Folder of `rcs-<UTC>.mcap`.
    pub dir: PathBuf,
    /// Capacity of the channel to the writer thread (records).
    pub channel_capacity: usize,
    /// Rate (Hz) of Foxglove transforms and scene.
    pub scene_rate_hz: f64,
}

/// `[log]`; the scene rate may not exceed the loop rate `rate_hz`.
pub(super) fn validate(ctx: Ctx<'_>, g: &RawLog, rate_hz: f64) -> Result<LogConfig, ConfigError> {
    Ok(LogConfig {
        enabled: g.enabled.unwrap_or(true),
        dir: g
            .dir
            .as_ref()
            .map_or_else(|| PathBuf::from("logs"), |d| PathBuf::from(d.get_ref())),
        channel_capacity: opt_int(
            ctx,
            "log.channel_capacity",
            g.channel_capacity.as_ref(),
            8192,
            16,
            1 << 24,
        )? as usize,
        scene_rate_hz: opt_in(
            ctx,
            "log.scene_rate_hz",
            g.scene_rate_hz.as_ref(),
            30.0,
            0.1,
            rate_hz,
        )?,
    })
}
