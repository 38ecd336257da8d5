//! The shared primitives every mode is written from: the arm's state as a validated view
//! ([`Arm`]), per-section motions that saturate at the section's feasible limits
//! ([`Arm::drive_curvature`], [`Arm::straighten`], [`Arm::drive_length`]) and the
//! selection helpers of the paper's algorithms ([`Arm::most_distal_not_at_max`], …).
//!
//! ## Limits, and starting outside them
//!
//! A motion never leaves the feasible set of octarm-kin (actuator length limits and the
//! curvature cap), and a section that is *already* outside it (a shape set by hand, or
//! a length changed after a curvature) is never driven further out; it may only move
//! back in:
//! - curvature moves within `planar_curvature_range_per_m(length)`; a curvature beyond
//!   that range may move toward it but not away. If the length itself is outside the
//!   limits, curvature may only move toward zero (straightening is what brings every
//!   actuator back toward the backbone length);
//! - length moves within `planar_length_range_m(curvature)`; a length outside it may move
//!   toward it but not away. If no length is feasible at the current curvature, the
//!   length does not move (straighten first).
//!
//! ## Time, not amounts
//!
//! Every motion is "this rate for this time". A [`Motion`] reports how much of the time
//! it used before it reached its bound and how much remains; a mode hands the
//! remainder to the next section in its order, which is what makes the result
//! independent of the tick rate.

use core::cell::Cell;

use octarm_kin::{PlanarShape, SectionGeometry, Side};

use crate::error::SynergyError;
use crate::report::{Activity, StepReport};
use crate::set::{MAX_SECTIONS, SectionSet};

/// Why a motion stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stop {
    /// It used all its time without reaching a bound (or it had no rate or no time).
    Free,
    /// It reached (or started at) a feasibility limit.
    Limit,
    /// It straightened the section to zero curvature.
    Zero,
}

/// The result of driving one section for a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Time spent moving (s).
    pub used_s: f64,
    /// Time left over after reaching the bound (s), `dt - used` (0 if it never reached it).
    pub remaining_s: f64,
    /// Why it stopped.
    pub stop: Stop,
}

impl Motion {
    const fn idle(dt_s: f64) -> Self {
        Self {
            used_s: 0.0,
            remaining_s: dt_s,
            stop: Stop::Free,
        }
    }
}

/// A validated, mutable view of the arm: one [`SectionGeometry`] and one
/// [`PlanarShape`] per section, index 0 = base. It also records which sections the
/// primitives moved and which reached a limit, for the [`StepReport`].
#[derive(Debug)]
pub struct Arm<'a> {
    geometry: &'a [SectionGeometry],
    shapes: &'a mut [PlanarShape],
    moved: SectionSet,
    at_limit: SectionSet,
    /// Feasible maximum curvature per section toward (right, left) at its current length,
    /// computed on first use (NaN = not yet; `-1` = the length is infeasible). Depends on
    /// the length only, so [`Arm::drive_length`] clears it.
    max_cache: [[Cell<f64>; 2]; MAX_SECTIONS],
}

/// The step of `value` toward `bound` at `rate` for `dt_s`: time to the bound, new value.
/// `rate` must be non-zero and point from `value` toward `bound` (else: already there).
fn advance(value: f64, bound: f64, rate: f64, dt_s: f64, at_bound: Stop) -> (f64, Motion) {
    if rate == 0.0 || dt_s.is_nan() || dt_s < 0.0 {
        return (value, Motion::idle(dt_s.max(0.0)));
    }
    let room = if rate > 0.0 {
        bound - value
    } else {
        value - bound
    };
    if room.is_nan() || room <= 0.0 {
        return (
            value,
            Motion {
                used_s: 0.0,
                remaining_s: dt_s,
                stop: at_bound,
            },
        );
    }
    let t_bound = room / rate.abs();
    if dt_s >= t_bound {
        (
            bound,
            Motion {
                used_s: t_bound,
                remaining_s: dt_s - t_bound,
                stop: at_bound,
            },
        )
    } else {
        let v = value + rate * dt_s;
        let v = if rate > 0.0 {
            v.min(bound)
        } else {
            v.max(bound)
        };
        (
            v,
            Motion {
                used_s: dt_s,
                remaining_s: 0.0,
                stop: Stop::Free,
            },
        )
    }
}

/// Time (s) `rate` needs to take `value` to `bound` (0 if already there, infinite for
/// zero rate). Same arithmetic as [`advance`], so driving for exactly this time lands
/// on the bound.
fn time_to(value: f64, bound: f64, rate: f64) -> f64 {
    if rate == 0.0 {
        return f64::INFINITY;
    }
    let room = if rate > 0.0 {
        bound - value
    } else {
        value - bound
    };
    if room > 0.0 { room / rate.abs() } else { 0.0 }
}

