//! The few RCS-log fields the latency join needs, read from an RCS run log.
//!
//! All decoding of the RCS's log lives here, so that a change of its encoding (JSON
//! channels today) touches this module only. The OCU does not depend on the `rcs` crate:
//! the fields are read by name from the log's topics.
//!
//! | topic | fields read |
//! |---|---|
//! | `/rcs/config` | `loop_rate_hz` |
//! | `/rcs/command` | `sequence`, `sent_at_us`, `received_mono_ns` |
//! | `/rcs/arm` | `tick_mono_ns`, `valves_written_mono_ns`, `command_sequence` |

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A command the RCS accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub struct RcsCommand {
    /// Its sequence.
    pub sequence: u64,
    /// The OCU's send stamp (OCU clock, µs).
    pub sent_at_us: u64,
    /// The wake time of the tick that accepted it (RCS `CLOCK_MONOTONIC`, ns).
    pub received_mono_ns: u64,
}

/// One RCS tick's times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub struct RcsTick {
    /// Wake time (ns).
    pub tick_mono_ns: u64,
    /// Valve write done (ns).
    pub valves_written_mono_ns: u64,
    /// The command applied, 0 if none.
    pub command_sequence: u64,
}

/// What the latency join reads from an RCS log.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RcsLog {
    /// The loop rate the run used (Hz).
    pub loop_rate_hz: f64,
    /// Accepted commands, in log order.
    pub commands: Vec<RcsCommand>,
    /// Ticks, in log order.
    pub ticks: Vec<RcsTick>,
}

/// Why an RCS log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RcsLogError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] runlog::RunLogError),
    /// A record does not have the fields the join needs.
    #[error(
        "{path}: {topic} message {sequence}: {source} (an RCS log without the latency fields?)"
    )]
    Decode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: &'static str,
        /// The message's sequence on its topic.
        sequence: u32,
        /// The JSON error.
        source: serde_json::Error,
    },
    /// The log has no configuration record.
    #[error("{0}: no /rcs/config record (is this an RCS log?)")]
    NoConfig(PathBuf),
}

#[derive(Deserialize)]
struct ConfigFields {
    loop_rate_hz: f64,
}

fn topic<T: for<'de> Deserialize<'de>>(
    path: &Path,
    topic: &'static str,
) -> Result<Vec<T>, RcsLogError> {
    runlog::read_topic(path, topic)?
        .iter()
        .map(|m| {
            serde_json::from_slice(&m.data).map_err(|source| RcsLogError::Decode {
                path: path.to_path_buf(),
                topic,
                sequence: m.sequence,
                source,
            })
        })
        .collect()
}

/// Reads the join's fields from the RCS log at `path`.
pub fn read(path: &Path) -> Result<RcsLog, RcsLogError> {
    let config: Vec<ConfigFields> = topic(path, "/rcs/config")?;
    let Some(cfg) = config.first() else {
        return Err(RcsLogError::NoConfig(path.to_path_buf()));
    };
    Ok(RcsLog {
        loop_rate_hz: cfg.loop_rate_hz,
        commands: topic(path, "/rcs/command")?,
        ticks: topic(path, "/rcs/arm")?,
    })
}
