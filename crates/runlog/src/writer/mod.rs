//! The run log itself: a builder that creates the file and registers channels, the writer
//! thread that owns the MCAP writer, and the cloneable, never-blocking [`LogSender`].
//!
//! This file holds what the parts share (the record and tap traits, channel ids, payloads,
//! counters, the stats channel's schema), the running [`RunLog`] and the [`LogSender`];
//! `builder.rs` creates the file and registers the channels, `thread.rs` is the writer
//! thread.

mod builder;
mod thread;

use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::Sender;

use crate::error::RunLogError;

pub use builder::RunLogBuilder;

/// Default queue capacity (messages) between the senders and the writer thread: about four
/// seconds of a 1 kHz tick record.
pub const DEFAULT_CAPACITY: usize = 4096;

/// Default time between flushes. A SIGKILL loses at most about this much (plus whatever was
/// still queued).
pub const DEFAULT_FLUSH_INTERVAL: Duration = Duration::from_millis(500);

/// How long the idle writer thread sleeps between polls of the queue. It polls instead of
/// blocking so that senders never have to wake it (no syscall on the control thread); the
/// queue must hold this long of traffic plus the sender's stalls (the default capacity holds
/// seconds).
pub const POLL_INTERVAL: Duration = Duration::from_millis(2);

/// Target uncompressed MCAP chunk size in bytes. Small, so a chunk also closes by size
/// between flushes when the log is busy.
pub const CHUNK_SIZE_BYTES: u64 = 128 * 1024;

/// The topic of the writer's own statistics records (see [`LogStats`]).
pub const STATS_TOPIC: &str = "/runlog/stats";

/// Schema name of [`STATS_TOPIC`].
pub const STATS_SCHEMA_NAME: &str = "octarm.RunLogStats";

/// JSON schema of [`STATS_TOPIC`] records.
pub const STATS_SCHEMA: &str = r#"{
  "title": "octarm.RunLogStats",
  "description": "Counters of the run-log writer, written about every flush interval while they change, and once at finish",
  "type": "object",
  "properties": {
    "written": { "type": "integer", "minimum": 0, "description": "Messages written to the file so far (excluding these stats records)" },
    "dropped": { "type": "integer", "minimum": 0, "description": "Messages dropped because the queue was full or the writer had failed" },
    "encode_errors": { "type": "integer", "minimum": 0, "description": "Records that could not be encoded, or named an unknown channel" },
    "flushes": { "type": "integer", "minimum": 0, "description": "Flushes (closed chunk + write to the OS) so far" }
  }
}"#;

/// A record type that the writer thread encodes, in the message encoding of the channel it
/// is sent on (JSON or protobuf: whatever the channel was registered with).
///
/// The hot path sends `R` by value through the queue (no heap allocation if `R` is plain
/// data: fixed arrays, numbers, `&'static str`); the writer thread calls
/// [`encode`](Record::encode) with a reused buffer and writes the bytes to the channel named
/// in the message. Usually an enum with one variant per topic. A JSON-only record implements
/// just [`encode_json`](Record::encode_json) (the default `encode` calls it); a record with
/// binary channels implements `encode` (e.g. with prost's `Message::encode`, or the Foxglove
/// SDK's `Encode`), per variant:
///
/// ```
/// #[derive(serde::Serialize)]
/// #[serde(untagged)]
/// enum RcsRecord {
///     Tick { tick: u64, lengths_m: [f64; 9] },
///     State { from: &'static str, to: &'static str },
/// }
///
/// impl runlog::Record for RcsRecord {
///     fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
///         serde_json::to_writer(out, self)
///     }
/// }
/// ```
pub trait Record: Send + 'static {
    /// Appends this record's encoding to `out` (which the writer has cleared). The default
    /// calls [`encode_json`](Record::encode_json).
    ///
    /// # Errors
    /// Any encoding error; the record is then skipped and counted in
    /// [`LogStats::encode_errors`].
    fn encode(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        self.encode_json(out).map_err(EncodeError::from)
    }

    /// Appends this record's JSON encoding to `out`, for records on JSON channels. The
    /// default refuses (a record that overrides [`encode`](Record::encode) needs no JSON).
    ///
    /// # Errors
    /// Any serialisation error.
    fn encode_json(&self, _out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        Err(<serde_json::Error as serde::ser::Error>::custom(
            "this record type has no JSON encoding",
        ))
    }
}

