#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
//!
//! ## Layers
//! - The configuration and what can go wrong: [`config`] ([`BusConfig`]), [`fault`]
//!   ([`BusFault`], [`BusEvent`], [`StartupError`]).
//! - The manager, one file per concern: [`manager`] ([`Manager`], its public API),
//!   `startup.rs` (the blocking start-up and the per-tick SDO scripts), `sdo_script.rs`
//!   (what the script writes), `cycle.rs` (heartbeat, RPDOs, SYNC each tick),
//!   `receive.rs` (draining the bus), `supervision.rs` (timeouts and faults), [`slot`]
//!   (the manager's view of a node and the counters).
//! - The nodes' host: [`hosted`] ([`HostedNode`], [`ModelIo`]), [`runner`]
//!   ([`runner::NodeRunner`], the `valve-node` program's loop body), [`sim`] (the
//!   in-memory bus with fault injection).
//! - The outside world: `socket` (Linux SocketCAN, on Linux only), [`dbc`] (the bus as
//!   a DBC file).
//!
//! ## Why these dependencies
//! - `canopen` (this workspace): the frame codec both ends share.
//! - `valve-node` (this workspace): the node logic the emulated nodes run, and the PDO
//!   mapping type ([`PdoMap`]) the manager and the nodes agree on.
//! - `embedded-can` 0.4 and `nb`: the manager drives any `embedded_can::nb::Can` bus, so
//!   the same code runs on SocketCAN, on the in-memory bus and on any HAL's driver.
//! - `socketcan` (Linux only): the kernel's CAN sockets, with error frames (bus-off,
//!   error-passive); `libc` for its `ENOBUFS` (full transmit queue).
//!
//! No clock: time is the sum of the dts the caller hands in; start-up waits through a
//! function the caller gives.

pub mod config;
mod cycle;
pub mod dbc;
pub mod fault;
pub mod hosted;
pub mod manager;
mod receive;
pub mod runner;
mod sdo_script;
pub mod sim;
pub mod slot;
mod startup;
mod supervision;

#[cfg(target_os = "linux")]
pub mod socket;

pub use config::{BusConfig, CommunicationLossAction, InterfaceName, MAX_NODES, PdoMap};
pub use fault::{BusEvent, BusFault, StartupError, classify_kind};
pub use hosted::{HostedNode, ModelIo};
pub use manager::Manager;
pub use slot::{BusCounters, NodeCounters};
