//! Property tests of the ordering the paper's algorithms prescribe (issue 3, item 4),
//! over random arms of 1..=16 sections with random limits, active sets and starting
//! shapes: curl / uncurl, corral / uncorral, the tuned-sweep ratio, and curl–uncurl
//! round trips.

#![allow(clippy::needless_range_loop)] // parallel before/after slices read clearest by index

mod synergy_common;

use octarm::kin::{PlanarShape, Side};
use octarm::synergy::modes::corralling_sweep::{corral, uncorral};
use octarm::synergy::modes::curling_reach::{curl, uncurl};
use octarm::synergy::{Activity, Arm, Engine, ModeId, SectionSet};
use proptest::prelude::*;
use synergy_common::*;

fn side_of(right: bool) -> Side {
    if right { Side::Right } else { Side::Left }
}

/// Sections whose shape differs between `a` and `b`.
fn changed(a: &[PlanarShape], b: &[PlanarShape]) -> SectionSet {
    let mut s = SectionSet::EMPTY;
    for (i, (a, b)) in a.iter().zip(b).enumerate() {
        if a != b {
            s = s.with(i);
        }
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Curl: only the most distal unsaturated active section changes, plus carry-over
    /// toward the base; curvature toward the curl side never decreases; every active
    /// section distal to it is at maximum; every section proximal to the carry-over is
    /// unchanged; the time used adds up.
    #[test]
    fn curl_ordering(f in fixture(false), right in any::<bool>(), speed in 0.1..20.0f64, dt in 0.0..0.5f64) {
        let side = side_of(right);
        let mut shapes = f.shapes.clone();
        let mut arm = Arm::new(&f.geometry, &mut shapes).expect("valid arm");
        let j = arm.most_distal_not_at_max(f.active, side);
        let unused = curl(&mut arm, f.active, side, speed, dt);
        let moved = arm.moved();
        let ch = changed(&f.shapes, &shapes);
        prop_assert_eq!(ch, moved);
        prop_assert!(ch.difference(f.active).is_empty(), "inactive section changed");
        let Some(j) = j else {
            prop_assert!(ch.is_empty());
            prop_assert_eq!(unused, dt);
            return Ok(());
        };
        for i in f.active.distal_of(j).proximal_to_distal() {
            prop_assert!(at_max(&f.geometry[i], &f.shapes[i], side), "section {} distal to {} not at max", i, j);
        }
        prop_assert!(ch.distal_of(j).is_empty(), "a section distal to the selected one changed");
        let mut used = 0.0;
        for i in 0..f.n() {
            let d = toward(&shapes[i], side) - toward(&f.shapes[i], side);
            prop_assert!(d >= 0.0, "section {} curvature toward the curl side decreased", i);
            used += d / speed;
        }
        prop_assert!((used + unused - dt).abs() <= 1e-9 * (1.0 + dt), "time used {} + unused {} != dt {}", used, unused, dt);
        if let Some(m) = ch.most_proximal() {
            // Carry-over: everything active from the most proximal changed section (exclusive) to j is at max.
            for i in f.active.distal_of(m).proximal_of(j + 1).proximal_to_distal() {
                prop_assert!(at_max(&f.geometry[i], &shapes[i], side), "section {} between {} and {} not saturated", i, m, j);
            }
        }
        if unused > 0.0 {
            for i in f.active.proximal_to_distal() {
                prop_assert!(at_max(&f.geometry[i], &shapes[i], side));
            }
        }
    }

    /// Uncurl: only the most proximal non-zero active section decreases, plus carry-over
    /// toward the tip; every active section proximal to it is straight; magnitudes never
    /// grow and never change sign.
    #[test]
    fn uncurl_ordering(f in fixture(false), speed in 0.1..20.0f64, dt in 0.0..0.5f64) {
        let mut shapes = f.shapes.clone();
        let mut arm = Arm::new(&f.geometry, &mut shapes).expect("valid arm");
        let j = arm.most_proximal_not_straight(f.active);
        let remaining = uncurl(&mut arm, f.active, speed, dt);
        let ch = changed(&f.shapes, &shapes);
        prop_assert!(ch.difference(f.active).is_empty());
        let Some(j) = j else {
            prop_assert!(ch.is_empty());
            prop_assert_eq!(remaining, dt);
            return Ok(());
        };
        for i in f.active.proximal_of(j).proximal_to_distal() {
            prop_assert_eq!(f.shapes[i].signed_curvature_per_m, 0.0);
        }
        prop_assert!(ch.proximal_of(j).is_empty());
        let mut used = 0.0;
        for i in 0..f.n() {
            let (a, b) = (f.shapes[i].signed_curvature_per_m, shapes[i].signed_curvature_per_m);
            prop_assert!(b.abs() <= a.abs() && a * b >= 0.0, "section {}: {} -> {}", i, a, b);
            prop_assert_eq!(f.shapes[i].length_m, shapes[i].length_m);
            used += (a.abs() - b.abs()) / speed;
        }
        prop_assert!((used + remaining - dt).abs() <= 1e-9 * (1.0 + dt));
        if let Some(m) = ch.most_distal() {
            for i in f.active.proximal_of(m).distal_of(j.saturating_sub(1)).proximal_to_distal() {
                if i >= j {
                    prop_assert_eq!(shapes[i].signed_curvature_per_m, 0.0, "section {} left curved before {}", i, m);
                }
            }
        }
        if remaining > 0.0 {
            prop_assert!(f.active.proximal_to_distal().all(|i| shapes[i].signed_curvature_per_m == 0.0));
        }
    }

    /// Corral: only the two end sections (most proximal and most distal active not at
    /// maximum) change, plus carry-over inward; the interior between the ends is untouched.
    #[test]
    fn corral_ordering(f in fixture(false), right in any::<bool>(), speed in 0.1..20.0f64, dt in 0.0..0.5f64) {
        let side = side_of(right);
        let mut shapes = f.shapes.clone();
        let mut arm = Arm::new(&f.geometry, &mut shapes).expect("valid arm");
        let p0 = arm.most_proximal_not_at_max(f.active, side);
        let q0 = arm.most_distal_not_at_max(f.active, side);
        let rate = side.sign() * speed;
        let small = match (p0, q0) {
            (Some(p), Some(q)) => dt <= arm.curvature_time_to_limit(p, rate).min(arm.curvature_time_to_limit(q, rate)),
            _ => false,
        };
        let unused = corral(&mut arm, f.active, side, speed, dt);
        let p1 = arm.most_proximal_not_at_max(f.active, side);
        let q1 = arm.most_distal_not_at_max(f.active, side);
        let ch = changed(&f.shapes, &shapes);
        prop_assert!(ch.difference(f.active).is_empty());
        let (Some(p0), Some(q0)) = (p0, q0) else {
            prop_assert!(ch.is_empty());
            prop_assert_eq!(unused, dt);
            return Ok(());
        };
        prop_assert!(ch.proximal_of(p0).is_empty() && ch.distal_of(q0).is_empty());
        let mut sum = 0.0;
        for i in 0..f.n() {
            let d = toward(&shapes[i], side) - toward(&f.shapes[i], side);
            prop_assert!(d >= 0.0);
            sum += d / speed;
        }
        let busy = dt - unused;
        prop_assert!(sum >= busy - 1e-9 * (1.0 + dt) && sum <= 2.0 * busy + 1e-9 * (1.0 + dt), "sum {} busy {}", sum, busy);
        if let (Some(p1), Some(q1)) = (p1, q1) {
            // The interior strictly between the current ends never moved.
            prop_assert!(ch.distal_of(p1).proximal_of(q1).is_empty(), "interior moved: {:?} ends {} {}", ch, p1, q1);
            // A changed section that is not saturated is one of the current ends.
            for i in ch.proximal_to_distal() {
                prop_assert!(i == p1 || i == q1 || at_max(&f.geometry[i], &shapes[i], side));
            }
        } else {
            prop_assert!(f.active.proximal_to_distal().all(|i| at_max(&f.geometry[i], &shapes[i], side)));
        }
        if small {
            let expect = if p0 == q0 { SectionSet::single(p0) } else { SectionSet::single(p0).with(q0) };
            prop_assert!(ch.difference(expect).is_empty());
            for i in expect.proximal_to_distal() {
                let d = toward(&shapes[i], side) - toward(&f.shapes[i], side);
                prop_assert!((d - speed * dt).abs() <= 1e-9 * (1.0 + speed * dt), "end {} moved {} not {}", i, d, speed * dt);
            }
        }
    }

    /// Uncorral: only the most proximal and most distal non-zero active sections
    /// straighten, plus carry-over inward.
    #[test]
    fn uncorral_ordering(f in fixture(false), speed in 0.1..20.0f64, dt in 0.0..0.5f64) {
        let mut shapes = f.shapes.clone();
        let mut arm = Arm::new(&f.geometry, &mut shapes).expect("valid arm");
        let p0 = arm.most_proximal_not_straight(f.active);
        let q0 = arm.most_distal_not_straight(f.active);
        let small = match (p0, q0) {
            (Some(p), Some(q)) => dt <= arm.straighten_time(p, speed).min(arm.straighten_time(q, speed)),
            _ => false,
        };
        let remaining = uncorral(&mut arm, f.active, speed, dt);
        let p1 = arm.most_proximal_not_straight(f.active);
        let q1 = arm.most_distal_not_straight(f.active);
        let ch = changed(&f.shapes, &shapes);
        prop_assert!(ch.difference(f.active).is_empty());
        let (Some(p0), Some(q0)) = (p0, q0) else {
            prop_assert!(ch.is_empty());
            prop_assert_eq!(remaining, dt);
            return Ok(());
        };
        prop_assert!(ch.proximal_of(p0).is_empty() && ch.distal_of(q0).is_empty());
        for i in 0..f.n() {
            let (a, b) = (f.shapes[i].signed_curvature_per_m, shapes[i].signed_curvature_per_m);
            prop_assert!(b.abs() <= a.abs() && a * b >= 0.0);
        }
        if let (Some(p1), Some(q1)) = (p1, q1) {
            prop_assert!(ch.distal_of(p1).proximal_of(q1).is_empty());
            for i in ch.proximal_to_distal() {
                prop_assert!(i == p1 || i == q1 || shapes[i].signed_curvature_per_m == 0.0);
            }
        } else {
            prop_assert!(f.active.proximal_to_distal().all(|i| shapes[i].signed_curvature_per_m == 0.0));
        }
        if small {
            let expect = SectionSet::single(p0).with(q0);
            prop_assert!(ch.difference(expect).is_empty());
            for i in expect.proximal_to_distal() {
                let d = f.shapes[i].signed_curvature_per_m.abs() - shapes[i].signed_curvature_per_m.abs();
                prop_assert!((d - speed * dt).abs() <= 1e-9 * (1.0 + speed * dt));
            }
        }
    }

    /// Tuned sweep: tuned rate / untuned rate = alpha wherever neither saturates, and the
    /// fastest section moves at the speed setting (with alpha > 1 and a tuned section
    /// active, the untuned ones at speed / alpha).
    #[test]
    fn tuned_ratio_is_alpha(
        f in fixture(false),
        tuned_bits in any::<u32>(),
        alpha in prop_oneof![Just(0.0), Just(1.0), Just(5.0), 0.0..16.0f64],
        x in prop_oneof![-1.0..-0.05f64, 0.05..1.0f64],
        dt in 0.001..0.05f64,
    ) {
        let mut f = f;
        let mut engine = Engine::new();
        let mut inp = input(ModeId::TunedSweep, &f, x, 0.0, dt);
        inp.tuned = SectionSet(tuned_bits);
        inp.alpha = alpha;
        inp.speeds = SPEEDS;
        let before = f.shapes.clone();
        engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid arm");
        let any_tuned = f.active.bits() & tuned_bits != 0;
        let fastest = if any_tuned { alpha.max(1.0) } else { 1.0 };
        let speed = x.abs() * SPEEDS.curvature_rate_per_m_s / fastest;
        let mut untuned_rate = None;
        let mut tuned_rate = None;
        for i in f.active.proximal_to_distal() {
            let (a, b) = (&before[i], &f.shapes[i]);
            let (delta, saturated) = if x > 0.0 {
                (toward(b, Side::Left) - toward(a, Side::Left), at_max(&f.geometry[i], b, Side::Left))
            } else {
                (a.signed_curvature_per_m.abs() - b.signed_curvature_per_m.abs(), b.signed_curvature_per_m == 0.0)
            };
            let is_tuned = SectionSet(tuned_bits).contains(i);
            let factor = if is_tuned { alpha } else { 1.0 };
            prop_assert!(delta >= 0.0);
            if !saturated {
                prop_assert!((delta - factor * speed * dt).abs() <= 1e-9, "section {} moved {} expected {}", i, delta, factor * speed * dt);
                let r = delta / dt;
                if is_tuned { tuned_rate = Some(r) } else { untuned_rate = Some(r) }
            }
            if is_tuned && alpha == 0.0 {
                prop_assert_eq!(a, b, "alpha = 0 must lock tuned section {}", i);
            }
        }
        if let (Some(t), Some(u)) = (tuned_rate, untuned_rate) {
            prop_assert!((t / u - alpha).abs() <= 1e-6, "ratio {} != alpha {}", t / u, alpha);
        }
    }

    /// From straight, curl then uncurl with the opposite input for the same time returns
    /// to straight; from a shape curl produced, curl more then uncurl as long returns to
    /// that shape (as long as curl never ran out of sections to curl).
    #[test]
    fn curl_then_uncurl_returns(
        f in fixture(true),
        right in any::<bool>(),
        x in 0.1..1.0f64,
        dt in prop_oneof![Just(0.001), Just(0.01), 0.001..0.05f64],
        first in 0usize..60,
        second in 1usize..60,
    ) {
        let mut f = f;
        let mut engine = Engine::new();
        let sx = if right { x } else { -x };
        let mut inp = input(ModeId::CurlingReach, &f, sx, 0.0, dt);
        inp.speeds = SPEEDS;
        let mut saturated = false;
        for _ in 0..first {
            saturated |= engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid").unused_s > 0.0;
        }
        let start = f.shapes.clone();
        for _ in 0..second {
            let r = engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid");
            saturated |= r.unused_s > 0.0;
            if !f.active.is_empty() {
                prop_assert_eq!(r.activity, Activity::Curl(side_of(right)));
            }
        }
        inp.stick_x = -sx;
        for _ in 0..second {
            engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid");
        }
        prop_assume!(!saturated);
        prop_assert!(close(&f.shapes, &start, 1e-9), "did not return:\n{:?}\n{:?}", f.shapes, start);
    }
}
