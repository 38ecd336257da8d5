//! The operator link over UDP (std): a non-blocking socket, the link crate's
//! [`CommandAcceptor`] (authentic, fresh commands only), reject counters by reason, and
//! telemetry back to the sender of the newest accepted command.
//!
//! [`Net::drain`] reads *every* waiting datagram each tick and keeps only the newest
//! accepted command, so after a stall of the RCS itself the fresh commands waiting in
//! the socket are used (and the watchdog sees them as fresh), while older ones are
//! dropped rather than executed late.

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};

use link::{
    Command, CommandAcceptor, Inbound, Key, MAX_DATAGRAM_LEN, RejectCounters, RejectReason,
    Telemetry, keyfile,
};

/// Largest number of datagrams read in one tick (a flood cannot starve the loop; the
/// rest is read next tick).
pub const MAX_DATAGRAMS_PER_TICK: usize = 256;

/// Errors setting up the link.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The socket could not be bound or configured.
    #[error("cannot bind UDP {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The key file could not be found, read or created.
    #[error(transparent)]
    Key(#[from] keyfile::KeyFileError),
    /// No key file and creating one is disabled.
    #[error("no key file at {}: create one (e.g. `head -c 32 /dev/urandom > {}; chmod 600 {}`) or set link.create_key_if_missing = true", path.display(), path.display(), path.display())]
    NoKey {
        /// Where the key was looked for.
        path: PathBuf,
    },
    /// The OS random source failed.
    #[error("no randomness from the OS: {0}")]
    Random(String),
    /// The arm's section count is not valid on the wire.
    #[error("link refused the arm's section count: {0:?}")]
    SectionCount(RejectReason),
}

/// The key in use, where it lives, and whether it was made now.
#[derive(Debug, Clone)]
pub struct KeyInfo {
    /// The key file.
    pub path: PathBuf,
    /// It did not exist and was created by this run.
    pub created: bool,
}

/// Fills `buf` from the OS CSPRNG.
pub fn random_bytes<const N: usize>() -> Result<[u8; N], NetError> {
    let mut b = [0u8; N];
    getrandom::fill(&mut b).map_err(|e| NetError::Random(e.to_string()))?;
    Ok(b)
}

/// Loads the key at `path` (or the link crate's default path), creating it (0600) if
/// missing and `create` is set.
pub fn load_key(path: Option<&Path>, create: bool) -> Result<(Key, KeyInfo), NetError> {
    let path = match path {
        Some(p) => p.to_path_buf(),
        None => keyfile::default_path()?,
    };
    if create {
        let (key, created) = keyfile::load_or_create(&path, random_bytes()?)?;
        Ok((key, KeyInfo { path, created }))
    } else if path.exists() {
        Ok((
            keyfile::load(&path)?,
            KeyInfo {
                path,
                created: false,
            },
        ))
    } else {
        Err(NetError::NoKey { path })
    }
}

/// A rejected datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rejected {
    /// Why.
    pub reason: RejectReason,
    /// From where.
    pub from: SocketAddr,
    /// Its length (bytes; more than [`MAX_DATAGRAM_LEN`] means "too long").
    pub len: usize,
}

/// A session offer answered this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Offered {
    /// To whom.
    pub to: SocketAddr,
}

/// The link endpoint of the RCS.
#[derive(Debug)]
pub struct Net {
    socket: UdpSocket,
    acceptor: CommandAcceptor,
    rejects: RejectCounters,
    peer: Option<SocketAddr>,
    buf: Box<[u8; MAX_DATAGRAM_LEN + 1]>,
    out: Box<[u8; MAX_DATAGRAM_LEN]>,
    send_errors: u64,
}

