//! Byte layout shared by every datagram: header, field codecs, lengths.
//!
//! Every datagram is `header ‖ body ‖ tag`:
//!
//! | offset | size | field | value |
//! |---|---|---|---|
//! | 0 | 4 | magic | ASCII `OCTL` (`4f 43 54 4c`) |
//! | 4 | 1 | version | [`VERSION`] (4) |
//! | 5 | 1 | message type | [`MessageType`] code |
//! | 6 | … | body | per message type, little-endian |
//! | len−16 | 16 | tag | first 16 bytes of HMAC-SHA256(key, bytes `0..len−16`) |
//!
//! All integers are little-endian, floats are IEEE-754 binary32 little-endian. No padding.
//! The receive order of checks is implemented by [`check_header`] (length, magic, version,
//! type) followed by the per-message exact length check and the tag
//! ([`crate::auth::Authenticator::verify`]). The cursors here ([`Reader`] and the internal writer) return
//! errors instead of panicking when they run past the end, so no accessor can panic on any
//! input even if a length constant were wrong.

use crate::error::RejectReason;

/// The four magic bytes every datagram starts with (`OCTL`).
pub const MAGIC: [u8; 4] = *b"OCTL";
/// The protocol version this crate speaks.
pub const VERSION: u8 = 4;
/// Header length: magic, version, message type.
pub const HEADER_LEN: usize = 6;
pub use crate::auth::TAG_LEN;
/// The most sections any message describes (mask bits 0..16, section indices 0..16).
pub const MAX_SECTIONS: usize = 16;
/// Bytes of one section record in telemetry.
pub const SECTION_RECORD_LEN: usize = 44;
/// The most discs telemetry reports contact with (the RCS's arm-file limit).
pub const MAX_DISCS: usize = 8;
/// Bytes of one disc (contact) record in telemetry.
pub const DISC_RECORD_LEN: usize = 28;

/// Length of a `Hello` datagram.
pub const HELLO_LEN: usize = HEADER_LEN + 16 + 8 + TAG_LEN;
/// Length of a `Welcome` datagram.
pub const WELCOME_LEN: usize = HEADER_LEN + 16 + 16 + 1 + TAG_LEN;
/// Length of a `Command` datagram.
pub const COMMAND_LEN: usize = HEADER_LEN + 67 + TAG_LEN;
/// Offset of the section count byte in a `Telemetry` datagram.
pub const TELEMETRY_SECTION_COUNT_OFFSET: usize = 239;
/// Offset of the disc count byte in a `Telemetry` datagram (right after the section count).
pub const TELEMETRY_DISC_COUNT_OFFSET: usize = TELEMETRY_SECTION_COUNT_OFFSET + 1;
/// Length of the fixed part of a `Telemetry` datagram (everything but section and disc
/// records).
pub const TELEMETRY_FIXED_LEN: usize = TELEMETRY_DISC_COUNT_OFFSET + 1 + TAG_LEN;
/// Length of a `Telemetry` datagram carrying `section_count` sections and `disc_count`
/// disc records.
#[must_use]
pub const fn telemetry_len(section_count: usize, disc_count: usize) -> usize {
    TELEMETRY_FIXED_LEN + SECTION_RECORD_LEN * section_count + DISC_RECORD_LEN * disc_count
}
/// The longest datagram of this protocol version (telemetry with 16 sections and 8 discs):
/// a receive buffer of this size never truncates a valid datagram.
pub const MAX_DATAGRAM_LEN: usize = telemetry_len(MAX_SECTIONS, MAX_DISCS);
/// The shortest datagram that can pass the header check.
pub const MIN_DATAGRAM_LEN: usize = HEADER_LEN + TAG_LEN;

/// Message type codes (byte 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MessageType {
    /// OCU → RCS: open a session.
    Hello = 1,
    /// RCS → OCU: the session id for that hello.
    Welcome = 2,
    /// OCU → RCS: one operator command.
    Command = 3,
    /// RCS → OCU: the robot's state.
    Telemetry = 4,
}

impl MessageType {
    /// Decode a type code.
    pub const fn from_code(code: u8) -> Result<Self, RejectReason> {
        match code {
            1 => Ok(MessageType::Hello),
            2 => Ok(MessageType::Welcome),
            3 => Ok(MessageType::Command),
            4 => Ok(MessageType::Telemetry),
            _ => Err(RejectReason::UnknownMessageType),
        }
    }

    /// The wire code.
    #[must_use]
    pub const fn code(self) -> u8 {
        self as u8
    }
}

