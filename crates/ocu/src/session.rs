//! An OCU run log read back as one timeline: the run's setup, then input events, Welcomes
//! and commands in the order the loop handled them. `ocu replay` and `ocu latency` read
//! logs through this.
//!
//! Order: by the OCU-clock time of each item (`at_us` of an input, of a Welcome,
//! `sent_at_us` of a command); at equal times inputs first, then Welcomes, then commands,
//! as one loop iteration handles them; within a topic, file order.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::log::{
    CommandView, InputRec, RunRec, TOPIC_COMMAND, TOPIC_INPUT, TOPIC_LINK, TOPIC_RUN,
};

/// One thing that happened in a session.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// An input event.
    Input(InputRec),
    /// A Welcome (sets the section count).
    Welcome {
        /// When (µs).
        at_us: u64,
        /// The RCS's section count.
        section_count: u8,
    },
    /// A command sent.
    Command(CommandView),
}

impl Item {
    fn key(&self) -> (u64, u8) {
        match self {
            Item::Input(r) => (r.at_us, 0),
            Item::Welcome { at_us, .. } => (*at_us, 1),
            Item::Command(c) => (c.sent_at_us, 2),
        }
    }
}

/// A session read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    /// How the run was set up.
    pub run: RunRec,
    /// Everything in loop order.
    pub items: Vec<Item>,
}

impl Session {
    /// The commands, in order.
    pub fn commands(&self) -> impl Iterator<Item = &CommandView> {
        self.items.iter().filter_map(|i| match i {
            Item::Command(c) => Some(c),
            _ => None,
        })
    }
}

/// Why a log could not be read as a session.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] runlog::RunLogError),
    /// A record does not decode.
    #[error("{path}: {topic} message {sequence}: {source}")]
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
    /// No `/ocu/run` record.
    #[error("{0}: no /ocu/run record (not an OCU log, or one written before replay support)")]
    NoRun(PathBuf),
}

#[derive(Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
enum LinkFields {
    Welcomed {
        section_count: u8,
        at_us: u64,
    },
    #[serde(other)]
    Other,
}

fn topic<T: for<'de> Deserialize<'de>>(
    path: &Path,
    topic: &'static str,
) -> Result<Vec<T>, SessionError> {
    runlog::read_topic(path, topic)?
        .iter()
        .map(|m| {
            serde_json::from_slice(&m.data).map_err(|source| SessionError::Decode {
                path: path.to_path_buf(),
                topic,
                sequence: m.sequence,
                source,
            })
        })
        .collect()
}

/// Reads the OCU log at `path` (a killed run's log too, up to its last flush).
pub fn read(path: &Path) -> Result<Session, SessionError> {
    let runs: Vec<RunRec> = topic(path, TOPIC_RUN)?;
    let Some(run) = runs.into_iter().next() else {
        return Err(SessionError::NoRun(path.to_path_buf()));
    };
    let mut items: Vec<Item> = topic::<InputRec>(path, TOPIC_INPUT)?
        .into_iter()
        .map(Item::Input)
        .collect();
    items.extend(
        topic::<LinkFields>(path, TOPIC_LINK)?
            .into_iter()
            .filter_map(|l| match l {
                LinkFields::Welcomed {
                    section_count,
                    at_us,
                } => Some(Item::Welcome {
                    at_us,
                    section_count,
                }),
                LinkFields::Other => None,
            }),
    );
    items.extend(
        topic::<CommandView>(path, TOPIC_COMMAND)?
            .into_iter()
            .map(Item::Command),
    );
    // Stable: file order within a topic is kept.
    items.sort_by_key(Item::key);
    Ok(Session { run, items })
}
