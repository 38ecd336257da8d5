//! The OCU end of the link: UDP socket, Hello/Welcome handshake (retried until welcomed),
//! the signed command stream, verified telemetry, round-trip time and loss.
//!
//! [`LinkMonitor`] is the pure part (handshake schedule, telemetry timeout, RTT from
//! `echo_sent_at_us`, loss from telemetry sequence gaps, new sessions when the RCS says
//! the commands arrive late or the host slept; time passed in). [`LinkClient`] adds the
//! non-blocking socket and the `link` crate's [`TelemetryReceiver`], which does the
//! cryptographic and replay checks.
//!
//! **New sessions.** The RCS never uses a command that arrives later than its delay bound
//! (docs/protocol.md §7), and measures lateness per session. When its telemetry says
//! `commands_late`, or this host was suspended (its monotonic clock, which stamps
//! `sent_at_us`, stood still while the RCS's ran on), the OCU starts a new Hello cycle:
//! the new session is the RCS's new baseline. The RCS stays in its latched fault until
//! the operator re-arms.
//!
//! **Floods.** [`LinkClient::poll`] reads at most [`MAX_DATAGRAMS_PER_POLL`] datagrams a
//! call, as the RCS bounds its own drain, so a flood cannot stall the OCU's loop (the rest
//! is read on the next iteration; the kernel drops what its buffer cannot hold).

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use link::{
    Command, CommandFlags, Key, MAX_DATAGRAM_LEN, Outbound, RejectReason, Telemetry,
    TelemetryReceiver,
};
use serde::Serialize;

use crate::operator::CommandIntent;
use crate::time::MonoTime;

/// Largest number of datagrams [`LinkClient::poll`] reads in one call.
pub const MAX_DATAGRAMS_PER_POLL: usize = 256;

/// Why the OCU started a new session by itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NewSessionReason {
    /// The RCS's telemetry says the commands arrive later than its delay bound.
    CommandsLate,
    /// This host was suspended: its command timestamps fell behind the RCS's clock.
    HostSuspended,
}

impl NewSessionReason {
    /// In plain words.
    #[must_use]
    pub const fn words(self) -> &'static str {
        match self {
            Self::CommandsLate => "the RCS says our commands arrive late",
            Self::HostSuspended => "this computer was suspended",
        }
    }
}

/// Link state shown to the operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    /// Sending Hello, no Welcome yet.
    Connecting,
    /// Welcomed, telemetry arriving.
    Up,
    /// Welcomed earlier, but no telemetry for the timeout; Hello re-sent, commands continue.
    Stale,
}

/// Link statistics (pure).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinkStats {
    /// Hellos sent.
    pub hellos_sent: u64,
    /// Commands sent.
    pub commands_sent: u64,
    /// Authentic telemetry accepted.
    pub telemetry_received: u64,
    /// Telemetry sequence numbers skipped (lost or reordered away).
    pub telemetry_lost: u64,
    /// Datagrams rejected (forged, replayed, malformed, other session…).
    pub rejected: u64,
    /// The last reject reason, if any.
    #[serde(skip)]
    pub last_reject: Option<RejectReason>,
    /// Rejects per reason, indexed by [`RejectReason::index`].
    pub rejected_by_reason: [u64; RejectReason::COUNT],
    /// Datagrams from an address other than the RCS's (ignored, not parsed).
    pub from_unknown_sender: u64,
    /// New sessions the OCU started by itself (late commands, suspend).
    pub new_sessions: u64,
    /// Why the last one was started.
    pub last_new_session: Option<NewSessionReason>,
    /// Last round-trip time (command sent → telemetry echoing it received), µs.
    pub rtt_last_us: Option<u64>,
    /// Smoothed round-trip time (EWMA, 1/8), µs.
    pub rtt_smoothed_us: Option<u64>,
}

impl LinkStats {
    /// The non-zero reject counters, by reason name.
    #[must_use]
    pub fn rejects(&self) -> Vec<(&'static str, u64)> {
        RejectReason::ALL
            .iter()
            .filter_map(|r| {
                let n = self.rejected_by_reason[r.index()];
                (n > 0).then_some((r.name(), n))
            })
            .collect()
    }

    /// Fraction of telemetry lost, 0..=1.
    #[must_use]
    pub fn loss_fraction(&self) -> f64 {
        let total = self.telemetry_received + self.telemetry_lost;
        if total == 0 {
            0.0
        } else {
            self.telemetry_lost as f64 / total as f64
        }
    }
}

