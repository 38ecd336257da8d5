//! Wrap-and-pull (paper IV-A): stick x wraps the distal "wrapping" sections, stick y
//! lengthens or shortens the other active, "pulling" sections. Dimensionality 6 → 2.
//!
//! > The x-axis of the joystick maps to a velocity control of the wrapping sections'
//! > curvature. Left on the joystick decreases the curvature of the sections, while right
//! > increases the curvature. The y-axis of the joystick maps to a velocity control of the
//! > trunk length of the pulling sections. Up on the joystick increases the length of the
//! > sections, while down decreases the length.
//!
//! ## Exact behaviour
//! - Wrapping sections: `wrapping ∩ active` (default the tip). x drives their **signed**
//!   curvature at `x × rate`: right increases it, left decreases it, through zero into a
//!   left wrap, so the operator can wrap on either side; each saturates at its own limit.
//!   Release is the opposite push of the wrap (the paper's "released by pushing right"
//!   contradicts its own mapping).
//! - Pulling sections: `active \ wrapping`. y drives their backbone length at
//!   `y × rate` (up lengthens), each saturating at the lengths feasible at its curvature.
//! - Sections move independently; nothing carries over between them.
//! - Works from any shape: curvature and length are driven from where they are.

use super::Synergy;
use crate::arm::Arm;
use crate::input::Command;
use crate::report::{Activity, StepReport};

/// The wrap-and-pull mode (stateless).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WrapAndPull;

impl Synergy for WrapAndPull {
    fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
        let (k_rate, l_rate, dt) = (
            cmd.x_curvature_rate_per_m_s(),
            cmd.y_length_rate_m_s(),
            cmd.dt_s(),
        );
        if (k_rate == 0.0 && l_rate == 0.0) || dt == 0.0 {
            return StepReport::IDLE;
        }
        let mut used = 0.0_f64;
        if k_rate != 0.0 {
            for i in cmd.wrapping().proximal_to_distal() {
                used = used.max(arm.drive_curvature(i, k_rate, dt).used_s);
            }
        }
        if l_rate != 0.0 {
            for i in cmd.pulling().proximal_to_distal() {
                used = used.max(arm.drive_length(i, l_rate, dt).used_s);
            }
        }
        arm.report(Activity::Moving, dt - used)
    }
}
