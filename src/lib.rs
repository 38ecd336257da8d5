//! # octarm
//!
//! Facade over the octarm workspace: it re-exports the library crates so that the
//! workspace-level `tests/` and `benches/` (and downstream users who want one
//! dependency) reach them by one name.
//!
//! | layer | crate | what lives there |
//! |---|---|---|
//! | kinematics | [`kin`] (`crates/octarm-kin`) | constant-curvature section shapes, actuator lengths, forward kinematics, Jacobians, feasibility |
//! | synergies | [`synergy`] (`crates/synergy`) | the grasp-synergy modes as pure state machines over the arm's shape |
//! | wire | [`link`] (`crates/link`) | the signed UDP protocol between operator and robot |
//! | robot | [`rcs`] (`crates/rcs`) | the control loop, plants, watchdog, log |
#![forbid(unsafe_code)]

pub use link;
pub use octarm_kin as kin;
pub use rcs;
pub use synergy;
