//! The pure replay/freshness state machines of both ends. No clock, no RNG, no I/O: the
//! caller passes datagrams, random bytes and times in and sends what comes out.
//!
//! * [`CommandAcceptor`] (RCS): answers `Hello`s, accepts `Command`s, stamps `Telemetry`.
//! * [`TelemetryReceiver`] (OCU): makes `Hello`s, accepts the `Welcome` for the latest one,
//!   stamps and signs `Command`s, accepts `Telemetry`.
//! * [`DelayMonitor`] (RCS, optional): flags authentic commands that arrive later than the
//!   session's best one-way delay, without trusting the two clocks to agree.
//!
//! Rules (see `docs/protocol.md`, "Sessions and replay"):
//! 1. Nothing changes state unless its tag verified and every field is valid.
//! 2. A `Hello` makes a fresh session *pending*; the current session stays current until
//!    the first valid `Command` of the pending one arrives. A replayed old `Hello` therefore
//!    cannot take the arm away from the live operator.
//! 3. Within a session a command's sequence must be strictly greater than the last accepted
//!    one; duplicates, replays and overtaken datagrams are dropped ([`RejectReason::Replayed`]).
//! 4. Sender timestamps are carried for latency measurement only.

use crate::auth::{Authenticator, Key};
use crate::command::Command;
use crate::error::{EmitError, RejectReason};
use crate::handshake::{Hello, SessionId, Welcome};
use crate::telemetry::Telemetry;
use crate::wire::{self, MessageType, WELCOME_LEN, check};

/// The current session and the last sequence accepted in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Current {
    id: SessionId,
    last_sequence: u64,
}

/// A signed `Welcome` ready to send back to the `Hello`'s source address.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WelcomeDatagram {
    bytes: [u8; WELCOME_LEN],
    hello: Hello,
    session: SessionId,
}

impl WelcomeDatagram {
    /// The datagram to send.
    #[must_use]
    pub const fn as_bytes(&self) -> &[u8; WELCOME_LEN] {
        &self.bytes
    }

    /// The `Hello` it answers (for logs).
    #[must_use]
    pub const fn hello(&self) -> &Hello {
        &self.hello
    }

    /// The session it offers (now pending).
    #[must_use]
    pub const fn session(&self) -> SessionId {
        self.session
    }
}

/// What an RCS datagram turned out to be ([`CommandAcceptor::handle`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Inbound {
    /// A valid `Hello`: send this `Welcome` back to its source.
    Welcome(WelcomeDatagram),
    /// A fresh, authentic, valid command of the current session.
    Command(Command),
}

/// The RCS end: session offers, command acceptance, telemetry stamping.
#[derive(Clone, Debug)]
pub struct CommandAcceptor {
    auth: Authenticator,
    section_count: u8,
    current: Option<Current>,
    pending: Option<SessionId>,
    /// `None` once `u64::MAX` was sent: never repeat or wrap.
    next_telemetry_sequence: Option<u64>,
}

impl CommandAcceptor {
    /// An acceptor for an arm of `section_count` sections (1..=16, else `OutOfRange`), with
    /// no session yet.
    pub fn new(key: &Key, section_count: u8) -> Result<Self, RejectReason> {
        Ok(Self {
            auth: Authenticator::new(key),
            section_count: check::section_count(section_count)?,
            current: None,
            pending: None,
            next_telemetry_sequence: Some(1),
        })
    }

    /// Verify a `Hello` and offer a new session with id `fresh_random` (16 bytes from a
    /// CSPRNG, fresh for every call). The new session becomes pending, replacing any earlier
    /// pending one; the current session is untouched.
    pub fn on_hello(
        &mut self,
        datagram: &[u8],
        fresh_random: [u8; 16],
    ) -> Result<WelcomeDatagram, RejectReason> {
        let hello = Hello::parse(datagram, &self.auth)?;
        let session = SessionId(fresh_random);
        let welcome = Welcome {
            client_nonce: hello.client_nonce,
            session,
            section_count: self.section_count,
        };
        let mut bytes = [0u8; WELCOME_LEN];
        // Cannot fail: the buffer has the exact length and section_count was checked in
        // `new`. Map defensively anyway rather than panic.
        welcome
            .emit(&self.auth, &mut bytes)
            .map_err(|_| RejectReason::OutOfRange)?;
        self.pending = Some(session);
        Ok(WelcomeDatagram {
            bytes,
            hello,
            session,
        })
    }

