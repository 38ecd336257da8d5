//! Scripted operators: closed-loop policies that see what the operator sees (the arm's
//! measured shape, the disc, the contact and wrap angle computed from that shape) and
//! answer with stick and settings, which [`crate::episode`] turns into the same
//! `link::Command` values the OCU sends. None knows how a task was made; each reacts to
//! what it sees, like an operator who watches the display.
//!
//! - [`wrap_and_pull::WrapAndPullOperator`] — y until the tip section's base is level
//!   with the disc centre, then x to wrap (paper IV-A);
//! - [`curling_reach::CurlOperator`] — x toward the disc until it wraps (IV-B);
//! - [`tuned_sweep::TunedSweepOperator`] — x curves every section together (alpha 1)
//!   until the arm wraps (IV-D);
//! - [`direct::DirectOperator`] — the paper's configuration-space baseline: one section
//!   at a time, curvature or length.
//!
//! The corralling sweep (IV-C) is a sweeping synergy (it drags objects toward the base
//! with a hook); none of the wrap grasps fits it, and no policy is written for it.

pub mod curling_reach;
pub mod direct;
pub mod object;
pub mod tuned_sweep;
pub mod wrap_and_pull;

use link::Mode;
use octarm_kin::contact::{Disc, DiscContact, SectionContact, planar_point};
use octarm_kin::{PlanarShape, Side};

/// What the operator sees at one command tick.
#[derive(Debug, Clone, Copy)]
pub struct Obs<'a> {
    /// Time since the task started (s).
    pub t_s: f64,
    /// The measured shape, base first.
    pub shapes: &'a [PlanarShape],
    /// Contact of the measured shape with the disc.
    pub contact: DiscContact,
    /// Per-section contact.
    pub sections: &'a [SectionContact],
    /// The object.
    pub disc: Disc,
    /// The side the disc is on.
    pub side: Side,
    /// Contact tolerance (m).
    pub tolerance_m: f64,
    /// The wrap the task needs (rad).
    pub target_wrap_rad: f64,
}

impl Obs<'_> {
    /// The wrap toward the disc's side (rad; negative = wrapped the wrong way).
    #[must_use]
    pub fn wrap_toward_side_rad(&self) -> f64 {
        self.side.sign() * self.contact.wrap_rad
    }

    /// The (x, z) of the base of section `i` (m); `i = n` is the tip.
    #[must_use]
    pub fn section_base(&self, i: usize) -> (f64, f64) {
        let arc: f64 = self.shapes[..i.min(self.shapes.len())]
            .iter()
            .map(|s| s.length_m)
            .sum();
        planar_point(self.shapes, arc).unwrap_or((0.0, 0.0))
    }
}

/// The operator's controls for one command: what the gamepad and the OCU settings set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stick {
    /// Mode.
    pub mode: Mode,
    /// Stick x in [-1, 1].
    pub x: f64,
    /// Stick y in [-1, 1].
    pub y: f64,
    /// Direct mode's section.
    pub direct_section: u8,
    /// Wrapping sections mask (wrap-and-pull).
    pub wrapping: u32,
    /// Tuned sections mask (tuned sweep).
    pub tuned: u32,
    /// Tuned sweep alpha.
    pub alpha: f64,
    /// Tuned sweep side: right (else the paper's left).
    pub sweep_right: bool,
    /// Speed setting as a fraction of the mode's speed cap (the OCU's slower / faster
    /// buttons), in (0, 1].
    pub speed: f64,
}

impl Stick {
    /// Centred stick in `mode`, default settings.
    #[must_use]
    pub fn still(mode: Mode) -> Self {
        Self {
            mode,
            x: 0.0,
            y: 0.0,
            direct_section: 0,
            wrapping: 0,
            tuned: 0,
            alpha: 1.0,
            sweep_right: false,
            speed: 1.0,
        }
    }
}

/// A scripted operator.
pub trait Policy {
    /// Short name for tables.
    fn name(&self) -> &'static str;
    /// The controls for this command tick, or `None` when the operator is done (grasped,
    /// or given up).
    fn act(&mut self, obs: &Obs<'_>) -> Option<Stick>;
}

/// Smallest stick deflection a policy uses (below the OCU's 0.1 dead zone nothing moves).
pub const MIN_STICK: f64 = 0.12;

/// Stick for an error `err` with full deflection at `full` and [`MIN_STICK`] near zero.
#[must_use]
pub fn proportional(err: f64, full: f64) -> f64 {
    let u = (err / full).clamp(-1.0, 1.0);
    if u == 0.0 {
        0.0
    } else {
        u.signum() * u.abs().max(MIN_STICK)
    }
}

/// How the wrap loop of [`WrapAxis`] stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WrapState {
    /// Still moving.
    Working,
    /// Settled at a grasp.
    Grasped,
    /// Nothing more this axis can do (saturated, or back-and-forth without a grasp).
    GaveUp,
}

