//! Direct mode (the paper's configuration-space baseline), one section at a time, each
//! driven on one axis. The operator picks a plan from where the disc is:
//!
//! - **disc near the tip** (its centre above half the arm's length): lengthen (or
//!   shorten) the sections one by one from the base until the tip section's base is
//!   level with the disc centre, then curve the tip toward the disc until it wraps;
//! - **disc beside the arm**: curve the sections one by one from the base, each until its
//!   end lies on the disc's rim, until the arm wraps.
//!
//! A section whose push no longer changes the shape (at its limits) is left for the next.

use link::Mode;

use super::{
    BEND_STALL_RAD, FINE_SPEED, MIN_STICK, Obs, Policy, Stall, Stick, WrapAxis, WrapState,
    proportional, total_bend_rad,
};

/// Height error (m) below which the tip counts as lined up.
const LEVEL_M: f64 = 0.003;
/// Settle time before judging (s).
const SETTLE_S: f64 = 0.8;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Plan,
    Reach(usize),
    WrapTip,
    Conform(usize),
}

/// The direct-mode operator.
#[derive(Debug, Clone)]
pub struct DirectOperator {
    phase: Phase,
    axis: WrapAxis,
    stall: Stall,
    clearance_f: Option<f64>,
    still_since_s: Option<f64>,
}

impl Default for DirectOperator {
    fn default() -> Self {
        Self {
            phase: Phase::Plan,
            axis: WrapAxis::default(),
            stall: Stall::default(),
            clearance_f: None,
            still_since_s: None,
        }
    }
}

impl DirectOperator {
    fn next(&mut self, phase: Phase) {
        self.phase = phase;
        self.stall = Stall::default();
        self.still_since_s = None;
    }

    fn select(i: usize, x: f64, y: f64) -> Stick {
        Stick {
            direct_section: u8::try_from(i).unwrap_or(u8::MAX),
            x,
            y,
            ..Stick::still(Mode::Direct)
        }
    }
}

impl Policy for DirectOperator {
    fn name(&self) -> &'static str {
        "direct"
    }

    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        let n = obs.shapes.len();
        loop {
            match self.phase {
                Phase::Plan => {
                    let length: f64 = obs.shapes.iter().map(|s| s.length_m).sum();
                    self.next(if obs.disc.centre_z_m > 0.5 * length {
                        Phase::Reach(0)
                    } else {
                        Phase::Conform(0)
                    });
                }
                Phase::Reach(j) => {
                    let err = obs.disc.centre_z_m - obs.section_base(n - 1).1;
                    if j + 1 >= n || err.abs() < LEVEL_M {
                        self.next(Phase::WrapTip);
                        continue;
                    }
                    if self
                        .stall
                        .stalled(obs.t_s, obs.section_base(n - 1).1, 0.001, true)
                    {
                        self.next(Phase::Reach(j + 1));
                        continue;
                    }
                    return Some(Stick {
                        speed: if err.abs() < 0.05 { FINE_SPEED } else { 1.0 },
                        ..Self::select(j, 0.0, proportional(err, 0.03))
                    });
                }
                Phase::WrapTip => {
                    let (u, speed, state) = self.axis.step_with_speed(obs);
                    return (state == WrapState::Working).then(|| Stick {
                        speed,
                        ..Self::select(n - 1, obs.side.sign() * u, 0.0)
                    });
                }
                Phase::Conform(i) => {
                    if i >= n {
                        return None;
                    }
                    let c = obs.contact.min_clearance_m;
                    let cf = self.clearance_f.map_or(c, |p| p + 0.3 * (c - p));
                    self.clearance_f = Some(cf);
                    let (ex, ez) = obs.section_base(i + 1);
                    let d = obs.disc;
                    let end_gap = (ex - d.centre_x_m).hypot(ez - d.centre_z_m) - d.radius_m;
                    let push = if cf < -0.6 * obs.tolerance_m {
                        -MIN_STICK
                    } else if end_gap > 0.25 * obs.tolerance_m {
                        proportional(end_gap, 0.05)
                    } else {
                        0.0
                    };
                    if push != 0.0 {
                        self.still_since_s = None;
                        if self.stall.stalled(
                            obs.t_s,
                            total_bend_rad(obs.shapes),
                            BEND_STALL_RAD,
                            true,
                        ) {
                            self.next(Phase::Conform(i + 1));
                            continue;
                        }
                        let speed = if end_gap < 0.05 * d.radius_m {
                            FINE_SPEED
                        } else {
                            1.0
                        };
                        return Some(Stick {
                            speed,
                            ..Self::select(i, obs.side.sign() * push, 0.0)
                        });
                    }
                    let since = *self.still_since_s.get_or_insert(obs.t_s);
                    if obs.t_s - since < SETTLE_S {
                        return Some(Self::select(i, 0.0, 0.0));
                    }
                    if obs.wrap_toward_side_rad() >= obs.target_wrap_rad {
                        return None;
                    }
                    self.next(Phase::Conform(i + 1));
                }
            }
        }
    }
}
