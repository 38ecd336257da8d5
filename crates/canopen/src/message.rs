//! Every frame of the octarm subset of CANopen, as one enum with [`Message::parse`] and
//! [`Message::emit`]. Parsing is by COB-ID (function code + node id) and checks the data
//! length of each object; it never panics on any frame.

use core::fmt;

use crate::emcy::Emergency;
use crate::frame::Frame;
use crate::nmt::{NmtCommand, NmtState};
use crate::node::{self, NodeId};
use crate::sdo::{SdoRequest, SdoResponse};

/// One CANopen message of the subset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Message {
    /// NMT command to one node or (`None`) to all.
    Nmt {
        /// The command.
        command: NmtCommand,
        /// The addressed node; `None` = broadcast (node id 0).
        node: Option<NodeId>,
    },
    /// SYNC, with the optional counter (1..=240) of 1006h/1019h.
    Sync {
        /// The counter, if the producer sends one.
        counter: Option<u8>,
    },
    /// Emergency of `node`.
    Emcy {
        /// The producer.
        node: NodeId,
        /// The message.
        emcy: Emergency,
    },
    /// Heartbeat (or boot-up, state [`NmtState::BootUp`]) of `node`.
    Heartbeat {
        /// The producer.
        node: NodeId,
        /// Its NMT state.
        state: NmtState,
    },
    /// Transmit PDO `n` (1..=4) of `node`: node → manager.
    Tpdo {
        /// PDO number 1..=4.
        n: u8,
        /// The producer.
        node: NodeId,
        /// Data bytes (`len` used).
        data: [u8; 8],
        /// Number of data bytes.
        len: u8,
    },
    /// Receive PDO `n` (1..=4) of `node`: manager → node.
    Rpdo {
        /// PDO number 1..=4.
        n: u8,
        /// The consumer.
        node: NodeId,
        /// Data bytes (`len` used).
        data: [u8; 8],
        /// Number of data bytes.
        len: u8,
    },
    /// SDO request to the server of `node`.
    SdoRequest {
        /// The server.
        node: NodeId,
        /// The request.
        req: SdoRequest,
    },
    /// SDO response of the server of `node`.
    SdoResponse {
        /// The server.
        node: NodeId,
        /// The response.
        resp: SdoResponse,
    },
}

/// Why a frame is not a message of the subset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ParseError {
    /// The COB-ID is not one of the pre-defined connection set (or uses node id 0).
    UnknownId,
    /// The data length does not fit the object.
    Length,
    /// A command specifier or state byte that the subset does not know.
    UnknownCode,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::UnknownId => "identifier is not in the pre-defined connection set",
            Self::Length => "data length does not fit the object",
            Self::UnknownCode => "unknown command specifier or state",
        })
    }
}

impl core::error::Error for ParseError {}

impl Message {
    /// A PDO message from packed bytes (see [`crate::pdo::pack`]).
    #[must_use]
    pub fn tpdo(n: u8, node: NodeId, bytes: &[u8]) -> Self {
        let (data, len) = copy8(bytes);
        Self::Tpdo { n, node, data, len }
    }

    /// An RPDO message from packed bytes.
    #[must_use]
    pub fn rpdo(n: u8, node: NodeId, bytes: &[u8]) -> Self {
        let (data, len) = copy8(bytes);
        Self::Rpdo { n, node, data, len }
    }