impl<'a> Arm<'a> {
    /// Checks that the slices match, hold 1..=[`MAX_SECTIONS`] sections, and every shape is
    /// finite with a positive length. Shapes outside the feasible limits are accepted
    /// (see the module docs for what the primitives do with them).
    pub fn new(
        geometry: &'a [SectionGeometry],
        shapes: &'a mut [PlanarShape],
    ) -> Result<Self, SynergyError> {
        if geometry.len() != shapes.len() {
            return Err(SynergyError::SectionCountMismatch);
        }
        if shapes.is_empty() {
            return Err(SynergyError::NoSections);
        }
        if shapes.len() > MAX_SECTIONS {
            return Err(SynergyError::TooManySections);
        }
        for (i, s) in shapes.iter().enumerate() {
            let section = i as u8;
            if !s.length_m.is_finite() || !s.signed_curvature_per_m.is_finite() {
                return Err(SynergyError::NonFiniteShape { section });
            }
            if s.length_m <= 0.0 {
                return Err(SynergyError::NonPositiveLength { section });
            }
        }
        Ok(Self {
            geometry,
            shapes,
            moved: SectionSet::EMPTY,
            at_limit: SectionSet::EMPTY,
            max_cache: core::array::from_fn(|_| [Cell::new(f64::NAN), Cell::new(f64::NAN)]),
        })
    }

    /// Number of sections (1..=16).
    #[must_use]
    pub fn section_count(&self) -> usize {
        self.shapes.len()
    }

    /// Every section of this arm.
    #[must_use]
    pub fn all(&self) -> SectionSet {
        SectionSet::all(self.shapes.len())
    }

    /// The shapes, base first.
    #[must_use]
    pub fn shapes(&self) -> &[PlanarShape] {
        self.shapes
    }

    /// The geometry, base first.
    #[must_use]
    pub fn geometry(&self) -> &[SectionGeometry] {
        self.geometry
    }

    /// The shape of section `i`, if it exists.
    #[must_use]
    pub fn shape(&self, i: usize) -> Option<PlanarShape> {
        self.shapes.get(i).copied()
    }

    /// Sections moved so far by this view's primitives.
    #[must_use]
    pub fn moved(&self) -> SectionSet {
        self.moved
    }

    /// Sections driven against a limit so far by this view's primitives.
    #[must_use]
    pub fn at_limit(&self) -> SectionSet {
        self.at_limit
    }

    /// The report of a step: what the primitives recorded, plus the mode's phase and
    /// unused time.
    #[must_use]
    pub fn report(&self, activity: Activity, unused_s: f64) -> StepReport {
        StepReport {
            moved: self.moved,
            at_limit: self.at_limit,
            activity,
            unused_s,
        }
    }

    fn k(&self, i: usize) -> f64 {
        self.shapes.get(i).map_or(0.0, |s| s.signed_curvature_per_m)
    }

    // ---- limits -------------------------------------------------------------------

    /// Curvature of section `i` toward `side` (1/m): `side.sign() × signed curvature`;
    /// negative when it is curved the other way. 0 for a missing section.
    #[must_use]
    pub fn curvature_toward(&self, i: usize, side: Side) -> f64 {
        side.sign() * self.k(i)
    }

    /// The curvature toward `side` (1/m) beyond which section `i` is not driven: the
    /// feasible maximum at its current length, or — if it already lies beyond that, or
    /// its length is outside the limits — where it is now (no further out), and at least 0
    /// when the length is infeasible.
    #[must_use]
    pub fn curvature_bound_toward(&self, i: usize, side: Side) -> f64 {
        let c = self.curvature_toward(i, side);
        match self.feasible_max_toward(i, side) {
            Some(max) => max.max(c),
            None => c.max(0.0),
        }
    }

    /// The feasible maximum curvature toward `side` at section `i`'s current length
    /// (cached), `None` if the length is outside the limits (or `i` is out of range).
    fn feasible_max_toward(&self, i: usize, side: Side) -> Option<f64> {
        let cell = &self.max_cache.get(i)?[usize::from(side == Side::Left)];
        let mut max = cell.get();
        if max.is_nan() {
            let (g, s) = (self.geometry.get(i)?, self.shapes.get(i)?);
            max = g
                .max_planar_curvature_per_m(s.length_m, side)
                .unwrap_or(-1.0);
            cell.set(max);
        }
        (max >= 0.0).then_some(max)
    }

    /// `true` if section `i` cannot curve further toward `side` (the paper's "at maximum
    /// curvature").
    #[must_use]
    pub fn is_at_max(&self, i: usize, side: Side) -> bool {
        self.curvature_toward(i, side) >= self.curvature_bound_toward(i, side)
    }

