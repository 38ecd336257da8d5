//! Reading a run log back, integrity first: per-topic summaries and messages, and a verdict
//! on the file — finished and intact, cut short (the writer was killed), or corrupted.
//!
//! The file is walked record by record at the top level by this module (so every record's
//! byte offset is known). Each chunk is handed on its own to the mcap crate's sans-I/O
//! `LinearReader` with `prevalidate_chunk_crcs`: the chunk is decompressed and its CRC checked
//! **before any record of it is yielded**, so a message of a damaged chunk is never used.
//! After each chunk its message indexes are checked against the chunk's messages; at the end
//! the data section CRC (`DataEnd`), every summary record, the footer's offsets and summary CRC,
//! the `Statistics` counts and the `ChunkIndex` offsets are checked against what was read.
//!
//! The verdict ([`Integrity`]):
//! - **intact**: all of the above hold, footer and end magic present, nothing after them;
//! - **cut short**: the file does not end with the MCAP magic and the walk ran out of bytes —
//!   a record (usually the torn chunk, whose length is still the writer's placeholder
//!   `u64::MAX`) reaching past the end of the file, or the file ending between records —
//!   before a footer was read. Everything before that point passed its checks;
//! - **corrupted**: any other failure — a CRC mismatch, a record that does not parse, a
//!   message on an undefined channel, an index or count that disagrees with the data, or
//!   running out of bytes in a file that ends with the magic (it was finished). Reading stops
//!   at the first failure; [`Corruption`] names its byte offset, the chunk, and the last
//!   message read before it.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::Path;

use mcap::records::{Record as McapRecord, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::RunLogError;

/// Largest uncompressed chunk accepted (B): far above what this crate writes (about
/// [`crate::CHUNK_SIZE_BYTES`] plus one record), so a corrupted size cannot ask for a huge
/// buffer.
const MAX_CHUNK_BYTES: usize = 64 * 1024 * 1024;

/// One topic of a log file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSummary {
    /// Schema name, e.g. `foxglove.FrameTransforms` (empty if the channel has no schema).
    pub schema_name: String,
    /// Schema encoding, e.g. `jsonschema`.
    pub schema_encoding: String,
    /// Message encoding, e.g. `json`.
    pub message_encoding: String,
    /// Messages read on this topic.
    pub message_count: u64,
}

/// Where and why a log file failed its checks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Corruption {
    /// Byte offset in the file of the record that failed (its opcode byte).
    pub offset: u64,
    /// The record, e.g. `chunk 7` (chunks counted from 0 in file order), `message index
    /// after chunk 7`, `data end`, `summary section`, `footer`.
    pub place: String,
    /// Why, e.g. `chunk CRC mismatch (saved 0x…, computed 0x…)`.
    pub reason: String,
    /// Log time (ns) of the last message read before the failure (None: none was).
    pub last_log_time_ns: Option<u64>,
    /// Messages read before the failure (all from chunks that passed their CRC).
    pub messages_before: u64,
}

impl fmt::Display for Corruption {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} at byte offset {}: {} ({} messages read before it)",
            self.place, self.offset, self.reason, self.messages_before
        )
    }
}

/// The verdict on a log file (see the module documentation for the exact rules).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Integrity {
    /// Finished and intact: every check passed, footer and end magic present.
    Intact,
    /// Cut short (no footer; e.g. the writer was killed): read up to the last intact chunk.
    CutShort {
        /// Byte offset where reading stopped (the torn record, or the end of the file).
        offset: u64,
        /// What stopped it, e.g. `torn chunk (placeholder length)`.
        reason: String,
    },
    /// Corrupted: a check failed; nothing at or after the failure was read.
    Corrupted(Corruption),
}

/// What a log file holds, as far as it could be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadBack {
    /// Every channel defined in the readable part, by topic.
    pub channels: BTreeMap<String, TopicSummary>,
    /// The verdict on the file.
    pub integrity: Integrity,
    /// Chunks read that passed their CRC.
    pub intact_chunks: u64,
    /// The file was finished and is intact (`integrity == Intact`).
    pub complete: bool,
    /// When not intact, why reading stopped, in words (e.g. a torn chunk, a CRC mismatch).
    pub stopped_by: Option<String>,
}

impl Default for ReadBack {
    fn default() -> Self {
        Self {
            channels: BTreeMap::new(),
            integrity: Integrity::Intact,
            intact_chunks: 0,
            complete: false,
            stopped_by: None,
        }
    }
}

