//! The writer thread: drains the bounded queue by polling (so senders never pay a wake-up),
//! encodes each record, writes it into the MCAP file, hands the bytes to the tap, flushes
//! on its interval and writes the stats records.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, TryRecvError};
use mcap::records::MessageHeader;

use crate::time::unix_time_ns;

use super::{
    ChannelId, Counters, Item, LogStats, McapFile, Message, POLL_INTERVAL, Payload, Record, Tap,
};

/// State of the writer thread.
pub(super) struct WriterThread<R> {
    pub(super) writer: McapFile,
    pub(super) rx: Receiver<Item<R>>,
    pub(super) counters: Arc<Counters>,
    pub(super) sequences: HashMap<u16, u32>,
    pub(super) buf: Vec<u8>,
    pub(super) stats_channel: ChannelId,
    pub(super) flush_interval: Duration,
    pub(super) drain_limit: usize,
    pub(super) last_stats: Option<(u64, u64, u64)>,
    pub(super) tap: Option<Box<dyn Tap>>,
    /// Something was written since the last flush.
    pub(super) dirty: bool,
    pub(super) error: Option<(&'static str, mcap::McapError)>,
}

impl<R: Record> WriterThread<R> {
    pub(super) fn run(mut self) -> Result<LogStats, (&'static str, mcap::McapError)> {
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
