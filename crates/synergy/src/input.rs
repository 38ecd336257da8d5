//! What the operator commands each tick ([`Input`]), its sanitised form the modes see
//! ([`Command`]), the mode names ([`ModeId`]) and the hat-switch alpha stepping
//! ([`AlphaRange`]).

use crate::error::SynergyError;
use crate::set::{MAX_SECTIONS, SectionSet};
use octarm_kin::Side;

/// The largest tick the core accepts (s). A longer `dt_s` (a stalled loop, a clock
/// jump) is cut to this, so one late tick cannot sweep the arm across its range.
pub const MAX_DT_S: f64 = 0.25;

/// The largest tuning factor alpha the core accepts; larger values are clamped to it.
pub const ALPHA_MAX: f64 = 16.0;

/// The movement modes. Each built-in synergy has one; [`ModeId::Direct`] is the
/// configuration-space baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ModeId {
    /// One selected section: x → curvature rate, y → length rate.
    #[default]
    Direct,
    /// Paper IV-A: x → curvature of the wrapping sections, y → length of the pulling ones.
    WrapAndPull,
    /// Paper IV-B: curl from the tip, uncurl from the base.
    CurlingReach,
    /// Paper IV-C: corral at both ends of the active sections at once.
    CorrallingSweep,
    /// Paper IV-D: all active sections curve together, the tuned ones at alpha × rate.
    TunedSweep,
}

impl ModeId {
    /// Every mode, in the order of [`ModeId::index`].
    pub const ALL: [Self; 5] = [
        Self::Direct,
        Self::WrapAndPull,
        Self::CurlingReach,
        Self::CorrallingSweep,
        Self::TunedSweep,
    ];

    /// A stable small number for the mode (0 = Direct … 4 = TunedSweep), for wire formats
    /// and logs.
    #[must_use]
    pub const fn index(self) -> u8 {
        match self {
            Self::Direct => 0,
            Self::WrapAndPull => 1,
            Self::CurlingReach => 2,
            Self::CorrallingSweep => 3,
            Self::TunedSweep => 4,
        }
    }

    /// The mode with [`ModeId::index`] `i`, if any.
    #[must_use]
    pub const fn from_index(i: u8) -> Option<Self> {
        match i {
            0 => Some(Self::Direct),
            1 => Some(Self::WrapAndPull),
            2 => Some(Self::CurlingReach),
            3 => Some(Self::CorrallingSweep),
            4 => Some(Self::TunedSweep),
            _ => None,
        }
    }

    /// A short human name (`"direct"`, `"wrap-and-pull"`, …), also used in config files.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Direct => "direct",
            Self::WrapAndPull => "wrap-and-pull",
            Self::CurlingReach => "curling-reach",
            Self::CorrallingSweep => "corralling-sweep",
            Self::TunedSweep => "tuned-sweep",
        }
    }

    /// The mode named `name` (as [`ModeId::name`] spells it), if any.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// The maximum speeds of the mode in use: full stick deflection moves at these rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speeds {
    /// Curvature rate at full deflection, 1/(m·s), `>= 0`.
    pub curvature_rate_per_m_s: f64,
    /// Backbone length rate at full deflection, m/s, `>= 0`.
    pub length_rate_m_s: f64,
}

impl Speeds {
    /// Plausible defaults for an OctArm-sized arm (sections ~0.3 m, curvatures of a few
    /// 1/m): 2 1/(m·s) and 0.05 m/s.
    pub const DEFAULT: Self = Self {
        curvature_rate_per_m_s: 2.0,
        length_rate_m_s: 0.05,
    };
}

