//! The few RCS-log fields the latency join needs, read from an RCS run log.
//!
//! All decoding of the RCS's log lives here (through `logschema`, the RCS log's protobuf
//! records: `docs/log-format.md`), so that a change of its encoding touches this module
//! only. The OCU does not depend on the `rcs` crate.
//!
//! | topic | fields read |
//! |---|---|
//! | `/rcs/config` | `loop_rate_hz` |
//! | `/rcs/command` | `sequence`, `sent_at_us`, `received_mono_ns` |
//! | `/rcs/arm` | `now_ns` (the tick's wake), `valves_written_mono_ns`, `command.sequence` |

use std::path::{Path, PathBuf};

use logschema::rcs;

/// A command the RCS accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RcsCommand {
    /// Its sequence.
    pub sequence: u64,
    /// The OCU's send stamp (OCU clock, µs).
    pub sent_at_us: u64,
    /// The wake time of the tick that accepted it (RCS `CLOCK_MONOTONIC`, ns).
    pub received_mono_ns: u64,
}

/// One RCS tick's times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// The file could not be read, or a record is not what this version writes.
    #[error(transparent)]
    Read(#[from] logschema::ReadError),
    /// The log has no configuration record.
    #[error("{0}: no /rcs/config record (is this an RCS log?)")]
    NoConfig(PathBuf),
}

/// Reads the join's fields from the RCS log at `path`.
pub fn read(path: &Path) -> Result<RcsLog, RcsLogError> {
    let config = logschema::read_topic::<rcs::Config>(path)?;
    let Some(cfg) = config.first() else {
        return Err(RcsLogError::NoConfig(path.to_path_buf()));
    };
    let commands = logschema::read_topic::<rcs::Command>(path)?
        .into_iter()
        .map(|d| RcsCommand {
            sequence: d.message.sequence,
            sent_at_us: d.message.sent_at_us,
            received_mono_ns: d.message.received_mono_ns,
        })
        .collect();
    let ticks = logschema::read_topic::<rcs::Arm>(path)?
        .into_iter()
        .map(|d| RcsTick {
            tick_mono_ns: d.message.now_ns,
            valves_written_mono_ns: d.message.valves_written_mono_ns,
            command_sequence: d.message.command.map_or(0, |c| c.sequence),
        })
        .collect();
    Ok(RcsLog {
        loop_rate_hz: cfg.message.loop_rate_hz,
        commands,
        ticks,
    })
}
