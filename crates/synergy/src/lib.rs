//! # synergy — octopus-inspired grasp synergies as pure state machines
//!
//! (Full crate docs follow in the next commit.)
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod arm;
pub mod engine;
pub mod error;
pub mod input;
pub mod modes;
pub mod report;
pub mod set;

pub use arm::{Arm, Motion, Stop};
pub use engine::Engine;
pub use error::SynergyError;
pub use input::{ALPHA_MAX, AlphaRange, Command, Input, MAX_DT_S, ModeId, Speeds};
pub use modes::corralling_sweep::CorrallingSweep;
pub use modes::curling_reach::CurlingReach;
pub use modes::direct::Direct;
pub use modes::tuned_sweep::{SWEEP_SIDE, TunedSweep};
pub use modes::wrap_and_pull::WrapAndPull;
pub use modes::{SideLatch, Synergy};
pub use octarm_kin::{PlanarShape, SectionGeometry, Side};
pub use report::{Activity, StepReport};
pub use set::{MAX_SECTIONS, SectionSet};
