//! Why a datagram was dropped ([`RejectKind`], [`Rejected`]) and the [`DelayGate`]:
//! the per-session judge of how late an authentic command arrived.

use std::net::SocketAddr;

use link::{Command, DelayMonitor, RejectReason, SessionId};

use crate::config::WatchdogConfig;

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
    /// Its length (bytes; more than [`MAX_DATAGRAM_LEN`](link::MAX_DATAGRAM_LEN) means "too long").
    pub len: usize,
}
