//! The operator link over UDP (std): a non-blocking socket, the link crate's
//! [`CommandAcceptor`] (authentic, fresh commands only), reject counters by reason, and
//! telemetry back to the sender of the newest accepted command.
//!
//! [`Net::drain`] reads *every* waiting datagram each tick and keeps only the newest
//! accepted command, so after a stall of the RCS itself the fresh commands waiting in
//! the socket are used (and the watchdog sees them as fresh), while older ones are
//! dropped rather than executed late.
//!
//! **Delayed commands.** An attacker on the network can hold an authentic command back
//! and release it later; the link crate accepts it if it is still the newest. The
//! [`DelayGate`] (the link crate's [`DelayMonitor`], reset per session) measures how much
//! later than the session's best one-way delay each accepted command arrived, comparing
//! the OCU's send timestamps with the RCS's receive times without assuming the clocks
//! agree. If the newest command of a tick is late by more than
//! `watchdog.max_command_delay_ms` (default: the stale timeout), it is dropped and
//! counted as [`RejectKind::Delayed`] (`"delayed"` in logs and summaries; telemetry's
//! `delayed` counter, not its `rejected` total, which counts the link's reject reasons):
//! it is never acted on, except that an e-stop it carries is honoured (acting late on a
//! stop is safe), and the state machine latches `CommandsLate` when only late commands
//! arrive for the stale timeout. Telemetry follows such an authentic command's sender and
//! says `commands_late`, so the OCU learns why and starts a new session (whose first
//! command is a new baseline); motion resumes only after a re-arm. Older commands drained
//! in the same tick are superseded anyway and
//! are not judged, so a stall of the RCS itself (commands waiting in the socket) does not
//! count as delay.
//!
//! **Arrival times.** The gate, its floor and the command log use each datagram's arrival
//! time on the RCS's monotonic clock ([`crate::arrival`]: the kernel's `SO_TIMESTAMPNS`
//! stamp, converted; the read time where there is none), never the tick's wake time: a
//! datagram read after a stall of the RCS thread would otherwise carry a time from before
//! it arrived, lower the floor by the stall, and make every later fresh command look late
//! (issue 20). Limits: the first command of a session sets the baseline, so a link
//! that is slow from the start is not flagged; the delay can grow unnoticed at
//! `watchdog.clock_drift_ppm` of elapsed time; the OCU must stamp `sent_at_us` from a
//! monotonic clock (a client that does not stamp at all is rejected as delayed after the
//! bound).

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};

use link::{
    Command, CommandAcceptor, DelayMonitor, Inbound, Key, MAX_DATAGRAM_LEN, RejectCounters,
    RejectReason, SessionId, Telemetry, keyfile,
};

use crate::arrival::{self, ArrivalStamps};
use crate::config::WatchdogConfig;
use crate::timing::{Clock, Timestamp};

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
    #[error("no key file at {}: create one (e.g. `(umask 077; head -c 32 /dev/urandom > {})`) or set link.create_key_if_missing = true", path.display(), path.display())]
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

/// Why the RCS dropped a datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RejectKind {
    /// The link crate refused it (forged, malformed, replayed, wrong session, …).
    Link(RejectReason),
    /// An authentic, in-sequence command that arrived too late to be fresh.
    Delayed {
        /// How much later than the session's best one-way delay it arrived (µs).
        excess_delay_us: u64,
    },
}

impl RejectKind {
    /// A stable snake_case name for logs and summaries (the link reason's name, or
    /// `"delayed"`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Link(r) => r.name(),
            Self::Delayed { .. } => "delayed",
        }
    }
}

/// Pure (no socket, no clock) check that an authentic command is not late: the link
/// crate's [`DelayMonitor`] with the RCS's bound, reset whenever the session changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DelayGate {
    monitor: DelayMonitor,
    max_excess_delay_us: u64,
    session: Option<SessionId>,
}

impl DelayGate {
    /// A gate that refuses commands more than `max_excess_delay_us` late, tolerating
    /// `drift_allowance_ppm` of clock drift.
    #[must_use]
    pub const fn new(max_excess_delay_us: u64, drift_allowance_ppm: u32) -> Self {
        Self {
            monitor: DelayMonitor::new(drift_allowance_ppm),
            max_excess_delay_us,
            session: None,
        }
    }

