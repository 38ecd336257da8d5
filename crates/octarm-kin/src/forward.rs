//! Forward kinematics: one section's transform in SE(3), and chains of N sections (tip
//! pose, the pose of every section end, and backbone points at any arc position).
//!
//! Section `i` is expressed in the frame at the tip of section `i-1` (the base frame for
//! section 0), so `T_tip = T_0 · T_1 · … · T_{N-1}`. Nothing allocates: chains are slices,
//! outputs are written into caller-provided slices.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use crate::error::KinError;
use crate::math::{sinc_from_sin, sincos};
use crate::shape::{PlanarShape, SectionShape};

/// A rigid transform (rotation as a unit quaternion, translation in metres).
pub type Pose = Isometry3<f64>;

/// Anything that describes one section's shape: the spatial [`SectionShape`] or the
/// planar [`PlanarShape`]. Lets every chain function take either kind of slice.
pub trait Section {
    /// The spatial shape `(s, kappa, phi)`.
    fn spatial(&self) -> SectionShape;
}

impl Section for SectionShape {
    #[inline]
    fn spatial(&self) -> SectionShape {
        *self
    }
}

impl Section for PlanarShape {
    #[inline]
    fn spatial(&self) -> SectionShape {
        self.to_spatial()
    }
}

/// The transform from a section's base frame to its tip frame:
/// `T = Rz(phi) · [Ry(theta), p] · Rz(-phi)` with `theta = kappa s`, written with
/// `sinc` forms so that it is exact and smooth through `kappa = 0`:
///
/// ```text
/// rotation:    theta about the axis n = (-sin phi, cos phi, 0)
/// translation: p = ( cos phi · s·theta·versinc(theta),
///                    sin phi · s·theta·versinc(theta),
///                    s·sinc(theta) )
/// ```
/// (`versinc(x) = (1 - cos x)/x²`). Fails on a shape that [`SectionShape::check`]
/// rejects.
#[inline]
pub fn section_transform(shape: &SectionShape) -> Result<Pose, KinError> {
    shape.check()?;
    Ok(transform_unchecked(
        shape.length_m,
        shape.curvature_per_m,
        shape.bend_plane_rad,
    ))
}

/// The transform of the first `arc_m` metres of a section with curvature `kappa` in
/// plane `phi` (no validation).
#[inline]
pub(crate) fn transform_unchecked(arc_m: f64, kappa: f64, phi: f64) -> Pose {
    let theta = kappa * arc_m;
    let (sp, cp) = sincos(phi);
    let half = 0.5 * theta;
    let (sh, ch) = sincos(half);
    // With q = sinc(theta/2): sinc(theta) = q cos(theta/2), versinc(theta) = q²/2.
    let q = sinc_from_sin(half, sh);
    let offset = arc_m * theta * 0.5 * q * q;
    let axial = arc_m * q * ch;
    let rotation = UnitQuaternion::new_unchecked(Quaternion::new(ch, -sp * sh, cp * sh, 0.0));
    Isometry3::from_parts(Translation3::new(cp * offset, sp * offset, axial), rotation)
}

/// The pose of the arm's tip in the base frame.
pub fn tip_pose<S: Section>(shapes: &[S]) -> Result<Pose, KinError> {
    let mut pose = Pose::identity();
    for s in shapes {
        pose *= section_transform(&s.spatial())?;
    }
    Ok(pose)
}

/// The pose of every section's tip in the base frame: `out[i]` is the end of section
/// `i`. `out` must be exactly as long as `shapes`.
pub fn section_end_poses<S: Section>(shapes: &[S], out: &mut [Pose]) -> Result<(), KinError> {
    if out.len() != shapes.len() {
        return Err(KinError::SliceLength);
    }
    let mut pose = Pose::identity();
    for (s, o) in shapes.iter().zip(out.iter_mut()) {
        pose *= section_transform(&s.spatial())?;
        *o = pose;
    }
    Ok(())
}

/// Total backbone length of the arm (m).
#[must_use]
pub fn total_length_m<S: Section>(shapes: &[S]) -> f64 {
    shapes.iter().map(|s| s.spatial().length_m).sum()
}

/// The backbone frame at arc position `arc_m` from the base (0 ≤ arc ≤ total length):
/// z along the backbone tangent. What a renderer samples to draw the arm smoothly.
pub fn backbone_pose<S: Section>(shapes: &[S], arc_m: f64) -> Result<Pose, KinError> {
    let arc_m = crate::error::finite(arc_m)?;
    let total = total_length_m(shapes);
    if !(0.0..=total * (1.0 + 1e-12)).contains(&arc_m) {
        return Err(KinError::ArcOutOfRange);
    }
    let mut pose = Pose::identity();
    let mut remaining = arc_m;
    for s in shapes {
        let shape = s.spatial();
        shape.check()?;
        if remaining <= shape.length_m {
            return Ok(
                pose * transform_unchecked(remaining, shape.curvature_per_m, shape.bend_plane_rad)
            );
        }
        pose *= transform_unchecked(shape.length_m, shape.curvature_per_m, shape.bend_plane_rad);
        remaining -= shape.length_m;
    }
    Ok(pose)
}

/// The backbone point at arc position `arc_m` from the base, in the base frame.
pub fn backbone_point<S: Section>(shapes: &[S], arc_m: f64) -> Result<Point3<f64>, KinError> {
    backbone_pose(shapes, arc_m).map(|p| Point3::from(p.translation.vector))
}

/// Fills `out` with points evenly spaced in arc length from the base (`out[0]`) to the
/// tip (`out[len-1]`): a polyline for drawing. Cost O(N + len).
pub fn sample_backbone<S: Section>(shapes: &[S], out: &mut [Point3<f64>]) -> Result<(), KinError> {
    let n = out.len();
    if n < 2 {
        return Err(KinError::SliceLength);
    }
    let total = total_length_m(shapes);
    let step = total / (n - 1) as f64;
    let mut base = Pose::identity();
    let mut start_m = 0.0; // arc position of the current section's base
    let mut sections = shapes.iter().map(Section::spatial);
    let mut current = sections.next();
    for (k, o) in out.iter_mut().enumerate() {
        let arc = if k == n - 1 { total } else { k as f64 * step };
        while let Some(shape) = current {
            shape.check()?;
            if arc <= start_m + shape.length_m || sections.len() == 0 {
                break;
            }
            base *=
                transform_unchecked(shape.length_m, shape.curvature_per_m, shape.bend_plane_rad);
            start_m += shape.length_m;
            current = sections.next();
        }
        *o = match current {
            Some(shape) => {
                let local = (arc - start_m).clamp(0.0, shape.length_m);
                let p =
                    base * transform_unchecked(local, shape.curvature_per_m, shape.bend_plane_rad);
                Point3::from(p.translation.vector)
            }
            None => Point3::from(base.translation.vector),
        };
    }
    Ok(())
}
