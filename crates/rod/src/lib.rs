//! A planar discrete Cosserat rod for the octarm plant: PyElastica's formulation reduced
//! to the bend plane, position-Verlet stepping with its stability limit computed from
//! the parameters and respected by sub-steps, analytic damping, gravity with a buoyancy
//! factor, penalty contact with regularised Coulomb friction against fixed or free discs
//! (cylinders normal to the bend plane), and pneumatic extensors behind valves.
//!
//! - [`cosserat`]: the rod and its integrator ([`Rod`]);
//! - [`disc`]: discs, the contact law and what the rod does to each disc ([`Disc`],
//!   [`DiscLoad`]: normal and friction force, contact point);
//! - [`pneumatic`]: valves, static map, sensed actuator path lengths ([`PneumaticArm`]);
//! - [`params`]: parameters and their validation ([`RodParams`], [`RodError`]).
//!
//! `no_std` (with `alloc`; feature `std`, on by default, uses the platform's float
//! functions). No clock, socket or file; every buffer is allocated when the rod is built, so
//! stepping never allocates; the result is a pure function of the parameters and the
//! sequence of inputs and dt. The model, units and validation are specified in
//! `docs/physics.md`.

#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod cosserat;
extern crate alloc;

pub mod disc;
mod math;
pub mod params;
pub mod pneumatic;

pub use cosserat::{MAX_DISCS, MAX_ELEMENTS, Rod};
pub use disc::{Disc, DiscLoad};
pub use params::{Clamp, RodError, RodParams, SHEAR_CORRECTION};
pub use pneumatic::{PneumaticArm, SectionSpec, ValveParams};
