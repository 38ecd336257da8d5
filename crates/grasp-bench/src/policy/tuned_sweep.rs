//! Tuned sweep (paper IV-D), one input at alpha = 1 (no section tuned): x curves every
//! section together toward the disc's side (the sweep side is set to it), so the arm
//! bends evenly; stop when it wraps, straighten a little when it penetrates.

use link::Mode;
use octarm_kin::Side;

use super::{Obs, Policy, Stick, WrapAxis, WrapState};

/// The tuned-sweep operator.
#[derive(Debug, Clone, Default)]
pub struct TunedSweepOperator {
    axis: WrapAxis,
}

impl Policy for TunedSweepOperator {
    fn name(&self) -> &'static str {
        "tuned sweep"
    }

    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        let (u, speed, state) = self.axis.step_with_speed(obs);
        (state == WrapState::Working).then(|| Stick {
            x: u,
            speed,
            alpha: 1.0,
            tuned: 0,
            sweep_right: obs.side == Side::Right,
            ..Stick::still(Mode::TunedSweep)
        })
    }
}
