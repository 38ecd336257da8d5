//! Property tests of the invariants every mode keeps (issue 3, item 4): limits are never
//! exceeded for any input sequence in any mode (and a start outside the limits never
//! moves further out), the result does not depend on the tick rate, inactive sections
//! never change, zero input changes nothing, and no input — however malformed — panics.

#![allow(clippy::needless_range_loop)] // parallel before/after slices read clearest by index

mod synergy_common;

use octarm::kin::{PlanarShape, Side};
use octarm::synergy::{Activity, Engine, Input, ModeId, SectionSet, Speeds, SynergyError};
use proptest::prelude::*;
use synergy_common::*;

/// One tick of operator input, every field random (including out-of-range values).
#[derive(Debug, Clone)]
struct Tick {
    mode: ModeId,
    x: f64,
    y: f64,
    dt_s: f64,
    alpha: f64,
    tuned: u32,
    wrapping: u32,
    direct: u8,
}

fn stick() -> impl Strategy<Value = f64> {
    prop_oneof![4 => -1.0..=1.0f64, 1 => Just(0.0), 1 => Just(1.0), 1 => Just(-1.0)]
}

fn tick() -> impl Strategy<Value = Tick> {
    (
        mode_strategy(),
        stick(),
        stick(),
        0.0..0.1f64,
        0.0..8.0f64,
        any::<u32>(),
        any::<u32>(),
        0u8..18,
    )
        .prop_map(|(mode, x, y, dt_s, alpha, tuned, wrapping, direct)| Tick {
            mode,
            x,
            y,
            dt_s,
            alpha,
            tuned,
            wrapping,
            direct,
        })
}

fn input_of(f: &Fixture, t: &Tick) -> Input {
    Input {
        tuned: SectionSet(t.tuned),
        wrapping: SectionSet(t.wrapping),
        alpha: t.alpha,
        direct_section: t.direct,
        speeds: SPEEDS,
        // The wrapping mask's top bit is beyond any arm: reuse it as a random sweep side.
        sweep_side: if t.wrapping & 0x8000_0000 != 0 {
            Side::Right
        } else {
            Side::Left
        },
        ..input(t.mode, f, t.x, t.y, t.dt_s)
    }
}

