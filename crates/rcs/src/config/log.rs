//! `[log]`: whether and where the run log is written, the capacity of the channel to its
//! writer thread, the rate of the Foxglove scene records, and how often `/rcs/arm` carries
//! what replay recomputes (checkpoints) and the sensor readings.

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
    /// `/rcs/arm` carries the recomputed outputs (shapes, set-points, estimates, valve
    /// commands) on tick 1 and every multiple of this (1 = every tick).
    pub checkpoint_every_ticks: u64,
    /// `/rcs/arm` carries the sensor readings on every tick (else on checkpoints only:
    /// allowed for plants replay re-runs). Default: true for the CAN plant (its readings are
    /// the replay's input), false for the emulated and rod plants.
    pub readings_every_tick: bool,
}

/// `[log]`; the scene rate may not exceed the loop rate `rate_hz`. `replay_reruns_plant`:
/// the plant is one replay re-runs (emulated, rod), so the readings may be left to
/// checkpoints; for any other plant `log.readings_every_tick = false` is an error.
pub(super) fn validate(
    ctx: Ctx<'_>,
    g: &RawLog,
    rate_hz: f64,
    replay_reruns_plant: bool,
) -> Result<LogConfig, ConfigError> {
    let readings_every_tick = match &g.readings_every_tick {
        None => !replay_reruns_plant,
        Some(v) if !*v.get_ref() && !replay_reruns_plant => {
            return Err(ctx.at(
                "log.readings_every_tick",
                v.span(),
                "must be true for this plant: its readings are what a replay feeds back",
            ));
        }
        Some(v) => *v.get_ref(),
    };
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
            10.0,
            0.1,
            rate_hz,
        )?,
        checkpoint_every_ticks: opt_int(
            ctx,
            "log.checkpoint_every_ticks",
            g.checkpoint_every_ticks.as_ref(),
            25,
            1,
            1000,
        )? as u64,
        readings_every_tick,
    })
}