impl Default for Speeds {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The operator's command for one tick, as received (from the link, the gamepad, a test).
///
/// Nothing in it is trusted: [`Command::new`] sanitises every field (see there) before
/// any mode sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input {
    /// Stick x deflection in `[-1, 1]`; `> 0` is right.
    pub stick_x: f64,
    /// Stick y deflection in `[-1, 1]`; `> 0` is up.
    pub stick_y: f64,
    /// Time this tick covers (s), passed in by the caller's clock.
    pub dt_s: f64,
    /// The selected mode.
    pub mode: ModeId,
    /// The active (selected) sections; sections outside it never change.
    pub active: SectionSet,
    /// The tuned sections of the tuned sweep.
    pub tuned: SectionSet,
    /// Tuning factor alpha of the tuned sweep: tuned sections move at alpha × the rate.
    pub alpha: f64,
    /// The wrapping sections of wrap-and-pull; the other active sections pull.
    pub wrapping: SectionSet,
    /// The section driven in direct mode (0 = base).
    pub direct_section: u8,
    /// The maximum speeds of the selected mode.
    pub speeds: Speeds,
    /// The side the tuned sweep curves toward (the paper's prototype: left).
    pub sweep_side: Side,
}

impl Input {
    /// A zero command for an arm of `n` sections: sticks centred, `dt_s = 0`, every
    /// section active, the tip wrapping, tuned and directly driven, alpha 1, default
    /// speeds.
    #[must_use]
    pub const fn new(mode: ModeId, n: usize) -> Self {
        let tip = SectionSet::tip(n);
        Self {
            stick_x: 0.0,
            stick_y: 0.0,
            dt_s: 0.0,
            mode,
            active: SectionSet::all(n),
            tuned: tip,
            alpha: 1.0,
            wrapping: tip,
            direct_section: if n == 0 { 0 } else { (n - 1) as u8 },
            speeds: Speeds::DEFAULT,
            sweep_side: Side::Left,
        }
    }
}

/// A value in `[lo, hi]`; NaN and infinities of either sign become `nan_to`.
fn clamp_or(v: f64, lo: f64, hi: f64, nan_to: f64) -> f64 {
    if v.is_finite() {
        v.clamp(lo, hi)
    } else {
        nan_to
    }
}

/// A rate in `[0, +inf)`: NaN, infinite and negative become 0.
fn rate(v: f64) -> f64 {
    if v.is_finite() && v > 0.0 { v } else { 0.0 }
}

/// An [`Input`] made safe for an arm of a given size. The modes only ever see this.
///
/// Sanitising rules:
/// - sticks: NaN/inf → 0, else clamped to `[-1, 1]`;
/// - `dt_s`: NaN/inf/negative → 0, else capped at [`MAX_DT_S`];
/// - speeds: NaN/inf/negative → 0;
/// - alpha: NaN/inf → 0 (locks the tuned sections), else clamped to `[0, ALPHA_MAX]`;
/// - sets: bits beyond the arm's sections dropped; `tuned` and `wrapping` are further
///   restricted to `active`;
/// - `direct_section`: out of range → no section is driven in direct mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    stick_x: f64,
    stick_y: f64,
    dt_s: f64,
    mode: ModeId,
    active: SectionSet,
    tuned: SectionSet,
    alpha: f64,
    wrapping: SectionSet,
    direct: SectionSet,
    speeds: Speeds,
    sweep_side: Side,
}

impl Command {
    /// Sanitises `input` for an arm of `n` sections (see the type docs).
    #[must_use]
    pub fn new(input: &Input, n: usize) -> Self {
        let n = n.min(MAX_SECTIONS);
        let active = input.active.within(n);
        let dt_s = if input.dt_s.is_finite() && input.dt_s > 0.0 {
            input.dt_s.min(MAX_DT_S)
        } else {
            0.0
        };
        Self {
            stick_x: clamp_or(input.stick_x, -1.0, 1.0, 0.0),
            stick_y: clamp_or(input.stick_y, -1.0, 1.0, 0.0),
            dt_s,
            mode: input.mode,
            active,
            tuned: input.tuned.intersection(active),
            alpha: clamp_or(input.alpha, 0.0, ALPHA_MAX, 0.0),
            wrapping: input.wrapping.intersection(active),
            direct: SectionSet::single(usize::from(input.direct_section)).intersection(active),
            speeds: Speeds {
                curvature_rate_per_m_s: rate(input.speeds.curvature_rate_per_m_s),
                length_rate_m_s: rate(input.speeds.length_rate_m_s),
            },
            sweep_side: input.sweep_side,
        }
    }

