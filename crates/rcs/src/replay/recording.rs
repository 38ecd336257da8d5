//! Reading a run back from its log: the configuration and every tick's inputs and outputs.
//! This is the only part of replay that depends on how the log encodes its records.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use link::{Command, CommandFlags, Mode, SessionId};
use octarm_kin::PlanarShape;
use serde::Deserialize;

use crate::core::TickInput;
use crate::plant::Reading;

fn readings(lengths_m: &[Option<f64>], pressures_kpa: &[Option<f64>]) -> Vec<Reading> {
    lengths_m
        .iter()
        .zip(pressures_kpa)
        .map(|(l, p)| Reading {
            length_m: l.unwrap_or(f64::NAN),
            pressure_kpa: p.unwrap_or(f64::NAN),
        })
        .collect()
}

/// One tick as logged.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedTick {
    /// Tick number (the first tick is 1).
    pub tick: u64,
    /// The core's time (ns, the RCS's monotonic clock).
    pub now_ns: u64,
    /// The plant's step (ns).
    pub period_ns: u64,
    /// The control step (ns).
    pub dt_ns: u64,
    /// What the link delivered.
    pub input: TickInput,
    /// State name after the tick.
    pub state: String,
    /// Setpoint shape after the tick.
    pub setpoint: Vec<PlanarShape>,
    /// Measured shape of the tick.
    pub measured: Vec<PlanarShape>,
    /// Actuator length setpoints (m).
    pub length_setpoints_m: Vec<f64>,
    /// Valve commands written (0..1).
    pub valve_commands: Vec<f64>,
    /// The plant's readings of the tick (missing values NaN).
    pub readings: Vec<Reading>,
}

/// A run as its log recorded it.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The log file.
    pub path: PathBuf,
    /// The RCS configuration file's text, and where it was read from.
    pub rcs_toml: String,
    /// Where the RCS configuration was read from.
    pub rcs_source: String,
    /// The arm file's text.
    pub arm_toml: String,
    /// Where the arm file was read from.
    pub arm_source: String,
    /// The plant's description.
    pub plant: String,
    /// The texts reproduce the run's control settings (false: edited in code after
    /// loading; a replay from the texts cannot be exact).
    pub config_matches_text: bool,
    /// The plant's reading before tick 1 (when the core was built).
    pub initial_readings: Vec<Reading>,
    /// Every tick logged, in order.
    pub ticks: Vec<RecordedTick>,
    /// The file was finished (false: cut short, e.g. by SIGKILL; read up to its last flush).
    pub complete: bool,
    /// The first tick number missing between logged ticks (records dropped: queue full).
    pub first_gap: Option<u64>,
}

/// Why a log could not be read as a run.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Log {
        /// The log.
        path: PathBuf,
        /// Why.
        source: runlog::RunLogError,
    },
    /// A record the replay needs is missing.
    #[error("{path}: no {what} in this log (is it an RCS log of this version?)")]
    Missing {
        /// The log.
        path: PathBuf,
        /// What.
        what: &'static str,
    },
    /// A record could not be decoded.
    #[error("{path}: {topic} record {index}: {message}")]
    Decode {
        /// The log.
        path: PathBuf,
        /// Topic.
        topic: &'static str,
        /// Message index on the topic.
        index: usize,
        /// Why.
        message: String,
    },
}

const CONFIG_TOPIC: &str = "/rcs/config";
const ARM_TOPIC: &str = "/rcs/arm";

#[derive(Deserialize)]
struct ConfigIn {
    rcs_source: String,
    arm_source: String,
    rcs_toml: String,
    arm_toml: String,
    plant: String,
    control_path_matches_text: bool,
    initial_lengths_m: Vec<Option<f64>>,
    initial_pressures_kpa: Vec<Option<f64>>,
}

#[derive(Deserialize)]
struct CommandIn {
    sequence: u64,
    mode: u8,
    flags: u8,
    direct_section: u8,
    stick_x: f32,
    stick_y: f32,
    active_sections: u32,
    tuned_sections: u32,
    wrapping_sections: u32,
    alpha: f32,
    max_curvature_rate_per_m_s: f32,
    max_length_rate_m_s: f32,
}

#[derive(Deserialize)]
struct ArmIn {
    tick: u64,
    state: String,
    setpoint: Vec<[f64; 2]>,
    measured: Vec<[f64; 2]>,
    length_setpoints_m: Vec<f64>,
    valve_commands: Vec<f64>,
    lengths_m: Vec<Option<f64>>,
    pressures_kpa: Vec<Option<f64>>,
    now_ns: u64,
    period_ns: u64,
    dt_ns: u64,
    late: bool,
    estop: bool,
    new_session: bool,
    command: Option<CommandIn>,
}

