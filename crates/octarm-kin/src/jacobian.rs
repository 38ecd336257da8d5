//! Jacobians of the tip pose of an N-section arm: with respect to the shape parameters
//! `(s, kappa, phi)` of every section, and with respect to the actuator lengths.
//!
//! Output is one 6×3 block per section (no allocation): rows 0–2 are the tip's linear
//! velocity, rows 3–5 its angular velocity, both in the base frame, per unit rate of the
//! block's three parameters. For section `j` with local derivative `(dp, w)` (in its own
//! base frame), prefix rotation `R` and end position `P_j`:
//!
//! ```text
//! v = R·dp + (R·w) × (p_tip − P_j)        omega = R·w
//! ```
//!
//! The length Jacobian goes through the curvature vector `(kx, ky) = kappa (cos phi,
//! sin phi)`, which is smooth at `kappa = 0` where phi is not; so it is finite and
//! continuous on straight sections too. The phi column of the shape Jacobian is zero
//! there, as it must be.

use nalgebra::{Matrix3, Matrix6x3, Vector3};

use crate::error::KinError;
use crate::forward::{Pose, Section, transform_unchecked};
use crate::geometry::SectionGeometry;
use crate::math::{cos, sin, sinc, versinc};
use crate::math::{d_axial, d_offset};
use crate::shape::SectionShape;

/// One 6×3 Jacobian block: columns are a section's three parameters.
pub type JacobianBlock = Matrix6x3<f64>;

/// Derivative of a section transform w.r.t. one parameter, in the section's base frame:
/// linear part `dp` (of the section tip position) and angular velocity `w`.
#[derive(Clone, Copy)]
struct LocalTwist {
    dp: Vector3<f64>,
    w: Vector3<f64>,
}

/// Local twists of a section w.r.t. `(s, kappa, phi)`.
fn shape_twists(shape: &SectionShape) -> [LocalTwist; 3] {
    let (s, k, phi) = (shape.length_m, shape.curvature_per_m, shape.bend_plane_rad);
    let theta = k * s;
    let (cp, sp) = (cos(phi), sin(phi));
    let (st, ct) = (sin(theta), cos(theta));
    let n = Vector3::new(-sp, cp, 0.0);
    let (f, g) = (d_offset(theta), d_axial(theta));
    let h = s * theta * versinc(theta); // (1 - cos theta)/kappa
    [
        LocalTwist {
            dp: Vector3::new(cp * st, sp * st, ct),
            w: n * k,
        },
        LocalTwist {
            dp: Vector3::new(cp * f, sp * f, g) * (s * s),
            w: n * s,
        },
        LocalTwist {
            dp: Vector3::new(-sp * h, cp * h, 0.0),
            w: Vector3::new(-cp * st, -sp * st, 1.0 - ct),
        },
    ]
}

/// Local twists of a section w.r.t. `(s, kx, ky)`, the curvature-vector coordinates.
fn curvature_vector_twists(shape: &SectionShape) -> [LocalTwist; 3] {
    let (s, k, phi) = (shape.length_m, shape.curvature_per_m, shape.bend_plane_rad);
    let theta = k * s;
    let (cp, sp) = (cos(phi), sin(phi));
    let [ds, dk, _] = shape_twists(shape);
    // d/dphi divided by kappa, in smooth form.
    let q = s * s * versinc(theta);
    let dphi_k = LocalTwist {
        dp: Vector3::new(-sp * q, cp * q, 0.0),
        w: Vector3::new(-cp * sinc(theta), -sp * sinc(theta), theta * versinc(theta)) * s,
    };
    let mix = |a: f64, b: f64| LocalTwist {
        dp: dk.dp * a + dphi_k.dp * b,
        w: dk.w * a + dphi_k.w * b,
    };
    [ds, mix(cp, -sp), mix(sp, cp)]
}

