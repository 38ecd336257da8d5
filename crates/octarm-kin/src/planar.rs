//! The planar specialisation the synergies use: every section bends in the x–z plane of
//! the arm's base frame, and its curvature carries a sign.
//!
//! ## Left and right
//!
//! The paper names directions of curvature "relative to looking along the manipulator
//! toward the base". Stand at the tip, look down the backbone toward the base (along −z),
//! with +y pointing up in your view: +x is then on your **right**.
//!
//! ```text
//!          +y (up in the view)
//!           |
//!   left    |    right            viewer at the tip looking toward the base (−z)
//!  (−x) ----+---- (+x)
//!           |
//! ```
//!
//! - **right**: signed curvature **> 0**, bending toward +x: `phi = 0`;
//! - **left**: signed curvature **< 0**, bending toward −x: `phi = π`;
//! - straight: signed curvature 0, reported as `phi = 0`.
//!
//! Because every section's frame then only rotates about y, the whole arm stays in the
//! x–z plane, and shapes compose section after section as in the spatial case.

use core::f64::consts::PI;

use crate::error::KinError;
use crate::geometry::{LengthRange, SectionGeometry};
use crate::shape::{PlanarShape, SectionShape};

/// Which way a planar section curves, seen from the tip looking toward the base.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// Toward −x (`phi = π`, negative signed curvature).
    Left,
    /// Toward +x (`phi = 0`, positive signed curvature).
    Right,
}

impl Side {
    /// The bend-plane angle phi of this side (rad).
    #[must_use]
    pub fn bend_plane_rad(self) -> f64 {
        match self {
            Self::Left => PI,
            Self::Right => 0.0,
        }
    }

    /// +1 for right, −1 for left: the sign this side gives a curvature magnitude.
    #[must_use]
    pub fn sign(self) -> f64 {
        match self {
            Self::Left => -1.0,
            Self::Right => 1.0,
        }
    }

    /// The other side.
    #[must_use]
    pub fn opposite(self) -> Self {
        match self {
            Self::Left => Self::Right,
            Self::Right => Self::Left,
        }
    }

    /// The side a signed curvature points to, `None` when it is zero (or NaN).
    #[must_use]
    pub fn of(signed_curvature_per_m: f64) -> Option<Self> {
        if signed_curvature_per_m > 0.0 {
            Some(Self::Right)
        } else if signed_curvature_per_m < 0.0 {
            Some(Self::Left)
        } else {
            None
        }
    }
}

impl PlanarShape {
    /// The spatial shape: `kappa = |k|`, `phi = 0` for `k >= 0` and `π` for `k < 0`.
    #[must_use]
    pub fn to_spatial(&self) -> SectionShape {
        let side = Side::of(self.signed_curvature_per_m).unwrap_or(Side::Right);
        SectionShape {
            length_m: self.length_m,
            curvature_per_m: self.signed_curvature_per_m.abs(),
            bend_plane_rad: side.bend_plane_rad(),
        }
    }
}

impl SectionGeometry {
    /// Largest curvature magnitude (1/m) reachable toward `side` at backbone length
    /// `length_m` — where the synergies' "at maximum curvature" comes from.
    pub fn max_planar_curvature_per_m(&self, length_m: f64, side: Side) -> Result<f64, KinError> {
        self.max_curvature_with_levers(length_m, self.planar_lever_arms_m(side.sign()))
    }

    /// The signed-curvature interval `[-max_left, max_right]` (1/m) reachable at
    /// `length_m`.
    pub fn planar_curvature_range_per_m(&self, length_m: f64) -> Result<(f64, f64), KinError> {
        Ok((
            -self.max_planar_curvature_per_m(length_m, Side::Left)?,
            self.max_planar_curvature_per_m(length_m, Side::Right)?,
        ))
    }

    /// The backbone lengths reachable at a signed curvature.
    pub fn planar_length_range_m(
        &self,
        signed_curvature_per_m: f64,
    ) -> Result<LengthRange, KinError> {
        let side = Side::of(signed_curvature_per_m).unwrap_or(Side::Right);
        self.length_range_with_levers(
            signed_curvature_per_m.abs(),
            self.planar_lever_arms_m(side.sign()),
        )
    }

    /// Planar shape → actuator lengths, `l_i = s (1 - k d cos sigma_i)` (no trigonometry).
    /// Fails like [`SectionGeometry::shape_to_lengths`].
    pub fn planar_to_lengths(&self, shape: &PlanarShape) -> Result<[f64; 3], KinError> {
        shape.to_spatial().check()?;
        let lengths = self.planar_lengths_unchecked(shape);
        if lengths.iter().any(|&l| !(l > 0.0)) {
            return Err(KinError::NonPositiveLength);
        }
        Ok(lengths)
    }

    fn planar_lengths_unchecked(&self, shape: &PlanarShape) -> [f64; 3] {
        let levers = self.planar_lever_arms_m(1.0);
        levers.map(|c| shape.length_m * (1.0 - shape.signed_curvature_per_m * c))
    }

    /// `true` if the planar shape is feasible (see [`SectionGeometry::is_feasible`]).
    #[must_use]
    pub fn is_planar_feasible(&self, shape: &PlanarShape) -> bool {
        shape.to_spatial().check().is_ok()
            && shape.signed_curvature_per_m.abs() <= self.curvature_cap_per_m() * (1.0 + 1e-12)
            && self
                .planar_lengths_unchecked(shape)
                .iter()
                .all(|&l| self.length_limits().contains(l))
    }

    /// The planar shape clamped into the feasible set: length first, then curvature on
    /// the same side. Non-finite fields are replaced (length by `l_min`, curvature by 0).
    #[must_use]
    pub fn clamp_planar(&self, shape: &PlanarShape) -> PlanarShape {
        let s = self.length_limits().clamp(shape.length_m);
        let k = if shape.signed_curvature_per_m.is_finite() {
            shape.signed_curvature_per_m
        } else {
            0.0
        };
        let side = Side::of(k).unwrap_or(Side::Right);
        let max = self.max_planar_curvature_per_m(s, side).unwrap_or(0.0);
        PlanarShape {
            length_m: s,
            signed_curvature_per_m: side.sign() * k.abs().min(max),
        }
    }
}

impl SectionShape {
    /// The planar shape seen in the x–z plane: the curvature vector projected onto x
    /// (`k = kappa cos phi`). Exact for shapes made by [`PlanarShape::to_spatial`]; for
    /// a measured shape slightly out of plane it drops the out-of-plane part.
    #[must_use]
    pub fn to_planar(&self) -> PlanarShape {
        PlanarShape {
            length_m: self.length_m,
            signed_curvature_per_m: self.curvature_per_m * crate::math::cos(self.bend_plane_rad),
        }
    }
}
