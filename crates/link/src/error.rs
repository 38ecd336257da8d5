//! Why a datagram was rejected, and why a message could not be emitted.
//!
//! Every check in the parsers and in the session state machines maps to exactly one
//! [`RejectReason`], so the RCS can keep one counter per reason ([`RejectCounters`]) and an
//! operator can tell a misconfigured client (wrong key → [`RejectReason::BadTag`]) from a
//! replay ([`RejectReason::Replayed`]) or a newer protocol ([`RejectReason::UnsupportedVersion`]).

use core::fmt;

/// Why a received datagram was dropped. Small, `Copy`, allocation-free.
///
/// The checks run in a fixed order (see `docs/protocol.md`, "Receive checks"): length,
/// magic, version, message type, exact length, tag, field values, then session and
/// sequence. Everything after [`RejectReason::BadTag`] in that order is only ever reported
/// for *authentic* datagrams.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RejectReason {
    /// Shorter than a header plus tag, or not the exact length its type (and, for
    /// telemetry, its section count) requires.
    BadLength,
    /// The first four bytes are not the protocol magic `OCTL`.
    BadMagic,
    /// A protocol version this build does not speak.
    UnsupportedVersion,
    /// A message type code this version does not define.
    UnknownMessageType,
    /// A defined message type that this endpoint does not accept (for example a
    /// `Telemetry` arriving at the RCS).
    UnexpectedMessageType,
    /// The HMAC tag does not match: forged, corrupted, or signed with another key.
    BadTag,
    /// A `Mode` code outside 0..=4.
    UnknownMode,
    /// An `RcsState` code this version does not define.
    UnknownState,
    /// A `FaultReason` code this version does not define.
    UnknownFault,
    /// A flag bit this version does not define is set.
    ReservedBits,
    /// A float that must be finite is NaN or infinite.
    NonFinite,
    /// A value outside its documented range (stick outside [-1, 1], negative alpha or
    /// rate, a mask bit or section index ≥ 16, a section count outside 1..=16).
    OutOfRange,
    /// An authentic command arrived while the RCS has neither a current nor a pending
    /// session (it has answered no `Hello` since it started, or its sessions were ended).
    NoSession,
    /// An authentic message for a session that is neither the current nor the pending one.
    WrongSession,
    /// An authentic message whose sequence number is not newer than the last accepted one
    /// (a replay, a duplicate, or a datagram overtaken by a newer one).
    Replayed,
    /// An authentic `Welcome` that does not answer the client's latest `Hello`.
    NonceMismatch,
    /// An authentic telemetry datagram arrived before any `Welcome` was accepted.
    NotConnected,
}

impl RejectReason {
    /// Number of distinct reasons.
    pub const COUNT: usize = 17;

    /// Every reason, in [`RejectReason::index`] order.
    pub const ALL: [RejectReason; Self::COUNT] = [
        RejectReason::BadLength,
        RejectReason::BadMagic,
        RejectReason::UnsupportedVersion,
        RejectReason::UnknownMessageType,
        RejectReason::UnexpectedMessageType,
        RejectReason::BadTag,
        RejectReason::UnknownMode,
        RejectReason::UnknownState,
        RejectReason::UnknownFault,
        RejectReason::ReservedBits,
        RejectReason::NonFinite,
        RejectReason::OutOfRange,
        RejectReason::NoSession,
        RejectReason::WrongSession,
        RejectReason::Replayed,
        RejectReason::NonceMismatch,
        RejectReason::NotConnected,
    ];

    /// Dense index in `0..COUNT`, for per-reason counter arrays.
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// A stable snake_case name for logs and metrics.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            RejectReason::BadLength => "bad_length",
            RejectReason::BadMagic => "bad_magic",
            RejectReason::UnsupportedVersion => "unsupported_version",
            RejectReason::UnknownMessageType => "unknown_message_type",
            RejectReason::UnexpectedMessageType => "unexpected_message_type",
            RejectReason::BadTag => "bad_tag",
            RejectReason::UnknownMode => "unknown_mode",
            RejectReason::UnknownState => "unknown_state",
            RejectReason::UnknownFault => "unknown_fault",
            RejectReason::ReservedBits => "reserved_bits",
            RejectReason::NonFinite => "non_finite",
            RejectReason::OutOfRange => "out_of_range",
            RejectReason::NoSession => "no_session",
            RejectReason::WrongSession => "wrong_session",
            RejectReason::Replayed => "replayed",
            RejectReason::NonceMismatch => "nonce_mismatch",
            RejectReason::NotConnected => "not_connected",
        }
    }

    /// True for reasons that can only be reported after the tag verified, i.e. the
    /// datagram was made by a holder of the key.
    #[must_use]
    pub const fn is_authentic(self) -> bool {
        self.index() > RejectReason::BadTag.index()
    }
}