fn weird() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(-0.0),
        -1e6..1e6f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// From feasible starts, no input sequence in any mode (switching modes at random)
    /// ever leaves the feasible set; inactive sections never change.
    #[test]
    fn limits_hold_and_inactive_sections_stay(f in fixture(false), ticks in prop::collection::vec(tick(), 1..60)) {
        let mut f = f;
        let start = f.shapes.clone();
        let mut engine = Engine::new();
        for t in &ticks {
            let inp = input_of(&f, t);
            engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid arm");
            for (i, (g, s)) in f.geometry.iter().zip(&f.shapes).enumerate() {
                prop_assert!(g.is_planar_feasible(s), "section {} left its limits: {:?} after {:?}", i, s, t);
                if !f.active.contains(i) {
                    prop_assert_eq!(*s, start[i], "inactive section {} changed", i);
                }
            }
        }
    }

    /// From starts outside the limits (lengths and curvatures scaled at random), no
    /// section is ever driven further out: its violation never grows.
    #[test]
    fn infeasible_starts_never_get_worse(
        f in fixture(false),
        scale in prop::collection::vec((0.7..1.4f64, 0.0..2.5f64), 16),
        ticks in prop::collection::vec(tick(), 1..40),
    ) {
        let mut f = f;
        for (s, (ls, ks)) in f.shapes.iter_mut().zip(&scale) {
            s.length_m *= ls;
            s.signed_curvature_per_m *= ks;
        }
        let mut engine = Engine::new();
        for t in &ticks {
            let before = f.shapes.clone();
            let inp = input_of(&f, t);
            engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid arm");
            for i in 0..f.n() {
                let (v0, v1) = (violation(&f.geometry[i], &before[i]), violation(&f.geometry[i], &f.shapes[i]));
                prop_assert!(v1 <= v0 + 1e-12, "section {} violation grew {} -> {} ({:?} -> {:?})", i, v0, v1, before[i], f.shapes[i]);
                if v0 <= 1e-12 {
                    prop_assert!(f.geometry[i].is_planar_feasible(&f.shapes[i]), "feasible section {} left its limits", i);
                }
            }
        }
    }

    /// The same input for the same time at 100 Hz and at 1 kHz ends in the same shape,
    /// in every mode (in direct mode one axis at a time: the two axes of one section
    /// share a limit boundary, where sliding along it depends on the step).
    #[test]
    fn tick_rate_invariance(f in fixture(false), t in tick(), seconds in 0.05..1.5f64, y_only in any::<bool>()) {
        let mut t = t;
        if t.mode == ModeId::Direct {
            if y_only { t.x = 0.0 } else { t.y = 0.0 }
        }
        let ticks_100 = (seconds * 100.0).round() as usize;
        let mut slow = f.clone();
        let mut fast = f.clone();
        let mut e_slow = Engine::new();
        let mut e_fast = Engine::new();
        let mut inp = input_of(&f, &t);
        inp.dt_s = 0.01;
        run(&mut e_slow, &mut slow, &inp, ticks_100);
        inp.dt_s = 0.001;
        run(&mut e_fast, &mut fast, &inp, ticks_100 * 10);
        prop_assert!(close(&slow.shapes, &fast.shapes, 1e-9), "100 Hz {:?}\n1 kHz {:?}", slow.shapes, fast.shapes);
    }

    /// Reaching through straight: curl (or corral) one way, then hold the stick the other
    /// way long enough to uncurl past straight and curl the other way. The crossing falls
    /// mid-tick at 100 Hz; the result must still match 1 kHz.
    #[test]
    fn reach_through_straight_is_tick_rate_invariant(
        f in fixture(true),
        corral in any::<bool>(),
        x in prop_oneof![-1.0..-0.2f64, 0.2..1.0f64],
        first_ms in 1usize..400,
        second_ticks in 1usize..80,
    ) {
        let mode = if corral { ModeId::CorrallingSweep } else { ModeId::CurlingReach };
        let mut f = f;
        let mut engine = Engine::new();
        let mut inp = input(mode, &f, x, 0.0, 0.001);
        inp.speeds = SPEEDS;
        run(&mut engine, &mut f, &inp, first_ms);
        inp.stick_x = -x;
        let (mut slow, mut fast) = (f.clone(), f);
        let mut e_fast = engine.clone();
        inp.dt_s = 0.01;
        let r = run(&mut engine, &mut slow, &inp, second_ticks);
        inp.dt_s = 0.001;
        run(&mut e_fast, &mut fast, &inp, second_ticks * 10);
        prop_assert!(close(&slow.shapes, &fast.shapes, 1e-9), "{:?}: 100 Hz {:?}\n1 kHz {:?}", r, slow.shapes, fast.shapes);
    }

    /// The speed setting bounds every section: in every mode, for any command (alpha up
    /// to 8, any tuned set, any speeds), no section's curvature or length moves faster
    /// than the mode's speeds, from feasible starts.
    #[test]
    fn no_section_exceeds_the_speed_setting(
        f in fixture(false),
        ticks in prop::collection::vec((tick(), 0.0..12.0f64, 0.0..0.2f64), 1..40),
    ) {
        let mut f = f;
        let mut engine = Engine::new();
        for (t, kdot, ldot) in &ticks {
            let mut inp = input_of(&f, t);
            inp.speeds = Speeds { curvature_rate_per_m_s: *kdot, length_rate_m_s: *ldot };
            let before = f.shapes.clone();
            engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid arm");
            for i in 0..f.n() {
                let dk = (f.shapes[i].signed_curvature_per_m - before[i].signed_curvature_per_m).abs();
                let ds = (f.shapes[i].length_m - before[i].length_m).abs();
                prop_assert!(dk <= kdot * t.dt_s * (1.0 + 1e-9) + 1e-12,
                    "{:?} section {} curvature moved {} in {} s at a cap of {} 1/(m·s)", t.mode, i, dk, t.dt_s, kdot);
                prop_assert!(ds <= ldot * t.dt_s * (1.0 + 1e-9) + 1e-12,
                    "{:?} section {} length moved {} in {} s at a cap of {} m/s", t.mode, i, ds, t.dt_s, ldot);
            }
        }
    }

    /// Zero input — centred sticks, zero dt, or zero speeds — never changes anything, in
    /// any mode, from any shape.
    #[test]
    fn zero_input_changes_nothing(f in fixture(false), t in tick(), which in 0u8..3) {
        let mut f = f;
        let mut inp = input_of(&f, &t);
        match which {
            0 => { inp.stick_x = 0.0; inp.stick_y = 0.0; }
            1 => inp.dt_s = 0.0,
            _ => inp.speeds = Speeds { curvature_rate_per_m_s: 0.0, length_rate_m_s: 0.0 },
        }
        let before = f.shapes.clone();
        let mut engine = Engine::new();
        for _ in 0..3 {
            let r = engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid arm");
            prop_assert!(r.moved.is_empty());
        }
        prop_assert_eq!(f.shapes, before);
    }

    /// Malformed input (NaN, infinities, huge values in every float field) never panics,
    /// never leaves the limits and never produces a non-finite shape.
    #[test]
    fn malformed_input_is_sanitised(
        f in fixture(false),
        mode in mode_strategy(),
        vals in prop::collection::vec(weird(), 6),
        bits in any::<(u32, u32, u32, u8)>(),
    ) {
        let mut f = f;
        let inp = Input {
            stick_x: vals[0],
            stick_y: vals[1],
            dt_s: vals[2],
            mode,
            active: SectionSet(bits.0),
            tuned: SectionSet(bits.1),
            alpha: vals[3],
            wrapping: SectionSet(bits.2),
            direct_section: bits.3,
            speeds: Speeds { curvature_rate_per_m_s: vals[4], length_rate_m_s: vals[5] },
            sweep_side: if bits.3 % 2 == 0 { Side::Left } else { Side::Right },
        };
        let mut engine = Engine::new();
        for _ in 0..3 {
            let r = engine.step(&f.geometry, &mut f.shapes, &inp).expect("valid arm");
            prop_assert!(r.unused_s.is_finite());
        }
        for (g, s) in f.geometry.iter().zip(&f.shapes) {
            prop_assert!(s.length_m.is_finite() && s.signed_curvature_per_m.is_finite());
            prop_assert!(g.is_planar_feasible(s));
        }
    }

    /// Curl from straight: the side follows the push, and the tip leads.
    #[test]
    fn curl_from_straight_follows_the_push(f in fixture(true), x in prop_oneof![-1.0..-0.1f64, 0.1..1.0f64]) {
        let mut f = f;
        prop_assume!(!f.active.is_empty());
        let mut inp = input(ModeId::CurlingReach, &f, x, 0.0, 0.01);
        inp.speeds = SPEEDS;
        let r = run(&mut Engine::new(), &mut f, &inp, 5);
        let side = if x > 0.0 { Side::Right } else { Side::Left };
        prop_assert_eq!(r.activity, Activity::Curl(side));
        for s in &f.shapes {
            prop_assert!(toward(s, side) >= 0.0);
        }
    }
}