    /// `true` if section `i` has exactly zero curvature (the primitives land on 0 exactly).
    #[must_use]
    pub fn is_straight(&self, i: usize) -> bool {
        self.k(i) == 0.0
    }

    /// `true` if every section of `set` is straight.
    #[must_use]
    pub fn all_straight(&self, set: SectionSet) -> bool {
        set.within(self.section_count())
            .proximal_to_distal()
            .all(|i| self.is_straight(i))
    }

    /// The side section `i` curves to, `None` when straight.
    #[must_use]
    pub fn side_of(&self, i: usize) -> Option<Side> {
        Side::of(self.k(i))
    }

    /// The backbone lengths section `i` may be driven within at its current curvature, or
    /// `None` if no length is feasible there.
    fn length_bounds(&self, i: usize) -> Option<(f64, f64)> {
        let (g, s) = (self.geometry.get(i)?, self.shapes.get(i)?);
        let r = g.planar_length_range_m(s.signed_curvature_per_m).ok()?;
        // Never further out: a length outside the range bounds its own side.
        Some((r.min_m.min(s.length_m), r.max_m.max(s.length_m)))
    }

    fn record(&mut self, i: usize, changed: bool, m: &Motion) {
        if changed {
            self.moved = self.moved.with(i);
        }
        if m.stop == Stop::Limit {
            self.at_limit = self.at_limit.with(i);
        }
    }

    // ---- motions ------------------------------------------------------------------

    /// Time (s) until signed curvature rate `rate_per_m_s` takes section `i` to its bound
    /// (0 if it is already there). Driving for exactly this time lands on the bound.
    #[must_use]
    pub fn curvature_time_to_limit(&self, i: usize, rate_per_m_s: f64) -> f64 {
        let side = if rate_per_m_s >= 0.0 {
            Side::Right
        } else {
            Side::Left
        };
        let bound = side.sign() * self.curvature_bound_toward(i, side);
        time_to(self.k(i), bound, rate_per_m_s)
    }

    /// Time (s) until straightening at `speed_per_m_s` takes section `i` to zero.
    #[must_use]
    pub fn straighten_time(&self, i: usize, speed_per_m_s: f64) -> f64 {
        let k = self.k(i);
        time_to(k, 0.0, -k.signum() * speed_per_m_s.abs())
    }

    /// Changes the signed curvature of section `i` at `rate_per_m_s` (1/(m·s); `> 0`
    /// toward the right) for `dt_s`, saturating at the feasible limit on that side. The
    /// motion passes through zero: a left-curved section driven right straightens and
    /// then curves right.
    pub fn drive_curvature(&mut self, i: usize, rate_per_m_s: f64, dt_s: f64) -> Motion {
        if i >= self.section_count() {
            return Motion::idle(dt_s);
        }
        let side = if rate_per_m_s >= 0.0 {
            Side::Right
        } else {
            Side::Left
        };
        let bound = side.sign() * self.curvature_bound_toward(i, side);
        let k = self.k(i);
        let (new, m) = advance(k, bound, rate_per_m_s, dt_s, Stop::Limit);
        self.shapes[i].signed_curvature_per_m = new;
        self.record(i, new != k, &m);
        m
    }

    /// Decreases the curvature magnitude of section `i` at `speed_per_m_s` (1/(m·s),
    /// sign ignored) for `dt_s`, stopping exactly at zero, whichever side it curves to.
    pub fn straighten(&mut self, i: usize, speed_per_m_s: f64, dt_s: f64) -> Motion {
        if i >= self.section_count() {
            return Motion::idle(dt_s);
        }
        let k = self.k(i);
        let (new, m) = advance(k, 0.0, -k.signum() * speed_per_m_s.abs(), dt_s, Stop::Zero);
        let m = if k == 0.0 {
            Motion {
                stop: Stop::Zero,
                ..m
            }
        } else {
            m
        };
        self.shapes[i].signed_curvature_per_m = new;
        self.record(i, new != k, &m);
        m
    }

    /// Changes the backbone length of section `i` at `rate_m_s` (m/s; `> 0` lengthens)
    /// for `dt_s`, saturating at the lengths feasible at its current curvature.
    pub fn drive_length(&mut self, i: usize, rate_m_s: f64, dt_s: f64) -> Motion {
        if i >= self.section_count() || rate_m_s == 0.0 {
            return Motion::idle(dt_s);
        }
        let s = self.shapes[i].length_m;
        let Some((lo, hi)) = self.length_bounds(i) else {
            let m = Motion {
                used_s: 0.0,
                remaining_s: dt_s,
                stop: Stop::Limit,
            };
            self.record(i, false, &m);
            return m;
        };
        let bound = if rate_m_s > 0.0 { hi } else { lo };
        let (new, m) = advance(s, bound, rate_m_s, dt_s, Stop::Limit);
        self.shapes[i].length_m = new;
        if new != s {
            for cell in &self.max_cache[i] {
                cell.set(f64::NAN);
            }
        }
        self.record(i, new != s, &m);
        m
    }

