//! The reference values of `shared/notes/kinematics.md`, which pin the conventions.

use approx::assert_relative_eq;
use octarm_kin::{
    KinError, LengthRange, PlanarShape, SectionGeometry, SectionShape, Side, forward,
};

fn geometry() -> SectionGeometry {
    SectionGeometry::new(0.02, LengthRange::new(0.1, 0.5).unwrap()).unwrap()
}

#[test]
fn lengths_to_shape_reference() {
    let s = geometry().lengths_to_shape([0.27, 0.31, 0.32]).unwrap();
    assert_relative_eq!(s.length_m, 0.3, epsilon = 1e-12);
    assert_relative_eq!(s.curvature_per_m, 5.091750772173, epsilon = 1e-11);
    assert_relative_eq!(s.bend_plane_rad, 0.190125603346, epsilon = 1e-11);
}

#[test]
fn equal_lengths_give_exactly_zero_curvature() {
    let s = geometry().lengths_to_shape([0.30, 0.30, 0.30]).unwrap();
    assert_relative_eq!(s.length_m, 0.3, epsilon = 1e-15);
    assert_eq!(s.curvature_per_m, 0.0);
    assert_eq!(s.bend_plane_rad, 0.0, "documented phi at zero curvature");
}

#[test]
fn shape_to_lengths_reference() {
    let shape = SectionShape::new(0.3, 5.0, core::f64::consts::FRAC_PI_6).unwrap();
    let l = geometry().shape_to_lengths(&shape).unwrap();
    for (got, want) in l
        .iter()
        .zip([0.274019237886, 0.300000000000, 0.325980762114])
    {
        assert_relative_eq!(*got, want, epsilon = 1e-12);
    }
}

#[test]
fn one_section_tip_reference() {
    let tip = forward::tip_pose(&[SectionShape::new(0.3, 2.0, 0.0).unwrap()]).unwrap();
    let p = tip.translation.vector;
    assert_relative_eq!(p.x, 0.087332192545, epsilon = 1e-12);
    assert_relative_eq!(p.y, 0.0, epsilon = 1e-15);
    assert_relative_eq!(p.z, 0.282321236698, epsilon = 1e-12);
}

#[test]
fn nearly_straight_tip_reference() {
    let tip = forward::tip_pose(&[SectionShape::new(0.3, 1e-9, 0.7).unwrap()]).unwrap();
    let p = tip.translation.vector;
    // x = cos(0.7) * kappa s²/2, y = sin(0.7) * kappa s²/2.
    assert_relative_eq!(p.x, 0.7f64.cos() * 0.5e-9 * 0.09, max_relative = 1e-9);
    assert_relative_eq!(p.y, 0.7f64.sin() * 0.5e-9 * 0.09, max_relative = 1e-9);
    assert!((p.x - 3.4e-11).abs() < 0.1e-11 && (p.y - 2.9e-11).abs() < 0.1e-11);
    assert_relative_eq!(p.z, 0.3, epsilon = 1e-15);
}

#[test]
fn planar_sign_convention() {
    // Right = positive = toward +x; left = negative = toward -x.
    let right = forward::tip_pose(&[PlanarShape {
        length_m: 0.3,
        signed_curvature_per_m: 2.0,
    }])
    .unwrap();
    let left = forward::tip_pose(&[PlanarShape {
        length_m: 0.3,
        signed_curvature_per_m: -2.0,
    }])
    .unwrap();
    assert!(right.translation.x > 0.08);
    assert!(left.translation.x < -0.08);
    assert_relative_eq!(right.translation.x, -left.translation.x, epsilon = 1e-12);
    assert_relative_eq!(left.translation.y, 0.0, epsilon = 1e-12);
    assert_eq!(Side::of(2.0), Some(Side::Right));
    assert_eq!(Side::of(-2.0), Some(Side::Left));
    assert_eq!(Side::of(0.0), None);
}

