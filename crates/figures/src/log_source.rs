//! The only module that knows how an RCS run log is encoded: log path → [`Run`] (plain
//! frames). Everything else in this crate works on [`Frame`]s, so a change of the log's
//! encoding (today JSON records on `/rcs/arm`, `/rcs/command`, `/rcs/config`, read with
//! `runlog`'s read helpers) is a change of this file alone.
//!
//! Time: a frame's `t_s` counts from the first accepted command of the run (the first one
//! the OCU sends after the RCS's Welcome), which is how OCU scripts count their time too, so
//! a script's `6.50 stick 0 1` is at `t_s ≈ 6.5` (within one command period). A log without
//! commands counts from its first arm record.

use std::fmt;
use std::path::{Path, PathBuf};

use octarm_kin::PlanarShape;
use serde_json::Value;

/// The `/rcs/arm` topic (per-tick arm state).
pub const TOPIC_ARM: &str = "/rcs/arm";
/// The `/rcs/command` topic (accepted operator commands).
pub const TOPIC_COMMAND: &str = "/rcs/command";
/// The `/rcs/config` topic (the configuration the run used).
pub const TOPIC_CONFIG: &str = "/rcs/config";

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
    /// The file could not be read as a run log.
    Read {
        /// The log.
        path: PathBuf,
        /// The reader's error.
        source: runlog::RunLogError,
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
            Self::Read { source, .. } => Some(source),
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
    let messages =
        runlog::read_topics(path, &[TOPIC_ARM, TOPIC_COMMAND, TOPIC_CONFIG]).map_err(|source| {
            LogSourceError::Read {
                path: path.to_path_buf(),
                source,
            }
        })?;
    let on = |topic: &'static str| messages.iter().filter(move |m| m.topic == topic);
    let bad = |topic, sequence, message: String| LogSourceError::Record {
        path: path.to_path_buf(),
        topic,
        sequence,
        message,
    };
    let arms: Vec<_> = on(TOPIC_ARM).collect();
    let mut commands = Vec::new();
    for m in on(TOPIC_COMMAND) {
        let v = json(&m.data).map_err(|e| bad(TOPIC_COMMAND, m.sequence, e))?;
        let cmd = command(&v).map_err(|e| bad(TOPIC_COMMAND, m.sequence, e))?;
        commands.push((m.log_time_ns, cmd));
    }
    let arm_name = on(TOPIC_CONFIG)
        .next()
        .and_then(|m| json(&m.data).ok())
        .and_then(|v| v["arm"]["name"].as_str().map(str::to_owned))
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
        // Typed, with only the fields used: the rest of a record is skipped, not built.
        let rec: ArmJson = serde_json::from_slice(&m.data)
            .map_err(|e| bad(TOPIC_ARM, m.sequence, format!("not an arm record: {e}")))?;
        let shape = shape(&rec.measured).map_err(|e| bad(TOPIC_ARM, m.sequence, e))?;
        while next_cmd < commands.len() && commands[next_cmd].0 <= m.log_time_ns {
            next_cmd += 1;
        }
        frames.push(Frame {
            t_s: seconds_between(t0_ns, m.log_time_ns),
            shape,
            state: rec.state,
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

fn json(data: &[u8]) -> Result<Value, String> {
    serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))
}

fn command(v: &Value) -> Result<CommandSample, String> {
    let num = |k: &str| {
        v[k].as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{k}` is not a finite number"))
    };
    Ok(CommandSample {
        mode: v["mode"]
            .as_str()
            .ok_or("`mode` is not a string")?
            .to_owned(),
        stick_x: num("stick_x")?,
        stick_y: num("stick_y")?,
        enable: v["enable"].as_bool().ok_or("`enable` is not a boolean")?,
        alpha: num("alpha")?,
    })
}

/// The fields of an `/rcs/arm` record this crate uses.
#[derive(serde::Deserialize)]
struct ArmJson {
    #[serde(default)]
    state: String,
    measured: Vec<[f64; 2]>,
}

fn shape(measured: &[[f64; 2]]) -> Result<Vec<PlanarShape>, String> {
    measured
        .iter()
        .enumerate()
        .map(|(i, &[length_m, k])| {
            if length_m.is_finite() && k.is_finite() {
                Ok(PlanarShape {
                    length_m,
                    signed_curvature_per_m: k,
                })
            } else {
                Err(format!("`measured[{i}]` is not finite"))
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    //! Logs written here in today's encoding (JSON records); these tests go with the module
    //! when the encoding changes.
    use super::*;

    fn write_log(path: &Path, records: &[(&str, u64, &str)]) {
        let mut b = runlog::RunLogBuilder::<runlog::NoRecord>::create_file(path).unwrap();
        let mut ids = std::collections::HashMap::new();
        for topic in [TOPIC_ARM, TOPIC_COMMAND, TOPIC_CONFIG] {
            let id = b.register_json(topic, "t", r#"{"type":"object"}"#).unwrap();
            ids.insert(topic, id);
        }
        let log = b.start().unwrap();
        let tx = log.sender();
        for (topic, t_ns, json) in records {
            assert!(tx.send_bytes(ids[topic], *t_ns, json.as_bytes().to_vec()));
        }
        log.finish().unwrap();
    }

    const ARM: &str = r#"{"tick":1,"state":"moving","measured":[[0.3,-1.5],[0.25,2.0]]}"#;
    const CMD: &str =
        r#"{"mode":"curling-reach","stick_x":-1.0,"stick_y":0.0,"enable":true,"alpha":1.0}"#;

    #[test]
    fn frames_count_from_the_first_command_and_carry_the_command_in_force() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        write_log(
            &path,
            &[
                (TOPIC_CONFIG, 1_000, r#"{"arm":{"name":"two"}}"#),
                (TOPIC_ARM, 1_000_000_000, ARM),
                (TOPIC_COMMAND, 1_500_000_000, CMD),
                (TOPIC_ARM, 2_000_000_000, ARM),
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
        let bad = r#"{"state":"moving","measured":[[0.3,"x"]]}"#;
        write_log(&path, &[(TOPIC_ARM, 1, ARM), (TOPIC_ARM, 2, bad)]);
        let e = read_run(&path).unwrap_err().to_string();
        assert!(
            e.contains("/rcs/arm record 2") && e.contains("expected f64"),
            "{e}"
        );

        let path = dir.path().join("c.mcap");
        write_log(&path, &[(TOPIC_COMMAND, 1, CMD)]);
        assert!(matches!(
            read_run(&path),
            Err(LogSourceError::NoArmRecords { .. })
        ));
        let e = read_run(&dir.path().join("missing.mcap")).unwrap_err();
        assert!(e.to_string().contains("missing.mcap"), "{e}");
    }
}
