//! Process data objects (CiA 301 §7.2.2): up to 8 bytes of mapped objects, packed in the
//! order of the mapping, each little-endian. A mapping entry (sub 1..n of 1600h+ /
//! 1A00h+) is `index << 16 | sub << 8 | bit length`, e.g. `0x6401_0110` = 6401h sub 1,
//! 16 bits. This codec supports whole-byte entries of 8, 16, 24 or 32 bits (what CiA 401
//! analog and digital I/O objects use), at most 8 entries and 64 bits per PDO.

use core::fmt;

/// One mapping entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MapEntry {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub sub: u8,
    /// Length in bits (8, 16, 24 or 32).
    pub bits: u8,
}

impl MapEntry {
    /// An entry (not validated; [`pack`] and [`unpack`] check it).
    #[must_use]
    pub const fn new(index: u16, sub: u8, bits: u8) -> Self {
        Self { index, sub, bits }
    }

    /// The 32-bit value of the mapping object's sub-entry.
    #[must_use]
    pub const fn to_u32(self) -> u32 {
        (self.index as u32) << 16 | (self.sub as u32) << 8 | self.bits as u32
    }

    /// The entry of a mapping object's 32-bit value.
    #[must_use]
    pub const fn from_u32(v: u32) -> Self {
        Self {
            index: (v >> 16) as u16,
            sub: (v >> 8) as u8,
            bits: v as u8,
        }
    }
}

/// Why a PDO could not be packed or unpacked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PdoError {
    /// An entry's bit length is not 8, 16, 24 or 32.
    BitLength,
    /// The mapping has more than 8 entries or more than 64 bits.
    TooLong,
    /// The number of values differs from the number of entries.
    ValueCount,
    /// The received PDO's length differs from the mapping's.
    FrameLength,
}

impl fmt::Display for PdoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BitLength => "mapping entry is not 8, 16, 24 or 32 bits long",
            Self::TooLong => "mapping longer than 8 entries or 64 bits",
            Self::ValueCount => "number of values differs from the mapping",
            Self::FrameLength => "PDO length differs from its mapping",
        })
    }
}

impl core::error::Error for PdoError {}

/// The byte length of a mapping, or why it is not valid.
pub fn mapped_len(mapping: &[MapEntry]) -> Result<usize, PdoError> {
    if mapping.len() > 8 {
        return Err(PdoError::TooLong);
    }
    let mut bits = 0usize;
    for e in mapping {
        if !matches!(e.bits, 8 | 16 | 24 | 32) {
            return Err(PdoError::BitLength);
        }
        bits += e.bits as usize;
    }
    if bits > 64 {
        return Err(PdoError::TooLong);
    }
    Ok(bits / 8)
}

/// Packs `values` (raw, truncated to each entry's length) into a PDO's data bytes.
/// Returns the bytes and their number.
pub fn pack(mapping: &[MapEntry], values: &[u32]) -> Result<([u8; 8], usize), PdoError> {
    let len = mapped_len(mapping)?;
    if values.len() != mapping.len() {
        return Err(PdoError::ValueCount);
    }
    let mut out = [0u8; 8];
    let mut at = 0;
    for (e, v) in mapping.iter().zip(values) {
        let n = e.bits as usize / 8;
        out[at..at + n].copy_from_slice(&v.to_le_bytes()[..n]);
        at += n;
    }
    Ok((out, len))
}

/// Unpacks a PDO's `data` into `values` (raw, zero-extended; see [`sign_extend`]).
pub fn unpack(mapping: &[MapEntry], data: &[u8], values: &mut [u32]) -> Result<(), PdoError> {
    let len = mapped_len(mapping)?;
    if values.len() != mapping.len() {
        return Err(PdoError::ValueCount);
    }
    if data.len() != len {
        return Err(PdoError::FrameLength);
    }
    let mut at = 0;
    for (e, v) in mapping.iter().zip(values.iter_mut()) {
        let n = e.bits as usize / 8;
        let mut b = [0u8; 4];
        b[..n].copy_from_slice(&data[at..at + n]);
        *v = u32::from_le_bytes(b);
        at += n;
    }
    Ok(())
}

/// A raw value of `bits` bits as a signed number (two's complement).
#[must_use]
pub const fn sign_extend(raw: u32, bits: u8) -> i32 {
    if bits == 0 || bits >= 32 {
        return raw as i32;
    }
    let shift = 32 - bits as u32;
    ((raw << shift) as i32) >> shift
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_round_trip() {
        let e = MapEntry::from_u32(0x6401_0110);
        assert_eq!(e, MapEntry::new(0x6401, 1, 16));
        assert_eq!(e.to_u32(), 0x6401_0110);
    }

    #[test]
    fn pack_and_unpack() {
        let m = [
            MapEntry::new(0x6411, 1, 16),
            MapEntry::new(0x6411, 2, 16),
            MapEntry::new(0x2000, 0, 8),
            MapEntry::new(0x2001, 0, 24),
        ];
        let (b, n) = pack(&m, &[0x1234, 0xFFFF_8000, 0x1AB, 0xDEAD_BEEF]).expect("pack");
        assert_eq!(&b[..n], &[0x34, 0x12, 0x00, 0x80, 0xAB, 0xEF, 0xBE, 0xAD]);
        let mut v = [0u32; 4];
        unpack(&m, &b[..n], &mut v).expect("unpack");
        assert_eq!(v, [0x1234, 0x8000, 0xAB, 0xAD_BEEF]);
        assert_eq!(sign_extend(v[1], 16), -32768);
        assert_eq!(unpack(&m, &b[..n - 1], &mut v), Err(PdoError::FrameLength));
    }

    #[test]
    fn refusals() {
        let m = [MapEntry::new(0x6401, 1, 12)];
        assert_eq!(pack(&m, &[0]), Err(PdoError::BitLength));
        let m = [MapEntry::new(0x6401, 1, 32); 3];
        assert_eq!(mapped_len(&m), Err(PdoError::TooLong));
        let m = [MapEntry::new(0x6401, 1, 16); 2];
        assert_eq!(pack(&m, &[1]), Err(PdoError::ValueCount));
        assert_eq!(sign_extend(0xFFFF, 16), -1);
        assert_eq!(sign_extend(0x7FFF, 16), 32767);
    }
}