    /// Accept a command: length, magic, version, type, tag (constant-time), field ranges,
    /// session, sequence, in that order. On success the sequence (and, for the first
    /// command of a pending session, the current session) advances.
    pub fn accept_command(&mut self, datagram: &[u8]) -> Result<Command, RejectReason> {
        let cmd = Command::parse(datagram, &self.auth)?;
        match self.current {
            Some(cur) if cur.id == cmd.session => {
                if cmd.sequence <= cur.last_sequence {
                    return Err(RejectReason::Replayed);
                }
                self.current = Some(Current {
                    id: cur.id,
                    last_sequence: cmd.sequence,
                });
            }
            _ if self.pending == Some(cmd.session) => {
                self.current = Some(Current {
                    id: cmd.session,
                    last_sequence: cmd.sequence,
                });
                self.pending = None;
            }
            None if self.pending.is_none() => return Err(RejectReason::NoSession),
            _ => return Err(RejectReason::WrongSession),
        }
        Ok(cmd)
    }

    /// Dispatch one received datagram: `Hello` → [`Self::on_hello`] (calling `fresh_random`
    /// only then), `Command` → [`Self::accept_command`], anything else rejected.
    pub fn handle(
        &mut self,
        datagram: &[u8],
        fresh_random: impl FnOnce() -> [u8; 16],
    ) -> Result<Inbound, RejectReason> {
        match wire::check_header(datagram)? {
            MessageType::Hello => self
                .on_hello(datagram, fresh_random())
                .map(Inbound::Welcome),
            MessageType::Command => self.accept_command(datagram).map(Inbound::Command),
            MessageType::Welcome | MessageType::Telemetry => {
                Err(RejectReason::UnexpectedMessageType)
            }
        }
    }

    /// Stamp `telemetry` with the current session and the next telemetry sequence, sign it
    /// and write it into `out`. Fails with `InvalidField(NoSession)` while no session is
    /// current (there is nobody to send it to), and with `SequenceExhausted` after sequence
    /// `u64::MAX` was sent (never wraps or repeats).
    pub fn emit_telemetry(
        &mut self,
        telemetry: &mut Telemetry,
        out: &mut [u8],
    ) -> Result<usize, EmitError> {
        let cur = self
            .current
            .ok_or(EmitError::InvalidField(RejectReason::NoSession))?;
        let sequence = self
            .next_telemetry_sequence
            .ok_or(EmitError::SequenceExhausted)?;
        telemetry.session = cur.id;
        telemetry.sequence = sequence;
        let len = telemetry.emit(&self.auth, out)?;
        self.next_telemetry_sequence = sequence.checked_add(1);
        Ok(len)
    }

    /// The session commands are accepted for, if any.
    #[must_use]
    pub fn current_session(&self) -> Option<SessionId> {
        self.current.map(|c| c.id)
    }

    /// The session offered by the latest `Hello` and not yet used.
    #[must_use]
    pub const fn pending_session(&self) -> Option<SessionId> {
        self.pending
    }

    /// Sequence of the last accepted command of the current session.
    #[must_use]
    pub fn last_sequence(&self) -> Option<u64> {
        self.current.map(|c| c.last_sequence)
    }

    /// The arm's section count announced in `Welcome`s.
    #[must_use]
    pub const fn section_count(&self) -> u8 {
        self.section_count
    }

    /// Forget the current and pending sessions (e.g. on shutdown of the control loop):
    /// every later command is rejected until a new handshake.
    pub fn end_sessions(&mut self) {
        self.current = None;
        self.pending = None;
    }
}

