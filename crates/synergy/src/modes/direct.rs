//! Direct (configuration-space) control of one section: stick x → its curvature rate,
//! stick y → its length rate. The non-synergy baseline the paper compares against (no
//! dimensionality reduction: 2 of the 2N shape parameters at a time), and the way to set
//! up arbitrary shapes.
//!
//! ## Exact behaviour
//! - The section is `direct_section` if it is active (otherwise nothing moves: inactive
//!   sections never change, in any mode).
//! - Curvature is signed and passes through zero (right increases it); it saturates at
//!   the limits for the section's length. Then the length moves, saturating at the
//!   lengths feasible at the new curvature.
//! - With both axes pushed, each tick is the curvature move followed by the length move.
//!   Away from the limits the two are independent and the result does not depend on the
//!   tick rate; where the section slides along a limit that couples them (e.g. curving
//!   to the maximum while lengthening shrinks that maximum) the path depends on the tick
//!   length by up to one tick of motion, always staying within the limits.

use super::Synergy;
use crate::arm::Arm;
use crate::input::Command;
use crate::report::{Activity, StepReport};

/// The direct mode (stateless).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Direct;

impl Synergy for Direct {
    fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
        let (k_rate, l_rate, dt) = (
            cmd.x_curvature_rate_per_m_s(),
            cmd.y_length_rate_m_s(),
            cmd.dt_s(),
        );
        let Some(i) = cmd.direct().most_proximal() else {
            return StepReport::IDLE;
        };
        if (k_rate == 0.0 && l_rate == 0.0) || dt == 0.0 {
            return StepReport::IDLE;
        }
        let mut used = 0.0_f64;
        if k_rate != 0.0 {
            used = used.max(arm.drive_curvature(i, k_rate, dt).used_s);
        }
        if l_rate != 0.0 {
            used = used.max(arm.drive_length(i, l_rate, dt).used_s);
        }
        arm.report(Activity::Moving, dt - used)
    }
}
