//! Per-client drop counts for the live view: a WebSocket relay in front of the Foxglove SDK's
//! server, with a bounded queue of our own per client.
//!
//! Why: the SDK (0.30.3, the newest release) drops the oldest queued messages of a slow
//! client and throws the count away (docs/log-format.md, "Live view"). So `rcs --foxglove
//! ADDR` binds ADDR itself and runs the SDK's server on an ephemeral loopback port; each
//! client connection gets its own connection to the SDK, and:
//! - client → SDK: bytes copied unchanged (the handshake request, subscriptions, …);
//! - SDK → client: the HTTP handshake reply copied unchanged, then the WebSocket frames
//!   (RFC 6455 §5.2; server frames, whole frames only) read by one thread as fast as the
//!   SDK writes them, into this client's queue of [`CLIENT_QUEUE_FRAMES`] frames, written
//!   to the client by another thread. When the queue is full, the **oldest Foxglove
//!   `MessageData` frame** (binary, FIN set, first payload byte 0x01) is dropped and
//!   counted for that client; control frames and text frames (advertise, serverInfo, …)
//!   are never dropped.
//!
//! The SDK's own queue for the relay never fills (the relay reads it at loopback speed), so
//! the counts here are what each client lost. Clients are kept in [`MAX_CLIENTS`] slots
//! (a disconnected client's slot is reused; its losses stay in the total; beyond
//! [`MAX_CLIENTS`] clients at once, the later ones share the last slot).

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Frames held for one client (the SDK's own per-client queue has 1024 messages).
pub const CLIENT_QUEUE_FRAMES: usize = 1024;

/// The kernel send buffer asked for each client's socket (bytes; Linux doubles it).
const CLIENT_SNDBUF: usize = 32 * 1024;

/// Clients reported one by one.
pub const MAX_CLIENTS: usize = 8;

/// A frame larger than this ends the connection (the largest record is ~15 kB).
const MAX_FRAME_BYTES: u64 = 64 << 20;

/// One client's figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClientDrops {
    /// The client's address.
    pub addr: SocketAddr,
    /// Messages dropped for it (queue full).
    pub dropped: u64,
    /// Still connected.
    pub connected: bool,
}

#[derive(Debug, Default)]
struct Slot {
    addr: Mutex<Option<SocketAddr>>,
    dropped: AtomicU64,
    connected: AtomicBool,
}

/// The relay's counters, shared with whoever reports them (lock-free to read but for the
/// addresses, which are read with `try_lock`).
#[derive(Debug, Default)]
pub struct RelayStats {
    slots: [Slot; MAX_CLIENTS],
    dropped_total: AtomicU64,
    clients_total: AtomicU64,
}

impl RelayStats {
    /// Messages dropped for all clients so far.
    #[must_use]
    pub fn dropped_total(&self) -> u64 {
        self.dropped_total.load(Ordering::Relaxed)
    }

    /// Clients that connected so far.
    #[must_use]
    pub fn clients_total(&self) -> u64 {
        self.clients_total.load(Ordering::Relaxed)
    }

    /// Each slot's client (never blocks: a slot being reassigned right now reads as None).
    #[must_use]
    pub fn clients(&self) -> [Option<ClientDrops>; MAX_CLIENTS] {
        std::array::from_fn(|i| {
            let s = &self.slots[i];
            let addr = (*s.addr.try_lock().ok()?)?;
            Some(ClientDrops {
                addr,
                dropped: s.dropped.load(Ordering::Relaxed),
                connected: s.connected.load(Ordering::Relaxed),
            })
        })
    }

    fn take_slot(&self, addr: SocketAddr) -> usize {
        self.clients_total.fetch_add(1, Ordering::Relaxed);
        let free = |s: &Slot| !s.connected.load(Ordering::Relaxed);
        let i = (0..MAX_CLIENTS)
            .find(|&i| self.slots[i].addr.lock().is_ok_and(|a| a.is_none()))
            .or_else(|| (0..MAX_CLIENTS).find(|&i| free(&self.slots[i])))
            .unwrap_or(MAX_CLIENTS - 1);
        let s = &self.slots[i];
        if let Ok(mut a) = s.addr.lock() {
            *a = Some(addr);
        }
        s.dropped.store(0, Ordering::Relaxed);
        s.connected.store(true, Ordering::Relaxed);
        i
    }
}

struct Frame {
    bytes: Vec<u8>,
    droppable: bool,
}

/// One client's queue: frames in order, and whether the reading side has ended.
#[derive(Default)]
struct Outbox {
    q: Mutex<(VecDeque<Frame>, bool)>,
    ready: Condvar,
}

impl Outbox {
    /// Queues `f`; when full, drops the oldest droppable frame and says so.
    fn push(&self, f: Frame) -> bool {
        let Ok(mut g) = self.q.lock() else {
            return false;
        };
        let mut dropped = false;
        if g.0.len() >= CLIENT_QUEUE_FRAMES
            && let Some(i) = g.0.iter().position(|f| f.droppable)
        {
            g.0.remove(i);
            dropped = true;
        }
        g.0.push_back(f);
        self.ready.notify_one();
        dropped
    }

