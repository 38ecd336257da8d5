//! Reading a run log back: per-topic summaries and messages, also from a file whose writer
//! was killed (no summary, no footer, a torn last chunk).
//!
//! The file is scanned linearly with the mcap crate's sans-I/O `LinearReader` (chunks
//! decompressed and CRC-checked, record lengths limited to the file size so a torn chunk's
//! placeholder length cannot ask for a huge buffer). The scan stops at the first error; for a
//! killed run that is the torn chunk after the last flush, and everything before it is
//! returned. The summary section is not needed. (`mcap::MessageStream` reads such files
//! too, but yields only messages, not channels that have none yet.)

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use mcap::records::Record as McapRecord;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::RunLogError;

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

/// What a log file holds, as far as it could be read.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ReadBack {
    /// Every channel defined in the readable part, by topic.
    pub channels: BTreeMap<String, TopicSummary>,
    /// The file ends with a valid footer and end magic (it was finished cleanly).
    pub complete: bool,
    /// For an incomplete file, the reader error where reading stopped (e.g. a torn chunk).
    pub stopped_by: Option<String>,
}

impl ReadBack {
    /// Messages on `topic` (0 if the topic is absent).
    #[must_use]
    pub fn count(&self, topic: &str) -> u64 {
        self.channels.get(topic).map_or(0, |t| t.message_count)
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

/// Summarises a log file: channels, schemas and message counts per topic; works on files
/// that were never finished.
///
/// # Errors
/// [`RunLogError::Read`] if the file cannot be read. A damaged or unfinished file is not an
/// error: see [`ReadBack::complete`] and [`ReadBack::stopped_by`].
pub fn read_back(path: impl AsRef<Path>) -> Result<ReadBack, RunLogError> {
    scan(path.as_ref(), |_| {})
}

/// All readable messages of `topic`, in file order (see [`read_back`] for unfinished files).
///
/// # Errors
/// [`RunLogError::Read`] if the file cannot be read.
pub fn read_topic(path: impl AsRef<Path>, topic: &str) -> Result<Vec<ReadMessage>, RunLogError> {
    let mut out = Vec::new();
    scan(path.as_ref(), |m| {
        if m.topic == topic {
            out.push(m);
        }
    })?;
    Ok(out)
}

/// All readable messages of any of `topics`, in file order: one pass over the file for
/// several topics (see [`read_back`] for unfinished files).
///
/// # Errors
/// [`RunLogError::Read`] if the file cannot be read.
pub fn read_topics(
    path: impl AsRef<Path>,
    topics: &[&str],
) -> Result<Vec<ReadMessage>, RunLogError> {
    let mut out = Vec::new();
    scan(path.as_ref(), |m| {
        if topics.contains(&m.topic.as_str()) {
            out.push(m);
        }
    })?;
    Ok(out)
}

/// [`read_back`] of a file already in memory (any bytes: never panics; for fuzzing too).
#[must_use]
pub fn read_back_bytes(bytes: &[u8]) -> ReadBack {
    scan_bytes(bytes, |_| {})
}

/// [`read_topic`] of a file already in memory.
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

fn scan_bytes(bytes: &[u8], mut on_message: impl FnMut(ReadMessage)) -> ReadBack {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_record_length_limit(bytes.len())
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true),
    );
    let mut rest: &[u8] = bytes;
    // schema id -> (name, encoding); channel id -> topic.
    let mut schemas: HashMap<u16, (String, String)> = HashMap::new();
    let mut topics: HashMap<u16, String> = HashMap::new();
    let mut out = ReadBack::default();
    let mut saw_footer = false;
    let mut error = None;

    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        };
        let record = match mcap::parse_record(opcode, data) {
            Ok(r) => r,
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        };
        match record {
            McapRecord::Schema { header, .. } => {
                schemas.insert(header.id, (header.name, header.encoding));
            }
            McapRecord::Channel(ch) => {
                let (schema_name, schema_encoding) =
                    schemas.get(&ch.schema_id).cloned().unwrap_or_default();
                out.channels
                    .entry(ch.topic.clone())
                    .or_insert_with(|| TopicSummary {
                        schema_name,
                        schema_encoding,
                        message_encoding: ch.message_encoding.clone(),
                        message_count: 0,
                    });
                topics.insert(ch.id, ch.topic);
            }
            McapRecord::Message { header, data } => {
                let Some(topic) = topics.get(&header.channel_id) else {
                    error = Some(format!(
                        "message on undefined channel {}",
                        header.channel_id
                    ));
                    break;
                };
                if let Some(t) = out.channels.get_mut(topic) {
                    t.message_count += 1;
                }
                on_message(ReadMessage {
                    topic: topic.clone(),
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    data: data.into_owned(),
                });
            }
            McapRecord::Footer(_) => saw_footer = true,
            _ => {}
        }
    }
    out.complete = saw_footer && error.is_none();
    out.stopped_by = if out.complete {
        None
    } else {
        Some(error.unwrap_or_else(|| "file ends without a footer".to_owned()))
    };
    out
}
