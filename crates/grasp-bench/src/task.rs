//! The grasp tasks: a disc placed relative to the arm's start shape (straight, every
//! actuator at mid-stroke, as the emulated plant starts), a side, a contact tolerance and
//! the wrap angle that counts as a grasp. Three kinds, each for every arm:
//!
//! - **tip wrap, in reach** — a disc beside the tip section, just small enough for the
//!   tip to wrap it (radius `1 / (0.95 · κ_max)` of the tip at its start length), its
//!   rim tangent to the straight arm at the tip section's base. Right side.
//! - **tip wrap, beyond reach** — the same disc on the left, raised by 60 % of what the
//!   other sections can lengthen together: the arm must reach (lengthen) before it wraps.
//! - **envelop** — a large disc beside the whole arm, its rim tangent to the straight arm
//!   at the base, of radius `L / 2.6` (`L` the arm's length): the whole arm curved
//!   evenly around it wraps 2.6 rad. Right side.
//!
//! The placement uses only the arm file's geometry; no policy sees how it was made (they
//! see the disc, the shape and the contact, as the operator does).

use octarm_kin::contact::Disc;
use octarm_kin::{KinError, Side};
use rcs::config::ArmConfig;

/// Wrap angle that counts as a grasp: a quarter of the rim (rad).
pub const GRASP_WRAP_RAD: f64 = core::f64::consts::FRAC_PI_2;

/// Which grasp a task asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskKind {
    /// Wrap the tip around a disc beside it.
    TipWrapInReach,
    /// Lengthen, then wrap the tip around a disc beyond the tip section's base.
    TipWrapBeyondReach,
    /// Curve the whole arm around a large disc beside it.
    Envelop,
}

impl TaskKind {
    /// Every kind, in table order.
    pub const ALL: [Self; 3] = [
        Self::TipWrapInReach,
        Self::TipWrapBeyondReach,
        Self::Envelop,
    ];

    /// Short name for tables.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::TipWrapInReach => "tip wrap, in reach",
            Self::TipWrapBeyondReach => "tip wrap, beyond reach",
            Self::Envelop => "envelop",
        }
    }
}

/// One grasp task on one arm.
#[derive(Debug, Clone)]
pub struct Task {
    /// What is asked.
    pub kind: TaskKind,
    /// The arm label (for tables).
    pub arm_label: String,
    /// The arm.
    pub arm: ArmConfig,
    /// The arm file's text (the RCS core is built from it).
    pub arm_toml: String,
    /// The object, as a disc in the bend plane.
    pub disc: Disc,
    /// The side of the arm the disc is on.
    pub side: Side,
    /// Contact tolerance (m): 3 % of the disc radius, at least 5 mm.
    pub tolerance_m: f64,
    /// The wrap that counts as a grasp (rad).
    pub target_wrap_rad: f64,
}

/// The shipped arms of the benchmark: 3 sections (`config/octarm-v.toml`), 6
/// (`config/six-section.toml`) and 16 (the synthetic tapered arm of
/// `rcs::loopback::synthetic_arm_toml`).
#[must_use]
pub fn arms() -> Vec<(String, String)> {
    vec![
        (
            "3 (octarm-v)".into(),
            include_str!("../../../config/octarm-v.toml").into(),
        ),
        (
            "6 (six-section)".into(),
            include_str!("../../../config/six-section.toml").into(),
        ),
        (
            "16 (synthetic)".into(),
            rcs::loopback::synthetic_arm_toml(16),
        ),
    ]
}

/// The start length of each section: the emulator starts every actuator at mid-stroke.
fn start_lengths_m(arm: &ArmConfig) -> Vec<f64> {
    arm.geometries()
        .iter()
        .map(|g| 0.5 * (g.length_limits().min_m + g.length_limits().max_m))
        .collect()
}

fn tolerance_for(radius_m: f64) -> f64 {
    (0.03 * radius_m).max(0.005)
}

/// The task of `kind` on the arm `arm_toml` (labelled `label`).
pub fn task(label: &str, arm_toml: &str, kind: TaskKind) -> Result<Task, TaskError> {
    let arm = ArmConfig::parse(label.as_ref(), arm_toml).map_err(|_| TaskError::Arm)?;
    let geometry = arm.geometries();
    let lengths = start_lengths_m(&arm);
    let n = lengths.len();
    let total_m: f64 = lengths.iter().sum();
    let tip_base_z_m: f64 = lengths[..n - 1].iter().sum();
    let (disc, side) = match kind {
        TaskKind::TipWrapInReach | TaskKind::TipWrapBeyondReach => {
            let side = if kind == TaskKind::TipWrapInReach {
                Side::Right
            } else {
                Side::Left
            };
            let k_max = geometry[n - 1].max_planar_curvature_per_m(lengths[n - 1], side)?;
            let r = 1.0 / (0.95 * k_max);
            let reach_m = if kind == TaskKind::TipWrapBeyondReach {
                let spare: f64 = geometry[..n - 1]
                    .iter()
                    .zip(&lengths)
                    .map(|(g, s)| g.length_limits().max_m - s)
                    .sum();
                0.6 * spare
            } else {
                0.0
            };
            (Disc::new(side.sign() * r, tip_base_z_m + reach_m, r)?, side)
        }
        TaskKind::Envelop => {
            let r = total_m / 2.6;
            (Disc::new(r, 0.0, r)?, Side::Right)
        }
    };
    Ok(Task {
        kind,
        arm_label: label.into(),
        arm,
        arm_toml: arm_toml.into(),
        tolerance_m: tolerance_for(disc.radius_m),
        disc,
        side,
        target_wrap_rad: GRASP_WRAP_RAD,
    })
}

/// Why a task could not be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskError {
    /// The arm file did not parse.
    Arm,
    /// The geometry refused a value.
    Kin(KinError),
}

impl From<KinError> for TaskError {
    fn from(e: KinError) -> Self {
        Self::Kin(e)
    }
}

impl core::fmt::Display for TaskError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Arm => f.write_str("arm file refused"),
            Self::Kin(e) => write!(f, "geometry: {e}"),
        }
    }
}

impl std::error::Error for TaskError {}