    fn close(&self) {
        if let Ok(mut g) = self.q.lock() {
            g.1 = true;
        }
        self.ready.notify_all();
    }

    /// The next frame; None once closed and empty.
    fn pop(&self) -> Option<Frame> {
        let mut g = self.q.lock().ok()?;
        loop {
            if let Some(f) = g.0.pop_front() {
                return Some(f);
            }
            if g.1 {
                return None;
            }
            g = self.ready.wait(g).ok()?;
        }
    }
}

/// The running relay.
pub struct Relay {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    stats: Arc<RelayStats>,
    streams: Arc<Streams>,
    thread: Option<JoinHandle<()>>,
}

/// The open connections (client and SDK side), by connection number, to close at the stop.
type Streams = Mutex<Vec<(u64, [TcpStream; 2])>>;

impl std::fmt::Debug for Relay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Relay")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl Relay {
    /// Listens on `addr` and relays each connection to the SDK's server at `upstream`.
    ///
    /// # Errors
    /// The bind or the thread start.
    pub fn start(addr: SocketAddr, upstream: SocketAddr) -> std::io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(RelayStats::default());
        let streams = Arc::new(Streams::default());
        let thread = {
            let (stop, stats, streams) = (stop.clone(), stats.clone(), streams.clone());
            std::thread::Builder::new()
                .name("rcs-live-relay".into())
                .spawn(move || accept_loop(&listener, upstream, &stop, &stats, &streams))?
        };
        Ok(Self {
            addr,
            stop,
            stats,
            streams,
            thread: Some(thread),
        })
    }

    /// The address clients connect to.
    #[must_use]
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The counters.
    #[must_use]
    pub fn stats(&self) -> Arc<RelayStats> {
        Arc::clone(&self.stats)
    }

    /// Stops accepting and closes every client connection.
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Ok(mut s) = self.streams.lock() {
            for (_, pair) in s.drain(..) {
                for st in pair {
                    let _ = st.shutdown(Shutdown::Both);
                }
            }
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop();
    }
}

