//! Disc contact (`octarm_kin::contact`) against brute force: for random planar arms of 1
//! to 16 sections (straight, nearly straight and strongly bent, either side) and random
//! discs, the closed-form clearance and wrap angle agree with dense sampling of the
//! backbone by the independent spatial sampler (`sample::sample_backbone_incremental`);
//! masks follow the clearances; mirroring the arm and disc keeps clearances and negates
//! the wrap.

use nalgebra::Point3;
use octarm_kin::contact::{Disc, SectionContact, disc_contact};
use octarm_kin::sample::sample_backbone_incremental;
use octarm_kin::{PlanarShape, forward};
use proptest::prelude::*;

fn shape() -> impl Strategy<Value = PlanarShape> {
    let s = 0.05..0.4f64;
    prop_oneof![
        1 => s.clone().prop_map(PlanarShape::straight),
        1 => (s.clone(), -1e-7..1e-7f64).prop_map(|(l, k)| PlanarShape { length_m: l, signed_curvature_per_m: k }),
        6 => (s, -15.0..15.0f64).prop_map(|(l, k)| PlanarShape { length_m: l, signed_curvature_per_m: k }),
    ]
}

fn disc() -> impl Strategy<Value = Disc> {
    (-0.8..0.8f64, -0.3..1.5f64, 0.02..0.3f64).prop_map(|(x, z, r)| Disc::new(x, z, r).unwrap())
}

/// `n + 1` points (x, z) evenly spaced along the whole arm, by the spatial sampler.
fn samples(shapes: &[PlanarShape], n: usize) -> Vec<(f64, f64)> {
    let mut pts = vec![Point3::origin(); n + 1];
    sample_backbone_incremental(shapes, &mut pts).unwrap();
    pts.iter().map(|p| (p.x, p.z)).collect()
}

fn turn(c: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (ax, az) = (a.0 - c.0, a.1 - c.1);
    let (bx, bz) = (b.0 - c.0, b.1 - c.1);
    -(ax * bz - az * bx).atan2(ax * bx + az * bz)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn clearance_and_wrap_match_dense_sampling(
        shapes in proptest::collection::vec(shape(), 1..=16),
        disc in disc(),
        tol in 0.0..0.01f64,
    ) {
        let n = 8_000;
        let pts = samples(&shapes, n);
        let spacing = forward::total_length_m(&shapes) / n as f64;
        let c = (disc.centre_x_m, disc.centre_z_m);
        let dist = |p: &(f64, f64)| (p.0 - c.0).hypot(p.1 - c.1);
        let brute_min = pts.iter().map(dist).fold(f64::INFINITY, f64::min) - disc.radius_m;
        let mut per = vec![SectionContact::default(); shapes.len()];
        let got = disc_contact(&shapes, &disc, tol, &mut per).unwrap();
        prop_assert!(got.min_clearance_m <= brute_min + 1e-9, "{got:?} vs {brute_min}");
        prop_assert!(got.min_clearance_m >= brute_min - spacing, "{got:?} vs {brute_min}");
        // The wrap: far from the centre only (sampling cannot resolve a pass through it).
        prop_assume!(brute_min > -0.8 * disc.radius_m);
        let rho = disc.radius_m + tol;
        let mut brute_wrap = 0.0;
        let mut boundaries = 0;
        for w in pts.windows(2) {
            let (a, b) = (dist(&w[0]) <= rho, dist(&w[1]) <= rho);
            if a && b {
                brute_wrap += turn(c, w[0], w[1]);
            }
            if a != b {
                boundaries += 1;
            }
        }
        // Each boundary of the contact set may cost the brute force one sample's turn.
        let slack = 1e-6 + boundaries as f64 * 2.0 * (spacing / (0.2 * rho)).atan();
        prop_assert!((got.wrap_rad - brute_wrap).abs() <= slack,
            "wrap {} vs brute {} (slack {slack})", got.wrap_rad, brute_wrap);
    }

    #[test]
    fn masks_follow_clearances_and_mirroring_negates_the_wrap(
        shapes in proptest::collection::vec(shape(), 1..=16),
        disc in disc(),
        tol in 0.0..0.01f64,
    ) {
        let mut per = vec![SectionContact::default(); shapes.len()];
        let got = disc_contact(&shapes, &disc, tol, &mut per).unwrap();
        for (i, p) in per.iter().enumerate() {
            prop_assert_eq!(got.touching >> i & 1 == 1, p.clearance_m <= tol);
            prop_assert_eq!(got.penetrating >> i & 1 == 1, p.clearance_m < -tol);
        }
        prop_assert!(got.penetrating & !got.touching == 0);
        let mirrored: Vec<PlanarShape> = shapes.iter().map(|s| PlanarShape {
            length_m: s.length_m,
            signed_curvature_per_m: -s.signed_curvature_per_m,
        }).collect();
        let mdisc = Disc::new(-disc.centre_x_m, disc.centre_z_m, disc.radius_m).unwrap();
        let mut mper = per.clone();
        let m = disc_contact(&mirrored, &mdisc, tol, &mut mper).unwrap();
        prop_assert!((m.min_clearance_m - got.min_clearance_m).abs() < 1e-9);
        prop_assert!((m.wrap_rad + got.wrap_rad).abs() < 1e-9);
        prop_assert_eq!(m.touching, got.touching);
    }

    #[test]
    fn never_panics_and_refuses_non_finite(
        x in proptest::num::f64::ANY, z in proptest::num::f64::ANY, r in proptest::num::f64::ANY,
        k in proptest::num::f64::ANY, tol in proptest::num::f64::ANY,
    ) {
        let shapes = [PlanarShape { length_m: 0.3, signed_curvature_per_m: k }];
        let disc = Disc { centre_x_m: x, centre_z_m: z, radius_m: r };
        let mut per = [SectionContact::default(); 1];
        if let Ok(c) = disc_contact(&shapes, &disc, tol, &mut per) {
            prop_assert!(c.min_clearance_m.is_finite() && c.wrap_rad.is_finite());
        }
    }
}

/// The proptest's shrunk counterexample (a disc whose distances overflow f64): refused as
/// non-finite instead of an infinite clearance.
#[test]
fn a_disc_whose_distances_overflow_is_refused() {
    let shapes = [PlanarShape {
        length_m: 0.3,
        signed_curvature_per_m: 0.0,
    }];
    let disc = Disc {
        centre_x_m: -2.27e108,
        centre_z_m: 0.0,
        radius_m: 3.9e241,
    };
    let mut per = [SectionContact::default(); 1];
    match disc_contact(&shapes, &disc, 0.0, &mut per) {
        Ok(c) => assert!(c.min_clearance_m.is_finite() && c.wrap_rad.is_finite()),
        Err(e) => assert_eq!(e, octarm_kin::KinError::NonFinite),
    }
}