/// What an OCU datagram turned out to be ([`TelemetryReceiver::handle`]).
// No `Box` in no_std: the telemetry variant lives on the caller's stack, once per datagram.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outbound {
    /// The `Welcome` answering the latest `Hello`: the session is now established.
    Welcome(Welcome),
    /// Fresh, authentic telemetry of the established session.
    Telemetry(Telemetry),
}

/// The OCU end: `Hello`s, the matching `Welcome`, command stamping, telemetry acceptance.
#[derive(Clone, Debug)]
pub struct TelemetryReceiver {
    auth: Authenticator,
    pending_nonce: Option<[u8; 16]>,
    session: Option<SessionId>,
    section_count: Option<u8>,
    last_telemetry: Option<u64>,
    /// `None` once `u64::MAX` was sent in this session: never repeat or wrap.
    next_command_sequence: Option<u64>,
}

impl TelemetryReceiver {
    /// A receiver with no session.
    #[must_use]
    pub fn new(key: &Key) -> Self {
        Self {
            auth: Authenticator::new(key),
            pending_nonce: None,
            session: None,
            section_count: None,
            last_telemetry: None,
            next_command_sequence: Some(1),
        }
    }

    /// Sign a `Hello` with `client_nonce` (16 fresh random bytes per call) into `out` and
    /// remember the nonce: only a `Welcome` echoing it will be accepted. The established
    /// session (if any) stays usable until that `Welcome` arrives.
    pub fn hello(
        &mut self,
        client_nonce: [u8; 16],
        client_time_us: u64,
        out: &mut [u8],
    ) -> Result<usize, EmitError> {
        let len = Hello {
            client_nonce,
            client_time_us,
        }
        .emit(&self.auth, out)?;
        self.pending_nonce = Some(client_nonce);
        Ok(len)
    }

    /// Accept the `Welcome` for the latest `Hello`. Starts the new session: command
    /// sequence restarts at 1 and telemetry of the old session is rejected from now on.
    pub fn on_welcome(&mut self, datagram: &[u8]) -> Result<Welcome, RejectReason> {
        let welcome = Welcome::parse(datagram, &self.auth)?;
        if self.pending_nonce != Some(welcome.client_nonce) {
            return Err(RejectReason::NonceMismatch);
        }
        self.pending_nonce = None;
        self.session = Some(welcome.session);
        self.section_count = Some(welcome.section_count);
        self.last_telemetry = None;
        self.next_command_sequence = Some(1);
        Ok(welcome)
    }

    /// Accept telemetry: length, header, tag, enum codes, session, the Welcome's section
    /// count (`OutOfRange` if telemetry describes another arm), strictly increasing
    /// sequence.
    pub fn accept_telemetry(&mut self, datagram: &[u8]) -> Result<Telemetry, RejectReason> {
        let t = Telemetry::parse(datagram, &self.auth)?;
        let session = self.session.ok_or(RejectReason::NotConnected)?;
        if t.session != session {
            return Err(RejectReason::WrongSession);
        }
        if self.section_count != Some(t.section_count) {
            return Err(RejectReason::OutOfRange);
        }
        if self.last_telemetry.is_some_and(|last| t.sequence <= last) {
            return Err(RejectReason::Replayed);
        }
        self.last_telemetry = Some(t.sequence);
        Ok(t)
    }

    /// Dispatch one received datagram: `Welcome` or `Telemetry`; anything else rejected.
    pub fn handle(&mut self, datagram: &[u8]) -> Result<Outbound, RejectReason> {
        match wire::check_header(datagram)? {
            MessageType::Welcome => self.on_welcome(datagram).map(Outbound::Welcome),
            MessageType::Telemetry => self.accept_telemetry(datagram).map(Outbound::Telemetry),
            MessageType::Hello | MessageType::Command => Err(RejectReason::UnexpectedMessageType),
        }
    }

