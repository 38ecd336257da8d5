#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod chord;
pub mod contact;
pub mod error;
pub mod forward;
pub mod geometry;
pub mod jacobian;
pub mod math;
pub mod planar;
pub mod sample;
pub mod shape;

pub use error::KinError;
pub use forward::{Pose, Section};
pub use geometry::{LengthRange, SectionGeometry};
pub use jacobian::JacobianBlock;
pub use planar::Side;
pub use shape::{PlanarShape, SectionShape};
