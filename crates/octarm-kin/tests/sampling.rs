//! Backbone sampling by incremental rotation (`octarm_kin::sample`) against the closed
//! form (`forward::sample_backbone`, `forward::backbone_pose`): for random arms of 1 to 16
//! sections (straight, nearly straight and strongly bent sections, any bend plane) and up
//! to 1000 samples, every point is within 1e-9 m and every frame within 1e-9 m and
//! 1e-9 rad of the closed form, the tip and the section ends are exact to rounding, and
//! the frames stay proper rotations.

use nalgebra::Point3;
use octarm_kin::sample::{
    sample_backbone_incremental, sample_section_frames, sample_section_frames_closed_form,
    sample_sections,
};
use octarm_kin::{Pose, SectionShape, forward};
use proptest::prelude::*;

const POINT_TOL_M: f64 = 1e-9;
const ANGLE_TOL_RAD: f64 = 1e-9;

fn shape_strategy() -> impl Strategy<Value = SectionShape> {
    prop_oneof![
        1 => (0.05..0.5f64).prop_map(SectionShape::straight),
        1 => (0.05..0.5f64, 0.0..1e-6f64, -3.2..3.2f64)
            .prop_map(|(s, k, p)| SectionShape::new(s, k, p).unwrap()),
        6 => (0.05..0.5f64, 0.0..25.0f64, -3.2..3.2f64)
            .prop_map(|(s, k, p)| SectionShape::new(s, k, p).unwrap()),
    ]
}

proptest! {
    #[test]
    fn points_stay_within_bound_of_the_closed_form(
        shapes in proptest::collection::vec(shape_strategy(), 1..=16),
        n in 2usize..1000,
    ) {
        let mut closed = vec![Point3::origin(); n];
        let mut inc = vec![Point3::origin(); n];
        forward::sample_backbone(&shapes, &mut closed).unwrap();
        sample_backbone_incremental(&shapes, &mut inc).unwrap();
        for (k, (a, b)) in closed.iter().zip(&inc).enumerate() {
            prop_assert!((a - b).norm() <= POINT_TOL_M, "point {k}: {a} vs {b}");
        }
        prop_assert!((closed[n - 1] - inc[n - 1]).norm() <= 1e-12, "tip");
    }

    #[test]
    fn section_points_and_frames_stay_within_bound(
        shapes in proptest::collection::vec(shape_strategy(), 1..=16),
        m in 1usize..64,
    ) {
        let len = shapes.len() * (m + 1);
        let mut pts = vec![Point3::origin(); len];
        let mut frames = vec![Pose::identity(); len];
        let mut closed = vec![Pose::identity(); len];
        sample_sections(&shapes, m, &mut pts).unwrap();
        sample_section_frames(&shapes, m, &mut frames).unwrap();
        sample_section_frames_closed_form(&shapes, m, &mut closed).unwrap();
        let total = forward::total_length_m(&shapes);
        let mut start = 0.0;
        for (i, s) in shapes.iter().enumerate() {
            for j in 0..=m {
                let at = i * (m + 1) + j;
                let arc = (start + s.length_m * j as f64 / m as f64).min(total);
                let exact = forward::backbone_pose(&shapes, arc).unwrap();
                let e = exact.translation.vector;
                prop_assert!((pts[at].coords - e).norm() <= POINT_TOL_M, "point {i}/{j}");
                prop_assert!((frames[at].translation.vector - e).norm() <= POINT_TOL_M);
                prop_assert!(
                    frames[at].rotation.angle_to(&exact.rotation) <= ANGLE_TOL_RAD,
                    "frame {i}/{j}"
                );
                prop_assert!(
                    (closed[at].translation.vector - e).norm() <= 1e-12,
                    "closed form {i}/{j}"
                );
                let q = frames[at].rotation.quaternion().norm();
                prop_assert!((q - 1.0).abs() <= 1e-12, "unit quaternion: {q}");
            }
            start += s.length_m;
        }
        // The section ends (tip included) are the closed-form chain.
        let mut ends = vec![Pose::identity(); shapes.len()];
        forward::section_end_poses(&shapes, &mut ends).unwrap();
        for (i, e) in ends.iter().enumerate() {
            let at = i * (m + 1) + m;
            prop_assert!((frames[at].translation.vector - e.translation.vector).norm() <= 1e-12);
        }
    }
}

#[test]
fn an_invalid_shape_anywhere_is_refused() {
    // (The closed-form `sample_backbone` checks only the sections its samples reach; with
    // a negative length the total is negative and it never reaches the bad one.)
    let mut shapes = [SectionShape::straight(0.3); 3];
    shapes[1].length_m = -1.0;
    let mut pts = [Point3::origin(); 12];
    assert!(sample_backbone_incremental(&shapes, &mut pts).is_err());
    shapes[1].length_m = f64::NAN;
    assert!(sample_backbone_incremental(&shapes, &mut pts).is_err());
    let mut frames = [Pose::identity(); 12];
    assert!(sample_section_frames(&shapes, 3, &mut frames).is_err());
}
