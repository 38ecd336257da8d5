//! Expedited SDO transfers (CiA 301 §7.2.4.3), at most 4 data bytes, which is all the
//! octarm manager needs at start-up (identity check, heartbeat times).
//!
//! Every SDO frame is 8 bytes: command specifier, index (u16 little-endian), sub-index,
//! 4 data bytes.
//!
//! | client → server (0x600 + node) | byte 0 |
//! |---|---|
//! | upload (read) request | 0x40 |
//! | expedited download (write) of 1 / 2 / 3 / 4 bytes | 0x2F / 0x2B / 0x27 / 0x23 |
//!
//! | server → client (0x580 + node) | byte 0 |
//! |---|---|
//! | expedited upload response of 1 / 2 / 3 / 4 bytes | 0x4F / 0x4B / 0x47 / 0x43 |
//! | download response | 0x60 |
//! | abort (bytes 4..8 = abort code, u32 LE) | 0x80 |

/// A request from the SDO client.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SdoRequest {
    /// Read `index:sub`.
    Upload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Write `len` (1..=4) bytes of `data` to `index:sub`.
    Download {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// The value, little-endian, `len` bytes used.
        data: [u8; 4],
        /// Number of bytes, 1..=4.
        len: u8,
    },
}

/// A response of the SDO server.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SdoResponse {
    /// The value of `index:sub`, `len` (1..=4) bytes (or 4 when the size was not indicated).
    Upload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value, little-endian.
        data: [u8; 4],
        /// Number of valid bytes.
        len: u8,
    },
    /// The download to `index:sub` succeeded.
    DownloadOk {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// The transfer was aborted with `code`.
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// SDO abort code, see [`abort_code_text`].
        code: u32,
    },
}

impl SdoRequest {
    /// A download of a u8 / u16 / u32 value.
    #[must_use]
    pub const fn download_u32(index: u16, sub: u8, value: u32, len: u8) -> Self {
        Self::Download {
            index,
            sub,
            data: value.to_le_bytes(),
            len,
        }
    }

    /// Object index and sub-index addressed.
    #[must_use]
    pub const fn address(&self) -> (u16, u8) {
        match *self {
            Self::Upload { index, sub } | Self::Download { index, sub, .. } => (index, sub),
        }
    }

    pub(crate) fn encode(&self) -> [u8; 8] {
        let (index, sub) = self.address();
        let mut b = [0u8; 8];
        b[1..3].copy_from_slice(&index.to_le_bytes());
        b[3] = sub;
        match *self {
            Self::Upload { .. } => b[0] = 0x40,
            Self::Download { data, len, .. } => {
                let len = len.clamp(1, 4);
                b[0] = 0x23 | ((4 - len) << 2);
                b[4..4 + len as usize].copy_from_slice(&data[..len as usize]);
            }
        }
        b
    }

    pub(crate) fn decode(b: &[u8]) -> Option<Self> {
        if b.len() != 8 {
            return None;
        }
        let index = u16::from_le_bytes([b[1], b[2]]);
        let sub = b[3];
        let cs = b[0];
        if cs == 0x40 {
            return Some(Self::Upload { index, sub });
        }
        // ccs = 1 (download initiate), e = 1 (expedited); s = size indicated or not.
        if cs & 0xE0 == 0x20 && cs & 0x02 != 0 {
            let len = if cs & 0x01 != 0 {
                4 - ((cs >> 2) & 0x03)
            } else {
                4
            };
            let mut data = [0u8; 4];
            data[..len as usize].copy_from_slice(&b[4..4 + len as usize]);
            return Some(Self::Download {
                index,
                sub,
                data,
                len,
            });
        }
        None
    }
}

impl SdoResponse {
    /// An upload response with a little-endian value of `len` bytes.
    #[must_use]
    pub const fn upload_u32(index: u16, sub: u8, value: u32, len: u8) -> Self {
        Self::Upload {
            index,
            sub,
            data: value.to_le_bytes(),
            len,
        }
    }

    /// Object index and sub-index answered.
    #[must_use]
    pub const fn address(&self) -> (u16, u8) {
        match *self {
            Self::Upload { index, sub, .. }
            | Self::DownloadOk { index, sub }
            | Self::Abort { index, sub, .. } => (index, sub),
        }
    }

