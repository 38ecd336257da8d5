//! Property tests: round trips, agreement with integrating the arc numerically,
//! continuity through zero curvature, proper rotations, Jacobians against finite
//! differences, and feasibility limits that really are the boundary.

use nalgebra::{Matrix3, Rotation3, Vector3};
use octarm_kin::jacobian::{JacobianBlock, tip_jacobian_lengths, tip_jacobian_shape};
use octarm_kin::{LengthRange, PlanarShape, Pose, SectionGeometry, SectionShape, forward};
use proptest::prelude::*;

fn geometry_strategy() -> impl Strategy<Value = SectionGeometry> {
    (0.005..0.06f64, 0.15..0.3f64, 0.05..0.25f64, -3.2..3.2f64).prop_map(|(d, lo, span, rot)| {
        let a = octarm_kin::geometry::DEFAULT_ACTUATOR_ANGLES_RAD;
        SectionGeometry::new(d, LengthRange::new(lo, lo + span).unwrap())
            .unwrap()
            .with_actuator_angles([a[0] + rot, a[1] + rot, a[2] + rot])
            .unwrap()
    })
}

fn shape_strategy() -> impl Strategy<Value = SectionShape> {
    prop_oneof![
        1 => (0.05..0.5f64).prop_map(SectionShape::straight),
        6 => (0.05..0.5f64, 0.0..15.0f64, -3.2..3.2f64)
            .prop_map(|(s, k, p)| SectionShape::new(s, k, p).unwrap()),
    ]
}

/// RK4 on dR/ds = R [u]x, dp/ds = R e_z, with u = kappa (-sin phi, cos phi, 0) constant
/// in the body frame of each section.
fn integrate(shapes: &[SectionShape], steps_per_section: usize) -> (Matrix3<f64>, Vector3<f64>) {
    let mut r = Matrix3::identity();
    let mut p = Vector3::zeros();
    for sh in shapes {
        let u = Vector3::new(-sh.bend_plane_rad.sin(), sh.bend_plane_rad.cos(), 0.0)
            * sh.curvature_per_m;
        let ux = u.cross_matrix();
        let h = sh.length_m / steps_per_section as f64;
        let f = |r: &Matrix3<f64>| (r * ux, r * Vector3::z());
        for _ in 0..steps_per_section {
            let (k1r, k1p) = f(&r);
            let (k2r, k2p) = f(&(r + k1r * (h / 2.0)));
            let (k3r, k3p) = f(&(r + k2r * (h / 2.0)));
            let (k4r, k4p) = f(&(r + k3r * h));
            r += (k1r + k2r * 2.0 + k3r * 2.0 + k4r) * (h / 6.0);
            p += (k1p + k2p * 2.0 + k3p * 2.0 + k4p) * (h / 6.0);
        }
    }
    (r, p)
}

fn tip(shapes: &[SectionShape]) -> Pose {
    forward::tip_pose(shapes).unwrap()
}

/// Central-difference twist of the tip pose w.r.t. a perturbation.
fn fd_twist(minus: &Pose, plus: &Pose, h: f64) -> [f64; 6] {
    let v = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
    let w = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
    [v.x, v.y, v.z, w.x, w.y, w.z]
}

