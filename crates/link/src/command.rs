//! `Command` (OCU → RCS): one operator command, sent at a fixed rate (50 Hz by default)
//! even while the stick is still.
//!
//! | offset | size | field | type / unit | valid |
//! |---|---|---|---|---|
//! | 6 | 16 | session | [`SessionId`] | current or pending session |
//! | 22 | 8 | sequence | u64 | ≥ 1, strictly increasing within a session |
//! | 30 | 8 | sent_at_us | u64, µs, sender clock | any (latency only) |
//! | 38 | 1 | mode | [`Mode`] code | 0..=4 |
//! | 39 | 1 | flags | bit 0 enable, bit 1 estop, bit 2 rearm, bit 3 sweep_right | bits 4..7 zero |
//! | 40 | 1 | direct_section | u8 section index | 0..=15 |
//! | 41 | 4 | stick_x | f32 | finite, −1..=1 |
//! | 45 | 4 | stick_y | f32 | finite, −1..=1 |
//! | 49 | 4 | active_sections | u32 mask, bit 0 = base | bits 16..31 zero |
//! | 53 | 4 | tuned_sections | u32 mask | bits 16..31 zero |
//! | 57 | 4 | wrapping_sections | u32 mask | bits 16..31 zero |
//! | 61 | 4 | alpha | f32 | finite, ≥ 0 |
//! | 65 | 4 | max_curvature_rate_per_m_s | f32, 1/(m·s) | finite, ≥ 0 |
//! | 69 | 4 | max_length_rate_m_s | f32, m/s | finite, ≥ 0 |
//! | 73 | 16 | tag | | |

use crate::auth::Authenticator;
use crate::error::{EmitError, RejectReason};
use crate::handshake::SessionId;
use crate::wire::{self, COMMAND_LEN, MessageType, Reader, check};

/// The operating mode the operator selected (the synergies of McMahan & Walker, plus
/// direct single-section control).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mode {
    /// Drive one section (`direct_section`) directly.
    #[default]
    Direct = 0,
    /// Wrap the wrapping sections, pull with the rest of the active ones.
    WrapAndPull = 1,
    /// Curl from the tip while reaching.
    CurlingReach = 2,
    /// Sweep the active sections together to corral an object.
    CorrallingSweep = 3,
    /// Sweep with the tuned sections weighted by alpha.
    TunedSweep = 4,
}

impl Mode {
    /// Every mode, in code order.
    pub const ALL: [Mode; 5] = [
        Mode::Direct,
        Mode::WrapAndPull,
        Mode::CurlingReach,
        Mode::CorrallingSweep,
        Mode::TunedSweep,
    ];

    /// Decode a mode code.
    pub const fn from_code(code: u8) -> Result<Self, RejectReason> {
        match code {
            0 => Ok(Mode::Direct),
            1 => Ok(Mode::WrapAndPull),
            2 => Ok(Mode::CurlingReach),
            3 => Ok(Mode::CorrallingSweep),
            4 => Ok(Mode::TunedSweep),
            _ => Err(RejectReason::UnknownMode),
        }
    }

    /// The wire code.
    #[must_use]
    pub const fn code(self) -> u8 {
        self as u8
    }
}

/// The command's flag byte.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct CommandFlags {
    /// The deadman/enable button is held. Without it the RCS does not move.
    pub enable: bool,
    /// Emergency stop requested.
    pub estop: bool,
    /// Request to re-arm after a fault.
    pub rearm: bool,
    /// The tuned sweep curves to the right instead of the left (the paper's default).
    pub sweep_right: bool,
}

impl CommandFlags {
    const ENABLE: u8 = 1 << 0;
    const ESTOP: u8 = 1 << 1;
    const REARM: u8 = 1 << 2;
    const SWEEP_RIGHT: u8 = 1 << 3;
    const KNOWN: u8 = Self::ENABLE | Self::ESTOP | Self::REARM | Self::SWEEP_RIGHT;

    /// Encode as the flag byte.
    #[must_use]
    pub const fn bits(self) -> u8 {
        (if self.enable { Self::ENABLE } else { 0 })
            | (if self.estop { Self::ESTOP } else { 0 })
            | (if self.rearm { Self::REARM } else { 0 })
            | (if self.sweep_right {
                Self::SWEEP_RIGHT
            } else {
                0
            })
    }

    /// Decode the flag byte; undefined bits are rejected rather than ignored, since a flag
    /// this build does not understand could be safety-relevant.
    pub const fn from_bits(bits: u8) -> Result<Self, RejectReason> {
        if bits & !Self::KNOWN != 0 {
            return Err(RejectReason::ReservedBits);
        }
        Ok(Self {
            enable: bits & Self::ENABLE != 0,
            estop: bits & Self::ESTOP != 0,
            rearm: bits & Self::REARM != 0,
            sweep_right: bits & Self::SWEEP_RIGHT != 0,
        })
    }
}

