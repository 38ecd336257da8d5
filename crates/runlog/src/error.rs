//! Structured errors of the run log (std only; every variant names the file or topic involved).

use std::io;
use std::path::PathBuf;

/// Everything that can go wrong creating, writing, finishing or reading a run log.
///
/// Each variant carries the path (and, where relevant, the topic) so a binary can print it as
/// is: `error: cannot create log folder logs/: Permission denied (os error 13)`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunLogError {
    /// The log folder does not exist and could not be created.
    #[error("cannot create log folder {}: {source}", path.display())]
    CreateDir {
        /// The folder that was asked for.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The log file could not be created (it is never overwritten: a new name is picked if a
    /// file of the same name exists).
    #[error("cannot create log file {}: {source}", path.display())]
    CreateFile {
        /// The file that was asked for.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The file name prefix is empty or contains a path separator.
    #[error("invalid log file prefix {prefix:?}: it must be non-empty and contain no '/' or '\\'")]
    InvalidPrefix {
        /// The prefix given.
        prefix: String,
    },
    /// The same topic was registered twice.
    #[error("topic {topic:?} registered twice in {}", path.display())]
    DuplicateTopic {
        /// The log file.
        path: PathBuf,
        /// The topic.
        topic: String,
    },
    /// The JSON schema text given for a topic is not valid JSON.
    #[error("JSON schema for topic {topic:?} (schema {schema_name:?}) is not valid JSON: {source}")]
    InvalidSchema {
        /// The topic.
        topic: String,
        /// The schema name.
        schema_name: String,
        /// Where the JSON parser gave up.
        source: serde_json::Error,
    },
    /// The MCAP writer failed (usually an I/O error such as a full disk).
    #[error("MCAP error in {} while {action}: {source}", path.display())]
    Mcap {
        /// The log file.
        path: PathBuf,
        /// What the writer was doing.
        action: &'static str,
        /// The writer's error.
        source: mcap::McapError,
    },
    /// The writer thread could not be started.
    #[error("cannot start the log writer thread for {}: {source}", path.display())]
    Spawn {
        /// The log file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The writer thread panicked (a bug); the file is readable up to its last flush.
    #[error("the log writer thread for {} panicked; the file is readable up to its last flush", path.display())]
    WriterPanicked {
        /// The log file.
        path: PathBuf,
    },
    /// A log file could not be read back.
    #[error("cannot read log file {}: {source}", path.display())]
    Read {
        /// The log file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// A log file failed its integrity checks (see [`crate::Integrity`]): nothing at or after
    /// the damage is used.
    #[error("log file {} is corrupted: {corruption}", path.display())]
    Corrupted {
        /// The log file.
        path: PathBuf,
        /// Where and why.
        corruption: Box<crate::Corruption>,
    },
}
