//! The run log itself: a builder that creates the file and registers channels, the writer
//! thread that owns the MCAP writer, and the cloneable, never-blocking [`LogSender`].

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use crossbeam_channel::{Receiver, Sender, TryRecvError};
use mcap::records::MessageHeader;

use crate::error::RunLogError;
use crate::time::{unix_time_ns, utc_stamp};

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

/// Creates the log file and registers channels; [`start`](RunLogBuilder::start) then hands the
/// file to the writer thread. Registration is only possible here, before the control loop.
pub struct RunLogBuilder<R: Record> {
    path: PathBuf,
    writer: McapFile,
    topics: HashSet<String>,
    channels: Vec<ChannelId>,
    stats_channel: ChannelId,
    capacity: usize,
    flush_interval: Duration,
    tap: Option<Box<dyn Tap>>,
    _record: PhantomData<fn() -> R>,
}

impl<R: Record> fmt::Debug for RunLogBuilder<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RunLogBuilder")
            .field("path", &self.path)
            .field("topics", &self.topics)
            .field("capacity", &self.capacity)
            .field("flush_interval", &self.flush_interval)
            .finish_non_exhaustive()
    }
}

impl<R: Record> RunLogBuilder<R> {
    /// Creates `<dir>/<prefix>-<UTC now>.mcap` (e.g. `logs/rcs-20261212T071400Z.mcap`),
    /// creating `dir` if missing. An existing file is never overwritten: `-1`, `-2`, … is
    /// appended to the name instead.
    ///
    /// # Errors
    /// [`RunLogError::InvalidPrefix`], [`RunLogError::CreateDir`], [`RunLogError::CreateFile`]
    /// or [`RunLogError::Mcap`], each naming the path.
    pub fn create(dir: impl AsRef<Path>, prefix: &str) -> Result<Self, RunLogError> {
        Self::create_at(dir, prefix, SystemTime::now())
    }

    /// Like [`create`](Self::create) with the file-name time given.
    ///
    /// # Errors
    /// As [`create`](Self::create).
    pub fn create_at(
        dir: impl AsRef<Path>,
        prefix: &str,
        when: SystemTime,
    ) -> Result<Self, RunLogError> {
        if prefix.is_empty() || prefix.contains(['/', '\\']) {
            return Err(RunLogError::InvalidPrefix {
                prefix: prefix.to_owned(),
            });
        }
        let dir = dir.as_ref();
        fs::create_dir_all(dir).map_err(|source| RunLogError::CreateDir {
            path: dir.to_path_buf(),
            source,
        })?;
        let stamp = utc_stamp(when);
        let first = dir.join(format!("{prefix}-{stamp}.mcap"));
        for n in 0..1000u32 {
            let path = if n == 0 {
                first.clone()
            } else {
                dir.join(format!("{prefix}-{stamp}-{n}.mcap"))
            };
            match Self::open_new(&path) {
                Ok(file) => return Self::from_file(path, file),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
                Err(source) => return Err(RunLogError::CreateFile { path, source }),
            }
        }
        Err(RunLogError::CreateFile {
            path: first,
            source: io::Error::new(
                io::ErrorKind::AlreadyExists,
                "1000 log files with this name and time already exist",
            ),
        })
    }

    /// Creates the log at exactly `path` (its folder must exist; an existing file is refused).
    ///
    /// # Errors
    /// [`RunLogError::CreateFile`] or [`RunLogError::Mcap`], naming the path.
    pub fn create_file(path: impl Into<PathBuf>) -> Result<Self, RunLogError> {
        let path = path.into();
        match Self::open_new(&path) {
            Ok(file) => Self::from_file(path, file),
            Err(source) => Err(RunLogError::CreateFile { path, source }),
        }
    }

    fn open_new(path: &Path) -> io::Result<File> {
        OpenOptions::new().write(true).create_new(true).open(path)
    }