    /// Stamp `command` with the session and the next sequence number, validate, sign and
    /// write it into `out`. The sequence advances only when a datagram was produced.
    /// Fails with `InvalidField(NotConnected)` before any `Welcome`, and with
    /// `SequenceExhausted` after sequence `u64::MAX` was sent in this session (never wraps
    /// or repeats; a new `Welcome` restarts at 1).
    pub fn emit_command(
        &mut self,
        command: &mut Command,
        out: &mut [u8],
    ) -> Result<usize, EmitError> {
        let session = self
            .session
            .ok_or(EmitError::InvalidField(RejectReason::NotConnected))?;
        let sequence = self
            .next_command_sequence
            .ok_or(EmitError::SequenceExhausted)?;
        command.session = session;
        command.sequence = sequence;
        let len = command.emit(&self.auth, out)?;
        self.next_command_sequence = sequence.checked_add(1);
        Ok(len)
    }

    /// The established session, if any.
    #[must_use]
    pub const fn session(&self) -> Option<SessionId> {
        self.session
    }

    /// The RCS's section count from the `Welcome`, if connected.
    #[must_use]
    pub const fn section_count(&self) -> Option<u8> {
        self.section_count
    }

    /// True while a `Hello` awaits its `Welcome`.
    #[must_use]
    pub const fn awaiting_welcome(&self) -> bool {
        self.pending_nonce.is_some()
    }

    /// Sequence of the last accepted telemetry.
    #[must_use]
    pub const fn last_telemetry_sequence(&self) -> Option<u64> {
        self.last_telemetry
    }
}

/// Estimates how late an authentic command arrived compared with the best one-way delay
/// seen in its session, using only the *difference* of the two clocks (never their
/// agreement).
///
/// For every accepted command the RCS computes `offset = received_at_us − sent_at_us`. That
/// is the clock offset plus the network delay; its minimum over the session (the *floor*) is
/// the offset plus the smallest delay. `offset − floor` is how much later than the best
/// case this command arrived. The floor rises by `drift_allowance_ppm` of elapsed RCS time
/// so that crystal drift between the machines does not accumulate into false lateness; an
/// attacker who delays datagrams can therefore grow the delay unnoticed only at that rate
/// (0.2 ms per second at 200 ppm). A command whose lateness exceeds the RCS's stale timeout
/// must not be applied as fresh.
///
/// Reset it whenever the session changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DelayMonitor {
    drift_allowance_ppm: u32,
    floor_us: Option<i128>,
    last_received_at_us: u64,
}

impl DelayMonitor {
    /// Default drift allowance: two ±100 ppm crystals.
    pub const DEFAULT_DRIFT_ALLOWANCE_PPM: u32 = 200;

    /// A monitor with no samples.
    #[must_use]
    pub const fn new(drift_allowance_ppm: u32) -> Self {
        Self {
            drift_allowance_ppm,
            floor_us: None,
            last_received_at_us: 0,
        }
    }

    /// Forget all samples (call on a new session).
    pub fn reset(&mut self) {
        self.floor_us = None;
        self.last_received_at_us = 0;
    }

    /// Record an accepted command sent at `sent_at_us` (sender clock) and received at
    /// `received_at_us` (RCS monotonic clock); return its lateness over the floor, µs.
    pub fn observe(&mut self, sent_at_us: u64, received_at_us: u64) -> u64 {
        let offset = i128::from(received_at_us) - i128::from(sent_at_us);
        let floor = match self.floor_us {
            None => offset,
            Some(floor) => {
                let elapsed = received_at_us.saturating_sub(self.last_received_at_us);
                let rise = i128::from(elapsed) * i128::from(self.drift_allowance_ppm) / 1_000_000;
                (floor + rise).min(offset)
            }
        };
        self.floor_us = Some(floor);
        self.last_received_at_us = self.last_received_at_us.max(received_at_us);
        u64::try_from(offset - floor).unwrap_or(u64::MAX)
    }
}