/// The closed loop an operator runs on one axis that wraps: push toward the disc,
/// slower as the wrap nears the goal; release and watch the arm settle; back off a
/// little if it penetrates; give up when the push no longer changes the shape or after
/// repeated back-and-forth. Filters what it sees over a few commands (the display
/// jitters with sensor noise).
#[derive(Debug, Clone)]
pub struct WrapAxis {
    wrap_f: Option<f64>,
    clearance_f: f64,
    still_since_s: Option<f64>,
    reversals: u32,
    last_sign: f64,
    stall: Stall,
}

/// Margin above the target the operator aims at (rad).
const AIM_MARGIN_RAD: f64 = 0.12;
/// Time the arm must rest, stick released, before the operator judges the grasp (s).
const SETTLE_S: f64 = 1.0;
/// The operator judges a grasp only this far above the target (the arm still creeps).
const JUDGE_MARGIN_RAD: f64 = 0.04;
/// The speed setting the operator switches to near the object (fraction of the cap).
pub const FINE_SPEED: f64 = 0.25;
/// Back-and-forth limit before giving up.
const MAX_REVERSALS: u32 = 8;

impl Default for WrapAxis {
    fn default() -> Self {
        Self {
            wrap_f: None,
            clearance_f: f64::INFINITY,
            still_since_s: None,
            reversals: 0,
            last_sign: 0.0,
            stall: Stall::default(),
        }
    }
}

impl WrapAxis {
    /// The push (> 0 toward a wrap, < 0 back off) for this observation, the speed
    /// setting to use (fine near the object), and the state.
    pub fn step_with_speed(&mut self, obs: &Obs<'_>) -> (f64, f64, WrapState) {
        let (push, state) = self.step(obs);
        let d = obs.disc;
        let tip = obs.section_base(obs.shapes.len());
        let gap = (tip.0 - d.centre_x_m).hypot(tip.1 - d.centre_z_m) - d.radius_m;
        let near = gap < 0.5 * d.radius_m || obs.contact.touching != 0;
        (push, if near { FINE_SPEED } else { 1.0 }, state)
    }

    /// The operator is busy with another axis: no settling or stall is being timed.
    pub fn pause(&mut self) {
        self.still_since_s = None;
        self.stall.stalled(0.0, 0.0, 0.0, false);
    }

    /// The push (> 0 toward a wrap, < 0 back off) for this observation, and the state.
    pub fn step(&mut self, obs: &Obs<'_>) -> (f64, WrapState) {
        let w = obs.wrap_toward_side_rad();
        let wf = self.wrap_f.map_or(w, |p| p + 0.3 * (w - p));
        self.wrap_f = Some(wf);
        let c = obs.contact.min_clearance_m;
        self.clearance_f = if self.clearance_f.is_finite() {
            self.clearance_f + 0.3 * (c - self.clearance_f)
        } else {
            c
        };
        let penetrating = self.clearance_f < -0.6 * obs.tolerance_m;
        let goal = obs.target_wrap_rad + AIM_MARGIN_RAD;
        let push = if penetrating {
            -MIN_STICK
        } else if wf < goal {
            proportional(goal - wf, 0.6)
        } else {
            0.0
        };
        if push != 0.0 {
            self.still_since_s = None;
            if push.signum() != self.last_sign && self.last_sign != 0.0 {
                self.reversals += 1;
            }
            self.last_sign = push.signum();
            if self.reversals > MAX_REVERSALS
                || self
                    .stall
                    .stalled(obs.t_s, total_bend_rad(obs.shapes), BEND_STALL_RAD, true)
            {
                return (0.0, WrapState::GaveUp);
            }
            return (push, WrapState::Working);
        }
        self.stall.stalled(obs.t_s, 0.0, 0.0, false);
        let since = *self.still_since_s.get_or_insert(obs.t_s);
        if obs.t_s - since >= SETTLE_S {
            if wf >= obs.target_wrap_rad + JUDGE_MARGIN_RAD && !penetrating {
                return (0.0, WrapState::Grasped);
            }
            self.still_since_s = None;
        }
        (0.0, WrapState::Working)
    }
}

/// Detects a push that no longer moves the arm (a section or synergy at its limits):
/// the watched quantity has not moved by more than `eps` for [`STALL_S`] while pushing.
#[derive(Debug, Clone, Default)]
pub struct Stall {
    reference: Option<(f64, f64)>,
}

/// How long a push may leave the watched quantity unchanged before it counts as stalled (s).
pub const STALL_S: f64 = 1.5;

impl Stall {
    /// Call every command with the watched `value`; `pushing`: the stick is deflected.
    pub fn stalled(&mut self, t_s: f64, value: f64, eps: f64, pushing: bool) -> bool {
        if !pushing {
            self.reference = None;
            return false;
        }
        match self.reference {
            Some((t0, v0)) if (value - v0).abs() < eps => t_s - t0 > STALL_S,
            _ => {
                self.reference = Some((t_s, value));
                false
            }
        }
    }
}

/// The arm's total bend (rad): what a curvature push changes.
#[must_use]
pub fn total_bend_rad(shapes: &[PlanarShape]) -> f64 {
    shapes
        .iter()
        .map(|s| (s.signed_curvature_per_m * s.length_m).abs())
        .sum()
}

/// Progress below this (rad of total bend) over [`STALL_S`] is a stall.
pub const BEND_STALL_RAD: f64 = 0.05;