    /// The side the tuned sweep curves toward.
    #[must_use]
    pub fn sweep_side(&self) -> Side {
        self.sweep_side
    }

    /// Stick x in `[-1, 1]` (`> 0` right).
    #[must_use]
    pub fn stick_x(&self) -> f64 {
        self.stick_x
    }

    /// Stick y in `[-1, 1]` (`> 0` up).
    #[must_use]
    pub fn stick_y(&self) -> f64 {
        self.stick_y
    }

    /// Tick length in `[0, MAX_DT_S]` (s).
    #[must_use]
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The selected mode.
    #[must_use]
    pub fn mode(&self) -> ModeId {
        self.mode
    }

    /// Active sections (within the arm).
    #[must_use]
    pub fn active(&self) -> SectionSet {
        self.active
    }

    /// Tuned sections (within `active`).
    #[must_use]
    pub fn tuned(&self) -> SectionSet {
        self.tuned
    }

    /// Alpha in `[0, ALPHA_MAX]`.
    #[must_use]
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Wrapping sections (within `active`).
    #[must_use]
    pub fn wrapping(&self) -> SectionSet {
        self.wrapping
    }

    /// Pulling sections: the active sections that do not wrap.
    #[must_use]
    pub fn pulling(&self) -> SectionSet {
        self.active.difference(self.wrapping)
    }

    /// The direct-mode section as a set: one active section, or empty.
    #[must_use]
    pub fn direct(&self) -> SectionSet {
        self.direct
    }

    /// The maximum speeds, each `>= 0` and finite.
    #[must_use]
    pub fn speeds(&self) -> Speeds {
        self.speeds
    }

    /// Curvature rate commanded by stick x: `stick_x × max curvature rate`, 1/(m·s).
    #[must_use]
    pub fn x_curvature_rate_per_m_s(&self) -> f64 {
        self.stick_x * self.speeds.curvature_rate_per_m_s
    }

    /// Length rate commanded by stick y: `stick_y × max length rate`, m/s.
    #[must_use]
    pub fn y_length_rate_m_s(&self) -> f64 {
        self.stick_y * self.speeds.length_rate_m_s
    }
}

/// The configured range and step of alpha, changed with the hat switch (up = more).
///
/// Values are kept on the grid `min + k·step` (capped at `max`), so repeated steps do
/// not accumulate rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaRange {
    min: f64,
    max: f64,
    step: f64,
}

impl AlphaRange {
    /// The paper's examples span 0 (lock) to 5: `[0, 5]` in steps of 0.5.
    pub const DEFAULT: Self = Self {
        min: 0.0,
        max: 5.0,
        step: 0.5,
    };

    /// A checked range: finite, `0 <= min <= max <= ALPHA_MAX`, `step > 0`.
    pub fn new(min: f64, max: f64, step: f64) -> Result<Self, SynergyError> {
        let ok = min.is_finite()
            && max.is_finite()
            && step.is_finite()
            && min >= 0.0
            && min <= max
            && max <= ALPHA_MAX
            && step > 0.0;
        if ok {
            Ok(Self { min, max, step })
        } else {
            Err(SynergyError::BadAlphaRange)
        }
    }

    /// Lower bound.
    #[must_use]
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Upper bound.
    #[must_use]
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Step of one hat-switch press.
    #[must_use]
    pub fn step(&self) -> f64 {
        self.step
    }

    /// `alpha` snapped to the nearest grid value within the range (NaN → `min`).
    #[must_use]
    pub fn clamp(&self, alpha: f64) -> f64 {
        self.at(self.grid_index(alpha))
    }