    fn from_file(path: PathBuf, file: File) -> Result<Self, RunLogError> {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // No zstd worker threads: the writer thread compresses; the 2-core target
            // machine has no cores to spare for a pool.
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE_BYTES))
            .library(concat!("octarm-runlog/", env!("CARGO_PKG_VERSION")));
        let writer = options
            .create(BufWriter::with_capacity(64 * 1024, file))
            .map_err(|source| RunLogError::Mcap {
                path: path.clone(),
                action: "writing the header",
                source,
            })?;
        let mut builder = Self {
            path,
            writer,
            topics: HashSet::new(),
            channels: Vec::new(),
            stats_channel: ChannelId(0),
            capacity: DEFAULT_CAPACITY,
            flush_interval: DEFAULT_FLUSH_INTERVAL,
            tap: None,
            _record: PhantomData,
        };
        builder.stats_channel =
            builder.register_json(STATS_TOPIC, STATS_SCHEMA_NAME, STATS_SCHEMA)?;
        Ok(builder)
    }

    /// The queue capacity in messages (at least 1). Default [`DEFAULT_CAPACITY`].
    #[must_use]
    pub fn capacity(mut self, messages: usize) -> Self {
        self.capacity = messages.max(1);
        self
    }

    /// The time between flushes (at least 1 ms). Default [`DEFAULT_FLUSH_INTERVAL`].
    #[must_use]
    pub fn flush_interval(mut self, interval: Duration) -> Self {
        self.flush_interval = interval.max(Duration::from_millis(1));
        self
    }

    /// The log file's path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Registers a JSON-encoded topic with its JSON schema (MCAP schema encoding
    /// `jsonschema`, message encoding `json`), returning the handle the hot path sends with.
    ///
    /// # Errors
    /// [`RunLogError::DuplicateTopic`], [`RunLogError::InvalidSchema`] (the schema text is not
    /// JSON), or [`RunLogError::Mcap`].
    pub fn register_json(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<ChannelId, RunLogError> {
        serde_json::from_str::<serde::de::IgnoredAny>(json_schema).map_err(|source| {
            RunLogError::InvalidSchema {
                topic: topic.to_owned(),
                schema_name: schema_name.to_owned(),
                source,
            }
        })?;
        self.register(
            topic,
            schema_name,
            "jsonschema",
            json_schema.as_bytes(),
            "json",
        )
    }

    /// Registers a protobuf topic: `full_name` is the message's full name (e.g.
    /// `octarm.rcs.v1.Arm`, or `foxglove.SceneUpdate`), `descriptor_set` a protobuf-encoded
    /// `FileDescriptorSet` holding it and its imports (MCAP schema encoding and message
    /// encoding `protobuf`, as Foxglove and `mcap-protobuf-support` read them).
    ///
    /// # Errors
    /// [`RunLogError::DuplicateTopic`] or [`RunLogError::Mcap`].
    pub fn register_protobuf(
        &mut self,
        topic: &str,
        full_name: &str,
        descriptor_set: &[u8],
    ) -> Result<ChannelId, RunLogError> {
        self.register(topic, full_name, "protobuf", descriptor_set, "protobuf")
    }

    /// Registers a topic with any MCAP schema and message encoding (see the MCAP registry of
    /// well-known encodings); [`register_json`](Self::register_json) and
    /// [`register_protobuf`](Self::register_protobuf) are the usual forms.
    ///
    /// # Errors
    /// [`RunLogError::DuplicateTopic`] or [`RunLogError::Mcap`].
    pub fn register(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema_data: &[u8],
        message_encoding: &str,
    ) -> Result<ChannelId, RunLogError> {
        if self.topics.contains(topic) {
            return Err(RunLogError::DuplicateTopic {
                path: self.path.clone(),
                topic: topic.to_owned(),
            });
        }
        let path = &self.path;
        let mcap_err = |source| RunLogError::Mcap {
            path: path.clone(),
            action: "registering a channel",
            source,
        };
        let id = self
            .writer
            .add_schema(schema_name, schema_encoding, schema_data)
            .and_then(|schema_id| {
                self.writer
                    .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())
            })
            .map_err(mcap_err)?;
        self.topics.insert(topic.to_owned());
        let id = ChannelId(id);
        self.channels.push(id);
        Ok(id)
    }

    /// Hands every written message to `tap` as well (see [`Tap`]), e.g. a live view.
    #[must_use]
    pub fn tap(mut self, tap: Box<dyn Tap>) -> Self {
        self.tap = Some(tap);
        self
    }

    /// Writes the channel definitions out (so even a run killed at once has them) and starts
    /// the writer thread.
    ///
    /// # Errors
    /// [`RunLogError::Mcap`] if the flush fails, [`RunLogError::Spawn`] if the thread cannot
    /// be started.
    pub fn start(mut self) -> Result<RunLog<R>, RunLogError> {
        self.writer.flush().map_err(|source| RunLogError::Mcap {
            path: self.path.clone(),
            action: "flushing the channel definitions",
            source,
        })?;
        let (tx, rx) = crossbeam_channel::bounded(self.capacity);
        let counters = Arc::new(Counters::default());
        let thread_state = WriterThread {
            writer: self.writer,
            rx,
            counters: Arc::clone(&counters),
            sequences: self.channels.iter().map(|c| (c.0, 0)).collect(),
            buf: Vec::with_capacity(4096),
            stats_channel: self.stats_channel,
            flush_interval: self.flush_interval,
            drain_limit: self.capacity,
            last_stats: None,
            tap: self.tap,
            dirty: false,
            error: None,
        };
        let thread = std::thread::Builder::new()
            .name("runlog-writer".into())
            .spawn(move || thread_state.run())
            .map_err(|source| RunLogError::Spawn {
                path: self.path.clone(),
                source,
            })?;
        Ok(RunLog {
            sender: LogSender { tx, counters },
            thread: Some(thread),
            path: self.path,
        })
    }
}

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