#[test]
fn bad_arms_are_refused_without_change() {
    let g = geometry(0.02, 0.2, 0.2, None);
    let inp = Input {
        stick_x: 1.0,
        dt_s: 0.01,
        ..Input::new(ModeId::CurlingReach, 3)
    };
    let mut e = Engine::new();
    let mut shapes = vec![PlanarShape::straight(0.3); 3];
    assert_eq!(
        e.step(&[g; 2], &mut shapes, &inp),
        Err(SynergyError::SectionCountMismatch)
    );
    assert_eq!(e.step(&[], &mut [], &inp), Err(SynergyError::NoSections));
    let mut many = vec![PlanarShape::straight(0.3); 17];
    assert_eq!(
        e.step(&[g; 17], &mut many, &inp),
        Err(SynergyError::TooManySections)
    );
    shapes[1].signed_curvature_per_m = f64::NAN;
    assert_eq!(
        e.step(&[g; 3], &mut shapes, &inp),
        Err(SynergyError::NonFiniteShape { section: 1 })
    );
    assert!(shapes[0] == PlanarShape::straight(0.3) && shapes[2] == PlanarShape::straight(0.3));
    shapes[1] = PlanarShape::straight(-0.1);
    assert_eq!(
        e.step(&[g; 3], &mut shapes, &inp),
        Err(SynergyError::NonPositiveLength { section: 1 })
    );
    assert_eq!(shapes[2], PlanarShape::straight(0.3));
}
