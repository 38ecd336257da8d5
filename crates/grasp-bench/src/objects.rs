//! Object-motion tasks on the Cosserat-rod plant (`config/rod.toml`, `docs/physics.md`):
//! success is what a free cylinder does, not a geometric threshold. One free cylinder
//! (0.5 kg, friction 0.3 against the table) per task, placed from the arm file's geometry
//! at the start shape (straight, mid-stroke):
//!
//! - **wrap and pull** — beside the tip section, as the emulator's tip wrap in reach: its
//!   *reach* (radius + the rod's radius) is `1 / (0.95 κ_max)` of the tip section, its
//!   centre beside the tip section's base, its surface 5 mm off the rod. Success: the
//!   object's centre ends at least [`PULL_M`] nearer the base than it started.
//! - **sweep** — a small cylinder (radius 0.06 m) beside the arm 0.1 m below the tip
//!   section's base, 20 mm off the rod, so the sections above it can hook over it.
//!   Success: as for the pull, [`PULL_M`] toward the base.
//! - **envelop and keep** — a large cylinder beside the two distal sections (reach
//!   `(l_1 + … + l_{n−1}) / 2.6`, centre level with the base section's end, touching the
//!   straight arm): the distal sections must wrap it, then the arm must carry it toward the
//!   base. Success: it moved at least [`KEEP_M`] toward the base and at the end, the arm
//!   settled, the arm still holds it: the backbone within the contact tolerance of its
//!   reach (the rod's surface on it) over at least a quarter turn of wrap.
//!
//! The policies see the object where the RCS sees it (the plant's position, `docs/
//! physics.md`, "What the RCS sees"), as a disc of the object's reach, so the backbone's
//! contact with it is the rod surface's contact with the object.

use octarm_kin::Side;
use octarm_kin::contact::Disc;
use rcs::config::ArmConfig;

use crate::task::TaskError;

/// The RCS configuration of the rod tasks: the shipped rod plant.
pub const ROD_RCS_TOML: &str = include_str!("../../../config/rod.toml");
/// The rod's radius in [`ROD_RCS_TOML`] (m).
pub const ROD_RADIUS_M: f64 = 0.04;
/// Pull and sweep goal: the object's centre this much nearer the base (m).
pub const PULL_M: f64 = 0.05;
/// Envelop-and-keep goal: the object carried this much toward the base (m).
pub const KEEP_M: f64 = 0.03;
/// The free cylinder's mass (kg) and its friction against the table.
pub const OBJECT_MASS_KG: f64 = 0.5;
/// See [`OBJECT_MASS_KG`].
pub const OBJECT_FRICTION: f64 = 0.3;

/// Which object task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectKind {
    /// Wrap the tip around the cylinder and pull it toward the base.
    WrapAndPull,
    /// Sweep the cylinder toward the base.
    Sweep,
    /// Wrap the distal sections around a large cylinder and carry it toward the base.
    EnvelopAndKeep,
}

impl ObjectKind {
    /// Every kind, in table order.
    pub const ALL: [Self; 3] = [Self::WrapAndPull, Self::Sweep, Self::EnvelopAndKeep];

    /// Short name for tables.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::WrapAndPull => "wrap and pull",
            Self::Sweep => "sweep toward base",
            Self::EnvelopAndKeep => "envelop and keep",
        }
    }
}

/// One object task.
#[derive(Debug, Clone)]
pub struct ObjectTask {
    /// What is asked.
    pub kind: ObjectKind,
    /// Arm label.
    pub arm_label: String,
    /// The arm file's text with the object as its one free `[[disc]]`.
    pub arm_toml: String,
    /// The arm.
    pub arm: ArmConfig,
    /// The object's start: centre and its real radius.
    pub object: Disc,
    /// The side it is on.
    pub side: Side,
    /// The goal distance toward the base (m).
    pub goal_m: f64,
}

impl ObjectTask {
    /// The object's reach: its radius plus the rod's (what the backbone may not enter).
    #[must_use]
    pub fn reach_radius_m(&self) -> f64 {
        self.object.radius_m + ROD_RADIUS_M
    }
}

/// The task of `kind` on the arm file `arm_toml` (its own discs are dropped).
pub fn object_task(label: &str, arm_toml: &str, kind: ObjectKind) -> Result<ObjectTask, TaskError> {
    let arm = ArmConfig::parse(label.as_ref(), arm_toml).map_err(|_| TaskError::Arm)?;
    let g = arm.geometries();
    let l: Vec<f64> = g
        .iter()
        .map(|g| 0.5 * (g.length_limits().min_m + g.length_limits().max_m))
        .collect();
    let n = l.len();
    let tip_base_z: f64 = l[..n - 1].iter().sum();
    let side = Side::Right;
    let (x, z, r) = match kind {
        ObjectKind::WrapAndPull => {
            let reach = 1.0 / (0.95 * g[n - 1].max_planar_curvature_per_m(l[n - 1], side)?);
            (reach + 0.005, tip_base_z, reach - ROD_RADIUS_M)
        }
        ObjectKind::Sweep => {
            let r = 0.06;
            (r + ROD_RADIUS_M + 0.02, tip_base_z - 0.1, r)
        }
        ObjectKind::EnvelopAndKeep => {
            let reach = l[1..].iter().sum::<f64>() / 2.6;
            (reach, l[0], reach - ROD_RADIUS_M)
        }
    };
    let object = Disc::new(side.sign() * x, z, r)?;
    // The arm file without its discs, and the object as a free disc.
    let sections_only = arm_toml
        .split("\n[[disc]]")
        .next()
        .unwrap_or(arm_toml)
        .to_owned();
    let text = format!(
        "{sections_only}\n[[disc]]\ncentre_x_m = {:?}\ncentre_z_m = {:?}\nradius_m = {:?}\nmass_kg = {OBJECT_MASS_KG:?}\nfriction = {OBJECT_FRICTION:?}\n",
        object.centre_x_m, object.centre_z_m, object.radius_m
    );
    let arm = ArmConfig::parse(label.as_ref(), &text).map_err(|_| TaskError::Arm)?;
    Ok(ObjectTask {
        kind,
        arm_label: label.into(),
        arm_toml: text,
        arm,
        object,
        side,
        goal_m: if kind == ObjectKind::EnvelopAndKeep {
            KEEP_M
        } else {
            PULL_M
        },
    })
}