/// State of the writer thread.
struct WriterThread<R> {
    writer: McapFile,
    rx: Receiver<Item<R>>,
    counters: Arc<Counters>,
    sequences: HashMap<u16, u32>,
    buf: Vec<u8>,
    stats_channel: ChannelId,
    flush_interval: Duration,
    drain_limit: usize,
    last_stats: Option<(u64, u64, u64)>,
    tap: Option<Box<dyn Tap>>,
    /// Something was written since the last flush.
    dirty: bool,
    error: Option<(&'static str, mcap::McapError)>,
}

impl<R: Record> WriterThread<R> {
    fn run(mut self) -> Result<LogStats, (&'static str, mcap::McapError)> {
        let mut next_flush = Instant::now() + self.flush_interval;
        loop {
            match self.rx.try_recv() {
                Ok(Item::Message(m)) => self.write_message(m),
                Ok(Item::Finish) | Err(TryRecvError::Disconnected) => break,
                Err(TryRecvError::Empty) => {
                    // Poll rather than block in `recv`: a parked receiver turns the senders'
                    // `try_send` into a futex wake-up, a syscall on the control thread.
                    let until_flush = next_flush.saturating_duration_since(Instant::now());
                    std::thread::sleep(until_flush.min(POLL_INTERVAL));
                }
            }
            // Checked after every message too, so a never-idle queue still flushes on time.
            let now = Instant::now();
            if now >= next_flush {
                self.write_stats(false);
                self.flush();
                next_flush = now + self.flush_interval;
            }
        }
        // Messages other senders queued behind the finish request (bounded, so senders that
        // keep sending cannot hold the finish up).
        for _ in 0..self.drain_limit {
            match self.rx.try_recv() {
                Ok(Item::Message(m)) => self.write_message(m),
                Ok(Item::Finish) => {}
                Err(_) => break,
            }
        }
        self.write_stats(true);
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let finished = self.writer.finish();
        // Anything still queued now is lost with the queue: count it.
        let late = self.rx.try_iter().count() as u64;
        self.counters.dropped.fetch_add(late, Ordering::Relaxed);
        match finished {
            Ok(_) => {
                let c = &self.counters;
                c.flushed
                    .store(c.written.load(Ordering::Relaxed), Ordering::Relaxed);
                c.flushes.fetch_add(1, Ordering::Relaxed);
                Ok(c.snapshot())
            }
            Err(e) => {
                self.counters.failed.store(true, Ordering::Relaxed);
                Err(("writing the summary and footer", e))
            }
        }
    }

    fn write_message(&mut self, m: Message<R>) {
        let c = &self.counters;
        if self.error.is_some() {
            c.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let Some(seq) = self.sequences.get_mut(&m.channel.0) else {
            c.encode_errors.fetch_add(1, Ordering::Relaxed);
            return;
        };
        let data: &[u8] = match &m.payload {
            Payload::Bytes(b) => b,
            Payload::Record(r) => {
                self.buf.clear();
                if r.encode(&mut self.buf).is_err() {
                    c.encode_errors.fetch_add(1, Ordering::Relaxed);
                    return;
                }
                &self.buf
            }
        };
        *seq = seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id: m.channel.0,
            sequence: *seq,
            log_time: m.log_time_ns,
            publish_time: m.publish_time_ns,
        };
        match self.writer.write_to_known_channel(&header, data) {
            Ok(()) => {
                c.written.fetch_add(1, Ordering::Relaxed);
                self.dirty = true;
                if let Some(tap) = &mut self.tap {
                    tap.message(m.channel, m.log_time_ns, data);
                }
            }
            Err(e) => {
                c.dropped.fetch_add(1, Ordering::Relaxed);
                self.fail("writing a message", e);
            }
        }
    }

    /// Writes a stats record if the counters changed since the last one (or `always`).
    fn write_stats(&mut self, always: bool) {
        if self.error.is_some() {
            return;
        }
        let s = self.counters.snapshot();
        let key = (s.written, s.dropped, s.encode_errors);
        if !always && self.last_stats == Some(key) {
            return;
        }
        self.last_stats = Some(key);
        self.buf.clear();
        let json = serde_json::json!({
            "written": s.written,
            "dropped": s.dropped,
            "encode_errors": s.encode_errors,
            "flushes": s.flushes,
        });
        if serde_json::to_writer(&mut self.buf, &json).is_err() {
            return;
        }
        let Some(seq) = self.sequences.get_mut(&self.stats_channel.0) else {
            return;
        };
        *seq = seq.wrapping_add(1);
        let now = unix_time_ns();
        let header = MessageHeader {
            channel_id: self.stats_channel.0,
            sequence: *seq,
            log_time: now,
            publish_time: now,
        };
        match self.writer.write_to_known_channel(&header, &self.buf) {
            Ok(()) => self.dirty = true,
            Err(e) => self.fail("writing a stats record", e),
        }
    }

    /// Closes the current chunk and writes it through to the OS, if anything is new.
    fn flush(&mut self) {
        if !self.dirty || self.error.is_some() {
            return;
        }
        let written = self.counters.written.load(Ordering::Relaxed);
        match self.writer.flush() {
            Ok(()) => {
                self.dirty = false;
                self.counters.flushed.store(written, Ordering::Relaxed);
                self.counters.flushes.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => self.fail("flushing", e),
        }
    }

    fn fail(&mut self, action: &'static str, e: mcap::McapError) {
        self.counters.failed.store(true, Ordering::Relaxed);
        if self.error.is_none() {
            self.error = Some((action, e));
        }
    }
}
