//! Section shapes: the spatial `(s, kappa, phi)` and the planar signed form.

use crate::error::{KinError, finite};

/// The constant-curvature shape of one section in its own base frame.
///
/// - `length_m` — backbone arc length s (m), > 0;
/// - `curvature_per_m` — curvature magnitude kappa (1/m), >= 0;
/// - `bend_plane_rad` — angle phi of the bend plane about the section's z axis,
///   measured from +x toward +y (rad). At `phi = 0` the section bends toward +x.
///   At `kappa = 0` phi carries no information; this crate reports 0 there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionShape {
    /// Backbone arc length s (m).
    pub length_m: f64,
    /// Curvature magnitude kappa (1/m), >= 0.
    pub curvature_per_m: f64,
    /// Bend-plane angle phi (rad) about z from +x.
    pub bend_plane_rad: f64,
}

impl SectionShape {
    /// A straight section of length `length_m`.
    #[must_use]
    pub const fn straight(length_m: f64) -> Self {
        Self {
            length_m,
            curvature_per_m: 0.0,
            bend_plane_rad: 0.0,
        }
    }

    /// A checked shape: finite, `s > 0`, `kappa >= 0`.
    pub fn new(length_m: f64, curvature_per_m: f64, bend_plane_rad: f64) -> Result<Self, KinError> {
        let shape = Self {
            length_m,
            curvature_per_m,
            bend_plane_rad,
        };
        shape.check()?;
        Ok(shape)
    }

    /// Checks the invariants of [`SectionShape::new`].
    pub fn check(&self) -> Result<(), KinError> {
        finite(self.length_m)?;
        finite(self.curvature_per_m)?;
        finite(self.bend_plane_rad)?;
        if self.length_m <= 0.0 {
            return Err(KinError::NonPositiveLength);
        }
        if self.curvature_per_m < 0.0 {
            return Err(KinError::NegativeCurvature);
        }
        Ok(())
    }

    /// Bending angle theta = kappa * s (rad).
    #[must_use]
    pub fn bend_angle_rad(&self) -> f64 {
        self.curvature_per_m * self.length_m
    }
}

/// The shape of one section confined to the arm's bend plane (the x–z plane of the
/// base frame), as the synergies see it.
///
/// `signed_curvature_per_m` > 0 is **right**, < 0 is **left** — see [`crate::planar`]
/// for the exact convention and its mapping to phi.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarShape {
    /// Backbone arc length s (m).
    pub length_m: f64,
    /// Signed curvature (1/m): positive bends right (toward +x), negative left.
    pub signed_curvature_per_m: f64,
}

impl PlanarShape {
    /// A straight planar section.
    #[must_use]
    pub const fn straight(length_m: f64) -> Self {
        Self {
            length_m,
            signed_curvature_per_m: 0.0,
        }
    }
}