fn accept_loop(
    listener: &TcpListener,
    upstream: SocketAddr,
    stop: &AtomicBool,
    stats: &Arc<RelayStats>,
    streams: &Arc<Streams>,
) {
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((client, peer)) => {
                if let Err(e) = connect(client, peer, upstream, stats, streams) {
                    tracing::warn!("foxglove live view: client {peer}: {e}");
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => {
                tracing::warn!("foxglove live view: accept: {e}");
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

/// Wires one client to its own connection to the SDK (three threads, ended by either side
/// closing).
fn connect(
    client: TcpStream,
    peer: SocketAddr,
    upstream: SocketAddr,
    stats: &Arc<RelayStats>,
    streams: &Arc<Streams>,
) -> std::io::Result<()> {
    client.set_nonblocking(false)?;
    client.set_nodelay(true)?;
    // A small kernel send buffer, so what a stalled client cannot take stays in (and is
    // dropped from) the counted queue rather than in megabytes of socket buffer.
    let _ =
        nix::sys::socket::setsockopt(&client, nix::sys::socket::sockopt::SndBuf, &CLIENT_SNDBUF);
    let up = TcpStream::connect(upstream)?;
    up.set_nodelay(true)?;
    let id = stats.clients_total.load(Ordering::Relaxed);
    if let Ok(mut s) = streams.lock() {
        s.push((id, [client.try_clone()?, up.try_clone()?]));
    }
    let slot = stats.take_slot(peer);
    let outbox = Arc::new(Outbox::default());
    let (mut c_read, mut u_write) = (client.try_clone()?, up.try_clone()?);
    std::thread::Builder::new()
        .name("rcs-live-in".into())
        .spawn(move || {
            let _ = std::io::copy(&mut c_read, &mut u_write);
            let _ = u_write.shutdown(Shutdown::Both);
        })?;
    let (reader_box, reader_stats, u_read) = (outbox.clone(), stats.clone(), up);
    std::thread::Builder::new()
        .name("rcs-live-read".into())
        .spawn(move || {
            let mut r = BufReader::new(u_read);
            let _ = read_upstream(&mut r, &reader_box, &reader_stats, slot);
            reader_box.close();
        })?;
    let (writer_stats, mut c_write, streams) = (stats.clone(), client, Arc::clone(streams));
    std::thread::Builder::new()
        .name("rcs-live-write".into())
        .spawn(move || {
            while let Some(f) = outbox.pop() {
                if c_write.write_all(&f.bytes).is_err() {
                    break;
                }
            }
            let _ = c_write.shutdown(Shutdown::Both);
            writer_stats.slots[slot]
                .connected
                .store(false, Ordering::Relaxed);
            if let Ok(mut s) = streams.lock() {
                s.retain(|(i, _)| *i != id);
            }
        })?;
    Ok(())
}

/// The SDK's side of one connection: the handshake reply, then whole frames, queued.
fn read_upstream(
    r: &mut BufReader<TcpStream>,
    outbox: &Outbox,
    stats: &RelayStats,
    slot: usize,
) -> std::io::Result<()> {
    let mut head = Vec::new();
    while !head.ends_with(b"\r\n\r\n") {
        if r.read_until(b'\n', &mut head)? == 0 {
            return Ok(());
        }
    }
    let upgraded = head.starts_with(b"HTTP/1.1 101");
    outbox.push(Frame {
        bytes: head,
        droppable: false,
    });
    if !upgraded {
        // Not a WebSocket connection (e.g. the SDK's HTTP 400): pass the rest unchanged.
        let mut rest = Vec::new();
        r.read_to_end(&mut rest)?;
        outbox.push(Frame {
            bytes: rest,
            droppable: false,
        });
        return Ok(());
    }
    while let Some(f) = read_frame(r)? {
        if outbox.push(f) {
            stats.slots[slot].dropped.fetch_add(1, Ordering::Relaxed);
            stats.dropped_total.fetch_add(1, Ordering::Relaxed);
        }
    }
    Ok(())
}

/// One WebSocket frame, header and payload as read (None at a clean end between frames).
fn read_frame(r: &mut impl Read) -> std::io::Result<Option<Frame>> {
    let mut h = [0u8; 2];
    match r.read_exact(&mut h) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e),
    }
    let mut bytes = h.to_vec();
    let len = match h[1] & 0x7f {
        126 => {
            let mut b = [0u8; 2];
            r.read_exact(&mut b)?;
            bytes.extend_from_slice(&b);
            u64::from(u16::from_be_bytes(b))
        }
        127 => {
            let mut b = [0u8; 8];
            r.read_exact(&mut b)?;
            bytes.extend_from_slice(&b);
            u64::from_be_bytes(b)
        }
        n => u64::from(n),
    };
    if len > MAX_FRAME_BYTES {
        return Err(std::io::Error::other(format!("a frame of {len} bytes")));
    }
    if h[1] & 0x80 != 0 {
        let mut key = [0u8; 4];
        r.read_exact(&mut key)?;
        bytes.extend_from_slice(&key);
    }
    let start = bytes.len();
    bytes.resize(start + len as usize, 0);
    r.read_exact(&mut bytes[start..])?;
    // FIN, no extension bits, binary, unmasked, Foxglove opcode 0x01 (MessageData).
    let droppable = h[0] == 0x82 && h[1] & 0x80 == 0 && bytes.get(start) == Some(&0x01);
    Ok(Some(Frame { bytes, droppable }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(opcode_byte: u8, payload: &[u8]) -> Vec<u8> {
        let mut v = vec![opcode_byte];
        match payload.len() {
            n if n < 126 => v.push(n as u8),
            n if n < 65536 => {
                v.push(126);
                v.extend_from_slice(&(n as u16).to_be_bytes());
            }
            n => {
                v.push(127);
                v.extend_from_slice(&(n as u64).to_be_bytes());
            }
        }
        v.extend_from_slice(payload);
        v
    }

    #[test]
    fn frames_are_read_whole_and_only_message_data_is_droppable() {
        let big = vec![1u8; 70_000];
        let mut bytes = frame(0x82, &[1, 2, 3]);
        bytes.extend(frame(0x81, b"{\"op\":\"advertise\"}"));
        bytes.extend(frame(0x82, &[1; 300]));
        bytes.extend(frame(0x82, &big));
        bytes.extend(frame(0x82, &[2, 0]));
        let mut r = bytes.as_slice();
        let mut got = Vec::new();
        while let Some(f) = read_frame(&mut r).expect("frames") {
            got.push((f.bytes.len(), f.droppable));
        }
        assert_eq!(
            got,
            [
                (5, true),
                (20, false),
                (304, true),
                (70_010, true),
                (4, false)
            ]
        );
        // A torn frame is an error, not a frame.
        let torn = frame(0x82, &[1; 10]);
        assert!(read_frame(&mut &torn[..7]).is_err());
    }

    #[test]
    fn a_full_queue_drops_the_oldest_message_data_never_control() {
        let o = Outbox::default();
        assert!(!o.push(Frame {
            bytes: b"advertise".to_vec(),
            droppable: false,
        }));
        for i in 0..CLIENT_QUEUE_FRAMES - 1 {
            assert!(!o.push(Frame {
                bytes: vec![i as u8],
                droppable: true,
            }));
        }
        assert!(o.push(Frame {
            bytes: b"new".to_vec(),
            droppable: true,
        }));
        o.close();
        assert_eq!(o.pop().expect("kept").bytes, b"advertise");
        assert_eq!(o.pop().expect("second").bytes, vec![1u8], "frame 0 dropped");
    }
}