fn shapes(v: &[[f64; 2]]) -> Vec<PlanarShape> {
    v.iter()
        .map(|s| PlanarShape {
            length_m: s[0],
            signed_curvature_per_m: s[1],
        })
        .collect()
}

impl CommandIn {
    fn command(&self) -> Result<Command, String> {
        Ok(Command {
            session: SessionId::default(),
            sequence: self.sequence,
            sent_at_us: 0,
            mode: Mode::from_code(self.mode).map_err(|e| format!("mode {}: {e:?}", self.mode))?,
            flags: CommandFlags::from_bits(self.flags)
                .map_err(|e| format!("flags {:#x}: {e:?}", self.flags))?,
            direct_section: self.direct_section,
            stick_x: self.stick_x,
            stick_y: self.stick_y,
            active_sections: self.active_sections,
            tuned_sections: self.tuned_sections,
            wrapping_sections: self.wrapping_sections,
            alpha: self.alpha,
            max_curvature_rate_per_m_s: self.max_curvature_rate_per_m_s,
            max_length_rate_m_s: self.max_length_rate_m_s,
        })
    }
}

impl Recording {
    /// Reads `path` (also a file cut short: up to its last complete chunk).
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let log_err = |source| ReadError::Log {
            path: path.to_path_buf(),
            source,
        };
        let back = runlog::read_back(path).map_err(log_err)?;
        let config = runlog::read_topic(path, CONFIG_TOPIC).map_err(log_err)?;
        let Some(first) = config.first() else {
            return Err(ReadError::Missing {
                path: path.to_path_buf(),
                what: "/rcs/config record",
            });
        };
        let decode = |topic, index, e: serde_json::Error| ReadError::Decode {
            path: path.to_path_buf(),
            topic,
            index,
            message: e.to_string(),
        };
        let c: ConfigIn =
            serde_json::from_slice(&first.data).map_err(|e| decode(CONFIG_TOPIC, 0, e))?;
        // A file cut short may hold chunks out of time order: order by tick.
        let mut by_tick = BTreeMap::new();
        for (i, m) in runlog::read_topic(path, ARM_TOPIC)
            .map_err(log_err)?
            .iter()
            .enumerate()
        {
            let a: ArmIn = serde_json::from_slice(&m.data).map_err(|e| decode(ARM_TOPIC, i, e))?;
            let command = match &a.command {
                Some(c) => Some(c.command().map_err(|message| ReadError::Decode {
                    path: path.to_path_buf(),
                    topic: ARM_TOPIC,
                    index: i,
                    message,
                })?),
                None => None,
            };
            by_tick.insert(
                a.tick,
                RecordedTick {
                    tick: a.tick,
                    now_ns: a.now_ns,
                    period_ns: a.period_ns,
                    dt_ns: a.dt_ns,
                    input: TickInput {
                        command,
                        late: a.late,
                        estop: a.estop,
                        new_session: a.new_session,
                    },
                    state: a.state,
                    setpoint: shapes(&a.setpoint),
                    measured: shapes(&a.measured),
                    length_setpoints_m: a.length_setpoints_m,
                    valve_commands: a.valve_commands,
                    readings: readings(&a.lengths_m, &a.pressures_kpa),
                },
            );
        }
        let ticks: Vec<RecordedTick> = by_tick.into_values().collect();
        let first_gap = ticks
            .iter()
            .zip(1u64..)
            .find(|(t, expected)| t.tick != *expected)
            .map(|(_, expected)| expected);
        Ok(Self {
            path: path.to_path_buf(),
            rcs_toml: c.rcs_toml,
            rcs_source: c.rcs_source,
            arm_toml: c.arm_toml,
            arm_source: c.arm_source,
            plant: c.plant,
            config_matches_text: c.control_path_matches_text,
            initial_readings: readings(&c.initial_lengths_m, &c.initial_pressures_kpa),
            ticks,
            complete: back.complete,
            first_gap,
        })
    }

    /// The ticks that can be replayed: from tick 1 up to the first gap.
    #[must_use]
    pub fn replayable(&self) -> &[RecordedTick] {
        let end = self
            .first_gap
            .map_or(self.ticks.len(), |g| (g - 1) as usize);
        &self.ticks[..end.min(self.ticks.len())]
    }
}
