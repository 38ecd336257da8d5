#![no_std]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]
//!
//! ## Layers
//! - [`io`]: [`AnalogIo`], the node's valves (6411h outputs) and sensors (6401h inputs) in
//!   counts — the one trait a board or an emulator implements.
//! - [`config`]: what the manager and the node agree on before power-up: [`PdoMap`],
//!   [`NodeConfig`], [`Identity`], [`DEVICE_TYPE`].
//! - [`node`]: [`ValveNode`], the CiA 301 / 401 state machine (NMT, heartbeats, SYNC,
//!   PDOs, EMCY, the safe output on communication loss) and [`NodeFaults`].
//! - [`od`]: the SDO server of the node's object dictionary.
//! - [`bus`]: the node on any `embedded-can` bus: frames of any [`embedded_can::Frame`]
//!   type in and out.
//!
//! ## Why these dependencies
//! - `canopen` (this workspace, `no_std`): the frame codec (NMT, SDO, PDO, EMCY) shared with
//!   the manager, so both ends read the same bytes the same way.
//! - `embedded-can` 0.4: the CAN traits every microcontroller HAL and the Linux `socketcan`
//!   crate implement, so the node runs on any of them without a driver of its own.
//! - `nb`: the non-blocking result type of `embedded_can::nb::Can`.
//!
//! No clock, no allocation, no `unsafe`: time is `now_us` passed in; frames leave through a
//! sink the caller gives (`&mut impl FnMut(Frame)`).

pub mod bus;
pub mod config;
pub mod io;
pub mod node;
pub mod od;

pub use config::{DEVICE_TYPE, Identity, NodeConfig, PdoMap};
pub use io::{AnalogIo, INPUTS, OUTPUTS};
pub use node::{NodeFaults, ValveNode};