/// Shared chain rule: walks the chain twice (tip first, then each section's block).
/// `twists` gives a section's local twists in some coordinates `q`; `map(i, shape)` is
/// `dq/dparams` (3×3), so the block is `J_q · map`.
fn chain_jacobian(
    n: usize,
    shape_at: impl Fn(usize) -> Result<SectionShape, KinError>,
    twists: impl Fn(&SectionShape) -> [LocalTwist; 3],
    map: impl Fn(usize, &SectionShape) -> Matrix3<f64>,
    out: &mut [JacobianBlock],
) -> Result<(), KinError> {
    if out.len() != n {
        return Err(KinError::SliceLength);
    }
    let mut tip = Pose::identity();
    for i in 0..n {
        let sh = shape_at(i)?;
        sh.check()?;
        tip *= transform_unchecked(sh.length_m, sh.curvature_per_m, sh.bend_plane_rad);
    }
    let p_tip = tip.translation.vector;
    let mut prefix = Pose::identity();
    for (i, o) in out.iter_mut().enumerate() {
        let sh = shape_at(i)?;
        let end = prefix * transform_unchecked(sh.length_m, sh.curvature_per_m, sh.bend_plane_rad);
        let lever = p_tip - end.translation.vector;
        let r = prefix.rotation;
        let mut block = JacobianBlock::zeros();
        for (c, t) in twists(&sh).iter().enumerate() {
            let w = r * t.w;
            let v = r * t.dp + w.cross(&lever);
            block.fixed_view_mut::<3, 1>(0, c).copy_from(&v);
            block.fixed_view_mut::<3, 1>(3, c).copy_from(&w);
        }
        *o = block * map(i, &sh);
        prefix = end;
    }
    Ok(())
}

/// Tip Jacobian w.r.t. each section's `(s, kappa, phi)`: `out[j]` is section `j`'s
/// block with columns `(d/ds, d/dkappa, d/dphi)`. `out` must be as long as `shapes`.
pub fn tip_jacobian_shape<S: Section>(
    shapes: &[S],
    out: &mut [JacobianBlock],
) -> Result<(), KinError> {
    chain_jacobian(
        shapes.len(),
        |i| Ok(shapes[i].spatial()),
        shape_twists,
        |_, _| Matrix3::identity(),
        out,
    )
}

/// Tip Jacobian w.r.t. each section's actuator lengths: `out[j]` has columns
/// `(d/dl1, d/dl2, d/dl3)` of section `j`. `geometry`, `lengths_m` and `out` must have
/// the same length; lengths must be finite and positive.
pub fn tip_jacobian_lengths(
    geometry: &[SectionGeometry],
    lengths_m: &[[f64; 3]],
    out: &mut [JacobianBlock],
) -> Result<(), KinError> {
    if geometry.len() != lengths_m.len() {
        return Err(KinError::SliceLength);
    }
    chain_jacobian(
        geometry.len(),
        |i| geometry[i].lengths_to_shape(lengths_m[i]),
        curvature_vector_twists,
        |i, shape| curvature_vector_per_length(&geometry[i], shape),
        out,
    )
}

/// `d(s, kx, ky)/d(l1, l2, l3)`: `s = r1·l`, `kx = (r2·l)/s`, `ky = (r3·l)/s` with `r`
/// the rows of the geometry's inverse actuator map.
fn curvature_vector_per_length(geometry: &SectionGeometry, shape: &SectionShape) -> Matrix3<f64> {
    let [r1, r2, r3] = *geometry.inverse_rows();
    let s = shape.length_m;
    let kx = shape.curvature_per_m * cos(shape.bend_plane_rad);
    let ky = shape.curvature_per_m * sin(shape.bend_plane_rad);
    Matrix3::from_fn(|row, col| match row {
        0 => r1[col],
        1 => (r2[col] - kx * r1[col]) / s,
        _ => (r3[col] - ky * r1[col]) / s,
    })
}
