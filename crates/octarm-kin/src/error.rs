//! The one error type of the kinematics core: small, `Copy`, no strings.

use core::fmt;

/// Why a kinematics call refused its input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum KinError {
    /// An input was NaN or infinite.
    NonFinite,
    /// A length (actuator or backbone) was zero or negative.
    NonPositiveLength,
    /// A curvature was negative where a magnitude (kappa >= 0) was expected.
    NegativeCurvature,
    /// An actuator radius was zero or negative.
    NonPositiveRadius,
    /// Actuator length limits are empty or not positive (`0 < l_min <= l_max` fails).
    BadLengthLimits,
    /// Actuator angles do not span the plane (two of them coincide or are opposite and
    /// collinear), so lengths cannot be turned into a shape.
    DegenerateActuatorAngles,
    /// A value lies outside the section's feasible set (actuator length limits or the
    /// curvature cap).
    OutOfLimits,
    /// A slice passed in (shapes, output poses, Jacobian blocks) has the wrong length.
    SliceLength,
    /// An arc position lies outside `[0, total length]`.
    ArcOutOfRange,
}

impl fmt::Display for KinError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "input is not finite",
            Self::NonPositiveLength => "length is zero or negative",
            Self::NegativeCurvature => "curvature magnitude is negative",
            Self::NonPositiveRadius => "actuator radius is zero or negative",
            Self::BadLengthLimits => "actuator length limits are not 0 < l_min <= l_max",
            Self::DegenerateActuatorAngles => "actuator angles do not span the plane",
            Self::OutOfLimits => "value is outside the section's feasible limits",
            Self::SliceLength => "slice has the wrong number of elements",
            Self::ArcOutOfRange => "arc position is outside the arm",
        })
    }
}

impl core::error::Error for KinError {}

/// `Ok(v)` if `v` is finite.
pub(crate) fn finite(v: f64) -> Result<f64, KinError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(KinError::NonFinite)
    }
}
