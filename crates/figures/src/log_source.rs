//! The only module that knows how an RCS run log is encoded: log path → [`Run`] (plain
//! frames). Everything else in this crate works on [`Frame`]s, so a change of the log's
//! encoding (the protobuf records of `logschema` on `/rcs/arm`, `/rcs/command`,
//! `/rcs/config`: `docs/log-format.md`) is a change of this file alone.
//!
//! Time: a frame's `t_s` counts from the first accepted command of the run (the first one
//! the OCU sends after the RCS's Welcome), which is how OCU scripts count their time too, so
//! a script's `6.50 stick 0 1` is at `t_s ≈ 6.5` (within one command period). A log without
//! commands counts from its first arm record.

use std::fmt;
use std::path::{Path, PathBuf};

use logschema::{LogTopic, rcs};
use octarm_kin::PlanarShape;

/// The `/rcs/arm` topic (per-tick arm state).
pub const TOPIC_ARM: &str = rcs::Arm::TOPIC;
/// The `/rcs/command` topic (accepted operator commands).
pub const TOPIC_COMMAND: &str = rcs::Command::TOPIC;
/// The `/rcs/config` topic (the configuration the run used).
pub const TOPIC_CONFIG: &str = rcs::Config::TOPIC;

/// The operator's command in force at a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandSample {
    /// Mode name as the RCS logs it (e.g. `wrap_and_pull`).
    pub mode: String,
    /// Logical stick x in [-1, 1] (right = +).
    pub stick_x: f64,
    /// Logical stick y in [-1, 1] (up = +).
    pub stick_y: f64,
    /// The deadman was held.
    pub enable: bool,
    /// The tuning parameter alpha (tuned sweep).
    pub alpha: f64,
}

/// One control tick of the run, as logged.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Seconds from the run's first accepted command (see the module docs).
    pub t_s: f64,
    /// The measured shape, base section first.
    pub shape: Vec<PlanarShape>,
    /// The RCS state name (e.g. `Moving`).
    pub state: String,
    /// The latest accepted command at or before this frame (`None` before the first).
    pub command: Option<CommandSample>,
}

/// A run log, decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The arm's name from the run's configuration record (empty if the log has none).
    pub arm_name: String,
    /// Every arm record, in time order.
    pub frames: Vec<Frame>,
}

/// Why a log could not be decoded.
#[derive(Debug)]
pub enum LogSourceError {
    /// The file could not be read as a run log of this version.
    Read {
        /// The log.
        path: PathBuf,
        /// The reader's error (boxed: it is large and errors are rare).
        source: Box<logschema::ReadError>,
    },
    /// A record did not have the expected fields.
    Record {
        /// The log.
        path: PathBuf,
        /// Its topic.
        topic: &'static str,
        /// Its sequence number on the topic (from 1).
        sequence: u32,
        /// What was wrong.
        message: String,
    },
    /// The log has no arm records to draw.
    NoArmRecords {
        /// The log.
        path: PathBuf,
    },
}

impl fmt::Display for LogSourceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Read { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Record {
                path,
                topic,
                sequence,
                message,
            } => write!(
                f,
                "{}: {topic} record {sequence}: {message}",
                path.display()
            ),
            Self::NoArmRecords { path } => write!(
                f,
                "{}: no {TOPIC_ARM} records (was the log written by the RCS?)",
                path.display()
            ),
        }
    }
}

