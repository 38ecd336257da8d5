//! Curling reach (paper IV-B), one input: push x toward the disc; the tip curls first,
//! then the sections toward the base. Stop when the wrap is a grasp; back off (which
//! uncurls from the base) when the arm penetrates; give up when the curl saturates.

use link::Mode;

use super::{Obs, Policy, Stick, WrapAxis, WrapState};

/// The curling-reach operator.
#[derive(Debug, Clone, Default)]
pub struct CurlOperator {
    axis: WrapAxis,
}

impl Policy for CurlOperator {
    fn name(&self) -> &'static str {
        "curling reach"
    }

    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        let (u, speed, state) = self.axis.step_with_speed(obs);
        (state == WrapState::Working).then(|| Stick {
            x: obs.side.sign() * u,
            speed,
            ..Stick::still(Mode::CurlingReach)
        })
    }
}