impl Default for DelayMonitor {
    fn default() -> Self {
        Self::new(Self::DEFAULT_DRIFT_ALLOWANCE_PPM)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn connected_pair() -> (CommandAcceptor, TelemetryReceiver) {
        let key = Key::from_bytes([7; 32]);
        let mut rcs = CommandAcceptor::new(&key, 3).expect("rcs");
        let mut ocu = TelemetryReceiver::new(&key);
        let mut buf = [0u8; WELCOME_LEN];
        let n = ocu.hello([1; 16], 0, &mut buf).expect("hello");
        let w = rcs.on_hello(&buf[..n], [2; 16]).expect("welcome");
        ocu.on_welcome(w.as_bytes()).expect("accepted");
        (rcs, ocu)
    }

    #[test]
    fn command_sequence_never_wraps_or_repeats() {
        let (mut rcs, mut ocu) = connected_pair();
        let mut buf = [0u8; crate::wire::MAX_DATAGRAM_LEN];
        let mut cmd = Command::default();
        ocu.next_command_sequence = Some(u64::MAX - 1);
        for want in [u64::MAX - 1, u64::MAX] {
            let n = ocu.emit_command(&mut cmd, &mut buf).expect("emit");
            assert_eq!(rcs.accept_command(&buf[..n]).map(|c| c.sequence), Ok(want));
        }
        assert_eq!(
            ocu.emit_command(&mut cmd, &mut buf),
            Err(EmitError::SequenceExhausted)
        );
        assert_eq!(
            cmd.sequence,
            u64::MAX,
            "the refused command was not restamped"
        );
        // A new session starts again at 1.
        let n = ocu.hello([3; 16], 0, &mut buf).expect("hello");
        let w = rcs.on_hello(&buf[..n], [4; 16]).expect("welcome");
        ocu.on_welcome(w.as_bytes()).expect("accepted");
        let n = ocu.emit_command(&mut cmd, &mut buf).expect("emit");
        assert_eq!(rcs.accept_command(&buf[..n]).map(|c| c.sequence), Ok(1));
    }

    #[test]
    fn telemetry_sequence_never_wraps_or_repeats() {
        let (mut rcs, mut ocu) = connected_pair();
        let mut buf = [0u8; crate::wire::MAX_DATAGRAM_LEN];
        let mut cmd = Command::default();
        let n = ocu.emit_command(&mut cmd, &mut buf).expect("emit");
        rcs.accept_command(&buf[..n]).expect("command");
        let mut t = Telemetry {
            section_count: 3,
            ..Telemetry::default()
        };
        rcs.next_telemetry_sequence = Some(u64::MAX);
        let n = rcs.emit_telemetry(&mut t, &mut buf).expect("last one");
        assert_eq!(
            ocu.accept_telemetry(&buf[..n]).map(|t| t.sequence),
            Ok(u64::MAX)
        );
        assert_eq!(
            rcs.emit_telemetry(&mut t, &mut buf),
            Err(EmitError::SequenceExhausted)
        );
    }

    #[test]
    fn delay_monitor_flags_late_arrivals_whatever_the_clock_offset() {
        let mut m = DelayMonitor::default();
        // OCU clock is 1e9 µs ahead of the RCS clock; base delay 2 ms.
        let ocu = |rcs: u64| rcs + 1_000_000_000;
        // Lateness is exact up to the floor's drift allowance (200 ppm of elapsed time).
        let near = |got: u64, want: u64| got.abs_diff(want) <= 50;
        assert_eq!(m.observe(ocu(0), 2_000), 0);
        assert!(near(m.observe(ocu(20_000), 22_000), 0));
        // This one spent 150 ms in transit instead of 2.
        let late = m.observe(ocu(40_000), 190_000);
        assert!(near(late, 148_000), "{late}");
        // A faster packet lowers the floor; later ones are measured against it.
        assert_eq!(m.observe(ocu(200_000), 201_000), 0);
        assert!(near(m.observe(ocu(220_000), 222_000), 1_000));
    }

    #[test]
    fn delay_monitor_tolerates_drift_within_allowance() {
        let mut m = DelayMonitor::new(200);
        // The OCU clock runs 100 ppm slow: the offset grows 100 µs per second.
        let mut worst = 0;
        for s in 0..3600u64 {
            let rcs = s * 1_000_000 + 2_000;
            let ocu = s * 1_000_000 - s * 100;
            worst = worst.max(m.observe(ocu, rcs));
        }
        assert!(worst <= 100, "drift accumulated into lateness: {worst} µs");
    }
}
