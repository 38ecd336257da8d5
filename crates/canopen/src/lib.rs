#![no_std]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]
//!
//! ## Layers
//! - [`frame`]: [`Frame`], a classic CAN data frame with an 11-bit identifier.
//! - [`node`]: [`NodeId`] (1..=127) and the pre-defined connection set's COB-IDs.
//! - [`nmt`]: NMT commands and the NMT states a heartbeat reports.
//! - [`emcy`]: emergency messages and the CiA 301 error codes in words.
//! - [`sdo`]: expedited SDO requests (client → server) and responses.
//! - [`pdo`]: PDO mapping entries and pack/unpack of a PDO from a mapping.
//! - [`message`]: [`Message`], every frame of the subset, with `parse` / `emit`.
//! - [`busload`]: worst-case bit counts of frames and the bus load of a cycle.
//! - [`od`]: the object dictionary indices the octarm bus uses.

pub mod busload;
pub mod emcy;
pub mod frame;
pub mod message;
pub mod nmt;
pub mod node;
pub mod od;
pub mod pdo;
pub mod sdo;

pub use emcy::{Emergency, emcy_code_text};
pub use frame::Frame;
pub use message::{Message, ParseError};
pub use nmt::{NmtCommand, NmtState};
pub use node::NodeId;
pub use pdo::{MapEntry, PdoError};
pub use sdo::{SdoRequest, SdoResponse, abort_code_text};