    /// The gate the watchdog configuration asks for.
    #[must_use]
    pub fn from_config(w: &WatchdogConfig) -> Self {
        Self::new(w.max_command_delay_us(), w.clock_drift_ppm)
    }

    /// Records an accepted command received at `received_at_us` (RCS monotonic clock);
    /// returns how late it is (µs over the session's best delay). A command of another
    /// session than the previous one starts over (it becomes the new baseline).
    pub fn observe(&mut self, cmd: &Command, received_at_us: u64) -> u64 {
        if self.session != Some(cmd.session) {
            self.monitor.reset();
            self.session = Some(cmd.session);
        }
        self.monitor.observe(cmd.sent_at_us, received_at_us)
    }

    /// True if `excess_delay_us` (from [`Self::observe`]) is over the bound.
    #[must_use]
    pub const fn is_late(&self, excess_delay_us: u64) -> bool {
        excess_delay_us > self.max_excess_delay_us
    }

    /// The bound (µs).
    #[must_use]
    pub const fn max_excess_delay_us(&self) -> u64 {
        self.max_excess_delay_us
    }
}

/// A rejected datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rejected {
    /// Why.
    pub reason: RejectKind,
    /// From where.
    pub from: SocketAddr,
    /// Its length (bytes; more than [`MAX_DATAGRAM_LEN`] means "too long").
    pub len: usize,
}

/// What [`Net::drain`] delivered in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Drained {
    /// The newest accepted command, if it is fresh (not late).
    pub command: Option<Command>,
    /// The newest accepted command was late and dropped: how late (µs over the session's
    /// best one-way delay).
    pub late_by_us: Option<u64>,
    /// Some accepted command of this tick (fresh, superseded or late) carried e-stop.
    pub estop: bool,
    /// [`Self::command`] is the first used command of a new session (another session's
    /// command was used before it, or none was).
    pub new_session: bool,
}

/// The link's counters as telemetry carries them ([`Net::counters`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkCounters {
    /// Datagrams refused by the link's checks (the sum of `reject_counts`).
    pub rejected: u32,
    /// Per [`RejectReason`], indexed by [`RejectReason::index`].
    pub reject_counts: [u32; RejectReason::COUNT],
    /// Authentic commands dropped as late.
    pub delayed: u32,
    /// The newest accepted command of the current session was late.
    pub commands_late: bool,
    /// Its lateness over the session's best delay (µs).
    pub last_excess_delay_us: u64,
    /// Welcomes sent (one per answered Hello).
    pub hellos_answered: u32,
    /// Valid Hellos left unanswered because a later one was read in the same drain.
    pub hellos_superseded: u32,
    /// The session telemetry is stamped with (the current one), if any.
    pub session: Option<SessionId>,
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
    gate: DelayGate,
    rejects: RejectCounters,
    delayed: u32,
    commands_late: bool,
    last_excess_delay_us: u64,
    used_session: Option<SessionId>,
    hellos_answered: u32,
    hellos_superseded: u32,
    stamps: ArrivalStamps,
    kernel_stamps: bool,
    peer: Option<SocketAddr>,
    buf: Box<[u8; MAX_DATAGRAM_LEN + 1]>,
    out: Box<[u8; MAX_DATAGRAM_LEN]>,
    send_errors: u64,
}

