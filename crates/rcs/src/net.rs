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
//! count as delay. Limits: the first command of a session sets the baseline, so a link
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

use crate::config::WatchdogConfig;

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

    /// Reads every waiting datagram (up to [`MAX_DATAGRAMS_PER_TICK`]) at `now_us` (RCS
    /// monotonic clock, µs): answers Hellos, counts and reports rejects, and returns the
    /// newest accepted command unless it is late ([`DelayGate`]; then it is reported as
    /// [`RejectKind::Delayed`] and [`Drained::late_by_us`] says so), plus whether any
    /// accepted command carried e-stop. Every command that is used or superseded goes
    /// through `on_accept` (for the log); a delayed one does not.
    pub fn drain(
        &mut self,
        now_us: u64,
        mut on_reject: impl FnMut(Rejected),
        mut on_accept: impl FnMut(&Command, SocketAddr),
        mut on_offer: impl FnMut(Offered),
    ) -> Drained {
        let mut newest: Option<(Command, SocketAddr, usize, u64)> = None;
        let mut estop = false;
        // Only the newest Hello's Welcome can ever start a session (each Hello replaces the
        // pending session), so answer only the last of the drain: Hellos an OCU retried
        // while the RCS was starting would otherwise draw Welcomes for nonces it has
        // already replaced, which it must reject (`NonceMismatch`).
        let mut welcome: Option<(link::WelcomeDatagram, SocketAddr)> = None;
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
                    // Every accepted command feeds the monitor (its best-delay floor);
                    // only the newest is judged: older ones are superseded anyway.
                    let late_us = self.gate.observe(&cmd, now_us);
                    estop |= cmd.flags.estop;
                    if let Some((older, older_from, _, _)) =
                        newest.replace((cmd, from, len, late_us))
                    {
                        on_accept(&older, older_from);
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
        let Some((cmd, from, len, late_us)) = newest else {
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
        on_accept(&cmd, from);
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
    use link::TelemetryReceiver;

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
            net.drain(0, |_| {}, |_, _| {}, |_| offers += 1);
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
        let d = net.drain(now_us, |r| rej.push(r), |_, _| acc += 1, |_| {});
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
            net.drain(0, |_| {}, |_, _| {}, |_| {}),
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
        net.drain(0, |_| {}, |_, _| {}, |_| offers += 1);
        assert_eq!(offers, 1);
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
        // 300 ms later: authentic, the newest, and refused as delayed.
        let held_sent = ocu_t(now + 20_000 - 2_000);
        send_at(&mut ocu, &client, addr, held_sent);
        now += 320_000;
        let (c, rej, accepted) = drain_settled(&mut net, now);
        assert_eq!(c, None, "a delayed command is never used");
        assert_eq!(accepted, 0, "a delayed command is not logged as accepted");
        assert_eq!(rej.len(), 1);
        let RejectKind::Delayed { excess_delay_us } = rej[0].reason else {
            panic!("{:?}", rej[0])
        };
        assert!(
            excess_delay_us.abs_diff(300_000) < 1_000,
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
}
