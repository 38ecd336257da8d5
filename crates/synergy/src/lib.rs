//! # synergy — octopus-inspired grasp synergies as pure state machines
//!
//! The grasp-synergy modes of McMahan & Walker (*octopus-inspired grasp synergies for
//! continuum manipulators*, Section IV) for a planar arm of 1 to 16 constant-curvature
//! sections: one or two stick axes coordinate every section into an octopus-like reach,
//! pull, wrap or sweep. `no_std`, allocation-free, no clock, no I/O: the caller passes in
//! the shape, the geometry, the stick and the elapsed time, and gets the new shape back.
//!
//! ## Layers
//!
//! | layer | module | what lives there |
//! |---|---|---|
//! | entry point | [`engine`] | [`Engine::step`]: validates, sanitises, dispatches to the selected mode, owns mode state |
//! | modes | [`modes`] | the [`Synergy`] trait and one file per mode |
//! | primitives | [`arm`] | [`Arm`]: rate × time motions saturating at the limits, with carry-over; selection helpers |
//! | input | [`input`] | [`Input`] (untrusted), [`Command`] (sanitised), [`ModeId`], [`Speeds`], [`AlphaRange`] |
//! | sets | [`set`] | [`SectionSet`] bitmasks, [`MAX_SECTIONS`] |
//! | limits | `octarm-kin` | per-section feasibility: `max_planar_curvature_per_m`, `planar_length_range_m`, … |
//!
//! ## Conventions
//!
//! - Sections are indexed **0 = base (most proximal) … N−1 = tip (most distal)**.
//! - The state is one [`PlanarShape`] per section: backbone length (m) and **signed
//!   curvature** (1/m): **> 0 = right** (bends toward +x), **< 0 = left**, as seen looking
//!   along the arm from the tip toward the base (see `octarm_kin::planar`).
//! - Velocity control: rate = stick deflection × the mode's maximum speed
//!   ([`Speeds`], curvature in 1/(m·s), length in m/s), for the `dt_s` passed in. A motion
//!   can be halted, reversed and restarted at any tick; more deflection is faster.
//! - **[`Speeds`] bound every section.** No section's curvature or length ever moves
//!   faster than the speeds passed in, in any mode: where sections move at different
//!   rates (the tuned sweep's alpha), the fastest moves at the speed and the others
//!   slower, keeping their ratio. A caller's speed cap is therefore a cap on every section
//!   (checked by a property test over every mode and any command).
//! - Within one tick, a section that saturates part-way hands its remaining *time* to the
//!   next section in the algorithm's order, so the motion does not depend on the tick
//!   rate (checked at 100 Hz against 1 kHz).
//! - Inactive sections never change. Zero input (centred stick, zero `dt`, zero speeds)
//!   changes nothing. No motion leaves the feasible set of octarm-kin, and a section that
//!   starts outside it is never driven further out (see [`arm`]).
//! - Every field of [`Input`] is sanitised ([`Command`]); only a malformed *arm* (slice
//!   lengths, 0 or more than 16 sections, non-finite or non-positive shapes) is an error
//!   ([`SynergyError`]), and then nothing changes.
//!
//! ## The modes (dimensionality for the paper's 3-section arm, 6 shape parameters)
//!
//! - [`ModeId::WrapAndPull`] — **6 → 2** ([`modes::wrap_and_pull`]). "The manipulator is
//!   divided into two sections: the wrapping sections and the pulling sections." x drives
//!   the signed curvature of the wrapping sections (default the tip; right increases,
//!   left decreases, through zero into a left wrap); y drives the length of the pulling
//!   sections (up lengthens). Elongating reach and straight-arm shortening pull.
//! - [`ModeId::CurlingReach`] — **6 → 1** ([`modes::curling_reach`]). *Curl*: "select the
//!   most distal section that is not at maximum curvature; increase its curvature"; the
//!   tip curls first, then the next toward the base. *Uncurl* (push the other way): the
//!   most proximal section not at zero straightens first. At straight the same push curls
//!   the other way: reach out, then grasp and pull, with one push.
//! - [`ModeId::CorrallingSweep`] — **6 → 1** ([`modes::corralling_sweep`]). *Corral*: the
//!   most proximal and the most distal active sections not at maximum curve together — a
//!   constricting hook sweeping across a surface. *Uncorral*: its mirror, straightening
//!   both ends first (the alternative reading is discussed in the module).
//! - [`ModeId::TunedSweep`] — **6 → 2** ([`modes::tuned_sweep`]). x curves every active
//!   section toward the left (fixed, as in the paper), the tuned ones at alpha × the
//!   untuned ones' rate (with alpha > 1 the tuned ones move at the speed, the others at
//!   speed / alpha);
//!   alpha (the second input) is stepped with the hat switch ([`AlphaRange`]); alpha = 0
//!   locks the tuned sections.
//! - [`ModeId::Direct`] — no reduction (2 of 6 at a time) ([`modes::direct`]): one
//!   section's curvature and length, the configuration-space baseline.
//!
//! For N sections the curl and corral modes remove 2N → 1, wrap-and-pull and the tuned
//! sweep 2N → 2: the interface does not grow with the arm.
//!
//! **Switching modes** mid-motion is normal: every mode works from any shape. Curl and
//! corral read their side from the shape when entered ([`SideLatch`]: the side of the
//! most distal curved active section); a section curved against that side counts as
//! below zero, so curl drives it through straight, and uncurl straightens it.
//!
//! ## Use
//!
//! ```
//! use octarm_kin::{LengthRange, PlanarShape, SectionGeometry, Side};
//! use synergy::{Activity, Engine, Input, ModeId};
//!
//! let g = SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4)?)?;
//! let geometry = [g; 3];
//! let mut shapes = [PlanarShape::straight(0.3); 3];
//! let mut engine = Engine::new();
//! // Full left on the stick for 1 s at 1 kHz, in curling reach: the tip curls left.
//! let input = Input { stick_x: -1.0, dt_s: 0.001, ..Input::new(ModeId::CurlingReach, 3) };
//! for _ in 0..1000 {
//!     let report = engine.step(&geometry, &mut shapes, &input)?;
//!     assert_eq!(report.activity, Activity::Curl(Side::Left));
//! }
//! assert!((shapes[2].signed_curvature_per_m + 2.0).abs() < 1e-9); // 2 1/(m·s) × 1 s
//! assert_eq!(shapes[0], PlanarShape::straight(0.3));
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
//!
//! ## Adding a synergy: one file, one trait
//!
//! Write a type implementing [`Synergy`] from the [`Arm`] primitives only; the limits,
//! carry-over bookkeeping and report come with them. A new built-in mode then gets a
//! file in `src/modes/`, a [`ModeId`] variant and one match arm in [`Engine::step`]; a
//! private one can be run directly, as here — a "ripple" that curls the active sections
//! from the base toward the tip (the mirror image of curl):
//!
//! ```
//! use octarm_kin::{LengthRange, PlanarShape, SectionGeometry, Side};
//! use synergy::{Activity, Arm, Command, Input, ModeId, StepReport, Synergy};
//!
//! struct Ripple;
//!
//! impl Synergy for Ripple {
//!     fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
//!         let rate = cmd.x_curvature_rate_per_m_s();
//!         if rate == 0.0 || cmd.dt_s() == 0.0 {
//!             return StepReport::IDLE;
//!         }
//!         let side = if rate > 0.0 { Side::Right } else { Side::Left };
//!         let (mut set, mut left) = (cmd.active(), cmd.dt_s());
//!         while left > 0.0 {
//!             // Most proximal section not at maximum gets the rate; its leftover time
//!             // carries on toward the tip.
//!             let Some(i) = arm.most_proximal_not_at_max(set, side) else {
//!                 return arm.report(Activity::Curl(side), left);
//!             };
//!             left = arm.drive_curvature(i, rate, left).remaining_s;
//!             set = set.distal_of(i);
//!         }
//!         arm.report(Activity::Curl(side), 0.0)
//!     }
//! }
//!
//! let geometry = [SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4)?)?; 3];
//! let mut shapes = [PlanarShape::straight(0.3); 3];
//! let input = Input { stick_x: 1.0, dt_s: 10.0, ..Input::new(ModeId::Direct, 3) };
//! let cmd = Command::new(&input, 3); // dt is capped at MAX_DT_S = 0.25 s
//! let mut arm = Arm::new(&geometry, &mut shapes)?;
//! let report = Ripple.step(&mut arm, &cmd);
//! assert_eq!(report.moved.bits(), 0b001);
//! assert!((shapes[0].signed_curvature_per_m - 0.5).abs() < 1e-12); // 2 × 0.25
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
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
