//! Per-section geometry: actuator placement and length limits, and the two conversions
//! between actuator lengths and section shape (continuous-backbone form).
//!
//! With actuator `i` at radius `d` and angle `sigma_i` (counter-clockwise from +x):
//!
//! ```text
//! l_i = s * (1 - kappa * d * cos(sigma_i - phi))
//!     = s - d * (a * cos(sigma_i) + b * sin(sigma_i))    with a = s*kappa*cos(phi),
//!                                                              b = s*kappa*sin(phi)
//! ```
//!
//! which is linear in `(s, a, b)`: `l = M (s, a, b)`. The geometry keeps `M^-1`, so
//! lengths → shape is one 3×3 product for any actuator angles. `a` and `b` are computed
//! from length *differences* `l_i - l_1` (the rows of `M^-1` for `a` and `b` sum to zero),
//! so equal lengths give exactly zero curvature: no false curvature from cancellation.
//! For the default angles this is exactly the closed form of Jones & Walker 2006,
//! `kappa = 2 sqrt(g) / (d (l1+l2+l3))` with `g` built from squared differences, and
//! `phi = atan2(sqrt(3) (l3 - l2), l2 + l3 - 2 l1)`.

use crate::error::{KinError, finite};
use crate::math::{atan2, cos, norm2, sin};
use crate::shape::SectionShape;

/// Default actuator angles: 0°, 120°, 240° counter-clockwise from +x (rad).
pub const DEFAULT_ACTUATOR_ANGLES_RAD: [f64; 3] = [
    0.0,
    2.0 * core::f64::consts::PI / 3.0,
    4.0 * core::f64::consts::PI / 3.0,
];

/// Slack allowed when checking lengths against limits (m), so that a shape computed *at*
/// a limit (e.g. by [`SectionGeometry::max_curvature_per_m`]) still counts as feasible
/// after rounding. Far below any physical resolution.
pub const LIMIT_SLACK_M: f64 = 1e-12;

/// Closed interval of actuator (or backbone) lengths, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthRange {
    /// Lower bound (m).
    pub min_m: f64,
    /// Upper bound (m).
    pub max_m: f64,
}

impl LengthRange {
    /// A checked range: finite and `0 < min_m <= max_m`.
    pub fn new(min_m: f64, max_m: f64) -> Result<Self, KinError> {
        finite(min_m)?;
        finite(max_m)?;
        if !(min_m > 0.0 && min_m <= max_m) {
            return Err(KinError::BadLengthLimits);
        }
        Ok(Self { min_m, max_m })
    }

    /// `true` if `v` lies in the range (with [`LIMIT_SLACK_M`]).
    #[must_use]
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min_m - LIMIT_SLACK_M && v <= self.max_m + LIMIT_SLACK_M
    }

    /// `v` clamped into the range (NaN maps to `min_m`).
    #[must_use]
    pub fn clamp(&self, v: f64) -> f64 {
        if v.is_nan() {
            self.min_m
        } else {
            v.clamp(self.min_m, self.max_m)
        }
    }
}

/// The physical description of one section. Sections of one arm may differ (OctArm
/// tapers toward the tip).
///
/// Built with [`SectionGeometry::new`] and refined with the `with_*` methods; every
/// constructor validates, so a `SectionGeometry` in hand is always usable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionGeometry {
    radius_m: f64,
    angles_rad: [f64; 3],
    limits: LengthRange,
    curvature_cap_per_m: f64,
    /// cos and sin of each actuator angle.
    cos_sigma: [f64; 3],
    sin_sigma: [f64; 3],
    /// Rows of M^-1: (s, a, b) = inv * l.
    inv: [[f64; 3]; 3],
}

impl SectionGeometry {
    /// A section with actuators at `actuator_radius_m` from the backbone, at the default
    /// angles, with actuator lengths limited to `limits`, and no curvature cap beyond
    /// what the limits imply.
    pub fn new(actuator_radius_m: f64, limits: LengthRange) -> Result<Self, KinError> {
        Self::build(
            actuator_radius_m,
            DEFAULT_ACTUATOR_ANGLES_RAD,
            limits,
            f64::INFINITY,
        )
    }