/// One operator command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// The session this command belongs to (from the `Welcome`).
    pub session: SessionId,
    /// Strictly increasing within a session.
    pub sequence: u64,
    /// The OCU's clock when sending, µs. Echoed in telemetry for round-trip time; never
    /// trusted for freshness.
    pub sent_at_us: u64,
    /// Selected mode.
    pub mode: Mode,
    /// Stick x in [-1, 1] (right positive).
    pub stick_x: f32,
    /// Stick y in [-1, 1] (up/forward positive).
    pub stick_y: f32,
    /// Sections the mode acts on (bit i = section i, bit 0 = base).
    pub active_sections: u32,
    /// Sections the tuned sweep weights by `alpha`.
    pub tuned_sections: u32,
    /// Sections that wrap in wrap-and-pull; only bits also in `active_sections` count.
    pub wrapping_sections: u32,
    /// The section direct mode drives (0 = base).
    pub direct_section: u8,
    /// Tuning parameter of the tuned sweep, ≥ 0.
    pub alpha: f32,
    /// Operator-requested maximum curvature rate, 1/(m·s), ≥ 0 (the RCS clamps to its cap).
    pub max_curvature_rate_per_m_s: f32,
    /// Operator-requested maximum length rate, m/s, ≥ 0 (the RCS clamps to its cap).
    pub max_length_rate_m_s: f32,
    /// Enable (deadman), e-stop, re-arm.
    pub flags: CommandFlags,
}

impl Command {
    /// Wrapping sections that are active: `wrapping_sections & active_sections`.
    #[must_use]
    pub const fn effective_wrapping_sections(&self) -> u32 {
        self.wrapping_sections & self.active_sections
    }

    /// Pulling sections: `active_sections & !wrapping_sections`.
    #[must_use]
    pub const fn pulling_sections(&self) -> u32 {
        self.active_sections & !self.wrapping_sections
    }

    /// Check every field against its documented range (what the receiver checks after
    /// the tag).
    pub fn validate(&self) -> Result<(), RejectReason> {
        check::sequence(self.sequence)?;
        check::unit_interval_signed(self.stick_x)?;
        check::unit_interval_signed(self.stick_y)?;
        check::section_mask(self.active_sections)?;
        check::section_mask(self.tuned_sections)?;
        check::section_mask(self.wrapping_sections)?;
        check::section_index(self.direct_section)?;
        check::non_negative(self.alpha)?;
        check::non_negative(self.max_curvature_rate_per_m_s)?;
        check::non_negative(self.max_length_rate_m_s)?;
        Ok(())
    }

    /// Validate, sign and write into `out`; returns the length ([`COMMAND_LEN`]).
    pub fn emit(&self, auth: &Authenticator, out: &mut [u8]) -> Result<usize, EmitError> {
        self.validate().map_err(EmitError::InvalidField)?;
        wire::seal(out, COMMAND_LEN, MessageType::Command, auth, |w| {
            w.bytes(&self.session.0);
            w.u64(self.sequence);
            w.u64(self.sent_at_us);
            w.u8(self.mode.code());
            w.u8(self.flags.bits());
            w.u8(self.direct_section);
            w.f32(self.stick_x);
            w.f32(self.stick_y);
            w.u32(self.active_sections);
            w.u32(self.tuned_sections);
            w.u32(self.wrapping_sections);
            w.f32(self.alpha);
            w.f32(self.max_curvature_rate_per_m_s);
            w.f32(self.max_length_rate_m_s);
        })
    }

    /// Check length, header and tag, then decode and validate every field. Does not check
    /// session or sequence: that is [`crate::session::CommandAcceptor`]'s job.
    pub fn parse(datagram: &[u8], auth: &Authenticator) -> Result<Self, RejectReason> {
        let r = wire::open(datagram, MessageType::Command, |_| Some(COMMAND_LEN), auth)?;
        Self::decode_body(r)
    }

    fn decode_body(mut r: Reader<'_>) -> Result<Self, RejectReason> {
        let session = SessionId(r.array()?);
        let sequence = check::sequence(r.u64()?)?;
        let sent_at_us = r.u64()?;
        let mode = Mode::from_code(r.u8()?)?;
        let flags = CommandFlags::from_bits(r.u8()?)?;
        let direct_section = r.u8()?;
        let cmd = Self {
            session,
            sequence,
            sent_at_us,
            mode,
            flags,
            direct_section,
            stick_x: r.f32()?,
            stick_y: r.f32()?,
            active_sections: r.u32()?,
            tuned_sections: r.u32()?,
            wrapping_sections: r.u32()?,
            alpha: r.f32()?,
            max_curvature_rate_per_m_s: r.f32()?,
            max_length_rate_m_s: r.f32()?,
        };
        cmd.validate()?;
        Ok(cmd)
    }
}
