//! Node ids and the COB-IDs of CiA 301's pre-defined connection set.
//!
//! | object | COB-ID |
//! |---|---|
//! | NMT | 0x000 |
//! | SYNC | 0x080 |
//! | EMCY | 0x080 + node |
//! | TPDO1..4 (node → manager) | 0x180 / 0x280 / 0x380 / 0x480 + node |
//! | RPDO1..4 (manager → node) | 0x200 / 0x300 / 0x400 / 0x500 + node |
//! | SDO response (server → client) | 0x580 + node |
//! | SDO request (client → server) | 0x600 + node |
//! | heartbeat / boot-up | 0x700 + node |

use core::fmt;

/// A CANopen node id, 1..=127.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(u8);

impl NodeId {
    /// A node id, or `None` outside 1..=127.
    #[must_use]
    pub const fn new(raw: u8) -> Option<Self> {
        if raw >= 1 && raw <= 127 {
            Some(Self(raw))
        } else {
            None
        }
    }

    /// The raw id.
    #[must_use]
    pub const fn raw(self) -> u8 {
        self.0
    }
}

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// COB-ID of NMT commands.
pub const NMT: u16 = 0x000;
/// COB-ID of SYNC (default of object 1005h).
pub const SYNC: u16 = 0x080;
/// Function code base of EMCY (+ node id).
pub const EMCY: u16 = 0x080;
/// Function code bases of TPDO1..4 (+ node id).
pub const TPDO: [u16; 4] = [0x180, 0x280, 0x380, 0x480];
/// Function code bases of RPDO1..4 (+ node id).
pub const RPDO: [u16; 4] = [0x200, 0x300, 0x400, 0x500];
/// Function code base of SDO responses, server → client (+ node id).
pub const SDO_TX: u16 = 0x580;
/// Function code base of SDO requests, client → server (+ node id).
pub const SDO_RX: u16 = 0x600;
/// Function code base of heartbeat and boot-up (+ node id).
pub const HEARTBEAT: u16 = 0x700;

/// COB-ID of TPDO `n` (1..=4) of `node`; `None` for another `n`.
#[must_use]
pub const fn tpdo_id(n: u8, node: NodeId) -> Option<u16> {
    if n >= 1 && n <= 4 {
        Some(TPDO[(n - 1) as usize] + node.0 as u16)
    } else {
        None
    }
}

/// COB-ID of RPDO `n` (1..=4) of `node`; `None` for another `n`.
#[must_use]
pub const fn rpdo_id(n: u8, node: NodeId) -> Option<u16> {
    if n >= 1 && n <= 4 {
        Some(RPDO[(n - 1) as usize] + node.0 as u16)
    } else {
        None
    }
}
