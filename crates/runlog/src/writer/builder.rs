//! [`RunLogBuilder`]: creates the log file (never overwriting one), registers every
//! channel up front and, in [`start`](RunLogBuilder::start), hands the file to the writer
//! thread.

use std::collections::{BTreeMap, HashSet};
use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use crate::error::RunLogError;
use crate::time::utc_stamp;

use super::thread::WriterThread;
use super::{
    CHUNK_SIZE_BYTES, ChannelId, Counters, DEFAULT_CAPACITY, DEFAULT_FLUSH_INTERVAL, LogSender,
    McapFile, Record, RunLog, STATS_SCHEMA, STATS_SCHEMA_NAME, STATS_TOPIC, Tap,
};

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
