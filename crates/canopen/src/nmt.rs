//! Network management (CiA 301 §7.2.8): the manager's commands and the states a node
//! reports in its heartbeat.
//!
//! NMT command: COB-ID 0x000, 2 bytes: command specifier, node id (0 = all nodes).
//! Heartbeat: COB-ID 0x700 + node, 1 byte: the node's state; the boot-up message is a
//! heartbeat with state 0x00, sent once when the node enters pre-operational after a
//! reset. PDOs flow only in operational.

use core::fmt;

/// An NMT command specifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtCommand {
    /// 0x01: start remote node (→ operational).
    Start,
    /// 0x02: stop remote node (→ stopped).
    Stop,
    /// 0x80: enter pre-operational.
    EnterPreOperational,
    /// 0x81: reset node (application and communication).
    ResetNode,
    /// 0x82: reset communication.
    ResetCommunication,
}

impl NmtCommand {
    /// The command specifier byte.
    #[must_use]
    pub const fn code(self) -> u8 {
        match self {
            Self::Start => 0x01,
            Self::Stop => 0x02,
            Self::EnterPreOperational => 0x80,
            Self::ResetNode => 0x81,
            Self::ResetCommunication => 0x82,
        }
    }

    /// The command of a specifier byte.
    #[must_use]
    pub const fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0x01 => Self::Start,
            0x02 => Self::Stop,
            0x80 => Self::EnterPreOperational,
            0x81 => Self::ResetNode,
            0x82 => Self::ResetCommunication,
            _ => return None,
        })
    }
}

/// The NMT state of a node as its heartbeat reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtState {
    /// 0x00: boot-up (sent once after a reset).
    BootUp,
    /// 0x04: stopped.
    Stopped,
    /// 0x05: operational (PDOs flow).
    Operational,
    /// 0x7F: pre-operational (SDO and NMT only).
    PreOperational,
}

impl NmtState {
    /// The heartbeat byte.
    #[must_use]
    pub const fn code(self) -> u8 {
        match self {
            Self::BootUp => 0x00,
            Self::Stopped => 0x04,
            Self::Operational => 0x05,
            Self::PreOperational => 0x7F,
        }
    }

    /// The state of a heartbeat byte (bit 7, the node-guarding toggle bit, is ignored).
    #[must_use]
    pub const fn from_code(c: u8) -> Option<Self> {
        Some(match c & 0x7F {
            0x00 => Self::BootUp,
            0x04 => Self::Stopped,
            0x05 => Self::Operational,
            0x7F => Self::PreOperational,
            _ => return None,
        })
    }
}

impl fmt::Display for NmtState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BootUp => "boot-up",
            Self::Stopped => "stopped",
            Self::Operational => "operational",
            Self::PreOperational => "pre-operational",
        })
    }
}