impl Net {
    /// Binds `addr` (non-blocking) for an arm of `section_count` sections.
    pub fn bind(addr: SocketAddr, key: &Key, section_count: u8) -> Result<Self, NetError> {
        let socket = UdpSocket::bind(addr).map_err(|source| NetError::Bind { addr, source })?;
        socket
            .set_nonblocking(true)
            .map_err(|source| NetError::Bind { addr, source })?;
        let acceptor = CommandAcceptor::new(key, section_count).map_err(NetError::SectionCount)?;
        Ok(Self {
            socket,
            acceptor,
            rejects: RejectCounters::new(),
            peer: None,
            buf: Box::new([0; MAX_DATAGRAM_LEN + 1]),
            out: Box::new([0; MAX_DATAGRAM_LEN]),
            send_errors: 0,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Reject counters by reason.
    #[must_use]
    pub fn rejects(&self) -> &RejectCounters {
        &self.rejects
    }

    /// Telemetry send failures.
    #[must_use]
    pub fn send_errors(&self) -> u64 {
        self.send_errors
    }

    /// Where telemetry goes (the sender of the newest accepted command).
    #[must_use]
    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// Reads every waiting datagram (up to [`MAX_DATAGRAMS_PER_TICK`]): answers Hellos,
    /// counts and reports rejects, and returns the newest accepted command (and every
    /// accepted one through `on_accept`, for the log).
    pub fn drain(
        &mut self,
        mut on_reject: impl FnMut(Rejected),
        mut on_accept: impl FnMut(&Command, SocketAddr),
        mut on_offer: impl FnMut(Offered),
    ) -> Option<Command> {
        let mut newest = None;
        for _ in 0..MAX_DATAGRAMS_PER_TICK {
            let (len, from) = match self.socket.recv_from(&mut self.buf[..]) {
                Ok(x) => x,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                // ICMP errors of earlier sends (ECONNREFUSED) and the like: not a datagram.
                Err(_) => continue,
            };
            let datagram = &self.buf[..len];
            let mut rng_failed = false;
            let result = self.acceptor.handle(datagram, || {
                random_bytes().unwrap_or_else(|_| {
                    rng_failed = true;
                    [0; 16]
                })
            });
            match result {
                Ok(Inbound::Command(cmd)) => {
                    self.peer = Some(from);
                    on_accept(&cmd, from);
                    newest = Some(cmd);
                }
                Ok(Inbound::Welcome(w)) if !rng_failed => {
                    if self.socket.send_to(w.as_bytes(), from).is_err() {
                        self.send_errors += 1;
                    }
                    on_offer(Offered { to: from });
                }
                Ok(Inbound::Welcome(_)) => {
                    // Never offer a predictable session id.
                    self.acceptor.end_sessions();
                    self.send_errors += 1;
                }
                Err(reason) => {
                    self.rejects.record(reason);
                    on_reject(Rejected { reason, from, len });
                }
            }
        }
        newest
    }

    /// Signs and sends `telemetry` to the peer (no-op without a current session).
    /// Returns whether a datagram was sent.
    pub fn send_telemetry(&mut self, telemetry: &mut Telemetry) -> bool {
        let Some(peer) = self.peer else { return false };
        match self.acceptor.emit_telemetry(telemetry, &mut self.out[..]) {
            Ok(len) => {
                if self.socket.send_to(&self.out[..len], peer).is_err() {
                    self.send_errors += 1;
                    false
                } else {
                    true
                }
            }
            Err(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use link::TelemetryReceiver;

    #[test]
    fn drain_keeps_only_the_newest_command_and_counts_rejects() {
        let key = Key::from_bytes([3; 32]);
        let mut net = Net::bind("127.0.0.1:0".parse().expect("addr"), &key, 3).expect("bind");
        let addr = net.local_addr().expect("addr");
        let client = UdpSocket::bind("127.0.0.1:0").expect("bind");
        client
            .set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .expect("timeout");
        let mut ocu = TelemetryReceiver::new(&key);
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        let n = ocu.hello([1; 16], 0, &mut b).expect("hello");
        client.send_to(&b[..n], addr).expect("send");
        let mut offers = 0;
        for _ in 0..200 {
            net.drain(|_| {}, |_, _| {}, |_| offers += 1);
            if offers > 0 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let (n, _) = client.recv_from(&mut b).expect("welcome");
        ocu.on_welcome(&b[..n]).expect("valid welcome");
        // Ten commands wait in the socket (as after a stall of the RCS), plus junk.
        for _ in 0..10 {
            let n = ocu
                .emit_command(&mut Command::default(), &mut b)
                .expect("emit");
            client.send_to(&b[..n], addr).expect("send");
        }
        client.send_to(b"junk", addr).expect("send");
        std::thread::sleep(std::time::Duration::from_millis(50));
        let (mut accepted, mut rejected) = (0, 0);
        let newest = net.drain(|_| rejected += 1, |_, _| accepted += 1, |_| {});
        assert_eq!(newest.map(|c| c.sequence), Some(10));
        assert_eq!((accepted, rejected), (10, 1));
        assert_eq!(net.rejects().total(), 1);
        assert_eq!(net.peer(), Some(client.local_addr().expect("addr")));
        assert!(
            net.drain(|_| {}, |_, _| {}, |_| {}).is_none(),
            "socket drained"
        );
    }
}