    // ---- selection ----------------------------------------------------------------

    /// The most distal section of `set` that is not at maximum curvature toward `side`.
    #[must_use]
    pub fn most_distal_not_at_max(&self, set: SectionSet, side: Side) -> Option<usize> {
        set.within(self.section_count())
            .distal_to_proximal()
            .find(|&i| !self.is_at_max(i, side))
    }

    /// The most proximal section of `set` that is not at maximum curvature toward `side`.
    #[must_use]
    pub fn most_proximal_not_at_max(&self, set: SectionSet, side: Side) -> Option<usize> {
        set.within(self.section_count())
            .proximal_to_distal()
            .find(|&i| !self.is_at_max(i, side))
    }

    /// The most proximal section of `set` that is not at zero curvature.
    #[must_use]
    pub fn most_proximal_not_straight(&self, set: SectionSet) -> Option<usize> {
        set.within(self.section_count())
            .proximal_to_distal()
            .find(|&i| !self.is_straight(i))
    }

    /// The most distal section of `set` that is not at zero curvature.
    #[must_use]
    pub fn most_distal_not_straight(&self, set: SectionSet) -> Option<usize> {
        set.within(self.section_count())
            .distal_to_proximal()
            .find(|&i| !self.is_straight(i))
    }
}

#[cfg(test)]
mod tests {
    use octarm_kin::LengthRange;

    use super::*;

    fn geometry() -> SectionGeometry {
        SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4).expect("range")).expect("geometry")
    }

    /// The maximum curvature depends on the length: after a length change the cached
    /// maximum is recomputed, so curvature is never driven to the old length's limit.
    #[test]
    fn length_change_refreshes_the_curvature_limit() {
        let g = [geometry()];
        let mut shapes = [PlanarShape::straight(0.3)];
        let mut arm = Arm::new(&g, &mut shapes).expect("valid arm");
        let at = |s: f64| {
            g[0].max_planar_curvature_per_m(s, Side::Right)
                .expect("feasible")
        };
        assert_eq!(arm.curvature_bound_toward(0, Side::Right), at(0.3));
        let m = arm.drive_length(0, 0.05, 1.0);
        assert_eq!(
            (m.stop, arm.shape(0).map(|s| s.length_m)),
            (Stop::Free, Some(0.35))
        );
        assert!(at(0.35) < at(0.3));
        assert_eq!(arm.curvature_bound_toward(0, Side::Right), at(0.35));
        let m = arm.drive_curvature(0, 100.0, 1.0);
        assert_eq!(m.stop, Stop::Limit);
        assert_eq!(
            arm.shape(0).map(|s| s.signed_curvature_per_m),
            Some(at(0.35))
        );
        assert!(g[0].is_planar_feasible(&shapes[0]));
    }

    /// Motions report the time they used and why they stopped, and land exactly on the
    /// bound; zero is reached exactly when straightening.
    #[test]
    fn motions_report_time_and_stop() {
        let g = [geometry(); 2];
        let mut shapes = [PlanarShape::straight(0.3); 2];
        let max = g[0]
            .max_planar_curvature_per_m(0.3, Side::Left)
            .expect("feasible");
        let mut arm = Arm::new(&g, &mut shapes).expect("valid arm");
        let m = arm.drive_curvature(1, -2.0, 1.0);
        assert_eq!(
            m,
            Motion {
                used_s: 1.0,
                remaining_s: 0.0,
                stop: Stop::Free
            }
        );
        let t = arm.curvature_time_to_limit(1, -2.0);
        assert!((t - (max - 2.0) / 2.0).abs() < 1e-12);
        let m = arm.drive_curvature(1, -2.0, 100.0);
        assert_eq!(
            (m.used_s, m.remaining_s, m.stop),
            (t, 100.0 - t, Stop::Limit)
        );
        assert_eq!(arm.curvature_toward(1, Side::Left), max);
        assert!(arm.is_at_max(1, Side::Left) && !arm.is_at_max(1, Side::Right));
        let m = arm.straighten(1, 3.0, 100.0);
        assert_eq!(m.stop, Stop::Zero);
        assert!((m.used_s - max / 3.0).abs() < 1e-12);
        assert!(arm.is_straight(1));
        assert_eq!(arm.moved().bits(), 0b10);
        assert_eq!(arm.at_limit().bits(), 0b10);
        assert_eq!(arm.straighten(0, 3.0, 1.0).stop, Stop::Zero);
        assert_eq!(arm.drive_curvature(7, 1.0, 1.0), Motion::idle(1.0));
    }
}