/// Check length ≥ header + tag, magic, version and type, in that order, and return the
/// type. Does not verify the tag: use it to dispatch, then parse with the type's parser.
pub fn check_header(datagram: &[u8]) -> Result<MessageType, RejectReason> {
    if datagram.len() < MIN_DATAGRAM_LEN {
        return Err(RejectReason::BadLength);
    }
    let mut r = Reader::new(datagram);
    if r.array::<4>()? != MAGIC {
        return Err(RejectReason::BadMagic);
    }
    if r.u8()? != VERSION {
        return Err(RejectReason::UnsupportedVersion);
    }
    MessageType::from_code(r.u8()?)
}

/// Write the header for `ty` at the start of `out` (which must hold `HEADER_LEN` bytes).
pub(crate) fn write_header(w: &mut Writer<'_>, ty: MessageType) {
    w.bytes(&MAGIC);
    w.u8(VERSION);
    w.u8(ty.code());
}

/// A bounds-checked little-endian reader. Running past the end yields
/// [`RejectReason::BadLength`], never a panic.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// Read from the start of `buf`.
    #[must_use]
    pub const fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    /// Read from `offset` on.
    #[must_use]
    pub const fn at(buf: &'a [u8], offset: usize) -> Self {
        Self { buf, pos: offset }
    }

    /// The next `N` bytes.
    pub fn array<const N: usize>(&mut self) -> Result<[u8; N], RejectReason> {
        let end = self.pos.checked_add(N).ok_or(RejectReason::BadLength)?;
        let slice = self.buf.get(self.pos..end).ok_or(RejectReason::BadLength)?;
        let mut out = [0u8; N];
        out.copy_from_slice(slice);
        self.pos = end;
        Ok(out)
    }

    /// One byte.
    pub fn u8(&mut self) -> Result<u8, RejectReason> {
        Ok(self.array::<1>()?[0])
    }

    /// A little-endian u32.
    pub fn u32(&mut self) -> Result<u32, RejectReason> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    /// A little-endian u64.
    pub fn u64(&mut self) -> Result<u64, RejectReason> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    /// A little-endian IEEE-754 binary32 (any bit pattern, including NaN).
    pub fn f32(&mut self) -> Result<f32, RejectReason> {
        Ok(f32::from_le_bytes(self.array()?))
    }

    /// Current offset.
    #[must_use]
    pub const fn position(&self) -> usize {
        self.pos
    }
}

/// A little-endian writer over a buffer whose length the caller already checked. Writes
/// past the end are dropped and remembered ([`Writer::overflowed`]) instead of panicking.
#[derive(Debug)]
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
    overflow: bool,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(buf: &'a mut [u8]) -> Self {
        Self {
            buf,
            pos: 0,
            overflow: false,
        }
    }

    pub(crate) fn bytes(&mut self, data: &[u8]) {
        let end = self.pos.saturating_add(data.len());
        match self.buf.get_mut(self.pos..end) {
            Some(dst) => dst.copy_from_slice(data),
            None => self.overflow = true,
        }
        self.pos = end;
    }

    pub(crate) fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }

    pub(crate) fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }

    pub(crate) fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }

    pub(crate) fn f32(&mut self, v: f32) {
        self.bytes(&v.to_le_bytes());
    }

    pub(crate) const fn position(&self) -> usize {
        self.pos
    }

    pub(crate) const fn overflowed(&self) -> bool {
        self.overflow
    }
}

/// Validation helpers shared by the message codecs.
pub(crate) mod check {
    use super::MAX_SECTIONS;
    use crate::error::RejectReason;

    /// All bits at or above `MAX_SECTIONS`.
    const MASK_HIGH_BITS: u32 = !((1u32 << MAX_SECTIONS) - 1);