impl ReadBack {
    /// Messages on `topic` (0 if the topic is absent).
    #[must_use]
    pub fn count(&self, topic: &str) -> u64 {
        self.channels.get(topic).map_or(0, |t| t.message_count)
    }

    /// The corruption found, if the file is corrupted.
    #[must_use]
    pub fn corruption(&self) -> Option<&Corruption> {
        match &self.integrity {
            Integrity::Corrupted(c) => Some(c),
            _ => None,
        }
    }
}

/// One message read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadMessage {
    /// Its topic.
    pub topic: String,
    /// Per-channel sequence number (from 1).
    pub sequence: u32,
    /// Log time, ns.
    pub log_time_ns: u64,
    /// Publish time, ns.
    pub publish_time_ns: u64,
    /// The encoded message (JSON for this crate's channels).
    pub data: Vec<u8>,
}

/// Summarises a log file: channels, schemas, message counts per topic and the integrity
/// verdict; works on files that were never finished or are damaged.
///
/// # Errors
/// [`RunLogError::Read`] if the file cannot be read. A damaged or unfinished file is not an
/// error here: see [`ReadBack::integrity`].
pub fn read_back(path: impl AsRef<Path>) -> Result<ReadBack, RunLogError> {
    scan(path.as_ref(), |_| {})
}

/// The verdict and the messages of any of `topics` read before any failure, in file order,
/// in one pass. Never fails on a damaged file (only on I/O): for readers that report damage
/// themselves, e.g. to name the last tick before a corruption.
///
/// # Errors
/// [`RunLogError::Read`] if the file cannot be read.
pub fn read_checked(
    path: impl AsRef<Path>,
    topics: &[&str],
) -> Result<(ReadBack, Vec<ReadMessage>), RunLogError> {
    let mut out = Vec::new();
    let back = scan(path.as_ref(), |m| {
        if topics.contains(&m.topic.as_str()) {
            out.push(m);
        }
    })?;
    Ok((back, out))
}

/// All messages of `topic`, in file order; a file cut short gives those up to its last intact
/// chunk.
///
/// # Errors
/// [`RunLogError::Read`] if the file cannot be read, [`RunLogError::Corrupted`] if it fails a
/// check (no messages are returned then: use [`read_checked`] for those before the damage).
pub fn read_topic(path: impl AsRef<Path>, topic: &str) -> Result<Vec<ReadMessage>, RunLogError> {
    read_topics(path, &[topic])
}

/// All messages of any of `topics`, in file order: one pass over the file for several topics
/// (as [`read_topic`]).
///
/// # Errors
/// As [`read_topic`].
pub fn read_topics(
    path: impl AsRef<Path>,
    topics: &[&str],
) -> Result<Vec<ReadMessage>, RunLogError> {
    let path = path.as_ref();
    let (back, out) = read_checked(path, topics)?;
    match back.integrity {
        Integrity::Corrupted(corruption) => Err(RunLogError::Corrupted {
            path: path.to_path_buf(),
            corruption: Box::new(corruption),
        }),
        _ => Ok(out),
    }
}

/// [`read_back`] of a file already in memory (any bytes: never panics; for fuzzing too).
#[must_use]
pub fn read_back_bytes(bytes: &[u8]) -> ReadBack {
    scan_bytes(bytes, |_| {})
}

/// The messages of `topic` in a file already in memory that were read before any failure
/// (see [`read_checked`]; check [`read_back_bytes`] for the verdict).
#[must_use]
pub fn read_topic_bytes(bytes: &[u8], topic: &str) -> Vec<ReadMessage> {
    let mut out = Vec::new();
    scan_bytes(bytes, |m| {
        if m.topic == topic {
            out.push(m);
        }
    });
    out
}

fn scan(path: &Path, on_message: impl FnMut(ReadMessage)) -> Result<ReadBack, RunLogError> {
    let bytes = std::fs::read(path).map_err(|source| RunLogError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(scan_bytes(&bytes, on_message))
}

/// Why the walk stopped.
enum Stop {
    /// Out of bytes (a torn or truncated record, or the end between records).
    OutOfBytes(String),
    /// A failed check.
    Bad(String),
}

/// The walk over one file.
struct Walk<'a, F> {
    bytes: &'a [u8],
    on_message: F,
    schemas: HashMap<u16, (String, String)>,
    topics: HashMap<u16, String>,
    out: ReadBack,
    messages: u64,
    per_channel: BTreeMap<u16, u64>,
    last_log_time_ns: Option<u64>,
    chunk_offsets: Vec<u64>,
    /// The last chunk's messages: offset in the chunk's records → (channel, log time).
    last_chunk: HashMap<u64, (u16, u64)>,
    /// The place of the record being checked (for the corruption report).
    place: String,
}