#[test]
fn invalid_inputs_are_errors() {
    let g = geometry();
    assert_eq!(
        g.lengths_to_shape([0.3, f64::NAN, 0.3]),
        Err(KinError::NonFinite)
    );
    assert_eq!(
        g.lengths_to_shape([0.3, -0.1, 0.3]),
        Err(KinError::NonPositiveLength)
    );
    assert_eq!(
        g.lengths_to_shape([0.3, 0.0, 0.3]),
        Err(KinError::NonPositiveLength)
    );
    assert_eq!(
        SectionShape::new(0.3, -1.0, 0.0),
        Err(KinError::NegativeCurvature)
    );
    assert_eq!(
        SectionShape::new(f64::INFINITY, 1.0, 0.0),
        Err(KinError::NonFinite)
    );
    assert_eq!(LengthRange::new(0.4, 0.2), Err(KinError::BadLengthLimits));
    assert_eq!(
        SectionGeometry::new(0.0, LengthRange::new(0.2, 0.4).unwrap()),
        Err(KinError::NonPositiveRadius)
    );
    assert_eq!(
        g.with_actuator_angles([0.0, 0.0, 1.0]),
        Err(KinError::DegenerateActuatorAngles)
    );
    assert_eq!(g.check_lengths([0.3, 0.6, 0.3]), Err(KinError::OutOfLimits));
    assert_eq!(g.max_curvature_per_m(0.6, 0.0), Err(KinError::OutOfLimits));
    // A curvature so large that an actuator would need a negative length.
    assert_eq!(
        g.shape_to_lengths(&SectionShape::new(0.3, 100.0, 0.0).unwrap()),
        Err(KinError::NonPositiveLength)
    );
    let shapes = [SectionShape::straight(0.3)];
    assert_eq!(
        forward::backbone_point(&shapes, 0.31),
        Err(KinError::ArcOutOfRange)
    );
    assert_eq!(
        forward::backbone_point(&shapes, f64::NAN),
        Err(KinError::NonFinite)
    );
    let mut out = [forward::Pose::identity(); 2];
    assert_eq!(
        forward::section_end_poses(&shapes, &mut out),
        Err(KinError::SliceLength)
    );
}

#[test]
fn custom_angles_match_default_when_rotated_consistently() {
    // Actuators listed in another order: the shape is the same.
    let d = geometry();
    let a = d.actuator_angles_rad();
    let swapped = d.with_actuator_angles([a[1], a[2], a[0]]).unwrap();
    let s1 = d.lengths_to_shape([0.27, 0.31, 0.32]).unwrap();
    let s2 = swapped.lengths_to_shape([0.31, 0.32, 0.27]).unwrap();
    assert_relative_eq!(s1.curvature_per_m, s2.curvature_per_m, epsilon = 1e-12);
    assert_relative_eq!(s1.bend_plane_rad, s2.bend_plane_rad, epsilon = 1e-12);
}

#[test]
fn max_curvature_default_geometry_closed_form() {
    // phi = 0: actuator 1 shortens (bound (s - lmin)/(s d)), actuators 2, 3 lengthen at
    // half the lever arm (bound (lmax - s)/(s d/2)).
    let g = SectionGeometry::new(0.02, LengthRange::new(0.25, 0.40).unwrap()).unwrap();
    let k = g.max_curvature_per_m(0.3, 0.0).unwrap();
    let expect = f64::min((0.3 - 0.25) / (0.3 * 0.02), (0.40 - 0.3) / (0.3 * 0.01));
    assert_relative_eq!(k, expect, epsilon = 1e-12);
    let capped = g.with_curvature_cap(3.0).unwrap();
    assert_relative_eq!(capped.max_curvature_per_m(0.3, 0.0).unwrap(), 3.0);
}

#[test]
fn chord_form_matches_jones_walker_closed_form() {
    // s = (n d S / sqrt(g)) asin(sqrt(g) / (3 n d)) with S = l1+l2+l3, same kappa.
    let g = geometry();
    let l = [0.27, 0.31, 0.32];
    let n = 4;
    let big_s: f64 = l.iter().sum();
    let gg = 0.5 * ((l[0] - l[1]).powi(2) + (l[1] - l[2]).powi(2) + (l[2] - l[0]).powi(2));
    let d = 0.02;
    let s_expected = (n as f64 * d * big_s / gg.sqrt()) * (gg.sqrt() / (3.0 * n as f64 * d)).asin();
    let shape = g.lengths_to_shape_chord(l, n).unwrap();
    assert_relative_eq!(shape.length_m, s_expected, epsilon = 1e-12);
    assert_relative_eq!(shape.curvature_per_m, 5.091750772173, epsilon = 1e-11);
    // Inverse: l_i = 2n sin(kappa s / 2n) (1/kappa - d cos(sigma_i - phi)).
    let back = g.shape_to_lengths_chord(&shape, n).unwrap();
    for i in 0..3 {
        assert_relative_eq!(back[i], l[i], epsilon = 1e-12);
    }
    let k = shape.curvature_per_m;
    let l1 = 2.0
        * n as f64
        * (k * shape.length_m / (2.0 * n as f64)).sin()
        * (1.0 / k - d * (0.0 - shape.bend_plane_rad).cos());
    assert_relative_eq!(l1, 0.27, epsilon = 1e-12);
    // Many spacers: the continuous form; zero spacers: refused.
    let many = g.lengths_to_shape_chord(l, 1_000_000).unwrap();
    assert_relative_eq!(many.length_m, 0.3, epsilon = 1e-9);
    assert_eq!(g.lengths_to_shape_chord(l, 0), Err(KinError::OutOfLimits));
    // Straight: chord and arc coincide.
    assert_eq!(
        g.lengths_to_shape_chord([0.3; 3], 3).unwrap().length_m,
        g.lengths_to_shape([0.3; 3]).unwrap().length_m
    );
}