    /// The uploaded value as a u32 (unused high bytes zero), if this is an upload.
    #[must_use]
    pub fn value_u32(&self) -> Option<u32> {
        match *self {
            Self::Upload { data, len, .. } => {
                let mut v = [0u8; 4];
                v[..len as usize].copy_from_slice(&data[..len as usize]);
                Some(u32::from_le_bytes(v))
            }
            _ => None,
        }
    }

    pub(crate) fn encode(&self) -> [u8; 8] {
        let (index, sub) = self.address();
        let mut b = [0u8; 8];
        b[1..3].copy_from_slice(&index.to_le_bytes());
        b[3] = sub;
        match *self {
            Self::Upload { data, len, .. } => {
                let len = len.clamp(1, 4);
                b[0] = 0x43 | ((4 - len) << 2);
                b[4..4 + len as usize].copy_from_slice(&data[..len as usize]);
            }
            Self::DownloadOk { .. } => b[0] = 0x60,
            Self::Abort { code, .. } => {
                b[0] = 0x80;
                b[4..8].copy_from_slice(&code.to_le_bytes());
            }
        }
        b
    }

    pub(crate) fn decode(b: &[u8]) -> Option<Self> {
        if b.len() != 8 {
            return None;
        }
        let index = u16::from_le_bytes([b[1], b[2]]);
        let sub = b[3];
        let cs = b[0];
        if cs == 0x60 {
            return Some(Self::DownloadOk { index, sub });
        }
        if cs == 0x80 {
            let code = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
            return Some(Self::Abort { index, sub, code });
        }
        // scs = 2 (upload initiate), e = 1.
        if cs & 0xE0 == 0x40 && cs & 0x02 != 0 {
            let len = if cs & 0x01 != 0 {
                4 - ((cs >> 2) & 0x03)
            } else {
                4
            };
            let mut data = [0u8; 4];
            data[..len as usize].copy_from_slice(&b[4..4 + len as usize]);
            return Some(Self::Upload {
                index,
                sub,
                data,
                len,
            });
        }
        None
    }
}

/// SDO abort codes used by the octarm node and manager.
pub mod abort {
    /// SDO protocol timed out.
    pub const TIMEOUT: u32 = 0x0504_0000;
    /// Client/server command specifier not valid or unknown.
    pub const BAD_COMMAND: u32 = 0x0504_0001;
    /// Attempt to write a read-only object.
    pub const READ_ONLY: u32 = 0x0601_0002;
    /// Object does not exist in the object dictionary.
    pub const NO_OBJECT: u32 = 0x0602_0000;
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH: u32 = 0x0607_0010;
    /// Sub-index does not exist.
    pub const NO_SUB: u32 = 0x0609_0011;
    /// Invalid value for parameter (download only).
    pub const BAD_VALUE: u32 = 0x0609_0030;
    /// Data cannot be transferred because of the present device state.
    pub const DEVICE_STATE: u32 = 0x0800_0022;
}

/// The SDO abort code in words (CiA 301 table 22).
#[must_use]
pub fn abort_code_text(code: u32) -> &'static str {
    match code {
        0x0503_0000 => "toggle bit not alternated",
        0x0504_0000 => "SDO protocol timed out",
        0x0504_0001 => "command specifier not valid or unknown",
        0x0504_0005 => "out of memory",
        0x0601_0000 => "unsupported access to an object",
        0x0601_0001 => "attempt to read a write only object",
        0x0601_0002 => "attempt to write a read only object",
        0x0602_0000 => "object does not exist in the object dictionary",
        0x0604_0041 => "object cannot be mapped to the PDO",
        0x0604_0042 => "the number and length of the objects to be mapped would exceed PDO length",
        0x0607_0010 => "data type does not match, length of service parameter does not match",
        0x0609_0011 => "sub-index does not exist",
        0x0609_0030 => "invalid value for parameter",
        0x0609_0031 => "value of parameter written too high",
        0x0609_0032 => "value of parameter written too low",
        0x0800_0000 => "general error",
        0x0800_0020 => "data cannot be transferred or stored to the application",
        0x0800_0022 => "data cannot be transferred because of the present device state",
        _ => "unknown abort code",
    }
}