fn scan_bytes(bytes: &[u8], on_message: impl FnMut(ReadMessage)) -> ReadBack {
    let mut walk = Walk {
        bytes,
        on_message,
        schemas: HashMap::new(),
        topics: HashMap::new(),
        out: ReadBack::default(),
        messages: 0,
        per_channel: BTreeMap::new(),
        last_log_time_ns: None,
        chunk_offsets: Vec::new(),
        last_chunk: HashMap::new(),
        place: "start magic".into(),
    };
    let (offset, result) = walk.run();
    // Start magic and end magic: the writer finished the file (a torn file cannot end so).
    let finished = bytes.len() >= 2 * mcap::MAGIC.len() && bytes.ends_with(mcap::MAGIC);
    let integrity = match result {
        Ok(()) => Integrity::Intact,
        Err(Stop::OutOfBytes(reason)) if !finished => Integrity::CutShort { offset, reason },
        Err(Stop::OutOfBytes(reason) | Stop::Bad(reason)) => Integrity::Corrupted(Corruption {
            offset,
            place: walk.place.clone(),
            reason,
            last_log_time_ns: walk.last_log_time_ns,
            messages_before: walk.messages,
        }),
    };
    let mut out = walk.out;
    out.stopped_by = match &integrity {
        Integrity::Intact => None,
        Integrity::CutShort { offset, reason } => {
            Some(format!("cut short at byte offset {offset}: {reason}"))
        }
        Integrity::Corrupted(c) => Some(format!("corrupted: {c}")),
    };
    out.complete = integrity == Integrity::Intact;
    out.integrity = integrity;
    out
}

fn bad<T>(reason: impl Into<String>) -> Result<T, Stop> {
    Err(Stop::Bad(reason.into()))
}

