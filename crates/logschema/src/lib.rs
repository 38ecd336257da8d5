//! `logschema`: the RCS run log's own records — proto3 schemas, their Rust types, the
//! descriptor set every log stores, and typed readers (std only).
//!
//! # Why a crate of its own
//! Readers of a log (replay, the figures command, the latency tool, tests) need the record
//! types and nothing else of the RCS; this crate gives them that without depending on `rcs`
//! (its plants, sockets and CAN code). The RCS depends on it to write.
//!
//! # Layers
//! - `proto/octarm/rcs/v1/rcs.proto`: **the specification** (field meanings and units in its
//!   comments; `docs/log-format.md` lists topics and rates). A second implementation reads
//!   only this file.
//! - `build.rs` compiles it with [`protox`](https://docs.rs/protox) — a protobuf compiler in
//!   pure Rust, so no `protoc` on the build machine — and generates [`prost`] structs with
//!   encode *and* decode (the `foxglove::Encode` derive only encodes, and its derived schema
//!   is not stable across SDK versions; replay must decode bit-exactly).
//! - [`DESCRIPTOR_SET`]: the compiled `FileDescriptorSet` (with comments; without them:
//!   [`DESCRIPTOR_SET_COMPACT`]). The writer stores it as the MCAP schema of `/rcs/config`
//!   and the compact set as the schema of each other channel (`encoding = "protobuf"`, name = [`LogTopic::FULL_NAME`]), so
//!   Foxglove and Python (`mcap-protobuf-support`) decode the log from the file alone.
//! - [`LogTopic`]: which topic carries which message; [`read_topic`] decodes a topic of a log
//!   file (also of an unfinished one) into typed messages.
//!
//! # Adding a record or a field
//! A field: add it to the `.proto` message with the next free number (never renumber), then
//! fill it in the RCS's conversion function for that record (`crates/rcs/src/logrec.rs`).
//! A record: a new message in the `.proto`, a [`LogTopic`] line in this file's
//! `topics!` list, a variant of the RCS's `LogRecord` and one conversion function there, and
//! a row in `docs/log-format.md`.
//!
//! ```
//! use prost::Message as _;
//! use logschema::rcs::Arm;
//! let a = Arm { tick: 7, state: "idle".into(), measured_curvature_per_m: vec![0.1, -2.5], ..Arm::default() };
//! let bytes = a.encode_to_vec();
//! assert_eq!(Arm::decode(bytes.as_slice()).unwrap(), a); // f64 values bit for bit
//! ```

#![warn(missing_docs)]

use std::path::Path;

/// The generated record types (package `octarm.rcs.v1`).
#[allow(missing_docs, clippy::all, clippy::pedantic)]
pub mod rcs {
    include!(concat!(env!("OUT_DIR"), "/octarm.rcs.v1.rs"));
}

/// The `FileDescriptorSet` (protobuf-encoded) of every record message, with source info
/// (field comments). Stored as each channel's MCAP schema data.
pub const DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/rcs_descriptor.bin"));

/// [`DESCRIPTOR_SET`] without source info (no comments): the same messages, fields and
/// numbers. Stored as the MCAP schema data of every channel but `/rcs/config` (whose schema
/// is the full set), so the comments travel with each log once, not once per channel.
pub const DESCRIPTOR_SET_COMPACT: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/rcs_descriptor_compact.bin"));

/// MCAP schema and message encoding of these records.
pub const ENCODING: &str = "protobuf";

/// A record message and the topic that carries it.
pub trait LogTopic: prost::Message + Default + Sized {
    /// The MCAP topic.
    const TOPIC: &'static str;
    /// The full protobuf message name (the MCAP schema name).
    const FULL_NAME: &'static str;
}

macro_rules! topics {
    ($($ty:ident => $topic:literal),* $(,)?) => {
        $(impl LogTopic for rcs::$ty {
            const TOPIC: &'static str = $topic;
            const FULL_NAME: &'static str = concat!("octarm.rcs.v1.", stringify!($ty));
        })*
        /// `(topic, full message name)` of every record, in registration order.
        pub const TOPICS: &[(&str, &str)] = &[$(($topic, concat!("octarm.rcs.v1.", stringify!($ty)))),*];
    };
}

topics! {
    Command => "/rcs/command",
    Reject => "/rcs/reject",
    State => "/rcs/state",
    Arm => "/rcs/arm",
    Timing => "/rcs/timing",
    Config => "/rcs/config",
    Contact => "/rcs/contact",
    Objects => "/rcs/objects",
    Physics => "/rcs/physics",
}

/// One decoded message with its log metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded<M> {
    /// Per-channel sequence number (from 1).
    pub sequence: u32,
    /// Log time (ns since the Unix epoch).
    pub log_time_ns: u64,
    /// The message.
    pub message: M,
}

/// Why a topic could not be read as its record type.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error(transparent)]
    Log(#[from] runlog::RunLogError),
    /// The topic's schema is not the expected message (e.g. an old JSON log).
    #[error(
        "{path}: topic {topic} has schema {found:?} ({encoding}), expected {expected} (protobuf)"
    )]
    WrongSchema {
        /// The file.
        path: String,
        /// The topic.
        topic: &'static str,
        /// Its schema name in the file.
        found: String,
        /// Its schema encoding in the file.
        encoding: String,
        /// The message expected.
        expected: &'static str,
    },
    /// A message did not decode.
    #[error("{path}: topic {topic}, message {sequence}: {source}")]
    Decode {
        /// The file.
        path: String,
        /// The topic.
        topic: &'static str,
        /// The message's sequence number.
        sequence: u32,
        /// The decoder's error.
        #[source]
        source: prost::DecodeError,
    },
}

/// Every `M` of a log file, in file order (for an unfinished file, up to its last intact
/// chunk, as [`runlog::read_topic`]; a corrupted file is an error). A topic absent from the
/// file gives an empty list. One pass over the file.
///
/// # Errors
/// [`ReadError::Log`] if the file cannot be read or is corrupted
/// ([`runlog::RunLogError::Corrupted`]), [`ReadError::WrongSchema`] if the topic is there
/// with another schema, [`ReadError::Decode`] naming the first bad message.
pub fn read_topic<M: LogTopic>(path: impl AsRef<Path>) -> Result<Vec<Decoded<M>>, ReadError> {
    let path = path.as_ref();
    let shown = || path.display().to_string();
    let (back, messages) = runlog::read_checked(path, &[M::TOPIC])?;
    if let runlog::Integrity::Corrupted(corruption) = back.integrity {
        return Err(ReadError::Log(runlog::RunLogError::Corrupted {
            path: path.to_path_buf(),
            corruption: Box::new(corruption),
        }));
    }
    let Some(summary) = back.channels.get(M::TOPIC) else {
        return Ok(Vec::new());
    };
    if summary.schema_name != M::FULL_NAME || summary.message_encoding != ENCODING {
        return Err(ReadError::WrongSchema {
            path: shown(),
            topic: M::TOPIC,
            found: summary.schema_name.clone(),
            encoding: summary.message_encoding.clone(),
            expected: M::FULL_NAME,
        });
    }
    messages
        .into_iter()
        .map(|m| {
            M::decode(m.data.as_slice())
                .map(|message| Decoded {
                    sequence: m.sequence,
                    log_time_ns: m.log_time_ns,
                    message,
                })
                .map_err(|source| ReadError::Decode {
                    path: shown(),
                    topic: M::TOPIC,
                    sequence: m.sequence,
                    source,
                })
        })
        .collect()
}
