//! Wrap-and-pull (paper IV-A), two inputs, the tip section wrapping and the others
//! pulling: y lengthens or shortens the arm until the tip section's base is level with
//! the disc centre (the operator lines the tip up beside the object), then x wraps the
//! tip toward the disc; y keeps correcting the height if it drifts.

use link::Mode;

use super::{FINE_SPEED, Obs, Policy, Stick, WrapAxis, WrapState, proportional};

/// Height error (m) below which the tip counts as lined up; above twice it, the
/// operator corrects again.
const LEVEL_M: f64 = 0.003;

/// The wrap-and-pull operator.
#[derive(Debug, Clone, Default)]
pub struct WrapAndPullOperator {
    axis: WrapAxis,
    lined_up: bool,
}

impl Policy for WrapAndPullOperator {
    fn name(&self) -> &'static str {
        "wrap-and-pull"
    }

    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        let n = obs.shapes.len();
        let err = obs.disc.centre_z_m - obs.section_base(n - 1).1;
        if err.abs() < LEVEL_M {
            self.lined_up = true;
        } else if err.abs() > 2.0 * LEVEL_M {
            self.lined_up = false;
        }
        let base = Stick {
            wrapping: 1 << (n - 1),
            ..Stick::still(Mode::WrapAndPull)
        };
        if !self.lined_up {
            self.axis.pause();
            return Some(Stick {
                y: proportional(err, 0.03),
                speed: if err.abs() < 0.05 { FINE_SPEED } else { 1.0 },
                ..base
            });
        }
        let (u, speed, state) = self.axis.step_with_speed(obs);
        (state == WrapState::Working).then(|| Stick {
            x: obs.side.sign() * u,
            speed,
            ..base
        })
    }
}
