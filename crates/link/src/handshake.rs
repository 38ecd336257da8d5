//! `Hello` (OCU → RCS) and `Welcome` (RCS → OCU): how a session starts.
//!
//! The OCU sends a `Hello` with a fresh random 16-byte client nonce. The RCS answers with
//! a `Welcome` that echoes the nonce and carries a fresh random 16-byte [`SessionId`] (made
//! by the RCS's caller; this crate never calls an RNG) and the arm's section count. Every
//! command of the session carries that id, so a datagram recorded in any earlier session is
//! useless, whatever the two clocks say. The state machines that enforce this are in
//! [`crate::session`].
//!
//! `Hello` body (offset from datagram start):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 6 | 16 | client nonce |
//! | 22 | 8 | client time, µs (u64; sender's clock, informative only) |
//! | 30 | 16 | tag |
//!
//! `Welcome` body:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 6 | 16 | client nonce (echo of the `Hello` being answered) |
//! | 22 | 16 | session id |
//! | 38 | 1 | section count N (1..=16) |
//! | 39 | 16 | tag |

use crate::auth::Authenticator;
use crate::error::{EmitError, RejectReason};
use crate::wire::{self, HELLO_LEN, MessageType, WELCOME_LEN, check};

/// A session id: 16 random bytes chosen by the RCS per accepted `Hello`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct SessionId(pub [u8; 16]);

/// OCU → RCS: please open a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Hello {
    /// Fresh random bytes; the `Welcome` must echo them.
    pub client_nonce: [u8; 16],
    /// The OCU's clock when sending, µs (for logs; never trusted).
    pub client_time_us: u64,
}

impl Hello {
    /// Sign and write into `out`; returns the length ([`HELLO_LEN`]).
    pub fn emit(&self, auth: &Authenticator, out: &mut [u8]) -> Result<usize, EmitError> {
        wire::seal(out, HELLO_LEN, MessageType::Hello, auth, |w| {
            w.bytes(&self.client_nonce);
            w.u64(self.client_time_us);
        })
    }

    /// Check and verify a `Hello` datagram.
    pub fn parse(datagram: &[u8], auth: &Authenticator) -> Result<Self, RejectReason> {
        let mut r = wire::open(datagram, MessageType::Hello, |_| Some(HELLO_LEN), auth)?;
        Ok(Self {
            client_nonce: r.array()?,
            client_time_us: r.u64()?,
        })
    }
}

/// RCS → OCU: the session id to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Welcome {
    /// Echo of the answered `Hello`'s nonce.
    pub client_nonce: [u8; 16],
    /// The session every command must carry.
    pub session: SessionId,
    /// Number of sections N of the arm (1..=16).
    pub section_count: u8,
}

impl Welcome {
    /// Sign and write into `out`; returns the length ([`WELCOME_LEN`]).
    pub fn emit(&self, auth: &Authenticator, out: &mut [u8]) -> Result<usize, EmitError> {
        check::section_count(self.section_count).map_err(EmitError::InvalidField)?;
        wire::seal(out, WELCOME_LEN, MessageType::Welcome, auth, |w| {
            w.bytes(&self.client_nonce);
            w.bytes(&self.session.0);
            w.u8(self.section_count);
        })
    }

    /// Check and verify a `Welcome` datagram.
    pub fn parse(datagram: &[u8], auth: &Authenticator) -> Result<Self, RejectReason> {
        let mut r = wire::open(datagram, MessageType::Welcome, |_| Some(WELCOME_LEN), auth)?;
        Ok(Self {
            client_nonce: r.array()?,
            session: SessionId(r.array()?),
            section_count: check::section_count(r.u8()?)?,
        })
    }
}
