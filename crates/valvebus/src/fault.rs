//! What can go wrong on the bus, as values: [`BusFault`] (what the manager reports each
//! tick; the RCS maps it one to one onto its plant faults), [`BusEvent`] (what a bus
//! error means, as the bus's classifier tells it) and [`StartupError`] (why start-up
//! failed, in words).

use core::fmt;

use embedded_can::ErrorKind;

/// A fault of the bus or of one of its nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BusFault {
    /// Lost contact (no node is to blame in particular).
    Communication,
    /// A slice of the wrong length was passed (valve commands or readings).
    SliceLength,
    /// A node sent no heartbeat within its timeout.
    NodeSilent {
        /// Node id.
        node: u8,
    },
    /// A node sent no sensor PDO within its timeout.
    NodeSensorTimeout {
        /// Node id.
        node: u8,
    },
    /// A node's sensor PDOs did not change for `frozen_tpdo_ms`.
    NodeSensorFrozen {
        /// Node id.
        node: u8,
    },
    /// A node is not operational.
    NodeNotOperational {
        /// Node id.
        node: u8,
        /// The NMT state code of its last heartbeat (0xFF: none yet).
        state: u8,
    },
    /// A node reported an emergency that is not reset.
    NodeEmergency {
        /// Node id.
        node: u8,
        /// EMCY error code.
        code: u16,
    },
    /// The CAN controller is bus-off.
    BusOff,
    /// The CAN controller is error-passive.
    BusErrorPassive,
    /// The transmit queue is full.
    TxQueueFull,
    /// Another interface error.
    BusError,
}

impl fmt::Display for BusFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Communication => f.write_str("lost contact with valves or sensors"),
            Self::SliceLength => f.write_str("wrong number of actuators"),
            Self::NodeSilent { node } => {
                write!(f, "CAN node {node}: no heartbeat within its timeout")
            }
            Self::NodeSensorTimeout { node } => {
                write!(f, "CAN node {node}: no sensor PDO within its timeout")
            }
            Self::NodeSensorFrozen { node } => {
                write!(f, "CAN node {node}: sensor PDOs frozen (unchanged)")
            }
            Self::NodeNotOperational { node, state } => match canopen::NmtState::from_code(state) {
                Some(s) => write!(f, "CAN node {node}: not operational (heartbeat says {s})"),
                None => write!(f, "CAN node {node}: not operational (no heartbeat yet)"),
            },
            Self::NodeEmergency { node, code } => write!(
                f,
                "CAN node {node}: emergency 0x{code:04X} ({})",
                canopen::emcy_code_text(code)
            ),
            Self::BusOff => f.write_str("CAN controller bus-off"),
            Self::BusErrorPassive => f.write_str("CAN controller error-passive"),
            Self::TxQueueFull => f.write_str("CAN transmit queue full"),
            Self::BusError => f.write_str("CAN interface error"),
        }
    }
}

impl core::error::Error for BusFault {}

/// What a bus error means to the manager, as told by the bus's classifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusEvent {
    /// The controller went bus-off (it takes no part in bus traffic).
    BusOff,
    /// The controller is error-passive.
    ErrorPassive,
    /// The controller is back to error-active (restarted after bus-off).
    Active,
    /// Received frames were lost (receive overrun).
    Overrun,
    /// The transmit queue is full.
    TxQueueFull,
    /// Another error (bit, stuff, CRC, form, acknowledge, ...).
    Other,
}

/// The classifier of any embedded-can error: its [`ErrorKind`] only (which has no bus-off
/// or error-passive), so buses that know more pass their own (see `socket::classify`).
pub fn classify_kind<E: embedded_can::Error>(e: &E) -> BusEvent {
    match e.kind() {
        ErrorKind::Overrun => BusEvent::Overrun,
        _ => BusEvent::Other,
    }
}

/// Why the start-up of the bus failed, in words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartupError {
    /// A node's device type (1000h) is not CiA 401.
    WrongProfile {
        /// Node id.
        node: u8,
        /// The 1000h value read.
        device_type: u32,
    },
    /// A node's identity (1018h) differs from the configured one.
    WrongIdentity {
        /// Node id.
        node: u8,
        /// Sub-index of 1018h (1 vendor, 2 product).
        sub: u8,
        /// Expected value.
        expected: u32,
        /// Value read.
        found: u32,
    },
    /// A node aborted an SDO transfer.
    SdoAbort {
        /// Node id.
        node: u8,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Abort code.
        code: u32,
    },
    /// A node did not answer an SDO request (3 tries).
    SdoTimeout {
        /// Node id.
        node: u8,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Nodes were not operational with fresh sensor PDOs when the start-up time ran out.
    NotReady {
        /// The first node that was not ready.
        node: u8,
        /// Why, as the fault it would be.
        fault: BusFault,
    },
    /// The bus refused a frame.
    Bus(BusFault),
}

impl fmt::Display for StartupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WrongProfile { node, device_type } => write!(
                f,
                "CAN node {node}: device type 0x{device_type:08X} is profile {}, not CiA 401",
                device_type & 0xFFFF
            ),
            Self::WrongIdentity {
                node,
                sub,
                expected,
                found,
            } => write!(
                f,
                "CAN node {node}: identity 1018h sub {sub} ({}) is 0x{found:08X}, expected 0x{expected:08X}",
                if sub == 1 {
                    "vendor id"
                } else {
                    "product code"
                }
            ),
            Self::SdoAbort {
                node,
                index,
                sub,
                code,
            } => write!(
                f,
                "CAN node {node}: SDO {index:04X}h sub {sub} aborted with 0x{code:08X} ({})",
                canopen::abort_code_text(code)
            ),
            Self::SdoTimeout { node, index, sub } => write!(
                f,
                "CAN node {node}: no answer to SDO {index:04X}h sub {sub} (3 tries)"
            ),
            Self::NotReady { node, fault } => {
                write!(
                    f,
                    "CAN node {node} not ready at the end of start-up: {fault}"
                )
            }
            Self::Bus(fault) => write!(f, "bus refused a frame: {fault}"),
        }
    }
}

impl core::error::Error for StartupError {}
