//! Curling reach-and-pull (paper IV-B): one stick axis curls the active sections from
//! the tip and uncurls them from the base. Dimensionality 6 → 1 on a 3-section arm (in
//! general 2N → 1).
//!
//! > 1. Select the most distal section that is not at maximum curvature.
//! > 2. Incrementally increase the curvature of this section. Go to step 1.
//!
//! and, pushing against the curl, *uncurl*:
//!
//! > 1. Select the most proximal section that is not at zero curvature.
//! > 2. Incrementally decrease the curvature of this section. Go to step 1.
//!
//! > Once the curvature of all the manipulator sections has reached zero, the *uncurl*
//! > algorithm is halted and the *curl* algorithm is implemented upon joystick x-axis
//! > operation.
//!
//! ## Exact behaviour
//! - The curl side comes from a [`SideLatch`]: from straight, the push chooses it.
//! - Pushing toward the curl side runs [`curl`]; pushing away runs [`uncurl`].
//! - Uncurl ends when every active section is straight. The rest of that tick is the
//!   "next x input": it curls toward the pushed side. One held push therefore reaches
//!   out (uncurl) and then grasps by curling the other way, as the paper describes, and
//!   the motion does not depend on where the tick boundaries fall.
//! - From any shape (e.g. after direct mode): "curvature" means curvature toward the curl
//!   side, so a section curved the other way is at less than zero. Curl drives it
//!   through straight to the curl side; uncurl straightens it (any side) to zero.

use octarm_kin::Side;

use super::{SideLatch, Synergy, step_latched};
use crate::arm::Arm;
use crate::input::Command;
use crate::report::{Activity, StepReport};
use crate::set::SectionSet;

/// The curl algorithm on `set` toward `side` at `speed_per_m_s` for `dt_s`: the most
/// distal section not at maximum curves; when it saturates, its remaining time goes to
/// the next such section toward the base. Returns the time left unused because every
/// section of `set` reached its maximum.
pub fn curl(arm: &mut Arm<'_>, set: SectionSet, side: Side, speed_per_m_s: f64, dt_s: f64) -> f64 {
    let rate = side.sign() * speed_per_m_s.abs();
    let mut set = set;
    let mut left = dt_s;
    while left > 0.0 {
        let Some(i) = arm.most_distal_not_at_max(set, side) else {
            return left;
        };
        left = arm.drive_curvature(i, rate, left).remaining_s;
        set = set.proximal_of(i);
    }
    0.0
}

/// The uncurl algorithm on `set` at `speed_per_m_s` for `dt_s`: the most proximal curved
/// section straightens; when it reaches zero, its remaining time goes to the next curved
/// section toward the tip. Returns the time left once every section of `set` is straight
/// (0 if it is not).
pub fn uncurl(arm: &mut Arm<'_>, set: SectionSet, speed_per_m_s: f64, dt_s: f64) -> f64 {
    let mut set = set;
    let mut left = dt_s;
    while left > 0.0 {
        let Some(i) = arm.most_proximal_not_straight(set) else {
            return left;
        };
        left = arm.straighten(i, speed_per_m_s, left).remaining_s;
        set = set.distal_of(i);
    }
    0.0
}

/// The curling reach-and-pull mode. Holds the latched curl side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CurlingReach {
    latch: SideLatch,
}

impl CurlingReach {
    /// A mode with no side latched.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            latch: SideLatch::new(),
        }
    }

    /// The latched curl side, if any.
    #[must_use]
    pub fn side(&self) -> Option<Side> {
        self.latch.side()
    }
}

impl Synergy for CurlingReach {
    fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
        step_latched(
            &mut self.latch,
            arm,
            cmd,
            (uncurl, Activity::Uncurl),
            (curl, Activity::Curl),
        )
    }

    fn reset(&mut self) {
        self.latch.reset();
    }
}