/// A record that could not be encoded (counted in [`LogStats::encode_errors`]; the record
/// is skipped). Carries no allocation: the writer thread only counts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncodeError {
    /// What failed, e.g. `"protobuf"` or `"JSON"`.
    pub encoding: &'static str,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot encode a record as {}", self.encoding)
    }
}

impl std::error::Error for EncodeError {}

impl From<serde_json::Error> for EncodeError {
    fn from(_: serde_json::Error) -> Self {
        Self { encoding: "JSON" }
    }
}

/// Sees every message the writer thread wrote, as written (channel, log time, encoded
/// bytes), right after it went to the file: the hook for a live view fed from the same
/// records as the log. Runs on the writer thread, so it must not block for long (a slow tap
/// delays the log, never the senders: their queue drops and counts).
pub trait Tap: Send + 'static {
    /// One written message.
    fn message(&mut self, channel: ChannelId, log_time_ns: u64, data: &[u8]);
}

/// The record type of a log that only ever carries pre-encoded bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoRecord {}

impl Record for NoRecord {
    fn encode(&self, _out: &mut Vec<u8>) -> Result<(), EncodeError> {
        match *self {}
    }
}

/// A registered channel: a small `Copy` handle, so the hot path does no string work.
///
/// Only meaningful for the log that returned it; a message naming a channel this log does not
/// know is skipped and counted in [`LogStats::encode_errors`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChannelId(u16);

impl ChannelId {
    /// The MCAP channel id.
    #[must_use]
    pub const fn raw(self) -> u16 {
        self.0
    }
}

/// What a message carries: a record for the writer thread to encode, or bytes already encoded.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload<R> {
    /// Plain data encoded by the writer thread (no allocation by the sender).
    Record(R),
    /// Bytes already encoded in the channel's message encoding. Allocated by the sender.
    Bytes(Vec<u8>),
}

/// Counters of a run log, readable at any time from [`RunLog::stats`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LogStats {
    /// Messages written to the MCAP writer (excluding the writer's own stats records).
    pub written: u64,
    /// Messages on disk as of the last flush: what survives a SIGKILL now.
    pub flushed: u64,
    /// Messages not logged because the queue was full, the writer had finished, or had failed.
    pub dropped: u64,
    /// Records that failed to encode or named an unknown channel.
    pub encode_errors: u64,
    /// Flushes so far.
    pub flushes: u64,
    /// Whether the MCAP writer failed (e.g. disk full); [`RunLog::finish`] returns the error.
    pub failed: bool,
}

#[derive(Debug, Default)]
struct Counters {
    written: AtomicU64,
    flushed: AtomicU64,
    dropped: AtomicU64,
    encode_errors: AtomicU64,
    flushes: AtomicU64,
    failed: AtomicBool,
}

impl Counters {
    fn snapshot(&self) -> LogStats {
        LogStats {
            written: self.written.load(Ordering::Relaxed),
            flushed: self.flushed.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
            encode_errors: self.encode_errors.load(Ordering::Relaxed),
            flushes: self.flushes.load(Ordering::Relaxed),
            failed: self.failed.load(Ordering::Relaxed),
        }
    }
}

struct Message<R> {
    channel: ChannelId,
    log_time_ns: u64,
    publish_time_ns: u64,
    payload: Payload<R>,
}

enum Item<R> {
    Message(Message<R>),
    Finish,
}

type McapFile = mcap::Writer<BufWriter<File>>;

/// A running log: owns the writer thread; [`finish`](RunLog::finish) (or drop) closes the
/// file cleanly with summary and footer.
pub struct RunLog<R: Record> {
    sender: LogSender<R>,
    thread: Option<JoinHandle<Result<LogStats, (&'static str, mcap::McapError)>>>,
    path: PathBuf,
}

impl<R: Record> fmt::Debug for RunLog<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RunLog")
            .field("path", &self.path)
            .field("stats", &self.stats())
            .finish_non_exhaustive()
    }
}

