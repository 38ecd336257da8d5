//! `runlog`: the MCAP run log shared by the octarm RCS and OCU (std only).
//!
//! Every run of either binary records what it did to `logs/<prefix>-<UTC>.mcap`
//! (e.g. `logs/rcs-20261212T071400Z.mcap`), readable with the `mcap` crate, the Python `mcap`
//! package, or Foxglove. Channels carry JSON (with a JSON schema) or protobuf (with the
//! `FileDescriptorSet` as schema): each is self-describing, so those tools decode a log
//! without this workspace's code.
//!
//! # Layers
//! - [`RunLogBuilder`] creates the file (and its folder) and registers every channel up
//!   front: [`register_json`](RunLogBuilder::register_json)`(topic, schema_name, json_schema)`
//!   or [`register_protobuf`](RunLogBuilder::register_protobuf)`(topic, full_name,
//!   descriptor_set)` returns a `Copy` [`ChannelId`], so the hot path does no string work.
//! - [`RunLogBuilder::start`] hands the MCAP writer to a **writer thread** and returns the
//!   [`RunLog`], which gives out cloneable [`LogSender`]s.
//! - [`LogSender::send`] puts `(ChannelId, log_time_ns, publish_time_ns, payload)` into a
//!   **bounded crossbeam channel with `try_send`**: it never blocks; when the queue is full the
//!   message is dropped and counted ([`LogSender::dropped`], [`RunLog::stats`]).
//! - The writer thread encodes each record ([`Record::encode`]), writes it, and hands the
//!   bytes to an optional [`Tap`] (the RCS's live Foxglove view), so a live view sees exactly
//!   the log's records and costs the sender nothing.
//! - [`read_back`] / [`read_topic`] read a file back (also an unfinished one); typed readers
//!   of the RCS's records live in the `logschema` crate.
//!
//! # Why the `mcap` crate and not the Foxglove SDK's writer
//! The SDK (`foxglove` crate) also writes MCAP, but through its logging `Context`: channels
//! logged with a lock and an `Arc` per channel, flushing on its own schedule. This writer
//! keeps what the RCS needs and the SDK does not promise: a bounded queue the control loop
//! `try_send`s plain `Copy` records into (no allocation, no encoding on the loop thread),
//! encoding only on the writer thread, a flush interval bounding what a SIGKILL loses, its own
//! drop/encode counters in the file, and JSON channels beside protobuf ones (the OCU log).
//! The SDK is used where it is strong: its well-known message types and schemas (encoded by
//! the binaries' [`Record::encode`]) and its WebSocket server, fed from a [`Tap`].
//!
//! Other readers of an unfinished (killed) file: the mcap crate's `MessageStream` yields the
//! messages up to the torn chunk, then an error; in Python (`pip install mcap`),
//! `NonSeekingReader(f).iter_messages(log_time_order=False)` or
//! `mcap.stream_reader.StreamReader(f).records` do the same (with the default
//! `log_time_order=True` it raises before yielding anything). Finished files open anywhere.
//!
//! # Records: plain data by value, encoded in the writer thread
//! A payload is either bytes already encoded ([`Payload::Bytes`], allocated by the sender) or
//! a value of the log's record type `R` ([`Payload::Record`]). `R` is the binary's own type —
//! usually an enum of fixed-size plain-data structs, one variant per topic — implementing
//! [`Record`]; it moves through the queue by value (the bounded queue is a preallocated ring)
//! and the writer thread encodes it (JSON with serde_json, or protobuf with prost or the
//! Foxglove SDK, per channel) into a reused buffer. So a 1 kHz
//! control tick can log its full state every tick **without heap allocation**; the cost on
//! the tick is one copy of `R` and an atomic or two. (A typed channel per topic would need one
//! queue per type; one enum keeps one queue and one ordering.)
//! Clippy's `large_enum_variant` fires on such enums: allow it rather than box variants,
//! since boxing is exactly the allocation this design avoids.
//!
//! # Flush policy and crash safety
//! The file is chunked MCAP (zstd, [`CHUNK_SIZE_BYTES`] uncompressed per chunk). The writer
//! thread drains the queue, sleeping [`POLL_INTERVAL`] when it is empty (polling, so a send
//! never has to wake it: no syscall on the control thread) and, about every flush interval
//! ([`DEFAULT_FLUSH_INTERVAL`], configurable), closes the current chunk and writes it through
//! to the OS — also when the queue never goes idle. A SIGKILL therefore loses only the last
//! interval or so (the torn chunk is skipped by readers; [`LogStats::flushed`] says what is
//! safe). It does not `fsync`: a power cut can lose more. At each flush the writer also logs
//! its own counters on [`STATS_TOPIC`] if they changed (written, dropped, encode errors).
//! [`RunLog::finish`] — call it on SIGINT/SIGTERM; dropping the `RunLog` does the same —
//! writes what is queued, a last stats record, the summary and the footer.
//!
//! # Use from a binary
//! ```no_run
//! # fn main() -> Result<(), runlog::RunLogError> {
//! #[derive(Clone, Copy, serde::Serialize)]
//! struct Tick { tick: u64, lengths_m: [f64; 9] }
//! impl runlog::Record for Tick {
//!     fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
//!         serde_json::to_writer(out, self)
//!     }
//! }
//! let mut builder = runlog::RunLogBuilder::<Tick>::create("logs", "rcs")?;
//! let tick_ch = builder.register_json("/rcs/tick", "octarm.Tick", r#"{"type":"object"}"#)?;
//! let log = builder.start()?;
//! let tx = log.sender(); // move into the control loop
//! for tick in 0..1000 {
//!     tx.send(tick_ch, runlog::unix_time_ns(), Tick { tick, lengths_m: [0.2; 9] });
//! }
//! let stats = log.finish()?; // on SIGINT/SIGTERM
//! eprintln!("log: {} messages, {} dropped", stats.written, stats.dropped);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

mod error;
mod read;
mod time;
mod writer;

pub use error::RunLogError;
pub use read::{
    Corruption, Integrity, ReadBack, ReadMessage, TopicSummary, read_back, read_back_bytes,
    read_checked, read_topic, read_topic_bytes, read_topics,
};
pub use time::{unix_time_ns, unix_time_ns_of, utc_stamp, utc_stamp_from_unix_secs};
pub use writer::{
    CHUNK_SIZE_BYTES, ChannelId, DEFAULT_CAPACITY, DEFAULT_FLUSH_INTERVAL, EncodeError, LogSender,
    LogStats, NoRecord, POLL_INTERVAL, Payload, Record, RunLog, RunLogBuilder, STATS_SCHEMA,
    STATS_SCHEMA_NAME, STATS_TOPIC, Tap,
};