    /// One step up from `alpha` (hat up), at most `max`.
    #[must_use]
    pub fn step_up(&self, alpha: f64) -> f64 {
        self.at(self.grid_index(alpha) + 1.0)
    }

    /// One step down from `alpha` (hat down), at least `min`.
    #[must_use]
    pub fn step_down(&self, alpha: f64) -> f64 {
        self.at(self.grid_index(alpha) - 1.0)
    }

    /// Index of `max`: the first grid index at or beyond it (`max` may lie off the grid).
    fn top(&self) -> f64 {
        libm::ceil((self.max - self.min) / self.step - 1e-9).max(0.0)
    }

    fn grid_index(&self, alpha: f64) -> f64 {
        if alpha.is_nan() {
            return 0.0;
        }
        if alpha >= self.max {
            return self.top();
        }
        libm::round((alpha.max(self.min) - self.min) / self.step).min(self.top())
    }

    fn at(&self, k: f64) -> f64 {
        if k >= self.top() {
            self.max
        } else {
            self.min + k.max(0.0) * self.step
        }
    }
}

impl Default for AlphaRange {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitises_everything() {
        let mut i = Input::new(ModeId::CurlingReach, 3);
        i.stick_x = f64::NAN;
        i.stick_y = 7.0;
        i.dt_s = f64::INFINITY;
        i.alpha = -3.0;
        i.active = SectionSet(u32::MAX);
        i.tuned = SectionSet(0b1000);
        i.direct_section = 200;
        i.speeds = Speeds {
            curvature_rate_per_m_s: f64::NAN,
            length_rate_m_s: -1.0,
        };
        let c = Command::new(&i, 3);
        assert_eq!(c.stick_x(), 0.0);
        assert_eq!(c.stick_y(), 1.0);
        assert_eq!(c.dt_s(), 0.0);
        assert_eq!(c.alpha(), 0.0);
        assert_eq!(c.active().bits(), 0b111);
        assert!(c.tuned().is_empty());
        assert!(c.direct().is_empty());
        assert_eq!(c.speeds().curvature_rate_per_m_s, 0.0);
        assert_eq!(c.speeds().length_rate_m_s, 0.0);
        i.dt_s = 10.0;
        i.alpha = 1e9;
        assert_eq!(Command::new(&i, 3).dt_s(), MAX_DT_S);
        assert_eq!(Command::new(&i, 3).alpha(), ALPHA_MAX);
    }

    #[test]
    fn alpha_steps_stay_on_grid_and_in_range() {
        let r = AlphaRange::new(0.0, 1.0, 0.1).expect("valid");
        let mut a = 0.0;
        for _ in 0..3 {
            a = r.step_up(a);
        }
        assert_eq!(a, 3.0 * 0.1);
        for _ in 0..20 {
            a = r.step_up(a);
        }
        assert_eq!(a, 1.0);
        for _ in 0..30 {
            a = r.step_down(a);
        }
        assert_eq!(a, 0.0);
        let odd = AlphaRange::new(0.0, 1.25, 0.5).expect("valid");
        assert_eq!(odd.step_up(1.0), 1.25);
        assert_eq!(odd.step_down(1.25), 1.0);
        assert_eq!(odd.step_up(f64::NAN), 0.5);
        assert!(AlphaRange::new(1.0, 0.5, 0.1).is_err());
        assert!(AlphaRange::new(0.0, 1.0, 0.0).is_err());
        assert!(AlphaRange::new(0.0, 100.0, 1.0).is_err());
    }

    #[test]
    fn mode_names_round_trip() {
        for m in ModeId::ALL {
            assert_eq!(ModeId::from_index(m.index()), Some(m));
            assert_eq!(ModeId::from_name(m.name()), Some(m));
        }
        assert_eq!(ModeId::from_index(5), None);
    }
}