impl<R: Record> RunLog<R> {
    /// A sender for the hot path (cheap to clone; send from any thread).
    #[must_use]
    pub fn sender(&self) -> LogSender<R> {
        self.sender.clone()
    }

    /// The log file's path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The writer's counters now.
    #[must_use]
    pub fn stats(&self) -> LogStats {
        self.sender.counters.snapshot()
    }

    /// Messages dropped so far (queue full, writer finished or failed).
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.sender.dropped()
    }

    /// Writes everything queued before this call, a last stats record, the summary and the
    /// footer, and waits for the writer thread. Call it on SIGINT/SIGTERM. Messages sent after
    /// this call are dropped (and counted).
    ///
    /// # Errors
    /// [`RunLogError::Mcap`] if any write failed during the run or at the end (the file is then
    /// readable up to its last good flush), [`RunLogError::WriterPanicked`] on a writer bug.
    pub fn finish(mut self) -> Result<LogStats, RunLogError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<LogStats, RunLogError> {
        let Some(thread) = self.thread.take() else {
            return Ok(self.stats());
        };
        // A blocking send: the writer drains the queue ahead of it. An error means the thread
        // is already gone, which `join` reports.
        let _ = self.sender.tx.send(Item::Finish);
        match thread.join() {
            Ok(Ok(stats)) => Ok(stats),
            Ok(Err((action, source))) => Err(RunLogError::Mcap {
                path: self.path.clone(),
                action,
                source,
            }),
            Err(_) => Err(RunLogError::WriterPanicked {
                path: self.path.clone(),
            }),
        }
    }
}

impl<R: Record> Drop for RunLog<R> {
    /// Finishes the file if [`RunLog::finish`] was not called (errors are lost; call `finish`
    /// to see them).
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}

/// The hot-path handle: `try_send` into a bounded queue, never blocking; a full queue drops
/// the message and counts it.
///
/// Sending a [`Payload::Record`] does not allocate: crossbeam's bounded channel is a
/// preallocated ring, and the record moves into it by value.
pub struct LogSender<R> {
    tx: Sender<Item<R>>,
    counters: Arc<Counters>,
}

impl<R> Clone for LogSender<R> {
    fn clone(&self) -> Self {
        Self {
            tx: self.tx.clone(),
            counters: Arc::clone(&self.counters),
        }
    }
}

impl<R> fmt::Debug for LogSender<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LogSender")
            .field("queued", &self.tx.len())
            .field("dropped", &self.counters.dropped.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl<R: Record> LogSender<R> {
    /// Queues `record` for `channel` with publish time = log time. Returns whether it was
    /// queued (`false`: dropped and counted).
    #[inline]
    pub fn send(&self, channel: ChannelId, log_time_ns: u64, record: R) -> bool {
        self.send_payload(channel, log_time_ns, log_time_ns, Payload::Record(record))
    }

    /// Queues bytes already encoded as JSON, with publish time = log time.
    #[inline]
    pub fn send_bytes(&self, channel: ChannelId, log_time_ns: u64, json: Vec<u8>) -> bool {
        self.send_payload(channel, log_time_ns, log_time_ns, Payload::Bytes(json))
    }

    /// The general form: explicit publish time and payload.
    #[inline]
    pub fn send_payload(
        &self,
        channel: ChannelId,
        log_time_ns: u64,
        publish_time_ns: u64,
        payload: Payload<R>,
    ) -> bool {
        let item = Item::Message(Message {
            channel,
            log_time_ns,
            publish_time_ns,
            payload,
        });
        match self.tx.try_send(item) {
            Ok(()) => true,
            Err(_) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Queues `record`, waiting for room when the queue is full: for offline writers (a
    /// replay) that run faster than the writer thread and must lose nothing — never on a
    /// control loop. Returns `false` only when the writer thread has gone.
    pub fn send_waiting(&self, channel: ChannelId, log_time_ns: u64, record: R) -> bool {
        let item = Item::Message(Message {
            channel,
            log_time_ns,
            publish_time_ns: log_time_ns,
            payload: Payload::Record(record),
        });
        self.tx.send(item).is_ok()
    }

    /// Messages dropped so far by all senders of this log.
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.counters.dropped.load(Ordering::Relaxed)
    }
}
