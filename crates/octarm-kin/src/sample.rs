//! Backbone sampling by incremental rotation, for renderers: points (or frames) evenly
//! spaced in arc length along each constant-curvature section, each from the previous one
//! by a fixed rigid step instead of a fresh section transform.
//!
//! Along one section (curvature `kappa`, bend plane `phi`) the frame at arc `s + h` is the
//! frame at `s` composed with the constant local step `D = T(h)` (the closed-form
//! transform of an arc of length `h`, [`crate::forward::section_transform`]). In the base
//! frame, with `R_k` the rotation and `p_k` the position of sample `k`:
//!
//! ```text
//! p_{k+1} = p_k + d_k,    d_k = R_k · t_D
//! R_{k+1} = R_k · R_D  =  W · R_k,    W = R_0 · R_D · R_0ᵀ   (one rotation, about a fixed axis)
//! d_{k+1} = W · d_k
//! ```
//!
//! so a point costs one 3×3 matrix-vector product and one vector add (18 flops), a frame
//! one quaternion product more, with no trigonometry. The sequence is restarted from the
//! closed form at the start of every section (and the tip is exact), so rounding cannot
//! build up across sections; within a section it grows at most linearly with the number
//! of steps (about `k · 1e-16` relative; `tests/properties.rs` bounds it against the
//! closed form: ≤ 1e-9 m and ≤ 1e-9 rad for up to 16 sections and 1000 samples). A
//! straight section (`kappa = 0`) is exact: `W` is the identity.
//!
//! The closed forms stay as the reference: [`crate::forward::sample_backbone`],
//! [`crate::forward::backbone_pose`].

use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};

use crate::error::KinError;
use crate::forward::{Pose, Section, total_length_m, transform_unchecked};

/// A backbone point in the base frame (m).
pub type Point = Point3<f64>;

/// One run of `count` samples along an arc: the first at `first` (exact), then steps of
/// the constant local transform `step` (the arc of one sample spacing). `put(j, p, q)`
/// receives sample `j` of the run; `q` is only advanced when `FRAMES` is set.
#[inline(always)]
fn arc_run<const FRAMES: bool>(
    first: &Pose,
    step: &Pose,
    count: usize,
    mut put: impl FnMut(usize, Vector3<f64>, UnitQuaternion<f64>),
) {
    if count == 0 {
        return;
    }
    let r0 = first.rotation;
    let w_q = r0 * step.rotation * r0.inverse();
    let w: Matrix3<f64> = *w_q.to_rotation_matrix().matrix();
    let mut p = first.translation.vector;
    let mut d = r0 * step.translation.vector;
    let mut q = r0;
    put(0, p, q);
    for j in 1..count {
        p += d;
        d = w * d;
        if FRAMES {
            q = w_q * q;
        }
        put(j, p, q);
    }
}

/// Like [`crate::forward::sample_backbone`] (points evenly spaced in arc length from the
/// base, `out[0]`, to the tip, `out[len-1]`), by incremental rotation: the same points
/// to within rounding (see the module docs), about three times cheaper per point.
pub fn sample_backbone_incremental<S: Section>(
    shapes: &[S],
    out: &mut [Point3<f64>],
) -> Result<(), KinError> {
    let n = out.len();
    if n < 2 {
        return Err(KinError::SliceLength);
    }
    for s in shapes {
        s.spatial().check()?;
    }
    let total = total_length_m(shapes);
    let step = total / (n - 1) as f64;
    let arc = |k: usize| if k == n - 1 { total } else { k as f64 * step };
    let mut base = Pose::identity();
    let mut start_m = 0.0;
    let mut k = 0usize;
    let count = shapes.len();
    for (i, s) in shapes.iter().enumerate() {
        let shape = s.spatial();
        let (len, kappa, phi) = (shape.length_m, shape.curvature_per_m, shape.bend_plane_rad);
        let end_m = start_m + len;
        let last = i + 1 == count;
        // The samples of this section: arc <= its end (every remaining one on the last).
        let mut m = 0;
        while k + m < n && (last || arc(k + m) <= end_m) {
            m += 1;
        }
        if m > 0 {
            let local = (arc(k) - start_m).clamp(0.0, len);
            let first = base * transform_unchecked(local, kappa, phi);
            let d = transform_unchecked(step, kappa, phi);
            let dst = &mut out[k..k + m];
            arc_run::<false>(&first, &d, m, |j, p, _| dst[j] = Point3::from(p));
            k += m;
        }
        base *= transform_unchecked(len, kappa, phi);
        start_m = end_m;
    }
    for o in &mut out[k..] {
        *o = Point3::from(base.translation.vector);
    }
    // The tip exactly (the incremental run ends within rounding of it).
    out[n - 1] = Point3::from(base.translation.vector);
    Ok(())
}

/// For each section: `run(at, base, step, per_section)` for its samples but the last
/// (from its base), then `run(at, tip, step, 0)` for its tip (exact), so that each
/// section gets `per_section + 1` samples. Returns the tip pose.
fn for_each_section<S: Section>(
    shapes: &[S],
    per_section: usize,
    out_len: usize,
    mut run: impl FnMut(usize, &Pose, &Pose, usize),
) -> Result<Pose, KinError> {
    if per_section == 0 || out_len != shapes.len() * (per_section + 1) {
        return Err(KinError::SliceLength);
    }
    let mut base = Pose::identity();
    for (i, s) in shapes.iter().enumerate() {
        let shape = s.spatial();
        shape.check()?;
        let (len, kappa, phi) = (shape.length_m, shape.curvature_per_m, shape.bend_plane_rad);
        let d = transform_unchecked(len / per_section as f64, kappa, phi);
        // The last sample of the section is its tip: written exactly below.
        run(i * (per_section + 1), &base, &d, per_section);
        base *= transform_unchecked(len, kappa, phi);
        run((i + 1) * (per_section + 1) - 1, &base, &d, 0);
    }
    Ok(base)
}

