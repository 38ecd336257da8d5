//! What one drain delivered ([`Drained`], [`Offered`]) and the link's counters as
//! telemetry carries them ([`LinkCounters`]).

use std::net::SocketAddr;

use link::{Command, RejectReason, SessionId};

/// What [`Net::drain`](super::Net::drain) delivered in one tick.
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

/// The link's counters as telemetry carries them ([`Net::counters`](super::Net::counters)).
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