impl Net {
    /// Binds `addr` (non-blocking) for an arm of `section_count` sections; `gate` judges
    /// whether accepted commands are late.
    pub fn bind(
        addr: SocketAddr,
        key: &Key,
        section_count: u8,
        gate: DelayGate,
    ) -> Result<Self, NetError> {
        let socket = UdpSocket::bind(addr).map_err(|source| NetError::Bind { addr, source })?;
        socket
            .set_nonblocking(true)
            .map_err(|source| NetError::Bind { addr, source })?;
        let acceptor = CommandAcceptor::new(key, section_count).map_err(NetError::SectionCount)?;
        let kernel_stamps = arrival::enable_kernel_stamps(&socket);
        Ok(Self {
            socket,
            acceptor,
            gate,
            rejects: RejectCounters::new(),
            delayed: 0,
            commands_late: false,
            last_excess_delay_us: 0,
            used_session: None,
            hellos_answered: 0,
            hellos_superseded: 0,
            stamps: ArrivalStamps::new(0),
            kernel_stamps,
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

    /// Reject counters of the link crate's reasons (without [`Self::delayed`]).
    #[must_use]
    pub fn rejects(&self) -> &RejectCounters {
        &self.rejects
    }

    /// Authentic commands dropped as delayed ([`RejectKind::Delayed`]).
    #[must_use]
    pub fn delayed(&self) -> u32 {
        self.delayed
    }

    /// Every datagram refused by the link's checks (telemetry's `rejected`); delayed
    /// authentic commands are counted apart ([`Self::delayed`]).
    #[must_use]
    pub fn rejected_total(&self) -> u32 {
        self.rejects.total()
    }

    /// The counters telemetry carries.
    #[must_use]
    pub fn counters(&self) -> LinkCounters {
        LinkCounters {
            rejected: self.rejected_total(),
            reject_counts: self.rejects.counts(),
            delayed: self.delayed,
            commands_late: self.commands_late,
            last_excess_delay_us: self.last_excess_delay_us,
            hellos_answered: self.hellos_answered,
            hellos_superseded: self.hellos_superseded,
            session: self.acceptor.current_session(),
        }
    }

    /// Valid Hellos answered with a Welcome, and left unanswered because a later one of
    /// the same drain replaced the session they would have been offered.
    #[must_use]
    pub fn hellos(&self) -> (u32, u32) {
        (self.hellos_answered, self.hellos_superseded)
    }

    /// The newest accepted command of the current session was dropped as late.
    #[must_use]
    pub fn commands_late(&self) -> bool {
        self.commands_late
    }

    /// How much later than the session's best one-way delay the newest accepted command
    /// arrived (µs; 0 before any).
    #[must_use]
    pub fn last_excess_delay_us(&self) -> u64 {
        self.last_excess_delay_us
    }

    /// Non-zero reject counts by name, the link reasons in index order, then `"delayed"`.
    pub fn reject_counts(&self) -> impl Iterator<Item = (&'static str, u32)> + '_ {
        self.rejects
            .iter()
            .map(|(r, n)| (r.name(), n))
            .chain(core::iter::once(("delayed", self.delayed)))
            .filter(|(_, n)| *n > 0)
    }

    /// The kernel agreed to stamp arrivals (`SO_TIMESTAMPNS`); otherwise every arrival is
    /// the read time.
    #[must_use]
    pub fn kernel_stamps(&self) -> bool {
        self.kernel_stamps
    }

    /// How the arrival times so far were obtained ([`ArrivalStamps`] counters).
    #[must_use]
    pub fn arrival_stamps(&self) -> &ArrivalStamps {
        &self.stamps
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

    /// Reads every waiting datagram (up to [`MAX_DATAGRAMS_PER_TICK`]), each stamped with
    /// its arrival time on `clock` (the RCS's monotonic clock; [`crate::arrival`]): answers
    /// the newest Hello of the drain and counts the others as superseded, counts and
    /// reports rejects, and returns the newest accepted command unless it is late
    /// ([`DelayGate`], on arrival times; then it is reported as [`RejectKind::Delayed`]
    /// and [`Drained::late_by_us`] says so), plus whether any accepted command carried
    /// e-stop. Every command that is used or superseded goes through `on_accept` with its
    /// arrival time (for the log); a delayed one does not.
    pub fn drain<C: Clock + ?Sized>(
        &mut self,
        clock: &C,
        mut on_reject: impl FnMut(Rejected),
        mut on_accept: impl FnMut(&Command, SocketAddr, Timestamp),
        mut on_offer: impl FnMut(Offered),
    ) -> Drained {
        let mut newest: Option<(Command, SocketAddr, usize, u64, Timestamp)> = None;
        let mut estop = false;
        // Only the newest Hello's Welcome can ever start a session (each Hello replaces the
        // pending session), so answer only the last of the drain and count the others as
        // superseded (telemetry's `hellos_superseded`): their Welcomes would offer sessions
        // that are no longer pending, which the OCU rejects (`NonceMismatch`).
        let mut welcome: Option<(link::WelcomeDatagram, SocketAddr)> = None;
        // The clock just before the next receive call: the lower bound of any arrival
        // that call returns (the socket was seen empty up to then, or it returned earlier
        // datagrams).
        let mut before_recv = clock.now();
        for _ in 0..MAX_DATAGRAMS_PER_TICK {
            let got = arrival::recv_stamped(&self.socket, &mut self.buf[..]);
            let read_mono = clock.now();
            let received = match got {
                Ok(r) => r,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    self.stamps.empty_since(before_recv.as_nanos());
                    break;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                // ICMP errors of earlier sends (ECONNREFUSED) and the like: not a datagram.
                Err(_) => continue,
            };
            let (arrived_ns, _) = self.stamps.arrival(
                received.kernel_real_ns,
                arrival::real_now_ns(),
                read_mono.as_nanos(),
            );
            let arrived = Timestamp::from_nanos(arrived_ns);
            before_recv = read_mono;
            let from = received.from;
            // A datagram the buffer cut is longer than any valid one: its length says so
            // (`BadLength`, docs/protocol.md §1), it is never parsed from the cut bytes.
            let len = if received.truncated {
                self.buf.len() + 1
            } else {
                received.len
            };
            let datagram = &self.buf[..received.len.min(self.buf.len())];
            let mut rng_failed = false;
            let result = if received.truncated {
                Err(RejectReason::BadLength)
            } else {
                self.acceptor.handle(datagram, || {
                    random_bytes().unwrap_or_else(|_| {
                        rng_failed = true;
                        [0; 16]
                    })
                })
            };
            match result {
                Ok(Inbound::Command(cmd)) => {
                    // Every accepted command feeds the monitor (its best-delay floor);
                    // only the newest is judged: older ones are superseded anyway.
                    let late_us = self.gate.observe(&cmd, arrived_ns / 1000);
                    estop |= cmd.flags.estop;
                    if let Some((older, older_from, _, _, older_at)) =
                        newest.replace((cmd, from, len, late_us, arrived))
                    {
                        on_accept(&older, older_from, older_at);
                    }
                }
                Ok(Inbound::Welcome(w)) if !rng_failed => {
                    if welcome.replace((w, from)).is_some() {
                        self.hellos_superseded = self.hellos_superseded.saturating_add(1);
                    }
                }
                Ok(Inbound::Welcome(_)) => {
                    // Never offer a predictable session id.
                    self.acceptor.end_sessions();
                    welcome = None;
                    self.send_errors += 1;
                }
                Err(reason) => {
                    self.rejects.record(reason);
                    on_reject(Rejected {
                        reason: RejectKind::Link(reason),
                        from,
                        len,
                    });
                }
            }
        }
        if let Some((w, to)) = welcome {
            if self.socket.send_to(w.as_bytes(), to).is_err() {
                self.send_errors += 1;
            }
            self.hellos_answered = self.hellos_answered.saturating_add(1);
            on_offer(Offered { to });
        }
        let Some((cmd, from, len, late_us, arrived)) = newest else {
            return Drained::default();
        };
        // Authentic and the newest: telemetry follows it even when it is late, so the OCU
        // hears why its commands are not used.
        self.peer = Some(from);
        self.last_excess_delay_us = late_us;
        self.commands_late = self.gate.is_late(late_us);
        if self.commands_late {
            self.delayed = self.delayed.saturating_add(1);
            on_reject(Rejected {
                reason: RejectKind::Delayed {
                    excess_delay_us: late_us,
                },
                from,
                len,
            });
            return Drained {
                command: None,
                late_by_us: Some(late_us),
                estop,
                new_session: false,
            };
        }
        on_accept(&cmd, from, arrived);
        let new_session = self.used_session != Some(cmd.session);
        self.used_session = Some(cmd.session);
        Drained {
            command: Some(cmd),
            late_by_us: None,
            estop,
            new_session,
        }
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
    use crate::timing::MockClock;
    use link::TelemetryReceiver;

    /// The RCS clock stopped at `now_us` (µs).
    fn at(now_us: u64) -> MockClock {
        MockClock::new(now_us * 1000)
    }

    const GATE: DelayGate = DelayGate::new(100_000, 200);

    /// An RCS `Net` on an ephemeral port and a connected OCU side.
    fn connected(key: &Key) -> (Net, SocketAddr, UdpSocket, TelemetryReceiver) {
        let mut net = Net::bind("127.0.0.1:0".parse().expect("addr"), key, 3, GATE).expect("bind");
        let addr = net.local_addr().expect("addr");
        let client = UdpSocket::bind("127.0.0.1:0").expect("bind");
        client
            .set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .expect("timeout");
        let mut ocu = TelemetryReceiver::new(key);
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        let n = ocu.hello([1; 16], 0, &mut b).expect("hello");
        client.send_to(&b[..n], addr).expect("send");
        let mut offers = 0;
        for _ in 0..200 {
            net.drain(&at(0), |_| {}, |_, _, _| {}, |_| offers += 1);
            if offers > 0 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let (n, _) = client.recv_from(&mut b).expect("welcome");
        ocu.on_welcome(&b[..n]).expect("valid welcome");
        (net, addr, client, ocu)
    }

    fn send_at(ocu: &mut TelemetryReceiver, client: &UdpSocket, addr: SocketAddr, sent_at_us: u64) {
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        let mut c = Command {
            sent_at_us,
            ..Command::default()
        };
        let n = ocu.emit_command(&mut c, &mut b).expect("emit");
        client.send_to(&b[..n], addr).expect("send");
    }

    /// Drains until a datagram has been handled (loopback delivery is not instant).
    fn drain_settled(net: &mut Net, now_us: u64) -> (Option<Command>, Vec<Rejected>, usize) {
        let (d, rej, acc) = drain_full(net, now_us);
        (d.command, rej, acc)
    }

    fn drain_full(net: &mut Net, now_us: u64) -> (Drained, Vec<Rejected>, usize) {
        std::thread::sleep(std::time::Duration::from_millis(30));
        let (mut rej, mut acc) = (Vec::new(), 0);
        let d = net.drain(&at(now_us), |r| rej.push(r), |_, _, _| acc += 1, |_| {});
        (d, rej, acc)
    }

    #[test]
    fn drain_keeps_only_the_newest_command_and_counts_rejects() {
        let key = Key::from_bytes([3; 32]);
        let (mut net, addr, client, mut ocu) = connected(&key);
        // Ten commands wait in the socket (as after a stall of the RCS), plus junk.
        for _ in 0..10 {
            send_at(&mut ocu, &client, addr, 0);
        }
        client.send_to(b"junk", addr).expect("send");
        let (newest, rej, accepted) = drain_settled(&mut net, 0);
        assert_eq!(newest.map(|c| c.sequence), Some(10));
        assert_eq!((accepted, rej.len()), (10, 1));
        assert_eq!(net.rejects().total(), 1);
        assert_eq!(net.rejected_total(), 1);
        assert_eq!(net.peer(), Some(client.local_addr().expect("addr")));
        assert_eq!(
            net.drain(&at(0), |_| {}, |_, _, _| {}, |_| {}),
            Drained::default(),
            "socket drained"
        );
    }

    /// Hellos an OCU retried while the RCS was busy (its start-up baseline) draw one
    /// Welcome, for the newest, which the OCU accepts: a clean start rejects nothing.
    #[test]
    fn hellos_queued_during_start_up_draw_one_welcome_for_the_newest() {
        let key = Key::from_bytes([8; 32]);
        let mut net = Net::bind("127.0.0.1:0".parse().expect("addr"), &key, 3, GATE).expect("bind");
        let addr = net.local_addr().expect("addr");
        let client = UdpSocket::bind("127.0.0.1:0").expect("bind");
        client
            .set_read_timeout(Some(std::time::Duration::from_millis(300)))
            .expect("timeout");
        let mut ocu = TelemetryReceiver::new(&key);
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        for nonce in [[1; 16], [2; 16], [3; 16]] {
            let n = ocu.hello(nonce, 0, &mut b).expect("hello");
            client.send_to(&b[..n], addr).expect("send");
        }
        std::thread::sleep(std::time::Duration::from_millis(30));
        let mut offers = 0;
        net.drain(&at(0), |_| {}, |_, _, _| {}, |_| offers += 1);
        assert_eq!(offers, 1);
        assert_eq!(
            net.hellos(),
            (1, 2),
            "one answered, two superseded and counted"
        );
        assert_eq!(
            (
                net.counters().hellos_answered,
                net.counters().hellos_superseded
            ),
            (1, 2)
        );
        let (n, _) = client.recv_from(&mut b).expect("a welcome");
        assert!(ocu.on_welcome(&b[..n]).is_ok(), "for the newest Hello");
        assert!(client.recv_from(&mut b).is_err(), "and no other");
    }

    #[test]
    fn the_first_used_command_of_each_session_is_flagged_new() {
        let key = Key::from_bytes([2; 32]);
        let (mut net, addr, client, mut ocu) = connected(&key);
        send_at(&mut ocu, &client, addr, 1_000);
        let (d, _, _) = drain_full(&mut net, 2_000);
        assert!(d.command.is_some() && d.new_session);
        send_at(&mut ocu, &client, addr, 21_000);
        let (d, _, _) = drain_full(&mut net, 22_000);
        assert!(d.command.is_some() && !d.new_session);
        // The OCU starts a new session: its first used command is flagged.
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        let n = ocu.hello([9; 16], 0, &mut b).expect("hello");
        client.send_to(&b[..n], addr).expect("send");
        drain_full(&mut net, 30_000);
        let (n, _) = client.recv_from(&mut b).expect("welcome");
        ocu.on_welcome(&b[..n]).expect("welcome accepted");
        send_at(&mut ocu, &client, addr, 41_000);
        let (d, _, _) = drain_full(&mut net, 42_000);
        assert!(d.command.is_some() && d.new_session);
    }

    #[test]
    fn delay_gate_measures_against_the_session_floor_and_resets_per_session() {
        let mut g = GATE;
        let at = |session: u8, sent_at_us: u64| Command {
            session: SessionId([session; 16]),
            sent_at_us,
            ..Command::default()
        };
        // OCU clock 5 s behind the RCS's, 1 ms base delay.
        let rcs = |ocu: u64| ocu + 5_000_000 + 1_000;
        assert_eq!(g.observe(&at(1, 0), rcs(0)), 0);
        let l = g.observe(&at(1, 20_000), rcs(20_000));
        assert!(!g.is_late(l), "{l}");
        // Held back 150 ms on the way.
        let late = g.observe(&at(1, 40_000), rcs(40_000) + 150_000);
        assert!(late.abs_diff(150_000) < 100 && g.is_late(late), "{late}");
        // Exactly at the bound is still fresh; 1 µs over is late.
        assert!(!g.is_late(100_000) && g.is_late(100_001));
        let just_under = g.observe(&at(1, 60_000), rcs(60_000) + 99_000);
        assert!(!g.is_late(just_under), "{just_under}");
        // A new session whose clock relation differs completely starts over: its first
        // command is the baseline, not "late" against the old session's floor.
        assert_eq!(g.observe(&at(2, 0), rcs(80_000) + 400_000), 0);
        let l = g.observe(&at(2, 20_000), rcs(100_000) + 400_000);
        assert!(!g.is_late(l), "{l}");
    }

    #[test]
    fn a_held_back_command_is_dropped_as_delayed_and_not_used() {
        let key = Key::from_bytes([4; 32]);
        let (mut net, addr, client, mut ocu) = connected(&key);
        // OCU clock: 1_000_000 µs ahead of "now"; base delay 2 ms.
        let ocu_t = |rcs_us: u64| rcs_us + 1_000_000;
        let mut now = 10_000u64;
        send_at(&mut ocu, &client, addr, ocu_t(now - 2_000));
        let (c, rej, _) = drain_settled(&mut net, now);
        assert!(c.is_some() && rej.is_empty());
        // A command stamped at `now + 20 ms` is held back by an attacker and delivered
        // 2 s later: authentic, the newest, and refused as delayed.
        let held_sent = ocu_t(now + 20_000 - 2_000);
        send_at(&mut ocu, &client, addr, held_sent);
        now += 2_020_000;
        let (c, rej, accepted) = drain_settled(&mut net, now);
        assert_eq!(c, None, "a delayed command is never used");
        assert_eq!(accepted, 0, "a delayed command is not logged as accepted");
        assert_eq!(rej.len(), 1);
        let RejectKind::Delayed { excess_delay_us } = rej[0].reason else {
            panic!("{:?}", rej[0])
        };
        // Judged on its arrival: held 2 s, less the real time it then waited in the socket
        // before the read (≥ 30 ms, more if the machine stalls), which is not delay.
        assert!(
            (1_000_000..=2_001_000).contains(&excess_delay_us),
            "{excess_delay_us}"
        );
        assert_eq!(rej[0].reason.name(), "delayed");
        assert_eq!((net.delayed(), net.rejects().total()), (1, 0));
        assert_eq!(net.rejected_total(), 0, "delayed is counted apart");
        assert!(net.commands_late());
        assert_eq!(
            net.reject_counts().collect::<Vec<_>>(),
            vec![("delayed", 1)]
        );
        // Fresh commands are used again.
        send_at(&mut ocu, &client, addr, ocu_t(now + 20_000 - 2_000));
        now += 20_000;
        let (c, rej, _) = drain_settled(&mut net, now);
        assert!(c.is_some() && rej.is_empty(), "{rej:?}");
        assert!(!net.commands_late());
    }

    fn send_flags(
        ocu: &mut TelemetryReceiver,
        client: &UdpSocket,
        addr: SocketAddr,
        sent_at_us: u64,
        estop: bool,
    ) {
        let mut b = [0u8; MAX_DATAGRAM_LEN];
        let mut c = Command {
            sent_at_us,
            ..Command::default()
        };
        c.flags.estop = estop;
        let n = ocu.emit_command(&mut c, &mut b).expect("emit");
        client.send_to(&b[..n], addr).expect("send");
    }

    #[test]
    fn a_late_estop_is_reported_and_telemetry_follows_the_late_sender() {
        let key = Key::from_bytes([6; 32]);
        let (mut net, addr, client, mut ocu) = connected(&key);
        let mut now = 10_000u64;
        send_flags(&mut ocu, &client, addr, now, false);
        assert!(drain_full(&mut net, now).0.command.is_some());
        // 10 s later by the RCS's clock, 20 ms later by the OCU's (its host slept).
        now += 10_000_000;
        send_flags(&mut ocu, &client, addr, 30_000, true);
        let (d, rej, accepted) = drain_full(&mut net, now);
        assert_eq!(d.command, None, "late: not used");
        assert!(d.estop, "but its e-stop is");
        assert!(d.late_by_us.is_some_and(|l| l > 9_000_000), "{d:?}");
        assert_eq!((accepted, rej.len()), (0, 1));
        assert!(net.commands_late());
        assert_eq!(net.peer(), Some(client.local_addr().expect("addr")));
        // An e-stop in a superseded (older) command of the same tick counts too.
        send_flags(&mut ocu, &client, addr, 40_000, true);
        send_flags(&mut ocu, &client, addr, 60_000, false);
        let (d, _, _) = drain_full(&mut net, now + 40_000);
        assert!(d.estop && d.command.is_none());
    }

    #[test]
    fn an_rcs_stall_with_commands_waiting_is_not_counted_as_delay() {
        let key = Key::from_bytes([5; 32]);
        let (mut net, addr, client, mut ocu) = connected(&key);
        let mut now = 1_000u64;
        send_at(&mut ocu, &client, addr, now - 500);
        assert!(drain_settled(&mut net, now).0.is_some());
        // The RCS does not drain for 400 ms while the OCU sends every 20 ms: the older
        // waiting commands look late, but only the newest (fresh) one is judged.
        for k in 1..=20 {
            send_at(&mut ocu, &client, addr, now + k * 20_000 - 500);
        }
        now += 400_000 + 300;
        let (c, rej, accepted) = drain_settled(&mut net, now);
        assert_eq!(c.map(|c| c.sequence), Some(21));
        assert!(rej.is_empty(), "{rej:?}");
        assert_eq!((accepted, net.delayed()), (20, 0));
    }

    /// Issue 20: the RCS thread stalls for 150 ms *inside* a drain while a burst is queued
    /// and the OCU keeps sending (real socket, real monotonic clock: the kernel stamps are
    /// real time). Datagrams read after the stall keep their arrival times, so the floor
    /// stays true: every fresh command after the stall is used, and a command genuinely
    /// held back 150 ms is still caught. (Judged on a time taken before the read, the
    /// commands that arrived during the stall would have lowered the floor by up to 150 ms
    /// and every later fresh command would have been dropped as late.)
    #[test]
    fn a_stall_inside_a_drain_with_a_burst_queued_keeps_fresh_commands_on_time() {
        use crate::timing::MonotonicClock;
        use std::sync::mpsc;
        use std::time::Duration;
        let key = Key::from_bytes([11; 32]);
        let (mut net, addr, client, mut ocu) = connected(&key);
        let clock = MonotonicClock;
        let mono_us = move || clock.now().as_nanos() / 1000;
        // The OCU: a command every 20 ms stamped on the same monotonic clock (any offset
        // would do), then one held back 150 ms on the way.
        let (done_tx, done_rx) = mpsc::channel();
        let sender = std::thread::spawn(move || {
            for _ in 0..40 {
                send_at(&mut ocu, &client, addr, mono_us());
                std::thread::sleep(Duration::from_millis(20));
            }
            send_at(&mut ocu, &client, addr, mono_us().saturating_sub(150_000));
            done_tx.send(()).expect("main thread waits");
        });
        let mut late = Vec::new();
        let mut used = 0u32;
        let mut read_after_stall = 0u32;
        let mut drains = 0u32;
        let mut sender_done = false;
        loop {
            drains += 1;
            if drains == 100 {
                // A burst queues up while the RCS does not drain for 60 ms.
                std::thread::sleep(Duration::from_millis(60));
            }
            let mut stalled = false;
            let mut accepted_after = 0u32;
            let d = net.drain(
                &clock,
                |_| {},
                |_, _, _| {
                    if drains == 100 && !stalled {
                        // The stall, mid-drain: the OCU goes on sending meanwhile.
                        stalled = true;
                        std::thread::sleep(Duration::from_millis(150));
                    } else if stalled {
                        accepted_after += 1;
                    }
                },
                |_| {},
            );
            if drains == 100 {
                assert!(stalled, "a burst was queued and drained");
                read_after_stall =
                    accepted_after + u32::from(d.command.is_some() || d.late_by_us.is_some());
            }
            used += u32::from(d.command.is_some());
            if let Some(l) = d.late_by_us {
                late.push(l);
            }
            if sender_done && d == Drained::default() {
                break;
            }
            sender_done |= done_rx.try_recv().is_ok();
            std::thread::sleep(Duration::from_millis(2));
        }
        sender.join().expect("sender");
        assert!(
            read_after_stall >= 3,
            "commands sent during the stall were read after it: {read_after_stall}"
        );
        // Only the held-back command was late, judged ~150 ms over the floor.
        assert_eq!(late.len(), 1, "fresh commands judged late: {late:?}");
        assert!(late[0] >= 140_000, "{late:?}");
        assert_eq!(net.delayed(), 1);
        assert!(used >= 10, "{used}");
        assert!(net.kernel_stamps(), "SO_TIMESTAMPNS in use");
        assert!(
            net.arrival_stamps().kernel() >= 40,
            "{:?}",
            net.arrival_stamps()
        );
    }

    /// The mechanism of issue 20 on made-up clocks: stamping the datagrams of a burst with a
    /// time from before a stall lowers the floor by the stall, and fresh commands look late.
    /// Stamped with their arrivals, the same commands are on time.
    #[test]
    fn stamps_from_before_a_stall_corrupt_the_floor_arrivals_do_not() {
        let cmd = |sent_at_us: u64| Command {
            session: SessionId([1; 16]),
            sent_at_us,
            ..Command::default()
        };
        // One-way delay 1 ms, same clock. Commands every 20 ms; the RCS stalls 150 ms
        // after taking its tick time at 100 ms.
        let sent = |k: u64| k * 20_000;
        let mut by_tick_time = GATE;
        let mut by_arrival = GATE;
        for k in 0..=5 {
            by_tick_time.observe(&cmd(sent(k)), sent(k) + 1_000);
            by_arrival.observe(&cmd(sent(k)), sent(k) + 1_000);
        }
        // Sent at 120..240 ms during the stall, read after it: the old stamp is 100 ms.
        for k in 6..=12 {
            by_tick_time.observe(&cmd(sent(k)), 100_000);
            by_arrival.observe(&cmd(sent(k)), sent(k) + 1_000);
        }
        let fresh = cmd(sent(13));
        let old = by_tick_time.observe(&fresh, sent(13) + 1_000);
        let new = by_arrival.observe(&fresh, sent(13) + 1_000);
        assert!(by_tick_time.is_late(old), "the defect: {old} us");
        assert!(!by_arrival.is_late(new) && new < 1_000, "{new} us");
    }
}
