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
//! [`DelayGate`] (the link crate's [`DelayMonitor`](link::DelayMonitor), reset per session) measures how much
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

mod counters;
mod gate;
mod key;
#[cfg(test)]
mod tests;

pub use counters::{Drained, LinkCounters, Offered};
pub use gate::{DelayGate, RejectKind, Rejected};
pub use key::{KeyInfo, NetError, load_key, random_bytes};

use std::io;
use std::net::{SocketAddr, UdpSocket};

use link::{
    Command, CommandAcceptor, Inbound, Key, MAX_DATAGRAM_LEN, RejectCounters, RejectReason,
    SessionId, Telemetry,
};

use crate::arrival::{self, ArrivalStamps};
use crate::timing::{Clock, Timestamp};

/// Largest number of datagrams read in one tick (a flood cannot starve the loop; the
/// rest is read next tick).
pub const MAX_DATAGRAMS_PER_TICK: usize = 256;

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
