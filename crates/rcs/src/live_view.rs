//! The live view, `rcs --foxglove [ADDR]`: the run log's records served over the Foxglove
//! WebSocket protocol by the Foxglove SDK's server, for Foxglove (Open connection → Foxglove
//! WebSocket → `ws://ADDR`) with `config/foxglove-layout.json`.
//!
//! Path of a record: loop thread → the run log's bounded queue (as without the live view) →
//! the log's writer thread encodes it and writes it to the file → [`LiveTap`] copies the
//! encoded bytes into a **second bounded queue** (`try_send`: when full the message is
//! dropped and counted, never waited for) → the `rcs-live` thread hands them to the SDK's
//! server channels, whose own per-client queues drop the oldest message for a slow client.
//!
//! Why a second queue rather than calling the SDK from the writer thread: the SDK's logging
//! takes locks shared with its tokio server tasks; the writer thread, and so the log file,
//! must never wait on a client. Why fed from the writer thread: the live view shows exactly
//! the log's records (same bytes, same schemas), and the loop thread's cost does not change
//! with `--foxglove` (one enqueue per record, as before).
//!
//! A client that connects late still gets the run's configuration: `/rcs/config` is
//! written once, at the start, so when a client subscribes to it the `rcs-live` thread sends
//! the stored record to that client alone (the SDK's `on_subscribe` hook and per-sink
//! logging). `/runlog/stats` (the log writer's own counters, a JSON channel) is **not**
//! served live; its figures are in the log and `/rcs/timing`'s `log_dropped`.
//!
//! Drops: messages this module drops (its queue full) are counted, reported every 2 s and at
//! the end with the number of clients. The SDK drops the oldest queued messages of a client
//! that reads too slowly and exposes no count of those (SDK 0.30.3), so clients do not talk
//! to the SDK directly: [`crate::live_relay`] listens on ADDR, relays each connection to the
//! SDK's server on a loopback port through a bounded queue of its own per client, and counts
//! what it drops per client — in the status line, `/rcs/timing` and the end summary.
//!
//! Off unless asked: without `--foxglove` nothing of this module runs and no port is opened.
//! The live view needs the run log (it is fed from its writer thread): `--no-log` with
//! `--foxglove` is refused.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TryRecvError};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, SinkId, WebSocketServer,
};
use runlog::{ChannelId, Tap};

/// Default address of the live view (`--foxglove` without a value): loopback only.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Messages held between the log's writer thread and the server thread (about 0.5 s of the
/// 1 kHz per-tick record plus the scene topics).
pub const QUEUE_CAPACITY: usize = 1024;

/// How often the server thread reports its counters (when they changed).
const REPORT_INTERVAL: Duration = Duration::from_secs(2);

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveViewError {
    /// The server could not bind or start.
    #[error("foxglove live view on {addr}: {source}")]
    Start {
        /// The address asked for.
        addr: SocketAddr,
        /// The SDK's error.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// A channel could not be created.
    #[error("foxglove live view: channel {topic}: {source}")]
    Channel {
        /// The topic.
        topic: String,
        /// The SDK's error.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// The server thread could not be started.
    #[error("foxglove live view: cannot start its thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The client port could not be bound.
    #[error("foxglove live view on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Counters of the live view.
#[derive(Debug, Default)]
pub struct LiveCounters {
    /// Messages handed to the server.
    pub sent: AtomicU64,
    /// Messages dropped because the queue to the server thread was full.
    pub dropped: AtomicU64,
}

/// The live view's counters, shared with the loop (for `/rcs/timing`).
#[derive(Debug, Clone)]
pub struct LiveStats {
    counters: Arc<LiveCounters>,
    clients: Arc<crate::live_relay::RelayStats>,
}

/// The live view's drops at one moment (`Copy`: built in the loop thread, no allocation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveSnapshot {
    /// Messages the RCS dropped toward the server (its queue full).
    pub queue_dropped: u64,
    /// Messages dropped for slow clients, all together.
    pub client_dropped: u64,
    /// Per client slot.
    pub clients: [Option<crate::live_relay::ClientDrops>; crate::live_relay::MAX_CLIENTS],
}

impl LiveStats {
    /// The counters now (atomics; the client addresses with `try_lock`: never blocks).
    #[must_use]
    pub fn snapshot(&self) -> LiveSnapshot {
        LiveSnapshot {
            queue_dropped: self.counters.dropped.load(Ordering::Relaxed),
            client_dropped: self.clients.dropped_total(),
            clients: self.clients.clients(),
        }
    }
}

struct Item {
    channel: u16,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// The topic sent again to each client that subscribes to it (written once per run).
const LATCHED_TOPIC: &str = "/rcs/config";

/// The SDK's hook: a subscription to [`LATCHED_TOPIC`] asks the `rcs-live` thread to send the
/// stored record to that client (never blocks the SDK's task: `try_send`).
struct Latch {
    tx: Sender<SinkId>,
}

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if let Some(sink) = client
            .sink_id()
            .filter(|_| channel.topic() == LATCHED_TOPIC)
        {
            let _ = self.tx.try_send(sink);
        }
    }
}

/// The running live view: the SDK's server, the relay in front of it and the thread
/// feeding it.
pub struct LiveView {
    relay: Option<crate::live_relay::Relay>,
    server: Option<foxglove::WebSocketServerHandle>,
    thread: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
    counters: Arc<LiveCounters>,
    addr: SocketAddr,
    /// Kept alive for the server's lifetime (the SDK's channels and server refer to it weakly).
    _ctx: Arc<Context>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("addr", &self.addr)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

/// The run-log tap that feeds the live view (runs on the log's writer thread).
pub struct LiveTap {
    tx: Sender<Item>,
    counters: Arc<LiveCounters>,
}

impl std::fmt::Debug for LiveTap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveTap").finish_non_exhaustive()
    }
}