impl std::error::Error for LogSourceError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Read { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

/// Reads the frames of an RCS run log (also of an unfinished one, up to its torn chunk).
///
/// # Errors
/// [`LogSourceError`] if the file cannot be read, a record lacks a field, or there are no
/// arm records.
pub fn read_run(path: &Path) -> Result<Run, LogSourceError> {
    let read = |e| LogSourceError::Read {
        path: path.to_path_buf(),
        source: Box::new(e),
    };
    let bad = |topic, sequence, message: String| LogSourceError::Record {
        path: path.to_path_buf(),
        topic,
        sequence,
        message,
    };
    let arms = logschema::read_topic::<rcs::Arm>(path).map_err(read)?;
    let mut commands = Vec::new();
    for m in logschema::read_topic::<rcs::Command>(path).map_err(read)? {
        let cmd = command(&m.message).map_err(|e| bad(TOPIC_COMMAND, m.sequence, e))?;
        commands.push((m.log_time_ns, cmd));
    }
    let arm_name = logschema::read_topic::<rcs::Config>(path)
        .map_err(read)?
        .into_iter()
        .next()
        .and_then(|m| m.message.arm.map(|a| a.name))
        .unwrap_or_default();
    let Some(first_arm) = arms.first() else {
        return Err(LogSourceError::NoArmRecords {
            path: path.to_path_buf(),
        });
    };
    let t0_ns = commands.first().map_or(first_arm.log_time_ns, |c| c.0);
    let mut frames = Vec::with_capacity(arms.len());
    let mut next_cmd = 0;
    for m in arms {
        let rec = &m.message;
        // Log format 2: the measured shape is on checkpoints only (`Arm.omitted` bit 0 set
        // on the other ticks); panels are drawn from checkpoints.
        if rec.omitted & 1 != 0 {
            continue;
        }
        let shape = shape(&rec.measured_length_m, &rec.measured_curvature_per_m)
            .map_err(|e| bad(TOPIC_ARM, m.sequence, e))?;
        while next_cmd < commands.len() && commands[next_cmd].0 <= m.log_time_ns {
            next_cmd += 1;
        }
        frames.push(Frame {
            t_s: seconds_between(t0_ns, m.log_time_ns),
            shape,
            state: rec.state.clone(),
            command: next_cmd.checked_sub(1).map(|i| commands[i].1.clone()),
        });
    }
    // Records are written in tick order; sort anyway so selection can bisect.
    frames.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    Ok(Run { arm_name, frames })
}

fn seconds_between(t0_ns: u64, t_ns: u64) -> f64 {
    if t_ns >= t0_ns {
        (t_ns - t0_ns) as f64 * 1e-9
    } else {
        -((t0_ns - t_ns) as f64 * 1e-9)
    }
}

fn command(c: &rcs::Command) -> Result<CommandSample, String> {
    let num = |k: &str, v: f32| {
        v.is_finite()
            .then_some(f64::from(v))
            .ok_or_else(|| format!("`{k}` is not a finite number"))
    };
    Ok(CommandSample {
        mode: c.mode.clone(),
        stick_x: num("stick_x", c.stick_x)?,
        stick_y: num("stick_y", c.stick_y)?,
        enable: c.enable,
        alpha: num("alpha", c.alpha)?,
    })
}

fn shape(lengths_m: &[f64], curvatures_per_m: &[f64]) -> Result<Vec<PlanarShape>, String> {
    if lengths_m.len() != curvatures_per_m.len() {
        return Err(format!(
            "{} measured lengths but {} curvatures",
            lengths_m.len(),
            curvatures_per_m.len()
        ));
    }
    lengths_m
        .iter()
        .zip(curvatures_per_m)
        .enumerate()
        .map(|(i, (&length_m, &k))| {
            if length_m.is_finite() && k.is_finite() {
                Ok(PlanarShape {
                    length_m,
                    signed_curvature_per_m: k,
                })
            } else {
                Err(format!("measured section {i} is not finite"))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    //! Logs written here in the log's encoding (protobuf records of `logschema`).
    use super::*;
    use prost::Message as _;

    enum Rec {
        Arm(rcs::Arm),
        Command(rcs::Command),
        Config(rcs::Config),
    }

    fn write_log(path: &Path, records: &[(u64, Rec)]) {
        let mut b = runlog::RunLogBuilder::<runlog::NoRecord>::create_file(path).unwrap();
        let mut id = |topic, name| {
            b.register_protobuf(topic, name, logschema::DESCRIPTOR_SET)
                .unwrap()
        };
        let ids = [
            id(TOPIC_ARM, rcs::Arm::FULL_NAME),
            id(TOPIC_COMMAND, rcs::Command::FULL_NAME),
            id(TOPIC_CONFIG, rcs::Config::FULL_NAME),
        ];
        let log = b.start().unwrap();
        let tx = log.sender();
        for (t_ns, r) in records {
            let (ch, bytes) = match r {
                Rec::Arm(m) => (ids[0], m.encode_to_vec()),
                Rec::Command(m) => (ids[1], m.encode_to_vec()),
                Rec::Config(m) => (ids[2], m.encode_to_vec()),
            };
            assert!(tx.send_bytes(ch, *t_ns, bytes));
        }
        log.finish().unwrap();
    }

    fn arm(curvature_1: f64) -> Rec {
        Rec::Arm(rcs::Arm {
            tick: 1,
            state: "moving".into(),
            measured_length_m: vec![0.3, 0.25],
            measured_curvature_per_m: vec![-1.5, curvature_1],
            ..rcs::Arm::default()
        })
    }

    fn cmd() -> Rec {
        Rec::Command(rcs::Command {
            mode: "curling-reach".into(),
            stick_x: -1.0,
            enable: true,
            alpha: 1.0,
            ..rcs::Command::default()
        })
    }

    #[test]
    fn frames_count_from_the_first_command_and_carry_the_command_in_force() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        let config = Rec::Config(rcs::Config {
            arm: Some(rcs::ArmLimits {
                name: "two".into(),
                ..rcs::ArmLimits::default()
            }),
            ..rcs::Config::default()
        });
        write_log(
            &path,
            &[
                (1_000, config),
                (1_000_000_000, arm(2.0)),
                (1_500_000_000, cmd()),
                (2_000_000_000, arm(2.0)),
            ],
        );
        let run = read_run(&path).unwrap();
        assert_eq!(run.arm_name, "two");
        assert_eq!(run.frames.len(), 2);
        assert!((run.frames[0].t_s + 0.5).abs() < 1e-12);
        assert!((run.frames[1].t_s - 0.5).abs() < 1e-12);
        assert_eq!(run.frames[0].command, None);
        let c = run.frames[1].command.as_ref().unwrap();
        assert_eq!(
            (c.mode.as_str(), c.stick_x, c.enable),
            ("curling-reach", -1.0, true)
        );
        assert_eq!(run.frames[1].shape[1].signed_curvature_per_m, 2.0);
        assert_eq!(run.frames[1].state, "moving");
    }

    #[test]
    fn a_bad_record_is_named_by_topic_and_sequence_and_no_arm_records_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b.mcap");
        write_log(&path, &[(1, arm(2.0)), (2, arm(f64::NAN))]);
        let e = read_run(&path).unwrap_err().to_string();
        assert!(
            e.contains("/rcs/arm record 2") && e.contains("not finite"),
            "{e}"
        );

        let path = dir.path().join("c.mcap");
        write_log(&path, &[(1, cmd())]);
        assert!(matches!(
            read_run(&path),
            Err(LogSourceError::NoArmRecords { .. })
        ));
        let e = read_run(&dir.path().join("missing.mcap")).unwrap_err();
        assert!(e.to_string().contains("missing.mcap"), "{e}");
    }
}