/// The pure link bookkeeping.
#[derive(Debug, Clone)]
pub struct LinkMonitor {
    hello_retry: Duration,
    telemetry_timeout: Duration,
    welcomed: bool,
    last_hello_at: Option<MonoTime>,
    last_rx_at: Option<MonoTime>,
    last_sequence: Option<u64>,
    new_session_wanted: bool,
    /// Statistics.
    pub stats: LinkStats,
}

impl LinkMonitor {
    /// A monitor that has not connected yet.
    #[must_use]
    pub fn new(hello_retry: Duration, telemetry_timeout: Duration) -> Self {
        Self {
            hello_retry,
            telemetry_timeout,
            welcomed: false,
            last_hello_at: None,
            last_rx_at: None,
            last_sequence: None,
            new_session_wanted: false,
            stats: LinkStats {
                new_sessions: 0,
                last_new_session: None,
                hellos_sent: 0,
                commands_sent: 0,
                telemetry_received: 0,
                telemetry_lost: 0,
                rejected: 0,
                last_reject: None,
                rejected_by_reason: [0; RejectReason::COUNT],
                from_unknown_sender: 0,
                rtt_last_us: None,
                rtt_smoothed_us: None,
            },
        }
    }

    /// The state at `now`.
    #[must_use]
    pub fn state(&self, now: MonoTime) -> LinkState {
        if !self.welcomed {
            return LinkState::Connecting;
        }
        match self.last_rx_at {
            Some(t) if now.saturating_since(t) < self.telemetry_timeout => LinkState::Up,
            _ => LinkState::Stale,
        }
    }

    /// How long ago the last authentic datagram from the RCS (Welcome or telemetry)
    /// arrived, if any has.
    #[must_use]
    pub fn telemetry_age(&self, now: MonoTime) -> Option<Duration> {
        self.last_rx_at.map(|t| now.saturating_since(t))
    }

    /// True when a Hello should go out at `now`: not welcomed, stale, or a new session
    /// wanted ([`Self::request_new_session`]), and the retry period has passed since the
    /// last Hello.
    #[must_use]
    pub fn hello_due(&self, now: MonoTime) -> bool {
        if self.state(now) == LinkState::Up && !self.new_session_wanted {
            return false;
        }
        self.last_hello_at
            .is_none_or(|t| now.saturating_since(t) >= self.hello_retry)
    }

    /// A Hello was sent at `now`.
    pub fn on_hello_sent(&mut self, now: MonoTime) {
        self.last_hello_at = Some(now);
        self.stats.hellos_sent += 1;
    }

    /// Ask for a new session (a Hello as soon as the retry period allows), for `reason`.
    /// Returns `true` if this is a new request (not one already pending).
    pub fn request_new_session(&mut self, reason: NewSessionReason) -> bool {
        if self.new_session_wanted || !self.welcomed {
            return false;
        }
        self.new_session_wanted = true;
        self.stats.new_sessions += 1;
        self.stats.last_new_session = Some(reason);
        true
    }

    /// True while a new session is wanted and not yet welcomed.
    #[must_use]
    pub fn new_session_pending(&self) -> bool {
        self.new_session_wanted
    }

    /// A Welcome was accepted at `now` (a new session: telemetry numbering restarts).
    pub fn on_welcome(&mut self, now: MonoTime) {
        self.welcomed = true;
        self.new_session_wanted = false;
        self.last_rx_at = Some(now);
        self.last_sequence = None;
    }

    /// Authentic telemetry with `sequence`, echoing `echo_sent_at_us`, accepted at `now`.
    pub fn on_telemetry(&mut self, sequence: u64, echo_sent_at_us: u64, now: MonoTime) {
        self.last_rx_at = Some(now);
        self.stats.telemetry_received += 1;
        if let Some(last) = self.last_sequence {
            self.stats.telemetry_lost += sequence.saturating_sub(last).saturating_sub(1);
        }
        self.last_sequence = Some(sequence);
        let now_us = now.as_micros();
        if echo_sent_at_us != 0 && echo_sent_at_us <= now_us {
            let rtt = now_us - echo_sent_at_us;
            self.stats.rtt_last_us = Some(rtt);
            self.stats.rtt_smoothed_us = Some(match self.stats.rtt_smoothed_us {
                None => rtt,
                Some(s) => (s * 7 + rtt) / 8,
            });
        }
    }