    /// The same section with other actuator angles (rad, counter-clockwise from +x).
    pub fn with_actuator_angles(self, angles_rad: [f64; 3]) -> Result<Self, KinError> {
        Self::build(
            self.radius_m,
            angles_rad,
            self.limits,
            self.curvature_cap_per_m,
        )
    }

    /// The same section with a configured curvature cap (1/m, > 0; `INFINITY` for none).
    pub fn with_curvature_cap(self, cap_per_m: f64) -> Result<Self, KinError> {
        if cap_per_m.is_nan() {
            return Err(KinError::NonFinite);
        }
        if cap_per_m <= 0.0 {
            return Err(KinError::NegativeCurvature);
        }
        Self::build(self.radius_m, self.angles_rad, self.limits, cap_per_m)
    }

    fn build(
        radius_m: f64,
        angles_rad: [f64; 3],
        limits: LengthRange,
        curvature_cap_per_m: f64,
    ) -> Result<Self, KinError> {
        finite(radius_m)?;
        for a in angles_rad {
            finite(a)?;
        }
        LengthRange::new(limits.min_m, limits.max_m)?;
        if radius_m <= 0.0 {
            return Err(KinError::NonPositiveRadius);
        }
        let cos_sigma = angles_rad.map(cos);
        let sin_sigma = angles_rad.map(sin);
        // M rows: [1, -d cos sigma_i, -d sin sigma_i].
        let m = [0, 1, 2].map(|i| [1.0, -radius_m * cos_sigma[i], -radius_m * sin_sigma[i]]);
        let inv = invert3(&m, radius_m * radius_m).ok_or(KinError::DegenerateActuatorAngles)?;
        Ok(Self {
            radius_m,
            angles_rad,
            limits,
            curvature_cap_per_m,
            cos_sigma,
            sin_sigma,
            inv,
        })
    }

    /// Actuator radius d (m).
    #[must_use]
    pub fn actuator_radius_m(&self) -> f64 {
        self.radius_m
    }

    /// Actuator angles sigma_i (rad, counter-clockwise from +x).
    #[must_use]
    pub fn actuator_angles_rad(&self) -> [f64; 3] {
        self.angles_rad
    }

    /// Actuator length limits.
    #[must_use]
    pub fn length_limits(&self) -> LengthRange {
        self.limits
    }

    /// Configured curvature cap (1/m); `INFINITY` when none is set.
    #[must_use]
    pub fn curvature_cap_per_m(&self) -> f64 {
        self.curvature_cap_per_m
    }

    /// Actuator lengths → section shape (continuous-backbone form). Lengths must be
    /// finite and positive; they need not lie within the limits (see
    /// [`SectionGeometry::check_lengths`]). At zero curvature phi is 0.
    #[inline]
    pub fn lengths_to_shape(&self, lengths_m: [f64; 3]) -> Result<SectionShape, KinError> {
        for l in lengths_m {
            if finite(l)? <= 0.0 {
                return Err(KinError::NonPositiveLength);
            }
        }
        let (s, a, b) = self.backbone_and_bend(lengths_m);
        if !(s > 0.0) {
            return Err(KinError::NonPositiveLength);
        }
        let curvature_per_m = norm2(a, b) / s;
        let bend_plane_rad = if a == 0.0 && b == 0.0 {
            0.0
        } else {
            atan2(b, a)
        };
        Ok(SectionShape {
            length_m: s,
            curvature_per_m,
            bend_plane_rad,
        })
    }

