//! Operators for the object-motion tasks on the rod plant ([`crate::objects`]): an
//! optional grasp phase (one of the wrap operators of this module's parent, run until it
//! says it holds the object), then a move phase that should bring the object toward the
//! base, watched closed loop on where the object is:
//!
//! - **pull** (wrap-and-pull): y shortens the sections that do not wrap;
//! - **curl** (curling reach): x keeps curling toward the object;
//! - **corral** (corralling sweep) and **sweep** (tuned sweep, alpha 1): x toward the
//!   object's side, the hook closing over it;
//! - **direct shorten** / **direct sweep**: one section at a time, y = shorten from the
//!   base, or x = curve toward the object from the tip, each until it stops changing.
//!
//! The operator is done when the object has come [`ObjectOperator::goal_m`] toward the
//! base, in either phase (then holds still for a moment), or gives up when pushing no longer changes the
//! arm for [`super::STALL_S`] (every section at its limit).

use link::Mode;
use octarm_kin::Side;

use super::{BEND_STALL_RAD, Obs, Policy, Stall, Stick, total_bend_rad};

/// How the move phase moves the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mover {
    /// Wrap-and-pull's y, shortening the sections outside `wrapping`.
    Pull {
        /// The wrapping sections (they keep their curvature).
        wrapping: u32,
    },
    /// Curling reach's x toward the object.
    Curl,
    /// Corralling sweep's x toward the object.
    Corral,
    /// Tuned sweep's x toward the object (alpha 1).
    TunedSweep,
    /// Direct mode: shorten section 0, then 1, … .
    DirectShorten,
    /// Direct mode: curve the tip section toward the object, then the one below, … .
    DirectSweep,
}

/// Time the operator holds still after reaching the goal (s).
const HOLD_S: f64 = 0.5;

/// A grasp (optional) then a move, judged on the object's motion.
pub struct ObjectOperator {
    name: &'static str,
    grasp: Option<Box<dyn Policy>>,
    mover: Mover,
    /// Distance toward the base that is the goal (m).
    pub goal_m: f64,
    start: Option<(f64, f64)>,
    section: usize,
    stall: Stall,
    reached_at: Option<f64>,
    last: Option<Stick>,
}

impl core::fmt::Debug for ObjectOperator {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ObjectOperator")
            .field("name", &self.name)
            .field("mover", &self.mover)
            .finish_non_exhaustive()
    }
}

impl ObjectOperator {
    /// `grasp` first (if any), then `mover`, until the object came `goal_m` toward the base.
    #[must_use]
    pub fn new(
        name: &'static str,
        grasp: Option<Box<dyn Policy>>,
        mover: Mover,
        goal_m: f64,
    ) -> Self {
        Self {
            name,
            grasp,
            mover,
            goal_m,
            start: None,
            section: 0,
            stall: Stall::default(),
            reached_at: None,
            last: None,
        }
    }

    fn toward_base_m(&self, obs: &Obs<'_>) -> f64 {
        let (x0, z0) = self
            .start
            .unwrap_or((obs.disc.centre_x_m, obs.disc.centre_z_m));
        x0.hypot(z0) - obs.disc.centre_x_m.hypot(obs.disc.centre_z_m)
    }

    fn direct(i: usize, x: f64, y: f64) -> Stick {
        Stick {
            direct_section: u8::try_from(i).unwrap_or(u8::MAX),
            x,
            y,
            ..Stick::still(Mode::Direct)
        }
    }

    /// The move phase's stick, or `None` when nothing is left to move.
    fn mover_stick(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        let n = obs.shapes.len();
        let s = obs.side.sign();
        let bend = total_bend_rad(obs.shapes);
        let length: f64 = obs.shapes.iter().map(|s| s.length_m).sum();
        Some(match self.mover {
            Mover::Pull { wrapping } => {
                if self.stall.stalled(obs.t_s, length, 0.001, true) {
                    return None;
                }
                Stick {
                    y: -1.0,
                    wrapping,
                    ..Stick::still(Mode::WrapAndPull)
                }
            }
            Mover::Curl | Mover::Corral | Mover::TunedSweep => {
                if self.stall.stalled(obs.t_s, bend, BEND_STALL_RAD, true) {
                    return None;
                }
                let mode = match self.mover {
                    Mover::Curl => Mode::CurlingReach,
                    Mover::Corral => Mode::CorrallingSweep,
                    _ => Mode::TunedSweep,
                };
                Stick {
                    x: if mode == Mode::TunedSweep { 1.0 } else { s },
                    sweep_right: obs.side == Side::Right,
                    alpha: 1.0,
                    ..Stick::still(mode)
                }
            }
            Mover::DirectShorten | Mover::DirectSweep => loop {
                if self.section >= n {
                    return None;
                }
                let (i, watched, eps) = if self.mover == Mover::DirectShorten {
                    (self.section, obs.shapes[self.section].length_m, 0.001)
                } else {
                    (n - 1 - self.section, bend, BEND_STALL_RAD)
                };
                if self.stall.stalled(obs.t_s, watched, eps, true) {
                    self.section += 1;
                    self.stall = Stall::default();
                    continue;
                }
                break if self.mover == Mover::DirectShorten {
                    Self::direct(i, 0.0, -1.0)
                } else {
                    Self::direct(i, s, 0.0)
                };
            },
        })
    }
}

impl Policy for ObjectOperator {
    fn name(&self) -> &'static str {
        self.name
    }

    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        self.start
            .get_or_insert((obs.disc.centre_x_m, obs.disc.centre_z_m));
        // The operator watches the object: once it has come far enough, whatever did it,
        // the task is done.
        if self.toward_base_m(obs) >= self.goal_m || self.reached_at.is_some() {
            let at = *self.reached_at.get_or_insert(obs.t_s);
            let still = Stick {
                x: 0.0,
                y: 0.0,
                ..self.last.unwrap_or(Stick::still(Mode::Direct))
            };
            return (obs.t_s - at < HOLD_S).then_some(still);
        }
        if let Some(g) = &mut self.grasp {
            if let Some(stick) = g.act(obs) {
                self.last = Some(stick);
                return Some(stick);
            }
            self.grasp = None;
        }
        let stick = self.mover_stick(obs)?;
        self.last = Some(stick);
        Some(stick)
    }
}

/// The wrap-and-pull grasp of a large object beside the distal sections: x curves the
/// `wrapping` sections together toward it (no lining up: the object is beside them
/// already), until they wrap it, backing off when they penetrate.
#[derive(Debug, Clone, Default)]
pub struct EnvelopWrap {
    /// The sections that wrap (bit i = section i).
    pub wrapping: u32,
    axis: super::WrapAxis,
}

impl EnvelopWrap {
    /// The grasp with the `wrapping` sections.
    #[must_use]
    pub fn new(wrapping: u32) -> Self {
        Self {
            wrapping,
            axis: super::WrapAxis::default(),
        }
    }
}

impl Policy for EnvelopWrap {
    fn name(&self) -> &'static str {
        "wrap-and-pull"
    }

    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick> {
        let (u, speed, state) = self.axis.step_with_speed(obs);
        (state == super::WrapState::Working).then(|| Stick {
            x: obs.side.sign() * u,
            speed,
            wrapping: self.wrapping,
            ..Stick::still(Mode::WrapAndPull)
        })
    }
}
