#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod auth;
pub mod command;
pub mod error;
pub mod handshake;
#[cfg(all(feature = "std", unix))]
pub mod keyfile;
pub mod session;
pub mod telemetry;
pub mod wire;

pub use auth::{Authenticator, KEY_LEN, Key};
pub use command::{Command, CommandFlags, Mode};
pub use error::{EmitError, RejectCounters, RejectReason};
pub use handshake::{Hello, SessionId, Welcome};
pub use session::{
    CommandAcceptor, DelayMonitor, Inbound, Outbound, TelemetryReceiver, WelcomeDatagram,
};
pub use telemetry::{
    DiscTelemetry, FaultReason, LinkStatus, LoopStats, PlantIo, RcsState, SectionTelemetry,
    Telemetry,
};
pub use wire::{MAX_DATAGRAM_LEN, MAX_DISCS, MAX_SECTIONS, MessageType};
