//! What the manager and a node agree on before power-up: the PDO mappings (1600h/1A00h),
//! the node's identity (1018h) and device type (1000h). The mappings are fixed at build
//! time (the manager reads them back by SDO, it does not write them).

use canopen::od;
use canopen::pdo::{self, MapEntry};

/// A PDO mapping of up to 8 entries, inline (`len == 0`: the PDO is not used).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PdoMap {
    entries: [MapEntry; 8],
    len: u8,
}

impl PdoMap {
    /// The unused PDO.
    pub const EMPTY: Self = Self {
        entries: [MapEntry::new(0, 0, 0); 8],
        len: 0,
    };

    /// A mapping of `entries` (at most 8; more are cut off).
    #[must_use]
    pub fn new(entries: &[MapEntry]) -> Self {
        let mut m = Self::EMPTY;
        for (d, s) in m.entries.iter_mut().zip(entries) {
            *d = *s;
        }
        m.len = entries.len().min(8) as u8;
        m
    }

    /// A mapping from 1600h/1A00h-style raw entries (`index << 16 | sub << 8 | bits`).
    #[must_use]
    pub fn from_raw(raw: &[u32]) -> Self {
        let mut m = Self::EMPTY;
        for (d, &s) in m.entries.iter_mut().zip(raw) {
            *d = MapEntry::from_u32(s);
        }
        m.len = raw.len().min(8) as u8;
        m
    }

    /// The entries.
    #[must_use]
    pub fn entries(&self) -> &[MapEntry] {
        &self.entries[..self.len as usize]
    }

    /// Data bytes of the PDO (0 = unused).
    #[must_use]
    pub fn byte_len(&self) -> u8 {
        pdo::mapped_len(self.entries()).unwrap_or(0) as u8
    }
}

/// The default mappings: RPDO1 = 6411h sub 1..3, TPDO1 = 6401h sub 1..3 (pressures),
/// TPDO2 = 6401h sub 4..6 (lengths), all 16-bit.
pub const DEFAULT_RPDO1: [u32; 3] = [0x6411_0110, 0x6411_0210, 0x6411_0310];
/// Default TPDO1 mapping (pressures of actuators 1..3).
pub const DEFAULT_TPDO1: [u32; 3] = [0x6401_0110, 0x6401_0210, 0x6401_0310];
/// Default TPDO2 mapping (lengths of actuators 1..3).
pub const DEFAULT_TPDO2: [u32; 3] = [0x6401_0410, 0x6401_0510, 0x6401_0610];

/// 1018h of a node. The emulator's vendor id is not a CiA-assigned one ("OCT" in ASCII).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// 1018h sub 1.
    pub vendor_id: u32,
    /// 1018h sub 2.
    pub product_code: u32,
    /// 1018h sub 3.
    pub revision: u32,
    /// 1018h sub 4.
    pub serial: u32,
}

impl Identity {
    /// The identity of the octarm emulated valve node.
    pub const EMULATOR: Self = Self {
        vendor_id: 0x0054_434F,
        product_code: 0x0000_0401,
        revision: 0x0001_0000,
        serial: 0,
    };
}

/// 1000h of the node: profile 401, analog inputs (bit 18) and outputs (bit 19).
pub const DEVICE_TYPE: u32 = 0x000C_0000 | od::PROFILE_401;

/// A node's fixed configuration: its identity and PDO mappings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeConfig {
    /// 1018h.
    pub identity: Identity,
    /// RPDO1..2 mappings (1600h, 1601h; manager → node).
    pub rpdo: [PdoMap; 2],
    /// TPDO1..3 mappings (1A00h..1A02h; node → manager).
    pub tpdo: [PdoMap; 3],
}

impl Default for NodeConfig {
    /// The emulator's identity and the default mappings.
    fn default() -> Self {
        Self {
            identity: Identity::EMULATOR,
            rpdo: [PdoMap::from_raw(&DEFAULT_RPDO1), PdoMap::EMPTY],
            tpdo: [
                PdoMap::from_raw(&DEFAULT_TPDO1),
                PdoMap::from_raw(&DEFAULT_TPDO2),
                PdoMap::EMPTY,
            ],
        }
    }
}