impl Tap for LiveTap {
    fn message(&mut self, channel: ChannelId, log_time_ns: u64, data: &[u8]) {
        let item = Item {
            channel: channel.raw(),
            log_time_ns,
            data: data.to_vec(),
        };
        if self.tx.try_send(item).is_err() {
            self.counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

impl LiveView {
    /// Starts the server on `addr` with one channel per `(id, topic, schema)` (protobuf
    /// messages), and returns it with the tap to install on the run log.
    ///
    /// # Errors
    /// [`LiveViewError`] if the port cannot be bound, a channel not created, or the thread not
    /// started.
    pub fn start(
        addr: SocketAddr,
        channels: &[(ChannelId, &str, Schema)],
    ) -> Result<(Self, LiveTap), LiveViewError> {
        // A context of its own: nothing else in the process logs to this server.
        let ctx = Context::new();
        let mut by_id: Vec<Option<Arc<RawChannel>>> = Vec::new();
        let latched = channels
            .iter()
            .find(|(_, topic, _)| *topic == LATCHED_TOPIC)
            .map(|(id, _, _)| id.raw());
        let (latch_tx, latch_rx) = crossbeam_channel::bounded(64);
        for (id, topic, schema) in channels {
            let ch = ChannelBuilder::new(*topic)
                .context(&ctx)
                .message_encoding(schema.encoding.clone())
                .schema(schema.clone())
                .build_raw()
                .map_err(|source| LiveViewError::Channel {
                    topic: (*topic).to_owned(),
                    source,
                })?;
            let i = usize::from(id.raw());
            if by_id.len() <= i {
                by_id.resize(i + 1, None);
            }
            by_id[i] = Some(ch);
        }
        let server = WebSocketServer::new()
            .name("octarm rcs")
            .context(&ctx)
            .listener(Arc::new(Latch { tx: latch_tx }))
            // Clients reach it through the relay only (its per-client drop counts).
            .bind("127.0.0.1", 0)
            .start_blocking()
            .map_err(|source| LiveViewError::Start { addr, source })?;
        let upstream = SocketAddr::from(([127, 0, 0, 1], server.port()));
        let relay = crate::live_relay::Relay::start(addr, upstream)
            .map_err(|source| LiveViewError::Bind { addr, source })?;
        let bound = relay.addr();
        let relay_stats = relay.stats();
        let (tx, rx) = crossbeam_channel::bounded(QUEUE_CAPACITY);
        let counters = Arc::new(LiveCounters::default());
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let counters = Arc::clone(&counters);
            let stop = Arc::clone(&stop);
            std::thread::Builder::new()
                .name("rcs-live".into())
                .spawn(move || {
                    let latch = Latched {
                        channel: latched,
                        requests: latch_rx,
                        record: None,
                    };
                    forward(&rx, &by_id, latch, &counters, &relay_stats, &stop);
                })
                .map_err(LiveViewError::Spawn)?
        };
        let view = Self {
            relay: Some(relay),
            server: Some(server),
            thread: Some(thread),
            stop,
            counters: Arc::clone(&counters),
            addr: bound,
            _ctx: ctx,
        };
        Ok((view, LiveTap { tx, counters }))
    }

    /// The address the server listens on (the real port if 0 was asked).
    #[must_use]
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Counters so far: (sent to the server, dropped).
    #[must_use]
    pub fn counts(&self) -> (u64, u64) {
        (
            self.counters.sent.load(Ordering::Relaxed),
            self.counters.dropped.load(Ordering::Relaxed),
        )
    }

    /// Connected clients now.
    #[must_use]
    pub fn client_count(&self) -> usize {
        self.server.as_ref().map_or(0, |s| s.client_count())
    }

    /// The counters, to share with the loop.
    #[must_use]
    pub fn stats(&self) -> LiveStats {
        LiveStats {
            counters: Arc::clone(&self.counters),
            clients: self
                .relay
                .as_ref()
                .map_or_else(Default::default, |r| r.stats()),
        }
    }

    /// What each client lost (the relay's counters; shared, never blocking to read).
    #[must_use]
    pub fn client_drops(&self) -> Option<Arc<crate::live_relay::RelayStats>> {
        self.relay.as_ref().map(crate::live_relay::Relay::stats)
    }

    /// Stops the thread and the server (what was queued is forwarded first).
    pub fn stop(mut self) {
        self.stop_inner();
    }

    fn stop_inner(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(mut r) = self.relay.take() {
            r.stop();
        }
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop_inner();
    }
}

/// The latched record: its channel, the clients asking for it, the record once seen.
struct Latched {
    channel: Option<u16>,
    requests: Receiver<SinkId>,
    record: Option<(u64, Vec<u8>)>,
}

/// The `rcs-live` thread: queue → server channels; the latched record to late subscribers;
/// reports its counters now and then.
fn forward(
    rx: &Receiver<Item>,
    by_id: &[Option<Arc<RawChannel>>],
    mut latch: Latched,
    counters: &LiveCounters,
    clients: &crate::live_relay::RelayStats,
    stop: &AtomicBool,
) {
    let mut next_report = Instant::now() + REPORT_INTERVAL;
    let mut reported = (0, 0, 0);
    let channel = |id: u16| by_id.get(usize::from(id)).and_then(Option::as_ref);
    loop {
        if let (Some(id), Some((t, data))) = (latch.channel, &latch.record) {
            while let Ok(sink) = latch.requests.try_recv() {
                if let Some(ch) = channel(id) {
                    ch.log_with_meta_to_sink(data, PartialMetadata::with_log_time(*t), Some(sink));
                }
            }
        }
        match rx.try_recv() {
            Ok(item) => {
                if let Some(ch) = channel(item.channel) {
                    ch.log_with_meta(&item.data, PartialMetadata::with_log_time(item.log_time_ns));
                    counters.sent.fetch_add(1, Ordering::Relaxed);
                }
                if Some(item.channel) == latch.channel {
                    latch.record = Some((item.log_time_ns, item.data));
                }
            }
            Err(TryRecvError::Disconnected) => break,
            Err(TryRecvError::Empty) => {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                // Polling like the log's writer: a parked receiver would make the tap's
                // `try_send` a wake-up syscall.
                std::thread::sleep(runlog::POLL_INTERVAL);
            }
        }
        if Instant::now() >= next_report {
            next_report = Instant::now() + REPORT_INTERVAL;
            let now = (
                counters.sent.load(Ordering::Relaxed),
                counters.dropped.load(Ordering::Relaxed),
                clients.dropped_total(),
            );
            if now != reported {
                reported = now;
                tracing::info!(
                    "foxglove live view: {} messages served, {} dropped by the RCS (queue \
                     full); {}",
                    now.0,
                    now.1,
                    client_summary(clients)
                );
            }
        }
    }
}

/// "N dropped for slow clients (ADDR: n, …)", as the status line and the end summary say it.
#[must_use]
pub fn client_summary(clients: &crate::live_relay::RelayStats) -> String {
    let each: Vec<String> = clients
        .clients()
        .iter()
        .flatten()
        .map(|c| {
            let gone = if c.connected { "" } else { ", gone" };
            format!("{}: {}{gone}", c.addr, c.dropped)
        })
        .collect();
    format!(
        "{} dropped for slow clients ({} clients so far{}{})",
        clients.dropped_total(),
        clients.clients_total(),
        if each.is_empty() { "" } else { ": " },
        each.join(", ")
    )
}