impl fmt::Display for RejectReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = match self {
            RejectReason::BadLength => "datagram has the wrong length",
            RejectReason::BadMagic => "datagram does not start with the octarm link magic",
            RejectReason::UnsupportedVersion => "unsupported protocol version",
            RejectReason::UnknownMessageType => "unknown message type",
            RejectReason::UnexpectedMessageType => "message type not accepted here",
            RejectReason::BadTag => "authentication tag does not verify",
            RejectReason::UnknownMode => "unknown mode code",
            RejectReason::UnknownState => "unknown RCS state code",
            RejectReason::UnknownFault => "unknown fault reason code",
            RejectReason::ReservedBits => "reserved flag bits set",
            RejectReason::NonFinite => "non-finite float field",
            RejectReason::OutOfRange => "field value out of range",
            RejectReason::NoSession => "no session offered yet",
            RejectReason::WrongSession => "session id is not current",
            RejectReason::Replayed => "sequence number not newer than the last accepted",
            RejectReason::NonceMismatch => "welcome does not answer the latest hello",
            RejectReason::NotConnected => "telemetry before any welcome",
        };
        f.write_str(text)
    }
}

impl core::error::Error for RejectReason {}

/// Why a message could not be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EmitError {
    /// The output buffer is shorter than the datagram; `needed` is the datagram length.
    BufferTooSmall {
        /// Bytes the datagram needs.
        needed: usize,
    },
    /// A field holds a value the receiver would reject (the same reason it would report).
    /// Emitting refuses rather than sending something that cannot be accepted.
    InvalidField(RejectReason),
    /// The sequence counter reached `u64::MAX`: sending more would repeat a sequence number
    /// the receiver must reject. The OCU must start a new session (a new `Hello`); the RCS
    /// must restart. (At 50 Hz this takes 10¹⁰ years; it exists so that no code path
    /// silently repeats a number.)
    SequenceExhausted,
}

impl fmt::Display for EmitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EmitError::BufferTooSmall { needed } => {
                write!(f, "output buffer too small: datagram needs {needed} bytes")
            }
            EmitError::InvalidField(reason) => write!(f, "refusing to emit: {reason}"),
            EmitError::SequenceExhausted => {
                f.write_str("sequence numbers exhausted: start a new session")
            }
        }
    }
}

impl core::error::Error for EmitError {}

/// One saturating counter per [`RejectReason`], for the RCS and OCU status displays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectCounters {
    counts: [u32; RejectReason::COUNT],
}

impl RejectCounters {
    /// All counters at zero.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            counts: [0; RejectReason::COUNT],
        }
    }

    /// Count one rejection (saturating at `u32::MAX`).
    pub fn record(&mut self, reason: RejectReason) {
        let slot = &mut self.counts[reason.index()];
        *slot = slot.saturating_add(1);
    }

    /// How many times `reason` was recorded.
    #[must_use]
    pub const fn get(&self, reason: RejectReason) -> u32 {
        self.counts[reason.index()]
    }

    /// Sum over all reasons (saturating), as carried in telemetry's `rejected` field.
    #[must_use]
    pub fn total(&self) -> u32 {
        self.counts
            .iter()
            .fold(0u32, |acc, c| acc.saturating_add(*c))
    }

    /// Every counter, indexed by [`RejectReason::index`] (telemetry's `reject_counts`).
    #[must_use]
    pub const fn counts(&self) -> [u32; RejectReason::COUNT] {
        self.counts
    }

    /// `(reason, count)` for every reason, in index order.
    pub fn iter(&self) -> impl Iterator<Item = (RejectReason, u32)> + '_ {
        RejectReason::ALL.iter().map(move |r| (*r, self.get(*r)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_is_in_index_order_and_distinct() {
        for (i, r) in RejectReason::ALL.iter().enumerate() {
            assert_eq!(r.index(), i);
        }
        for a in RejectReason::ALL {
            for b in RejectReason::ALL {
                if a != b {
                    assert_ne!(a.name(), b.name());
                }
            }
        }
    }

    #[test]
    fn counters_count_each_reason_separately() {
        let mut c = RejectCounters::new();
        c.record(RejectReason::BadTag);
        c.record(RejectReason::BadTag);
        c.record(RejectReason::Replayed);
        assert_eq!(c.get(RejectReason::BadTag), 2);
        assert_eq!(c.get(RejectReason::Replayed), 1);
        assert_eq!(c.get(RejectReason::BadMagic), 0);
        assert_eq!(c.total(), 3);
    }
}
