//! Corralling sweep (paper IV-C): one stick axis curls both ends of the active sections
//! at once, like a slowly constricting hook sweeping across a surface. Dimensionality
//! 6 → 1 on a 3-section arm (in general 2N → 1).
//!
//! > 1. Select the most proximal section that is not at maximum curvature.
//! > 2. Increase the curvature of this section.
//! > 3. Select the most distal section that is not at maximum curvature.
//! > 4. Increase the curvature of this section. Go to step 1.
//!
//! > \[Uncorral\] is the opposite of the *corral* algorithm and has the effect of
//! > practically unrolling the manipulator from a curled configuration in a sweeping
//! > motion until the manipulator is again at a straight, zero curvature configuration.
//!
//! ## Exact behaviour
//! - **Corral** ([`corral`]): the most proximal and the most distal active sections not
//!   at maximum each curve at the commanded rate, at the same time. When one saturates,
//!   its end moves on (the proximal end toward the tip, the distal end toward the base)
//!   with the remaining time. Once both ends are the same section, it gets the rate once.
//! - **Uncorral** ([`uncorral`]) mirrors corral the way uncurl mirrors curl: the most
//!   proximal and the most distal active sections *not at zero* straighten at the same
//!   time, the ends moving inward, until every active section is straight. The rest of
//!   that tick corrals toward the pushed side (as in curling reach).
//! - *Alternative reading, not implemented:* "opposite" could also mean undoing corral
//!   in reverse order, i.e. straightening from the middle outward. It is not chosen
//!   because the paper derives uncurl from curl by exchanging "maximum" for "zero" and
//!   keeping the selection rules, and says uncorral unrolls "in a sweeping motion".
//! - The side comes from a [`SideLatch`], and from any shape "curvature" means curvature
//!   toward that side, exactly as in [`super::curling_reach`].

use octarm_kin::Side;

use super::{SideLatch, Synergy, step_latched};
use crate::arm::Arm;
use crate::input::Command;
use crate::report::{Activity, StepReport};
use crate::set::{MAX_SECTIONS, SectionSet};

/// Every loop below saturates (or straightens) at least one section per pass or ends;
/// this bound only guards against a logic error turning into a hang.
const MAX_PASSES: usize = 2 * MAX_SECTIONS + 2;

/// `set` restricted to sections `p..=q`.
fn between(set: SectionSet, p: usize, q: usize) -> SectionSet {
    set.difference(set.proximal_of(p))
        .difference(set.distal_of(q))
}

/// The corral algorithm on `set` toward `side` at `speed_per_m_s` for `dt_s` (see the
/// module docs). Returns the time left unused because every section reached maximum.
pub fn corral(
    arm: &mut Arm<'_>,
    set: SectionSet,
    side: Side,
    speed_per_m_s: f64,
    dt_s: f64,
) -> f64 {
    let rate = side.sign() * speed_per_m_s.abs();
    let mut set = set;
    let mut left = dt_s;
    for _ in 0..MAX_PASSES {
        if left.is_nan() || left <= 0.0 {
            return 0.0;
        }
        let (Some(p), Some(q)) = (
            arm.most_proximal_not_at_max(set, side),
            arm.most_distal_not_at_max(set, side),
        ) else {
            return left;
        };
        set = between(set, p, q);
        if p == q {
            left = arm.drive_curvature(p, rate, left).remaining_s;
            continue;
        }
        let t = left
            .min(arm.curvature_time_to_limit(p, rate))
            .min(arm.curvature_time_to_limit(q, rate));
        arm.drive_curvature(p, rate, t);
        arm.drive_curvature(q, rate, t);
        left -= t;
    }
    0.0
}

/// The uncorral algorithm on `set` at `speed_per_m_s` for `dt_s` (see the module docs).
/// Returns the time left once every section of `set` is straight (0 if not).
pub fn uncorral(arm: &mut Arm<'_>, set: SectionSet, speed_per_m_s: f64, dt_s: f64) -> f64 {
    let mut set = set;
    let mut left = dt_s;
    for _ in 0..MAX_PASSES {
        if left.is_nan() || left <= 0.0 {
            return 0.0;
        }
        let (Some(p), Some(q)) = (
            arm.most_proximal_not_straight(set),
            arm.most_distal_not_straight(set),
        ) else {
            return left;
        };
        set = between(set, p, q);
        if p == q {
            left = arm.straighten(p, speed_per_m_s, left).remaining_s;
            continue;
        }
        let t = left
            .min(arm.straighten_time(p, speed_per_m_s))
            .min(arm.straighten_time(q, speed_per_m_s));
        arm.straighten(p, speed_per_m_s, t);
        arm.straighten(q, speed_per_m_s, t);
        left -= t;
    }
    0.0
}

/// The corralling sweep mode. Holds the latched corral side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CorrallingSweep {
    latch: SideLatch,
}

impl CorrallingSweep {
    /// A mode with no side latched.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            latch: SideLatch::new(),
        }
    }

    /// The latched corral side, if any.
    #[must_use]
    pub fn side(&self) -> Option<Side> {
        self.latch.side()
    }
}

impl Synergy for CorrallingSweep {
    fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
        step_latched(
            &mut self.latch,
            arm,
            cmd,
            (uncorral, Activity::Uncorral),
            (corral, Activity::Corral),
        )
    }

    fn reset(&mut self) {
        self.latch.reset();
    }
}