/// Points along every section for drawing it as one line strip per section: section `i`
/// gets `out[i·(m+1) ..= i·(m+1)+m]`, from its base to its tip in `m = per_section` equal
/// arc steps (so each section's first point repeats the previous section's last). By
/// incremental rotation; section ends are exact. `out.len()` must be
/// `shapes.len() · (per_section + 1)`, `per_section ≥ 1`.
pub fn sample_sections<S: Section>(
    shapes: &[S],
    per_section: usize,
    out: &mut [Point3<f64>],
) -> Result<(), KinError> {
    let len = out.len();
    for_each_section(shapes, per_section, len, |at, first, step, count| {
        if count == 0 {
            out[at] = Point3::from(first.translation.vector);
        } else {
            let dst = &mut out[at..at + count];
            arc_run::<false>(first, step, count, |j, p, _| dst[j] = Point3::from(p));
        }
    })
    .map(|_| ())
}

/// Frames (poses, z along the backbone tangent) along every section, laid out as in
/// [`sample_sections`]: what a renderer or a mapping to a robot-independent description
/// needs (the frames of CRVisToolkit's `robotindependentmapping`). By incremental
/// rotation; section ends are exact.
pub fn sample_section_frames<S: Section>(
    shapes: &[S],
    per_section: usize,
    out: &mut [Pose],
) -> Result<(), KinError> {
    let len = out.len();
    for_each_section(shapes, per_section, len, |at, first, step, count| {
        if count == 0 {
            out[at] = *first;
        } else {
            let dst = &mut out[at..at + count];
            arc_run::<true>(first, step, count, |j, p, q| {
                dst[j] = Pose::from_parts(p.into(), q);
            });
        }
    })
    .map(|_| ())
}

/// The closed-form counterpart of [`sample_section_frames`] (each frame a fresh section
/// transform): the reference for tests and benchmarks.
pub fn sample_section_frames_closed_form<S: Section>(
    shapes: &[S],
    per_section: usize,
    out: &mut [Pose],
) -> Result<(), KinError> {
    let len = out.len();
    let mut shape_of = shapes.iter().map(Section::spatial);
    let mut current = shape_of.next();
    for_each_section(shapes, per_section, len, |at, first, _, count| {
        let Some(s) = current else { return };
        if count == 0 {
            out[at] = *first;
            current = shape_of.next();
            return;
        }
        let h = s.length_m / per_section as f64;
        for (j, o) in out[at..at + count].iter_mut().enumerate() {
            *o = first * transform_unchecked(j as f64 * h, s.curvature_per_m, s.bend_plane_rad);
        }
    })
    .map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forward::{backbone_point, sample_backbone};
    use crate::shape::SectionShape;

    fn arm() -> [SectionShape; 3] {
        [
            SectionShape::new(0.3, 2.0, 0.0).expect("s"),
            SectionShape::new(0.25, 0.0, 1.0).expect("s"),
            SectionShape::new(0.2, 4.0, 2.5).expect("s"),
        ]
    }

    #[test]
    fn matches_the_closed_form_sampler() {
        let shapes = arm();
        let mut a = [Point3::origin(); 57];
        let mut b = a;
        sample_backbone(&shapes, &mut a).expect("closed");
        sample_backbone_incremental(&shapes, &mut b).expect("incremental");
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).norm() < 1e-12, "{x} vs {y}");
        }
        assert!((a[56] - b[56]).norm() < 1e-14, "the tip to rounding");
    }

    #[test]
    fn section_strips_start_and_end_on_the_section_ends() {
        let shapes = arm();
        let mut pts = [Point3::origin(); 3 * 9];
        sample_sections(&shapes, 8, &mut pts).expect("sections");
        let mut start = 0.0;
        for (i, s) in shapes.iter().enumerate() {
            for j in 0..=8 {
                let arc = start + s.length_m * j as f64 / 8.0;
                let exact = backbone_point(&shapes, arc.min(0.75)).expect("point");
                assert!((pts[i * 9 + j] - exact).norm() < 1e-12);
            }
            start += s.length_m;
        }
        let mut f = [Pose::identity(); 27];
        let mut g = f;
        sample_section_frames(&shapes, 8, &mut f).expect("frames");
        sample_section_frames_closed_form(&shapes, 8, &mut g).expect("closed");
        for (x, y) in f.iter().zip(&g) {
            assert!((x.translation.vector - y.translation.vector).norm() < 1e-12);
            assert!(x.rotation.angle_to(&y.rotation) < 1e-9);
        }
    }

    #[test]
    fn wrong_lengths_are_refused() {
        let shapes = arm();
        let mut pts = [Point3::origin(); 10];
        assert_eq!(
            sample_sections(&shapes, 8, &mut pts),
            Err(KinError::SliceLength)
        );
        assert_eq!(
            sample_backbone_incremental(&shapes, &mut pts[..1]),
            Err(KinError::SliceLength)
        );
    }
}
