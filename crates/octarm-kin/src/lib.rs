#![cfg_attr(not(feature = "std"), no_std)]
//! docs to come
pub mod error;
pub mod geometry;
pub mod math;
pub mod planar;
pub mod shape;

pub use error::KinError;
pub use geometry::{LengthRange, SectionGeometry};
pub use planar::Side;
pub use shape::{PlanarShape, SectionShape};
