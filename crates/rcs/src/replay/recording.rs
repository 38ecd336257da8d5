//! Reading a run back from its log: the configuration and every tick's inputs and outputs.
//! This is the only part of replay that depends on how the log encodes its records (the
//! protobuf messages of `logschema`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use logschema::rcs;
use octarm_kin::PlanarShape;

use crate::core::TickInput;
use crate::plant::Reading;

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
    /// The tick's outputs below (shapes, set-points, valve commands) are in the log: a
    /// checkpoint (false: left out, and the four lists below are empty).
    pub outputs_logged: bool,
    /// Setpoint shape after the tick.
    pub setpoint: Vec<PlanarShape>,
    /// Measured shape of the tick.
    pub measured: Vec<PlanarShape>,
    /// Actuator length setpoints (m).
    pub length_setpoints_m: Vec<f64>,
    /// Valve commands written (0..1).
    pub valve_commands: Vec<f64>,
    /// The plant's readings of the tick (missing values NaN); empty when the log left them
    /// out (`readings_logged` false).
    pub readings: Vec<Reading>,
    /// The readings are in the log.
    pub readings_logged: bool,
    /// Where the discs were for the tick's contact check (`/rcs/objects`, `[x_m, z_m]`
    /// per disc), for a plant that moves them; `None` otherwise (the arm file's stand).
    pub objects: Option<Vec<[f64; 2]>>,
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
    /// Outputs are logged on tick 1 and every multiple of this (1: every tick; a format-1
    /// log).
    pub checkpoint_every_ticks: u64,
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
    /// The file is not an MCAP file at all (e.g. a configuration file given by mistake).
    #[error("{path}: not an MCAP file (no MCAP magic at its start): give a run log (.mcap)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The log failed its integrity checks: nothing is replayed.
    #[error(
        "{path}: corrupted log, not replayed: {corruption}; the last tick before it is {}",
        last_tick.map_or_else(|| "none (no tick was read)".to_owned(), |t| t.to_string())
    )]
    Corrupted {
        /// The log.
        path: PathBuf,
        /// Where and why (chunk, byte offset).
        corruption: Box<runlog::Corruption>,
        /// The last tick read from intact chunks before the damage.
        last_tick: Option<u64>,
    },
    /// A record the replay needs is missing.
    #[error("{path}: no {what} in this log (is it an RCS log of this version?)")]
    Missing {
        /// The log.
        path: PathBuf,
        /// What.
        what: &'static str,
    },
    /// A record's schema or bytes are not what this version writes.
    #[error(transparent)]
    Schema(#[from] logschema::ReadError),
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

fn readings(lengths_m: &[f64], pressures_kpa: &[f64]) -> Vec<Reading> {
    lengths_m
        .iter()
        .zip(pressures_kpa)
        .map(|(&length_m, &pressure_kpa)| Reading {
            length_m,
            pressure_kpa,
        })
        .collect()
}

fn shapes(lengths_m: &[f64], curvatures_per_m: &[f64]) -> Vec<PlanarShape> {
    lengths_m
        .iter()
        .zip(curvatures_per_m)
        .map(|(&length_m, &signed_curvature_per_m)| PlanarShape {
            length_m,
            signed_curvature_per_m,
        })
        .collect()
}

impl Recording {
    /// Reads `path` (also a file cut short: up to its last complete chunk).
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let log_error = |source| ReadError::Log {
            path: path.to_path_buf(),
            source,
        };
        let back = runlog::read_back(path).map_err(log_error)?;
        if let runlog::Integrity::Corrupted(corruption) = back.integrity {
            if corruption.place == "start magic" {
                return Err(ReadError::NotMcap {
                    path: path.to_path_buf(),
                });
            }
            let (_, arms) = runlog::read_checked(path, &["/rcs/arm"]).map_err(log_error)?;
            let last_tick = arms.iter().rev().find_map(|m| {
                use prost::Message as _;
                rcs::Arm::decode(m.data.as_slice()).ok().map(|a| a.tick)
            });
            return Err(ReadError::Corrupted {
                path: path.to_path_buf(),
                corruption: Box::new(corruption),
                last_tick,
            });
        }
        let config = logschema::read_topic::<rcs::Config>(path)?;
        let Some(c) = config.into_iter().next().map(|d| d.message) else {
            return Err(ReadError::Missing {
                path: path.to_path_buf(),
                what: "/rcs/config record",
            });
        };
        // A file cut short may hold chunks out of time order: order by tick.
        let (lres, pres) = (c.length_resolution_m, c.pressure_resolution_kpa);
        let mut by_tick = BTreeMap::new();
        for d in logschema::read_topic::<rcs::Arm>(path)? {
            let a = d.message;
            let command = match &a.command {
                Some(c) => Some(crate::logrec::command_of_applied(c).map_err(|message| {
                    ReadError::Decode {
                        path: path.to_path_buf(),
                        topic: "/rcs/arm",
                        index: d.sequence as usize,
                        message,
                    }
                })?),
                None => None,
            };
            let lengths_m = crate::logrec::from_counts(&a.lengths_m, &a.length_counts, lres);
            let pressures_kpa =
                crate::logrec::from_counts(&a.pressures_kpa, &a.pressure_counts, pres);
            by_tick.insert(
                a.tick,
                RecordedTick {
                    tick: a.tick,
                    now_ns: a.now_ns,
                    period_ns: a.period_ns,
                    // Format 2 leaves `dt_ns` out when it equals `period_ns`.
                    dt_ns: if a.dt_ns == 0 { a.period_ns } else { a.dt_ns },
                    input: TickInput {
                        command,
                        late: a.late,
                        estop: a.estop,
                        new_session: a.new_session,
                    },
                    state: a.state,
                    outputs_logged: a.omitted & 1 == 0,
                    setpoint: shapes(&a.setpoint_length_m, &a.setpoint_curvature_per_m),
                    measured: shapes(&a.measured_length_m, &a.measured_curvature_per_m),
                    length_setpoints_m: a.length_setpoints_m,
                    valve_commands: a.valve_commands,
                    readings: readings(&lengths_m, &pressures_kpa),
                    readings_logged: a.omitted & 2 == 0,
                    objects: None,
                },
            );
        }
        for d in logschema::read_topic::<rcs::Objects>(path)? {
            let o = d.message;
            if let Some(t) = by_tick.get_mut(&o.tick) {
                t.objects = Some(
                    o.centre_x_m
                        .iter()
                        .zip(&o.centre_z_m)
                        .map(|(&x, &z)| [x, z])
                        .collect(),
                );
            }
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
            checkpoint_every_ticks: c.checkpoint_every_ticks.max(1),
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