    /// `(s, a, b)` with `a = s kappa cos phi`, `b = s kappa sin phi`, from lengths,
    /// computed from differences so that equal lengths give exactly `a = b = 0`.
    pub(crate) fn backbone_and_bend(&self, l: [f64; 3]) -> (f64, f64, f64) {
        let dev = [0.0, l[1] - l[0], l[2] - l[0]];
        let dot = |row: &[f64; 3]| row[1] * dev[1] + row[2] * dev[2];
        (
            l[0] + dot(&self.inv[0]),
            dot(&self.inv[1]),
            dot(&self.inv[2]),
        )
    }

    /// Rows of `M^-1`, mapping lengths to `(s, a, b)` (used by the Jacobians).
    pub(crate) fn inverse_rows(&self) -> &[[f64; 3]; 3] {
        &self.inv
    }

    /// Section shape → actuator lengths. Fails on invalid shapes and on shapes whose
    /// lengths would not be positive; does not check the limits.
    pub fn shape_to_lengths(&self, shape: &SectionShape) -> Result<[f64; 3], KinError> {
        shape.check()?;
        let lengths = self.lengths_unchecked(shape);
        if lengths.iter().any(|&l| !(l > 0.0)) {
            return Err(KinError::NonPositiveLength);
        }
        Ok(lengths)
    }

    fn lengths_unchecked(&self, shape: &SectionShape) -> [f64; 3] {
        let (cp, sp) = (cos(shape.bend_plane_rad), sin(shape.bend_plane_rad));
        let kd = shape.curvature_per_m * self.radius_m;
        [0, 1, 2].map(|i| {
            let c = self.cos_sigma[i] * cp + self.sin_sigma[i] * sp; // cos(sigma_i - phi)
            shape.length_m * (1.0 - kd * c)
        })
    }

    /// `Ok` if every length is finite and within the limits.
    pub fn check_lengths(&self, lengths_m: [f64; 3]) -> Result<(), KinError> {
        for l in lengths_m {
            if !self.limits.contains(finite(l)?) {
                return Err(KinError::OutOfLimits);
            }
        }
        Ok(())
    }

    /// `d * cos(sigma_i - phi)` for each actuator: how much actuator `i` shortens per
    /// unit of `s * kappa` in bend plane `phi`.
    fn lever_arms_m(&self, bend_plane_rad: f64) -> [f64; 3] {
        let (cp, sp) = (cos(bend_plane_rad), sin(bend_plane_rad));
        [0, 1, 2].map(|i| self.radius_m * (self.cos_sigma[i] * cp + self.sin_sigma[i] * sp))
    }

    /// The lever arms for the planar bend planes, `phi = 0` (`sign = 1`) and `phi = π`
    /// (`sign = -1`), without trigonometry: the synergies ask for these every tick.
    pub(crate) fn planar_lever_arms_m(&self, sign: f64) -> [f64; 3] {
        self.cos_sigma.map(|c| sign * self.radius_m * c)
    }

    /// The largest curvature (1/m) reachable at backbone length `length_m` in bend plane
    /// `bend_plane_rad` without any actuator leaving its limits, and at most the
    /// curvature cap. Fails with [`KinError::OutOfLimits`] if `length_m` itself lies
    /// outside the limits (then not even the straight section is feasible).
    pub fn max_curvature_per_m(&self, length_m: f64, bend_plane_rad: f64) -> Result<f64, KinError> {
        finite(bend_plane_rad)?;
        self.max_curvature_with_levers(length_m, self.lever_arms_m(bend_plane_rad))
    }

    pub(crate) fn max_curvature_with_levers(
        &self,
        length_m: f64,
        levers_m: [f64; 3],
    ) -> Result<f64, KinError> {
        finite(length_m)?;
        if length_m <= 0.0 {
            return Err(KinError::NonPositiveLength);
        }
        if !self.limits.contains(length_m) {
            return Err(KinError::OutOfLimits);
        }
        let s = length_m;
        let mut max = self.curvature_cap_per_m;
        for c in levers_m {
            // l_i = s - s*kappa*c: shortens if c > 0, lengthens if c < 0.
            let bound = if c > 0.0 {
                (s - self.limits.min_m) / (s * c)
            } else if c < 0.0 {
                (self.limits.max_m - s) / (s * -c)
            } else {
                f64::INFINITY
            };
            max = max.min(bound.max(0.0));
        }
        Ok(max)
    }

