//! The [`Synergy`] trait and the built-in modes, one file each.
//!
//! A mode is written only from the primitives of [`crate::arm`]: it reads the sanitised
//! [`Command`], picks sections with the selection helpers, drives them with rate × time
//! motions, and hands on the remaining time. See the crate docs for how to add one.

use octarm_kin::Side;

use crate::arm::Arm;
use crate::input::Command;
use crate::report::{Activity, StepReport};
use crate::set::SectionSet;

pub mod corralling_sweep;
pub mod curling_reach;
pub mod direct;
pub mod tuned_sweep;
pub mod wrap_and_pull;

/// One movement mode: a (possibly stateful) map from operator command to shape change.
///
/// Contract, which the property tests check for the built-in modes:
/// - only sections in `cmd.active()` change; zero stick or zero `dt` changes nothing;
/// - every change goes through the [`Arm`] primitives, so limits are never exceeded;
/// - a rate that saturates a section part-way carries its remaining time on to the next
///   section in the mode's order, so the result does not depend on the tick rate.
pub trait Synergy {
    /// Advances the arm by one tick of `cmd`.
    fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport;

    /// Forgets internal state (a latched direction). Called when the mode is entered.
    fn reset(&mut self) {}
}

/// The direction memory of the curl and corral modes: which side the active sections are
/// curled (or corralled) toward.
///
/// - When every active section is straight, the push chooses the side.
/// - Otherwise the latched side is kept. With none latched (after [`SideLatch::reset`],
///   i.e. on entering the mode, or when the active set changed), it is taken from the
///   shape: the side of the **most distal curved active section**. For any shape the
///   mode itself produced, every curved section is on that side.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SideLatch {
    side: Option<Side>,
    active: SectionSet,
}

impl SideLatch {
    /// No side latched.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            side: None,
            active: SectionSet::EMPTY,
        }
    }

    /// Forgets the side; the next [`SideLatch::resolve`] reads it from the shape.
    pub fn reset(&mut self) {
        self.side = None;
    }

    /// The latched side, if any.
    #[must_use]
    pub fn side(&self) -> Option<Side> {
        self.side
    }

    /// Latches `side`.
    pub fn set(&mut self, side: Side) {
        self.side = Some(side);
    }

    /// The side the `active` sections are curled toward, given that the operator pushes
    /// toward `push` (see the type docs), latching it.
    pub fn resolve(&mut self, arm: &Arm<'_>, active: SectionSet, push: Side) -> Side {
        if self.active != active {
            self.active = active;
            self.side = None;
        }
        let side = if arm.all_straight(active) {
            push
        } else if let Some(s) = self.side {
            s
        } else {
            arm.most_distal_not_straight(active)
                .and_then(|i| arm.side_of(i))
                .unwrap_or(push)
        };
        self.side = Some(side);
        side
    }
}

/// The step shared by the two latched modes (curl/uncurl, corral/uncorral): resolve the
/// side; a push against it runs `undo` (which returns the time left once every active
/// section is straight), and then, or at once when the push agrees, `forward` toward the
/// push with the rest of the tick.
pub(crate) fn step_latched(
    latch: &mut SideLatch,
    arm: &mut Arm<'_>,
    cmd: &Command,
    undo: (
        impl FnOnce(&mut Arm<'_>, SectionSet, f64, f64) -> f64,
        fn(Side) -> Activity,
    ),
    forward: (
        impl FnOnce(&mut Arm<'_>, SectionSet, Side, f64, f64) -> f64,
        fn(Side) -> Activity,
    ),
) -> StepReport {
    let rate = cmd.x_curvature_rate_per_m_s();
    let (dt, active) = (cmd.dt_s(), cmd.active());
    if rate == 0.0 || dt == 0.0 || active.is_empty() {
        return StepReport::IDLE;
    }
    let (push, speed) = (side_of_rate(rate), rate.abs());
    let mut side = latch.resolve(arm, active, push);
    let mut left = dt;
    if side != push {
        left = (undo.0)(arm, active, speed, left);
        if left <= 0.0 {
            return arm.report((undo.1)(side), 0.0);
        }
        // Every active section is straight: the rest of the tick goes toward the push.
        latch.set(push);
        side = push;
    }
    let unused = (forward.0)(arm, active, side, speed, left);
    arm.report((forward.1)(side), unused)
}

/// `Side::Right` for a positive rate, `Side::Left` otherwise.
pub(crate) fn side_of_rate(rate: f64) -> Side {
    if rate > 0.0 { Side::Right } else { Side::Left }
}