    pub(crate) fn finite(v: f32) -> Result<f32, RejectReason> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(RejectReason::NonFinite)
        }
    }

    pub(crate) fn unit_interval_signed(v: f32) -> Result<f32, RejectReason> {
        let v = finite(v)?;
        if (-1.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    pub(crate) fn non_negative(v: f32) -> Result<f32, RejectReason> {
        let v = finite(v)?;
        // `-0.0 >= 0.0` holds, so negative zero is accepted as zero.
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    pub(crate) fn section_mask(m: u32) -> Result<u32, RejectReason> {
        if m & MASK_HIGH_BITS == 0 {
            Ok(m)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    /// A section mask of an arm of `n` sections: no bit at or beyond `n` (nor 16..31).
    pub(crate) fn section_mask_of(m: u32, n: u8) -> Result<u32, RejectReason> {
        let allowed = (1u32 << u32::from(n).min(MAX_SECTIONS as u32)) - 1;
        if m & !allowed == 0 {
            Ok(m)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    /// An actuator mask of an arm of `n` sections (bit `3·i + j`): no bit at or beyond
    /// `3·n`, else `ReservedBits`.
    pub(crate) fn actuator_mask_of(m: u64, n: u8) -> Result<u64, RejectReason> {
        let bits = 3 * u32::from(n).min(MAX_SECTIONS as u32);
        let allowed = (1u64 << bits) - 1;
        if m & !allowed == 0 {
            Ok(m)
        } else {
            Err(RejectReason::ReservedBits)
        }
    }

    /// A command sequence number: 1 or more (0 would read as "nothing applied yet" in
    /// telemetry's `last_applied_command`).
    pub(crate) fn sequence(s: u64) -> Result<u64, RejectReason> {
        if s >= 1 {
            Ok(s)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    pub(crate) fn section_index(i: u8) -> Result<u8, RejectReason> {
        if usize::from(i) < MAX_SECTIONS {
            Ok(i)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    pub(crate) fn section_count(n: u8) -> Result<u8, RejectReason> {
        if (1..=MAX_SECTIONS).contains(&usize::from(n)) {
            Ok(n)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    pub(crate) fn disc_count(n: u8) -> Result<u8, RejectReason> {
        if usize::from(n) <= super::MAX_DISCS {
            Ok(n)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }

    pub(crate) fn positive(v: f32) -> Result<f32, RejectReason> {
        if finite(v)? > 0.0 {
            Ok(v)
        } else {
            Err(RejectReason::OutOfRange)
        }
    }
}

/// Run the receive checks up to and including the tag for a datagram that must be of type
/// `ty` and exactly `expected_len(datagram)` bytes long; return a reader positioned at the
/// body. `expected_len` may look at the (not yet authenticated) bytes, e.g. telemetry's
/// section count; it returns `None` when no valid length exists.
pub(crate) fn open<'a>(
    datagram: &'a [u8],
    ty: MessageType,
    expected_len: impl FnOnce(&[u8]) -> Option<usize>,
    auth: &crate::auth::Authenticator,
) -> Result<Reader<'a>, RejectReason> {
    let got = check_header(datagram)?;
    if got != ty {
        return Err(RejectReason::UnexpectedMessageType);
    }
    if expected_len(datagram) != Some(datagram.len()) {
        return Err(RejectReason::BadLength);
    }
    auth.verify(datagram)?;
    Ok(Reader::at(datagram, HEADER_LEN))
}

/// Check that `out` can hold `len` bytes, then let `body` write header and body into it
/// and sign it. Returns `len`.
pub(crate) fn seal(
    out: &mut [u8],
    len: usize,
    ty: MessageType,
    auth: &crate::auth::Authenticator,
    body: impl FnOnce(&mut Writer<'_>),
) -> Result<usize, crate::error::EmitError> {
    let Some(dst) = out.get_mut(..len) else {
        return Err(crate::error::EmitError::BufferTooSmall { needed: len });
    };
    let mut w = Writer::new(dst);
    write_header(&mut w, ty);
    body(&mut w);
    debug_assert_eq!(w.position() + TAG_LEN, len, "layout constant out of date");
    if w.overflowed() || w.position() + TAG_LEN != len {
        // A layout bug, not an input problem; never sign a malformed datagram.
        return Err(crate::error::EmitError::BufferTooSmall { needed: len });
    }
    auth.sign_in_place(dst);
    Ok(len)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_match_the_spec_tables() {
        assert_eq!(HELLO_LEN, 46);
        assert_eq!(WELCOME_LEN, 55);
        assert_eq!(COMMAND_LEN, 89);
        assert_eq!(TELEMETRY_FIXED_LEN, 257);
        assert_eq!(telemetry_len(3, 0), 389);
        assert_eq!(telemetry_len(3, 2), 445);
        assert_eq!(MAX_DATAGRAM_LEN, 1185);
    }

    #[test]
    fn reader_reports_short_input_instead_of_panicking() {
        let mut r = Reader::new(&[1, 2, 3]);
        assert_eq!(r.u32(), Err(RejectReason::BadLength));
        let mut r = Reader::at(&[1, 2, 3], usize::MAX);
        assert_eq!(r.u8(), Err(RejectReason::BadLength));
    }

    #[test]
    fn writer_flags_overflow() {
        let mut buf = [0u8; 3];
        let mut w = Writer::new(&mut buf);
        w.u32(7);
        assert!(w.overflowed());
    }

    #[test]
    fn header_checks_run_in_order() {
        let mut d = [0u8; MIN_DATAGRAM_LEN];
        assert_eq!(check_header(&d[..5]), Err(RejectReason::BadLength));
        assert_eq!(check_header(&d), Err(RejectReason::BadMagic));
        d[..4].copy_from_slice(&MAGIC);
        assert_eq!(check_header(&d), Err(RejectReason::UnsupportedVersion));
        d[4] = VERSION;
        assert_eq!(check_header(&d), Err(RejectReason::UnknownMessageType));
        d[5] = 3;
        assert_eq!(check_header(&d), Ok(MessageType::Command));
    }
}