fn assert_column_close(
    block: &JacobianBlock,
    col: usize,
    fd: [f64; 6],
    scale: f64,
) -> Result<(), TestCaseError> {
    for (row, want) in fd.iter().enumerate() {
        let got = block[(row, col)];
        prop_assert!(
            (got - want).abs() <= 1e-5 * (1.0 + scale),
            "row {row} col {col}: analytic {got} vs finite difference {want}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn lengths_shape_lengths_round_trip(g in geometry_strategy(), f in prop::array::uniform3(0.0..1.0f64)) {
        let lim = g.length_limits();
        let l = f.map(|t| lim.min_m + t * (lim.max_m - lim.min_m));
        let shape = g.lengths_to_shape(l).unwrap();
        let back = g.shape_to_lengths(&shape).unwrap();
        for i in 0..3 {
            prop_assert!((back[i] - l[i]).abs() < 1e-12, "{l:?} -> {shape:?} -> {back:?}");
        }
    }

    #[test]
    fn shape_lengths_shape_round_trip(g in geometry_strategy(), s in 0.2..0.3f64, k in 1e-4..5.0f64, phi in -3.1..3.1f64) {
        let shape = SectionShape::new(s, k, phi).unwrap();
        let back = g.lengths_to_shape(g.shape_to_lengths(&shape).unwrap()).unwrap();
        prop_assert!((back.length_m - s).abs() < 1e-12);
        prop_assert!((back.curvature_per_m - k).abs() < 1e-9 * (1.0 + k));
        let dphi = (back.bend_plane_rad - phi + core::f64::consts::PI).rem_euclid(core::f64::consts::TAU) - core::f64::consts::PI;
        prop_assert!(dphi.abs() < 1e-7 / k.min(1.0), "phi {phi} came back as {}", back.bend_plane_rad);
    }

    #[test]
    fn forward_kinematics_matches_integrated_arc(shapes in prop::collection::vec(shape_strategy(), 1..6)) {
        let pose = tip(&shapes);
        let (r, p) = integrate(&shapes, 1000);
        prop_assert!((pose.translation.vector - p).norm() < 1e-8, "{} vs {}", pose.translation.vector, p);
        let r_fk = pose.rotation.to_rotation_matrix().into_inner();
        prop_assert!((r_fk - r).norm() < 1e-8);
    }

    #[test]
    fn rotations_are_proper(shapes in prop::collection::vec(shape_strategy(), 1..16)) {
        let mut out = [Pose::identity(); 16];
        forward::section_end_poses(&shapes, &mut out[..shapes.len()]).unwrap();
        for pose in &out[..shapes.len()] {
            let r = pose.rotation.to_rotation_matrix().into_inner();
            prop_assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
            prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn continuous_through_zero_curvature(s in 0.05..0.5f64, eps_exp in -12.0..-2.0f64, n in 1usize..5) {
        // Planar signed curvature crossing zero: tip pose changes at most linearly.
        let eps = 10f64.powf(eps_exp);
        let arm = |k: f64| vec![PlanarShape { length_m: s, signed_curvature_per_m: k }; n];
        let at = |k: f64| forward::tip_pose(&arm(k)).unwrap();
        let (minus, zero, plus) = (at(-eps), at(0.0), at(eps));
        let total = s * n as f64;
        for p in [minus, plus] {
            let dp = (p.translation.vector - zero.translation.vector).norm();
            prop_assert!(dp <= 2.0 * eps * total * total + 1e-15, "jump {dp} at eps {eps}");
            prop_assert!(p.rotation.angle_to(&zero.rotation) <= 2.0 * eps * total + 1e-15);
        }
        // And the series/closed-form switch inside sinc is seamless.
        let x = 1e-3;
        let (below, above) = (octarm_kin::math::sinc(x * (1.0 - 1e-12)), octarm_kin::math::sinc(x * (1.0 + 1e-12)));
        prop_assert!((below - above).abs() < 1e-15);
    }

    #[test]
    fn lengths_to_shape_continuous_at_equal_lengths(base in 0.2..0.4f64, dl in prop::array::uniform3(-1e-9..1e-9f64)) {
        let g = SectionGeometry::new(0.02, LengthRange::new(0.1, 0.5).unwrap()).unwrap();
        let shape = g.lengths_to_shape([base + dl[0], base + dl[1], base + dl[2]]).unwrap();
        // |dl| <= 1e-9 bends by at most ~ |dl| / (d s).
        prop_assert!(shape.curvature_per_m <= 4.0 * 1e-9 / (0.02 * base));
        prop_assert!(shape.curvature_per_m.is_finite() && shape.bend_plane_rad.is_finite());
    }

    #[test]
    fn shape_jacobian_matches_finite_differences(shapes in prop::collection::vec(
        (0.1..0.4f64, 0.01..8.0f64, -3.1..3.1f64).prop_map(|(s, k, p)| SectionShape::new(s, k, p).unwrap()), 1..5)) {
        let mut jac = [JacobianBlock::zeros(); 4];
        tip_jacobian_shape(&shapes, &mut jac[..shapes.len()]).unwrap();
        let h = 1e-6;
        for j in 0..shapes.len() {
            for col in 0..3 {
                let perturb = |sign: f64| {
                    let mut v = shapes.clone();
                    match col {
                        0 => v[j].length_m += sign * h,
                        1 => v[j].curvature_per_m += sign * h,
                        _ => v[j].bend_plane_rad += sign * h,
                    }
                    tip(&v)
                };
                assert_column_close(&jac[j], col, fd_twist(&perturb(-1.0), &perturb(1.0), h), 10.0)?;
            }
        }
    }

    #[test]
    fn length_jacobian_matches_finite_differences(
        g in geometry_strategy(),
        fracs in prop::collection::vec(prop::array::uniform3(0.0..1.0f64), 1..5),
        straight in any::<bool>(),
    ) {
        let lim = g.length_limits();
        let lengths: Vec<[f64; 3]> = fracs.iter().map(|f| {
            if straight { [lim.min_m + f[0] * (lim.max_m - lim.min_m); 3] }
            else { f.map(|t| lim.min_m + t * (lim.max_m - lim.min_m)) }
        }).collect();
        let geoms = vec![g; lengths.len()];
        let mut jac = [JacobianBlock::zeros(); 4];
        tip_jacobian_lengths(&geoms, &lengths, &mut jac[..lengths.len()]).unwrap();
        let pose_of = |ls: &[[f64; 3]]| {
            let shapes: Vec<SectionShape> = ls.iter().map(|l| g.lengths_to_shape(*l).unwrap()).collect();
            tip(&shapes)
        };
        let h = 1e-7;
        for j in 0..lengths.len() {
            for col in 0..3 {
                let perturb = |sign: f64| { let mut v = lengths.clone(); v[j][col] += sign * h; pose_of(&v) };
                let scale = 1.0 / g.actuator_radius_m();
                assert_column_close(&jac[j], col, fd_twist(&perturb(-1.0), &perturb(1.0), h), scale)?;
            }
        }
    }

    #[test]
    fn max_curvature_is_the_boundary(g in geometry_strategy(), t in 0.0..1.0f64, phi in -3.2..3.2f64, cap in prop::option::of(0.5..20.0f64)) {
        let g = match cap { Some(c) => g.with_curvature_cap(c).unwrap(), None => g };
        let lim = g.length_limits();
        let s = lim.min_m + t * (lim.max_m - lim.min_m);
        let k = g.max_curvature_per_m(s, phi).unwrap();
        prop_assert!(k.is_finite() && k >= 0.0);
        prop_assert!(g.is_feasible(&SectionShape::new(s, k, phi).unwrap()));
        prop_assert!(g.is_feasible(&SectionShape::new(s, k * (1.0 - 1e-9), phi).unwrap()));
        prop_assert!(!g.is_feasible(&SectionShape::new(s, k * (1.0 + 1e-6) + 1e-6, phi).unwrap()));
    }

    #[test]
    fn length_range_is_the_boundary(g in geometry_strategy(), t in 0.0..1.0f64, f in 0.0..0.95f64, phi in -3.2..3.2f64) {
        let lim = g.length_limits();
        let s = lim.min_m + t * (lim.max_m - lim.min_m);
        let k = f * g.max_curvature_per_m(s, phi).unwrap();
        let range = g.length_range_m(k, phi).unwrap();
        prop_assert!(range.min_m <= s + 1e-12 && s <= range.max_m + 1e-12);
        let feasible = |len: f64| g.is_feasible(&SectionShape::new(len, k, phi).unwrap());
        prop_assert!(feasible(range.min_m) && feasible(range.max_m));
        prop_assert!(feasible(range.min_m * (1.0 + 1e-9)) && feasible(range.max_m * (1.0 - 1e-9)));
        prop_assert!(!feasible(range.min_m * (1.0 - 1e-6)));
        prop_assert!(!feasible(range.max_m * (1.0 + 1e-6)));
    }

    #[test]
    fn clamp_is_feasible_and_idempotent(g in geometry_strategy(), s in -1.0..2.0f64, k in -5.0..60.0f64, phi in -7.0..7.0f64) {
        let raw = SectionShape { length_m: s, curvature_per_m: k, bend_plane_rad: phi };
        let c = g.clamp_shape(&raw);
        prop_assert!(g.is_feasible(&c), "{raw:?} clamped to infeasible {c:?}");
        prop_assert_eq!(g.clamp_shape(&c), c);
        let planar = g.clamp_planar(&PlanarShape { length_m: s, signed_curvature_per_m: k - 30.0 });
        prop_assert!(g.is_planar_feasible(&planar));
    }

    #[test]
    fn no_panic_on_any_f64(l in prop::array::uniform3(any::<f64>()), s in any::<f64>(), k in any::<f64>(), phi in any::<f64>()) {
        let g = SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4).unwrap()).unwrap();
        let _ = g.lengths_to_shape(l);
        let shape = SectionShape { length_m: s, curvature_per_m: k, bend_plane_rad: phi };
        let _ = g.shape_to_lengths(&shape);
        let _ = g.max_curvature_per_m(s, phi);
        let _ = g.length_range_m(k, phi);
        let _ = g.is_feasible(&shape);
        let c = g.clamp_shape(&shape);
        prop_assert!(g.is_feasible(&c));
        let _ = forward::tip_pose(&[shape]);
        let _ = forward::backbone_point(&[shape], s);
        let mut jac = [JacobianBlock::zeros()];
        let _ = tip_jacobian_shape(&[shape], &mut jac);
        let _ = tip_jacobian_lengths(&[g], &[l], &mut jac);
    }

    #[test]
    fn backbone_points_follow_the_chain(shapes in prop::collection::vec(shape_strategy(), 1..6), n in 2usize..40) {
        let total = forward::total_length_m(&shapes);
        let end = forward::backbone_point(&shapes, total).unwrap();
        prop_assert!((end.coords - tip(&shapes).translation.vector).norm() < 1e-12);
        let mut pts = vec![nalgebra::Point3::origin(); n];
        forward::sample_backbone(&shapes, &mut pts).unwrap();
        prop_assert!(pts[0].coords.norm() < 1e-15);
        prop_assert!((pts[n - 1] - end).norm() < 1e-12);
        for (i, p) in pts.iter().enumerate() {
            let q = forward::backbone_point(&shapes, (total * i as f64 / (n - 1) as f64).min(total)).unwrap();
            prop_assert!((p - q).norm() < 1e-9);
        }
        let _ = Rotation3::<f64>::identity();
    }

    #[test]
    fn planar_forms_agree_with_spatial(g in geometry_strategy(), t in -0.1..1.1f64, k in -40.0..40.0f64) {
        let lim = g.length_limits();
        let s = lim.min_m + t * (lim.max_m - lim.min_m);
        let planar = PlanarShape { length_m: s, signed_curvature_per_m: k };
        let spatial = planar.to_spatial();
        prop_assert_eq!(g.is_planar_feasible(&planar), g.is_feasible(&spatial));
        match (g.planar_to_lengths(&planar), g.shape_to_lengths(&spatial)) {
            (Ok(a), Ok(b)) => for i in 0..3 { prop_assert!((a[i] - b[i]).abs() < 1e-12) },
            (a, b) => prop_assert_eq!(a.is_ok(), b.is_ok()),
        }
        let c = g.clamp_planar(&planar);
        let cs = g.clamp_shape(&spatial).to_planar();
        prop_assert!((c.length_m - cs.length_m).abs() < 1e-12);
        prop_assert!((c.signed_curvature_per_m - cs.signed_curvature_per_m).abs() < 1e-9);
        for side in [octarm_kin::Side::Left, octarm_kin::Side::Right] {
            let a = g.max_planar_curvature_per_m(s, side);
            let b = g.max_curvature_per_m(s, side.bend_plane_rad());
            match (a, b) {
                (Ok(a), Ok(b)) => prop_assert!((a - b).abs() <= 1e-9 * (1.0 + b)),
                (a, b) => prop_assert_eq!(a.is_ok(), b.is_ok()),
            }
        }
        if let (Ok(a), Ok(b)) = (g.planar_length_range_m(k), g.length_range_m(k.abs(), spatial.bend_plane_rad)) {
            prop_assert!((a.min_m - b.min_m).abs() < 1e-12 && (a.max_m - b.max_m).abs() < 1e-12);
        }
    }

    #[test]
    fn chord_form_round_trips_and_tends_to_continuous(g in geometry_strategy(), f in prop::array::uniform3(0.0..1.0f64), n in 1u32..12) {
        let lim = g.length_limits();
        let l = f.map(|t| lim.min_m + t * (lim.max_m - lim.min_m));
        let Ok(shape) = g.lengths_to_shape_chord(l, n) else { return Ok(()) };
        let back = g.shape_to_lengths_chord(&shape, n).unwrap();
        for i in 0..3 {
            prop_assert!((back[i] - l[i]).abs() < 1e-12, "{l:?} -> {shape:?} -> {back:?}");
        }
        // Chords are shorter than arcs: the chord model's backbone is at least as long.
        let arc = g.lengths_to_shape(l).unwrap();
        prop_assert!(shape.length_m >= arc.length_m - 1e-15);
        let fine = g.lengths_to_shape_chord(l, 100_000).unwrap();
        prop_assert!((fine.length_m - arc.length_m).abs() < 1e-9);
    }
}
