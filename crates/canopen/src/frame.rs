//! A classic CAN data frame: 11-bit identifier, 0..=8 data bytes. CANopen's pre-defined
//! connection set uses only standard identifiers and no remote frames.

/// A classic CAN data frame with a standard (11-bit) identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Frame {
    id: u16,
    len: u8,
    data: [u8; 8],
}

impl Frame {
    /// Largest standard identifier.
    pub const MAX_ID: u16 = 0x7FF;

    /// A frame, or `None` if `id > 0x7FF` or `data` is longer than 8 bytes.
    #[must_use]
    pub fn new(id: u16, data: &[u8]) -> Option<Self> {
        if id > Self::MAX_ID || data.len() > 8 {
            return None;
        }
        let mut d = [0u8; 8];
        d[..data.len()].copy_from_slice(data);
        Some(Self {
            id,
            len: data.len() as u8,
            data: d,
        })
    }

    /// A frame from parts that are valid by construction (`id <= 0x7FF`, `len <= 8`).
    pub(crate) const fn from_parts(id: u16, len: u8, data: [u8; 8]) -> Self {
        Self {
            id: id & Self::MAX_ID,
            len: if len > 8 { 8 } else { len },
            data,
        }
    }

    /// The 11-bit identifier (COB-ID).
    #[must_use]
    pub const fn id(&self) -> u16 {
        self.id
    }

    /// The data bytes (`len()` of them).
    #[must_use]
    pub fn data(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }

    /// Number of data bytes (the DLC).
    #[must_use]
    pub const fn len(&self) -> usize {
        self.len as usize
    }

    /// `true` if the frame has no data bytes.
    #[must_use]
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits() {
        assert!(Frame::new(0x800, &[]).is_none());
        assert!(Frame::new(0x7FF, &[0; 9]).is_none());
        let f = Frame::new(0x7FF, &[1, 2, 3]).expect("valid");
        assert_eq!((f.id(), f.data(), f.len()), (0x7FF, &[1, 2, 3][..], 3));
    }
}