impl<F: FnMut(ReadMessage)> Walk<'_, F> {
    /// Walks the file; returns the offset reached (where it stopped, on failure).
    fn run(&mut self) -> (u64, Result<(), Stop>) {
        let mut at = 0usize;
        let r = self.records(&mut at);
        (at as u64, r)
    }

    /// The next top-level record at `*at`: (opcode, body); `*at` is left on the record.
    fn record_at(&self, at: usize) -> Result<(u8, &[u8]), Stop> {
        let rest = &self.bytes[at..];
        if rest.is_empty() {
            return Err(Stop::OutOfBytes("the file ends between records".into()));
        }
        if rest.len() < 9 {
            return Err(Stop::OutOfBytes(
                "the file ends inside a record header".into(),
            ));
        }
        let opcode = rest[0];
        let len = u64::from_le_bytes(rest[1..9].try_into().unwrap_or([0; 8]));
        if opcode == op::CHUNK && len == u64::MAX {
            return Err(Stop::OutOfBytes(
                "torn chunk (its length is still the writer's placeholder)".into(),
            ));
        }
        match usize::try_from(len).ok().filter(|&n| n <= rest.len() - 9) {
            Some(n) => Ok((opcode, &rest[9..9 + n])),
            None => Err(Stop::OutOfBytes(format!(
                "a record (opcode {opcode:#04x}) of {len} bytes reaches past the end of the file"
            ))),
        }
    }

    fn records(&mut self, at: &mut usize) -> Result<(), Stop> {
        if !self.bytes.starts_with(mcap::MAGIC) {
            return if mcap::MAGIC.starts_with(self.bytes) {
                Err(Stop::OutOfBytes(
                    "the file ends inside the start magic".into(),
                ))
            } else {
                bad("not an MCAP file (no MCAP magic at its start)")
            };
        }
        *at = mcap::MAGIC.len();
        self.place = "header".into();
        let (opcode, _) = self.record_at(*at)?;
        if opcode != op::HEADER {
            return bad(format!(
                "the first record is opcode {opcode:#04x}, not a header"
            ));
        }
        // Data section.
        let mut after_chunk = None;
        let bytes = self.bytes;
        loop {
            let index = self.chunk_offsets.len();
            self.place = match bytes.get(*at) {
                Some(&op::CHUNK) => format!("chunk {index}"),
                Some(&op::MESSAGE_INDEX) => match after_chunk {
                    Some(i) => format!("message index after chunk {i}"),
                    None => "message index".into(),
                },
                Some(&op::DATA_END) => "data end".into(),
                Some(&op::HEADER) if *at == mcap::MAGIC.len() => "header".into(),
                Some(&opcode) => format!("record (opcode {opcode:#04x}) after chunk {index}"),
                None => format!("the end of the data section after chunk {index}"),
            };
            let (opcode, body) = self.record_at(*at)?;
            let next = *at + 9 + body.len();
            match opcode {
                op::HEADER if *at == mcap::MAGIC.len() => {
                    self.parse(opcode, body)?;
                }
                op::HEADER | op::FOOTER | op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    return bad("a record this writer never puts there");
                }
                op::CHUNK => {
                    self.chunk(&bytes[*at..next])?;
                    self.chunk_offsets.push(*at as u64);
                    self.out.intact_chunks += 1;
                    after_chunk = Some(index);
                }
                op::MESSAGE_INDEX => {
                    if after_chunk.is_none() {
                        return bad("a message index with no chunk before it");
                    }
                    self.message_index(body)?;
                }
                op::DATA_END => {
                    let Ok(McapRecord::DataEnd(end)) = mcap::parse_record(opcode, body) else {
                        return bad("the data end record does not parse");
                    };
                    let computed = crc32fast::hash(&self.bytes[..*at]);
                    if end.data_section_crc != 0 && end.data_section_crc != computed {
                        // The chunks passed their own CRCs: the damage is outside them.
                        self.place = "data section (outside the chunks)".into();
                        *at = 0;
                        return bad(format!(
                            "data section CRC mismatch (saved {:#010x}, computed {computed:#010x})",
                            end.data_section_crc
                        ));
                    }
                    *at = next;
                    break;
                }
                _ => {
                    self.parse(opcode, body)?;
                }
            }
            *at = next;
        }
        self.summary(at)
    }

    fn parse<'b>(&self, opcode: u8, body: &'b [u8]) -> Result<McapRecord<'b>, Stop> {
        mcap::parse_record(opcode, body).map_err(|e| Stop::Bad(format!("does not parse: {e}")))
    }

    /// One chunk record (opcode, length, body): CRC first, then its records.
    fn chunk(&mut self, record: &[u8]) -> Result<(), Stop> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(MAX_CHUNK_BYTES),
        );
        let mut rest = record;
        let mut records = Vec::new();
        let mut inner_offset = 0u64;
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(rest.len());
                    reader.insert(n).copy_from_slice(&rest[..n]);
                    reader.notify_read(n);
                    rest = &rest[n..];
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    records.push((inner_offset, opcode, data.to_vec()));
                    inner_offset += 9 + data.len() as u64;
                }
                Err(e) => return bad(format!("{e}")),
            }
        }
        // Only now, with the whole chunk checked, are its records used.
        self.last_chunk.clear();
        for (inner_offset, opcode, data) in records {
            match self.parse(opcode, &data)? {
                McapRecord::Schema { header, .. } => {
                    self.schemas
                        .insert(header.id, (header.name, header.encoding));
                }
                McapRecord::Channel(ch) => {
                    let (schema_name, schema_encoding) =
                        self.schemas.get(&ch.schema_id).cloned().unwrap_or_default();
                    self.out
                        .channels
                        .entry(ch.topic.clone())
                        .or_insert_with(|| TopicSummary {
                            schema_name,
                            schema_encoding,
                            message_encoding: ch.message_encoding.clone(),
                            message_count: 0,
                        });
                    self.topics.insert(ch.id, ch.topic);
                }
                McapRecord::Message { header, data } => {
                    let Some(topic) = self.topics.get(&header.channel_id) else {
                        return bad(format!(
                            "a message on undefined channel {}",
                            header.channel_id
                        ));
                    };
                    if let Some(t) = self.out.channels.get_mut(topic) {
                        t.message_count += 1;
                    }
                    self.messages += 1;
                    *self.per_channel.entry(header.channel_id).or_default() += 1;
                    self.last_log_time_ns = Some(header.log_time);
                    self.last_chunk
                        .insert(inner_offset, (header.channel_id, header.log_time));
                    (self.on_message)(ReadMessage {
                        topic: topic.clone(),
                        sequence: header.sequence,
                        log_time_ns: header.log_time,
                        publish_time_ns: header.publish_time,
                        data: data.into_owned(),
                    });
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// A message index must point at messages of its channel and time in the chunk before.
    fn message_index(&self, body: &[u8]) -> Result<(), Stop> {
        let McapRecord::MessageIndex(index) = self.parse(op::MESSAGE_INDEX, body)? else {
            return bad("not a message index");
        };
        for e in &index.records {
            if self.last_chunk.get(&e.offset) != Some(&(index.channel_id, e.log_time)) {
                return bad(format!(
                    "entry (time {}, offset {}) of channel {} names no such message in the chunk",
                    e.log_time, e.offset, index.channel_id
                ));
            }
        }
        Ok(())
    }

    /// The summary section, the footer and the end magic; `*at` is just after the data end.
    fn summary(&mut self, at: &mut usize) -> Result<(), Stop> {
        let summary_start = *at;
        let mut first_offset = None;
        let mut chunk_indexes = Vec::new();
        loop {
            self.place = "summary section".into();
            let (opcode, body) = self.record_at(*at)?;
            let next = *at + 9 + body.len();
            match self.parse(opcode, body)? {
                McapRecord::Footer(footer) => {
                    self.place = "footer".into();
                    let summary_start_expected = if summary_start == *at {
                        0
                    } else {
                        summary_start as u64
                    };
                    if footer.summary_start != summary_start_expected {
                        return bad(format!(
                            "summary start {} where the summary starts at {summary_start_expected}",
                            footer.summary_start
                        ));
                    }
                    if footer.summary_offset_start != first_offset.unwrap_or(0) {
                        return bad(format!(
                            "summary offset start {} where the summary offsets start at {}",
                            footer.summary_offset_start,
                            first_offset.unwrap_or(0)
                        ));
                    }
                    // The CRC covers the summary up to and including summary_offset_start.
                    let computed = crc32fast::hash(&self.bytes[summary_start..*at + 9 + 16]);
                    if footer.summary_crc != 0 && footer.summary_crc != computed {
                        self.place = "summary section".into();
                        *at = summary_start;
                        return bad(format!(
                            "summary section CRC mismatch (saved {:#010x}, computed {computed:#010x})",
                            footer.summary_crc
                        ));
                    }
                    *at = next;
                    break;
                }
                McapRecord::SummaryOffset(_) => {
                    first_offset.get_or_insert(*at as u64);
                }
                McapRecord::Statistics(s) => self.statistics(&s)?,
                McapRecord::ChunkIndex(c) => chunk_indexes.push(c.chunk_start_offset),
                McapRecord::Chunk { .. }
                | McapRecord::Message { .. }
                | McapRecord::MessageIndex(_)
                | McapRecord::DataEnd(_)
                | McapRecord::Header(_) => {
                    return bad(format!("opcode {opcode:#04x} does not belong in a summary"));
                }
                _ => {}
            }
            *at = next;
        }
        if !chunk_indexes.is_empty() && chunk_indexes != self.chunk_offsets {
            self.place = "summary section".into();
            *at = summary_start;
            return bad("the chunk indexes do not match the chunks of the data section");
        }
        self.place = "end magic".into();
        let rest = &self.bytes[*at..];
        if rest.len() < mcap::MAGIC.len() && mcap::MAGIC.starts_with(rest) {
            return Err(Stop::OutOfBytes(
                "the file ends inside the end magic".into(),
            ));
        }
        if rest != mcap::MAGIC {
            return bad("no MCAP end magic (alone) right after the footer");
        }
        *at += mcap::MAGIC.len();
        Ok(())
    }

    fn statistics(&self, s: &mcap::records::Statistics) -> Result<(), Stop> {
        if s.message_count != self.messages
            || s.chunk_count as usize != self.chunk_offsets.len()
            || s.channel_message_counts
                .iter()
                .filter(|(_, n)| **n > 0)
                .ne(self.per_channel.iter())
        {
            return bad(format!(
                "statistics say {} messages in {} chunks; the data section holds {} in {}",
                s.message_count,
                s.chunk_count,
                self.messages,
                self.chunk_offsets.len()
            ));
        }
        Ok(())
    }
}
