//! # rcs — the octarm robot control system
//!
//! A library (the loop and everything it drives) with a thin binary over it.
//!
//! ## Layers
//! - [`config`]: TOML → raw serde structs → validated typed config; errors name file,
//!   key and line.
//! - [`plant`]: the one narrow [`plant::Plant`] trait (write valves, advance, read
//!   sensors, report faults), the emulated nine-valve plant and a fault injector.
//! - [`control`]: shape setpoints → feasible → actuator lengths → per-actuator
//!   feedforward + PI with anti-windup → valve commands in `[0, 1]`.
//! - [`state`]: the pure safety state machine (idle → armed → moving → holding → fault),
//!   time passed in.
//! - [`timing`]: clock trait, absolute deadlines without catch-up bursts, histograms.
pub mod config;
pub mod control;
pub mod plant;
pub mod state;
pub mod timing;
