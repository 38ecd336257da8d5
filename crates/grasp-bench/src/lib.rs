//! # grasp-bench — grasp tasks and the operator-effort benchmark
//!
//! The paper's claim (McMahan & Walker) is that the grasp synergies cut what the operator
//! must control — 2N shape parameters down to 2 or 1 stick axes — and turn grasps that
//! took minutes in configuration space into seconds. This crate measures that on the
//! emulator: grasp tasks (a disc in the bend plane, [`task`]), scripted closed-loop
//! operators ([`policy`]) that see only what the operator sees and act through the same
//! `link::Command` stream the OCU sends, and a runner ([`episode`]) that drives the real
//! RCS core (`rcs::core::Core` over the emulated plant, simulated time) and counts the
//! effort. [`table`] turns the runs into the table of `docs/operator-effort.md`
//! (`cargo run --release -p grasp-bench --bin operator-effort`).
//!
//! ## Layers
//!
//! | layer | module | what lives there |
//! |---|---|---|
//! | geometry | `octarm_kin::contact` | disc vs backbone: clearance, touching / penetrating, wrap angle |
//! | tasks | [`task`] | disc placements from the arm file's geometry, the grasp criterion |
//! | operators | [`policy`] | one policy per synergy that fits a task, and direct mode |
//! | runner | [`episode`] | the RCS core in simulated time; metrics |
//! | report | [`table`] | the markdown table |
//! | rod plant | [`objects`], [`rod_episode`], [`rod_table`], [`policy::object`] | object-motion tasks on the Cosserat-rod plant: success is what a free cylinder does |
//!
//! Depends on `rcs` (the core and the emulated plant: the benchmark drives exactly what
//! runs on the robot side), `link` (the command type) and `octarm-kin` (contact).

pub mod episode;
pub mod objects;
pub mod policy;
pub mod rod_episode;
pub mod rod_table;
pub mod table;
pub mod task;
pub mod wander;
