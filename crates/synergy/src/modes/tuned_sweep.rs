//! Tuned sweep (paper IV-D): one stick axis curves every active section together, the
//! tuned sections at alpha × the rate, alpha stepped with the hat switch. Dimensionality
//! 6 → 2 on a 3-section arm (stick x plus the alpha setting).
//!
//! > The x-axis of the joystick maps to a velocity control of the manipulator sections'
//! > trunk curvature, with left on the joystick decreasing the trunk curvature of the
//! > sections and right increasing curvature. Currently, the direction of curvature is
//! > fixed to the left. [...] If α = 0 then the tuned sections do not change curvature
//! > at all.
//!
//! The side is a setting here ([`crate::Input::sweep_side`], default [`SWEEP_SIDE`], the
//! paper's left), so that pushing right can bend the arm right on an operator's request.
//! ## Exact behaviour
//! - Right (x > 0): every active section's curvature toward the sweep side (default left)
//!   increases at `x × rate` (tuned: `alpha × x × rate`), each saturating at its own
//!   maximum. A section curved the other way is driven through straight to the sweep
//!   side.
//! - Left (x < 0): every active section straightens at `|x| × rate` (tuned: `alpha ×`),
//!   stopping at zero; it never crosses to the other side.
//! - Sections move independently, so nothing carries over between them.
//! - `alpha` is [`crate::AlphaRange`]-stepped by the caller and sanitised to
//!   `[0, ALPHA_MAX]` here.
//! - **The speed setting bounds the fastest section.** With `alpha > 1` and a tuned
//!   section active, the untuned sections move at `x × rate / alpha` and the tuned ones
//!   at `x × rate`: the alpha ratio is kept and no section exceeds `rate` (the paper
//!   leaves the absolute speeds open; a speed cap that some section may exceed fivefold
//!   is no cap). With `alpha ≤ 1` the untuned sections are the fastest and move at
//!   `x × rate`.

use octarm_kin::Side;

use super::Synergy;
use crate::arm::Arm;
use crate::input::Command;
use crate::report::{Activity, StepReport};

/// The default side the tuned sweep curves toward (the paper's prototype fixes it to the
/// left).
pub const SWEEP_SIDE: Side = Side::Left;

/// The tuned sweep mode (stateless).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TunedSweep;

impl Synergy for TunedSweep {
    fn step(&mut self, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
        let rate = cmd.x_curvature_rate_per_m_s();
        let dt = cmd.dt_s();
        if rate == 0.0 || dt == 0.0 || cmd.active().is_empty() {
            return StepReport::IDLE;
        }
        let any_tuned = cmd.active().bits() & cmd.tuned().bits() != 0;
        let fastest = if any_tuned { cmd.alpha().max(1.0) } else { 1.0 };
        let mut used = 0.0_f64;
        for i in cmd.active().proximal_to_distal() {
            let factor = if cmd.tuned().contains(i) {
                cmd.alpha()
            } else {
                1.0
            };
            let speed = rate.abs() * factor / fastest;
            if speed == 0.0 {
                continue;
            }
            let m = if rate > 0.0 {
                arm.drive_curvature(i, cmd.sweep_side().sign() * speed, dt)
            } else {
                arm.straighten(i, speed, dt)
            };
            used = used.max(m.used_s);
        }
        arm.report(Activity::Moving, dt - used)
    }
}
