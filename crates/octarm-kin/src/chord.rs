//! The Jones & Walker (2006) "n spacers" form: actuators run as straight chords between
//! `n` spacer disks instead of following the backbone's arc.
//!
//! Each of the `n` segments of a section is an arc of angle `theta/n`; an actuator at
//! radius `r_i = 1/kappa - d cos(sigma_i - phi)` from the centre of curvature spans it as a
//! chord `2 r_i sin(theta/2n)`. Summed over the segments:
//!
//! ```text
//! l_i = s_c (1 - kappa d cos(sigma_i - phi)),   s_c = s · sinc(kappa s / 2n)
//! ```
//!
//! i.e. the continuous-backbone map with the arc length `s` replaced by the chord length
//! `s_c`. So lengths → shape is the continuous form followed by
//! `s = (2n/kappa) asin(kappa s_c / 2n)` (with the default angles this is Jones & Walker's
//! `s = (n d S / sqrt(g)) asin(sqrt(g) / (3 n d))`), and it tends to the continuous form
//! as `n → ∞`. Worth having where a section has few spacers (short chords sag inward).

use crate::error::KinError;
use crate::geometry::SectionGeometry;
use crate::math::{asin, sinc};
use crate::shape::SectionShape;

impl SectionGeometry {
    /// Actuator lengths → shape with `spacers` (n ≥ 1) spacer disks per section.
    /// Fails like [`SectionGeometry::lengths_to_shape`], with [`KinError::OutOfLimits`]
    /// for `spacers = 0`, and with [`KinError::OutOfLimits`] when the lengths are
    /// impossible for chords (a segment would bend past a half turn).
    pub fn lengths_to_shape_chord(
        &self,
        lengths_m: [f64; 3],
        spacers: u32,
    ) -> Result<SectionShape, KinError> {
        if spacers == 0 {
            return Err(KinError::OutOfLimits);
        }
        let continuous = self.lengths_to_shape(lengths_m)?;
        let two_n = 2.0 * f64::from(spacers);
        let x = continuous.curvature_per_m * continuous.length_m / two_n; // = sin(theta / 2n)
        if x > 1.0 {
            return Err(KinError::OutOfLimits);
        }
        // s = s_c · asin(x)/x, smooth at x = 0.
        let ratio = if x < 1e-4 {
            1.0 + x * x / 6.0
        } else {
            asin(x) / x
        };
        Ok(SectionShape {
            length_m: continuous.length_m * ratio,
            ..continuous
        })
    }

    /// Shape → actuator lengths with `spacers` (n ≥ 1) spacer disks per section. Fails
    /// like [`SectionGeometry::shape_to_lengths`], and for `spacers = 0`.
    pub fn shape_to_lengths_chord(
        &self,
        shape: &SectionShape,
        spacers: u32,
    ) -> Result<[f64; 3], KinError> {
        if spacers == 0 {
            return Err(KinError::OutOfLimits);
        }
        shape.check()?;
        let half_segment = shape.bend_angle_rad() / (2.0 * f64::from(spacers));
        let chord = SectionShape {
            length_m: shape.length_m * sinc(half_segment),
            ..*shape
        };
        self.shape_to_lengths(&chord)
    }
}