    /// The backbone lengths reachable at curvature `curvature_per_m` in bend plane
    /// `bend_plane_rad` with every actuator within its limits. Fails with
    /// [`KinError::OutOfLimits`] if there are none (or the curvature exceeds the cap).
    pub fn length_range_m(
        &self,
        curvature_per_m: f64,
        bend_plane_rad: f64,
    ) -> Result<LengthRange, KinError> {
        finite(bend_plane_rad)?;
        self.length_range_with_levers(curvature_per_m, self.lever_arms_m(bend_plane_rad))
    }

    pub(crate) fn length_range_with_levers(
        &self,
        curvature_per_m: f64,
        levers_m: [f64; 3],
    ) -> Result<LengthRange, KinError> {
        finite(curvature_per_m)?;
        if curvature_per_m < 0.0 {
            return Err(KinError::NegativeCurvature);
        }
        if curvature_per_m > self.curvature_cap_per_m {
            return Err(KinError::OutOfLimits);
        }
        let (mut lo, mut hi) = (0.0_f64, f64::INFINITY);
        for c in levers_m {
            // l_i = s * k_i with k_i = 1 - kappa*c.
            let k = 1.0 - curvature_per_m * c;
            if !(k > 0.0) {
                return Err(KinError::OutOfLimits);
            }
            lo = lo.max(self.limits.min_m / k);
            hi = hi.min(self.limits.max_m / k);
        }
        if lo > hi {
            return Err(KinError::OutOfLimits);
        }
        Ok(LengthRange {
            min_m: lo,
            max_m: hi,
        })
    }

    /// `true` if the shape is valid, its actuator lengths lie within the limits and its
    /// curvature is at most the cap (both with rounding slack).
    #[must_use]
    pub fn is_feasible(&self, shape: &SectionShape) -> bool {
        shape.check().is_ok()
            && shape.curvature_per_m <= self.curvature_cap_per_m * (1.0 + 1e-12)
            && self
                .lengths_unchecked(shape)
                .iter()
                .all(|&l| self.limits.contains(l))
    }

    /// The feasible shape nearest in the sense a controller wants: the length clamped
    /// into the limits first, then the curvature clamped to what that length allows, in
    /// the same bend plane. Non-finite fields are replaced (length by `l_min`, curvature
    /// by 0, phi by 0), so the result is always feasible.
    #[must_use]
    pub fn clamp_shape(&self, shape: &SectionShape) -> SectionShape {
        let phi = if shape.bend_plane_rad.is_finite() {
            shape.bend_plane_rad
        } else {
            0.0
        };
        let s = self.limits.clamp(shape.length_m);
        let kappa = if shape.curvature_per_m.is_finite() {
            shape.curvature_per_m.max(0.0)
        } else {
            0.0
        };
        let max = self.max_curvature_per_m(s, phi).unwrap_or(0.0);
        SectionShape {
            length_m: s,
            curvature_per_m: kappa.min(max),
            bend_plane_rad: phi,
        }
    }
}

/// Inverse of a 3×3 matrix, or `None` if its determinant is negligible relative to
/// `scale` (the determinant's natural size).
fn invert3(m: &[[f64; 3]; 3], scale: f64) -> Option<[[f64; 3]; 3]> {
    let c = |r: usize, k: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
        m[r1][k1] * m[r2][k2] - m[r1][k2] * m[r2][k1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    if !(det.abs() > 1e-6 * scale) {
        return None;
    }
    // inverse = adjugate / det; adjugate[i][j] = cofactor[j][i].
    Some([0, 1, 2].map(|i| [0, 1, 2].map(|j| c(j, i) / det)))
}