    /// Parses a frame.
    pub fn parse(f: &Frame) -> Result<Self, ParseError> {
        let id = f.id();
        let d = f.data();
        if id == node::NMT {
            if d.len() != 2 {
                return Err(ParseError::Length);
            }
            let command = NmtCommand::from_code(d[0]).ok_or(ParseError::UnknownCode)?;
            let node = match d[1] {
                0 => None,
                n => Some(NodeId::new(n).ok_or(ParseError::UnknownCode)?),
            };
            return Ok(Self::Nmt { command, node });
        }
        if id == node::SYNC {
            return match d {
                [] => Ok(Self::Sync { counter: None }),
                [c] => Ok(Self::Sync { counter: Some(*c) }),
                _ => Err(ParseError::Length),
            };
        }
        let function = id & 0x780;
        let node = NodeId::new((id & 0x7F) as u8).ok_or(ParseError::UnknownId)?;
        match function {
            node::EMCY => {
                if d.len() != 8 {
                    return Err(ParseError::Length);
                }
                let mut vendor = [0u8; 5];
                vendor.copy_from_slice(&d[3..8]);
                Ok(Self::Emcy {
                    node,
                    emcy: Emergency {
                        code: u16::from_le_bytes([d[0], d[1]]),
                        register: d[2],
                        vendor,
                    },
                })
            }
            node::HEARTBEAT => {
                if d.len() != 1 {
                    return Err(ParseError::Length);
                }
                let state = NmtState::from_code(d[0]).ok_or(ParseError::UnknownCode)?;
                Ok(Self::Heartbeat { node, state })
            }
            node::SDO_TX => {
                let resp = SdoResponse::decode(d).ok_or(if d.len() == 8 {
                    ParseError::UnknownCode
                } else {
                    ParseError::Length
                })?;
                Ok(Self::SdoResponse { node, resp })
            }
            node::SDO_RX => {
                let req = SdoRequest::decode(d).ok_or(if d.len() == 8 {
                    ParseError::UnknownCode
                } else {
                    ParseError::Length
                })?;
                Ok(Self::SdoRequest { node, req })
            }
            f => {
                if let Some(i) = node::TPDO.iter().position(|&b| b == f) {
                    Ok(Self::tpdo(i as u8 + 1, node, d))
                } else if let Some(i) = node::RPDO.iter().position(|&b| b == f) {
                    Ok(Self::rpdo(i as u8 + 1, node, d))
                } else {
                    Err(ParseError::UnknownId)
                }
            }
        }
    }

    /// The frame of this message. A PDO number outside 1..=4 is emitted as PDO 1's COB-ID
    /// with the number's low two bits: callers build PDOs with `n` in 1..=4.
    #[must_use]
    pub fn emit(&self) -> Frame {
        let mut b = [0u8; 8];
        match *self {
            Self::Nmt { command, node } => {
                b[0] = command.code();
                b[1] = node.map_or(0, NodeId::raw);
                Frame::from_parts(node::NMT, 2, b)
            }
            Self::Sync { counter } => match counter {
                None => Frame::from_parts(node::SYNC, 0, b),
                Some(c) => {
                    b[0] = c;
                    Frame::from_parts(node::SYNC, 1, b)
                }
            },
            Self::Emcy { node, emcy } => {
                b[..2].copy_from_slice(&emcy.code.to_le_bytes());
                b[2] = emcy.register;
                b[3..].copy_from_slice(&emcy.vendor);
                Frame::from_parts(node::EMCY + u16::from(node.raw()), 8, b)
            }
            Self::Heartbeat { node, state } => {
                b[0] = state.code();
                Frame::from_parts(node::HEARTBEAT + u16::from(node.raw()), 1, b)
            }
            Self::Tpdo { n, node, data, len } => Frame::from_parts(
                node::TPDO[usize::from(n.wrapping_sub(1) & 3)] + u16::from(node.raw()),
                len,
                data,
            ),
            Self::Rpdo { n, node, data, len } => Frame::from_parts(
                node::RPDO[usize::from(n.wrapping_sub(1) & 3)] + u16::from(node.raw()),
                len,
                data,
            ),
            Self::SdoRequest { node, req } => {
                Frame::from_parts(node::SDO_RX + u16::from(node.raw()), 8, req.encode())
            }
            Self::SdoResponse { node, resp } => {
                Frame::from_parts(node::SDO_TX + u16::from(node.raw()), 8, resp.encode())
            }
        }
    }
}

fn copy8(bytes: &[u8]) -> ([u8; 8], u8) {
    let n = bytes.len().min(8);
    let mut data = [0u8; 8];
    data[..n].copy_from_slice(&bytes[..n]);
    (data, n as u8)
}