    /// A datagram was rejected.
    pub fn on_reject(&mut self, reason: RejectReason) {
        self.stats.rejected += 1;
        self.stats.last_reject = Some(reason);
        if let Some(c) = self.stats.rejected_by_reason.get_mut(reason.index()) {
            *c += 1;
        }
    }
}

/// Build the link command from the operator's intent (session and sequence are stamped by
/// [`TelemetryReceiver::emit_command`]).
#[must_use]
pub fn command_from_intent(intent: &CommandIntent, sent_at_us: u64) -> Command {
    Command {
        sent_at_us,
        mode: intent.mode,
        stick_x: intent.stick_x,
        stick_y: intent.stick_y,
        active_sections: intent.active_sections,
        tuned_sections: intent.tuned_sections,
        wrapping_sections: intent.wrapping_sections,
        direct_section: intent.direct_section,
        alpha: intent.alpha,
        max_curvature_rate_per_m_s: intent.max_curvature_rate_per_m_s,
        max_length_rate_m_s: intent.max_length_rate_m_s,
        flags: CommandFlags {
            enable: intent.enable,
            estop: intent.estop,
            rearm: intent.rearm,
            sweep_right: intent.sweep_right,
        },
        ..Command::default()
    }
}

/// Something the link received.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// Welcomed: a session with an arm of this many sections.
    Welcomed {
        /// The RCS's section count.
        section_count: u8,
    },
    /// Fresh authentic telemetry (boxed: it is large).
    Telemetry(Box<Telemetry>),
    /// A datagram was refused.
    Rejected(RejectReason),
    /// A new session was asked for (a Hello goes out as soon as the retry period allows).
    NewSession(NewSessionReason),
}

/// Link errors worth stopping for.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The socket could not be opened.
    #[error("cannot open UDP socket on {addr}: {source}")]
    Bind {
        /// The bind address.
        addr: SocketAddr,
        /// The OS error.
        source: io::Error,
    },
    /// A socket operation failed.
    #[error("UDP socket error: {0}")]
    Io(#[from] io::Error),
    /// No OS randomness for the Hello nonce.
    #[error("no OS random numbers for the handshake nonce: {0}")]
    Random(String),
}

/// The OCU's UDP link to the RCS.
#[derive(Debug)]
pub struct LinkClient {
    socket: UdpSocket,
    rcs: SocketAddr,
    receiver: TelemetryReceiver,
    /// Pure bookkeeping (state, statistics).
    pub monitor: LinkMonitor,
    buf: [u8; MAX_DATAGRAM_LEN],
}

/// The socket, for callers that wait on it (poll/epoll) or tune it (buffer sizes).
#[cfg(unix)]
impl std::os::fd::AsRawFd for LinkClient {
    fn as_raw_fd(&self) -> std::os::fd::RawFd {
        self.socket.as_raw_fd()
    }
}

impl LinkClient {
    /// Open a non-blocking socket on `bind` that talks to `rcs` with `key`.
    pub fn new(
        bind: SocketAddr,
        rcs: SocketAddr,
        key: &Key,
        hello_retry: Duration,
        telemetry_timeout: Duration,
    ) -> Result<Self, LinkError> {
        let socket =
            UdpSocket::bind(bind).map_err(|source| LinkError::Bind { addr: bind, source })?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            rcs,
            receiver: TelemetryReceiver::new(key),
            monitor: LinkMonitor::new(hello_retry, telemetry_timeout),
            buf: [0; MAX_DATAGRAM_LEN],
        })
    }

    /// The local address (useful with an ephemeral port).
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The RCS address.
    #[must_use]
    pub fn rcs_addr(&self) -> SocketAddr {
        self.rcs
    }

    /// True once a session is established.
    #[must_use]
    pub fn has_session(&self) -> bool {
        self.receiver.session().is_some()
    }

    /// Send a Hello if one is due at `now`.
    pub fn service(&mut self, now: MonoTime) -> Result<(), LinkError> {
        if !self.monitor.hello_due(now) {
            return Ok(());
        }
        let mut nonce = [0u8; 16];
        getrandom::fill(&mut nonce).map_err(|e| LinkError::Random(e.to_string()))?;
        let mut out = [0u8; MAX_DATAGRAM_LEN];
        let len = match self.receiver.hello(nonce, now.as_micros(), &mut out) {
            Ok(len) => len,
            Err(e) => unreachable!("a Hello always fits MAX_DATAGRAM_LEN: {e:?}"),
        };
        self.send(&out[..len])?;
        self.monitor.on_hello_sent(now);
        Ok(())
    }

    fn send(&self, bytes: &[u8]) -> Result<(), LinkError> {
        match self.socket.send_to(bytes, self.rcs) {
            Ok(_) => Ok(()),
            // A full buffer or no route yet (RCS not up): the next period tries again.
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::ConnectionRefused
                        | io::ErrorKind::NetworkUnreachable
                        | io::ErrorKind::HostUnreachable
                ) =>
            {
                Ok(())
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Send one command built from `intent` at `now`. Returns the command (with session and
    /// sequence) if one went out, `None` before the first Welcome.
    pub fn send_command(
        &mut self,
        intent: &CommandIntent,
        now: MonoTime,
    ) -> Result<Option<Command>, LinkError> {
        if !self.has_session() {
            return Ok(None);
        }
        let mut cmd = command_from_intent(intent, now.as_micros().max(1));
        let mut out = [0u8; MAX_DATAGRAM_LEN];
        match self.receiver.emit_command(&mut cmd, &mut out) {
            Ok(len) => {
                self.send(&out[..len])?;
                self.monitor.stats.commands_sent += 1;
                Ok(Some(cmd))
            }
            Err(e) => {
                // Intent fields are sanitised by the operator core; this indicates a bug.
                tracing::error!(?e, "command refused by the link encoder; not sent");
                Ok(None)
            }
        }
    }

    /// Receive what is waiting (non-blocking) at `now`, at most
    /// [`MAX_DATAGRAMS_PER_POLL`] datagrams. Telemetry of the current session that says
    /// `commands_late` asks for a new session ([`LinkMonitor::request_new_session`]).
    pub fn poll(&mut self, now: MonoTime) -> Result<Vec<LinkEvent>, LinkError> {
        let mut events = Vec::new();
        for _ in 0..MAX_DATAGRAMS_PER_POLL {
            let (len, from) = match self.socket.recv_from(&mut self.buf) {
                Ok(x) => x,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                // ICMP port unreachable from an earlier send (RCS not running yet).
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => continue,
                Err(e) if e.kind() == io::ErrorKind::ConnectionReset => continue,
                Err(e) => return Err(e.into()),
            };
            if from != self.rcs {
                self.monitor.stats.from_unknown_sender += 1;
                continue;
            }
            match self.receiver.handle(&self.buf[..len]) {
                Ok(Outbound::Welcome(w)) => {
                    self.monitor.on_welcome(now);
                    events.push(LinkEvent::Welcomed {
                        section_count: w.section_count,
                    });
                }
                Ok(Outbound::Telemetry(t)) => {
                    self.monitor
                        .on_telemetry(t.sequence, t.echo_sent_at_us, now);
                    if t.link_status.commands_late
                        && self
                            .monitor
                            .request_new_session(NewSessionReason::CommandsLate)
                    {
                        events.push(LinkEvent::NewSession(NewSessionReason::CommandsLate));
                    }
                    events.push(LinkEvent::Telemetry(Box::new(t)));
                }
                Err(r) => {
                    self.monitor.on_reject(r);
                    events.push(LinkEvent::Rejected(r));
                }
            }
        }
        Ok(events)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ms: u64) -> MonoTime {
        MonoTime::from_micros(ms * 1000)
    }

    #[test]
    fn handshake_retries_until_welcomed_then_stops_until_stale() {
        let mut m = LinkMonitor::new(Duration::from_millis(500), Duration::from_secs(1));
        assert!(m.hello_due(t(0)));
        m.on_hello_sent(t(0));
        assert!(!m.hello_due(t(499)));
        assert!(m.hello_due(t(500)));
        m.on_hello_sent(t(500));
        m.on_welcome(t(600));
        assert_eq!(m.state(t(600)), LinkState::Up);
        assert!(!m.hello_due(t(1200)));
        m.on_telemetry(1, 0, t(1500));
        assert_eq!(m.state(t(2499)), LinkState::Up);
        assert_eq!(m.state(t(2500)), LinkState::Stale);
        assert!(m.hello_due(t(2500)));
    }

    #[test]
    fn a_requested_new_session_sends_a_hello_while_up_then_stops_at_the_welcome() {
        let mut m = LinkMonitor::new(Duration::from_millis(500), Duration::from_secs(1));
        assert!(
            !m.request_new_session(NewSessionReason::CommandsLate),
            "nothing to renew before the first Welcome"
        );
        m.on_hello_sent(t(0));
        m.on_welcome(t(10));
        m.on_telemetry(1, 0, t(600));
        assert!(!m.hello_due(t(600)));
        assert!(m.request_new_session(NewSessionReason::CommandsLate));
        assert!(
            !m.request_new_session(NewSessionReason::CommandsLate),
            "one request at a time"
        );
        assert_eq!(m.state(t(600)), LinkState::Up);
        assert!(
            m.hello_due(t(600)),
            "due at once: the last Hello is 600 ms old"
        );
        m.on_hello_sent(t(600));
        assert!(!m.hello_due(t(1000)), "rate-limited by the retry period");
        assert!(m.hello_due(t(1100)), "Welcome lost: retried");
        m.on_welcome(t(1150));
        assert!(!m.new_session_pending());
        assert!(!m.hello_due(t(1700)));
        assert_eq!(
            (m.stats.new_sessions, m.stats.last_new_session),
            (1, Some(NewSessionReason::CommandsLate))
        );
    }

    /// A flood cannot stall the OCU's loop: one poll reads at most
    /// `MAX_DATAGRAMS_PER_POLL` datagrams and leaves the rest for the next.
    #[test]
    fn a_datagram_flood_is_read_in_bounded_slices() {
        let rcs = UdpSocket::bind("127.0.0.1:0").expect("bind");
        let key = Key::from_bytes([1; 32]);
        let mut c = LinkClient::new(
            "127.0.0.1:0".parse().expect("addr"),
            rcs.local_addr().expect("addr"),
            &key,
            Duration::from_millis(500),
            Duration::from_secs(1),
        )
        .expect("client");
        let to = c.local_addr().expect("addr");
        // Room for the whole flood in the kernel's queue (the default holds about 256).
        let size: libc::c_int = 4 << 20;
        // SAFETY: a valid socket fd and a c_int option value of the stated size.
        let rc = unsafe {
            libc::setsockopt(
                std::os::fd::AsRawFd::as_raw_fd(&c),
                libc::SOL_SOCKET,
                libc::SO_RCVBUF,
                (&raw const size).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        assert_eq!(rc, 0);
        let flood = MAX_DATAGRAMS_PER_POLL + 150;
        for _ in 0..flood {
            rcs.send_to(b"junk", to).expect("send");
        }
        std::thread::sleep(Duration::from_millis(50));
        let first = c.poll(t(0)).expect("poll");
        assert_eq!(first.len(), MAX_DATAGRAMS_PER_POLL, "one bounded slice");
        assert_eq!(c.monitor.stats.rejected, MAX_DATAGRAMS_PER_POLL as u64);
        let second = c.poll(t(20)).expect("poll");
        assert!(!second.is_empty(), "the rest is read on the next call");
        assert!(
            second
                .iter()
                .all(|e| *e == LinkEvent::Rejected(RejectReason::BadLength))
        );
    }

    #[test]
    fn loss_and_rtt() {
        let mut m = LinkMonitor::new(Duration::from_millis(500), Duration::from_secs(1));
        m.on_welcome(t(0));
        m.on_telemetry(1, 0, t(10));
        m.on_telemetry(2, 5_000, t(12));
        m.on_telemetry(5, 9_000, t(20));
        assert_eq!(m.stats.telemetry_received, 3);
        assert_eq!(m.stats.telemetry_lost, 2);
        assert!((m.stats.loss_fraction() - 0.4).abs() < 1e-12);
        assert_eq!(m.stats.rtt_last_us, Some(11_000));
        // An echo from the future (other clock, bug) is ignored, not wrapped.
        m.on_telemetry(6, 999_999_999, t(21));
        assert_eq!(m.stats.rtt_last_us, Some(11_000));
        // New session: numbering restarts without counting loss.
        m.on_welcome(t(30));
        m.on_telemetry(1, 0, t(31));
        assert_eq!(m.stats.telemetry_lost, 2);
    }
}
