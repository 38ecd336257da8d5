//! Scenario tests: the paper's figure sequences replayed on 3- and 6-section arms, checked
//! qualitatively (which sections curled, in which order, lengths grew or shrank), plus
//! mode switches mid-motion.

use octarm_kin::{LengthRange, PlanarShape, SectionGeometry, Side};
use synergy::{Activity, Engine, Input, ModeId, SectionSet, Speeds};

const DT: f64 = 0.01;
const SPEEDS: Speeds = Speeds {
    curvature_rate_per_m_s: 2.0,
    length_rate_m_s: 0.05,
};

/// Sections 0.3 m long, actuators at 0.02 m, actuator lengths in [0.2, 0.4] m: straight
/// lengths 0.2..0.4 m, max curvature 16.7 1/m at 0.3 m either way.
struct Rig {
    geometry: Vec<SectionGeometry>,
    shapes: Vec<PlanarShape>,
    engine: Engine,
    input: Input,
}

impl Rig {
    fn new(n: usize, mode: ModeId) -> Self {
        let g = SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4).expect("range"))
            .expect("geometry");
        let input = Input {
            dt_s: DT,
            speeds: SPEEDS,
            ..Input::new(mode, n)
        };
        Self {
            geometry: vec![g; n],
            shapes: vec![PlanarShape::straight(0.3); n],
            engine: Engine::new(),
            input,
        }
    }

    fn mode(&mut self, mode: ModeId) -> &mut Self {
        self.input.mode = mode;
        self
    }

    /// Holds the stick at (x, y) for `seconds`, calling `each` after every tick.
    fn hold_with(
        &mut self,
        x: f64,
        y: f64,
        seconds: f64,
        mut each: impl FnMut(&[PlanarShape], Activity),
    ) -> &mut Self {
        self.input.stick_x = x;
        self.input.stick_y = y;
        for _ in 0..(seconds / DT).round() as usize {
            let r = self
                .engine
                .step(&self.geometry, &mut self.shapes, &self.input)
                .expect("valid arm");
            each(&self.shapes, r.activity);
        }
        self
    }

    fn hold(&mut self, x: f64, y: f64, seconds: f64) -> &mut Self {
        self.hold_with(x, y, seconds, |_, _| {})
    }

    fn k(&self, i: usize) -> f64 {
        self.shapes[i].signed_curvature_per_m
    }

    fn len(&self, i: usize) -> f64 {
        self.shapes[i].length_m
    }

    fn max(&self, i: usize, side: Side) -> f64 {
        self.geometry[i]
            .max_planar_curvature_per_m(self.len(i), side)
            .expect("feasible length")
    }

    fn at_max(&self, i: usize, side: Side) -> bool {
        side.sign() * self.k(i) >= self.max(i, side) - 1e-12
    }
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// Within one 100 Hz tick of motion at full speed (2 1/(m s) × 0.01 s), for durations that
/// do not fall on tick boundaries.
fn approx(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.021
}

/// Fig. 3: tip wrapping, the other two pulling. Up (reach), right (wrap), down (pull),
/// then left (release, and on past straight into a left wrap).
#[test]
fn fig3_wrap_and_pull_three_sections() {
    let mut rig = Rig::new(3, ModeId::WrapAndPull);
    rig.hold(0.0, 1.0, 1.0);
    assert!(
        near(rig.len(0), 0.35) && near(rig.len(1), 0.35),
        "pulling sections lengthen"
    );
    assert!(
        near(rig.len(2), 0.3) && (0..3).all(|i| rig.k(i) == 0.0),
        "tip and curvatures untouched"
    );
    rig.hold(1.0, 0.0, 3.0);
    assert!(
        near(rig.k(2), 6.0),
        "tip wraps right at 2 1/(m s) for 3 s: {}",
        rig.k(2)
    );
    assert!(rig.k(0) == 0.0 && rig.k(1) == 0.0 && near(rig.len(0), 0.35));
    rig.hold(0.0, -1.0, 2.0);
    assert!(
        near(rig.len(0), 0.25) && near(rig.len(1), 0.25),
        "pulling sections shorten"
    );
    assert!(
        near(rig.k(2), 6.0) && near(rig.len(2), 0.3),
        "the wrap holds while pulling"
    );
    rig.hold(-1.0, 0.0, 3.0);
    assert!(rig.k(2).abs() < 1e-9, "release is the opposite push");
    rig.hold(-1.0, 0.0, 1.0);
    assert!(near(rig.k(2), -2.0), "pushing on wraps to the left");
    // Held far past the limit: the wrap saturates and the pull stops at its limits.
    rig.hold(-1.0, 1.0, 30.0);
    assert!(rig.at_max(2, Side::Left) && near(rig.len(0), 0.4));
}

/// The same sequence on six sections with the two distal sections wrapping.
#[test]
fn fig3_wrap_and_pull_six_sections() {
    let mut rig = Rig::new(6, ModeId::WrapAndPull);
    rig.input.wrapping = SectionSet::single(4).with(5);
    rig.hold(0.0, 1.0, 1.0)
        .hold(1.0, 0.0, 2.0)
        .hold(0.0, -1.0, 1.5);
    for i in 0..4 {
        assert!(
            near(rig.len(i), 0.275) && rig.k(i) == 0.0,
            "pulling section {i}"
        );
    }
    for i in 4..6 {
        assert!(
            near(rig.len(i), 0.3) && near(rig.k(i), 4.0),
            "wrapping section {i}"
        );
    }
}

/// Checks the curl ordering on a shape: the curled sections (toward `side`) are a run at
/// the tip, and all but the most proximal of them are at maximum.
fn assert_curl_order(rig: &Rig, shapes: &[PlanarShape], side: Side) {
    let n = shapes.len();
    let curled: Vec<usize> = (0..n)
        .filter(|&i| shapes[i].signed_curvature_per_m != 0.0)
        .collect();
    if let Some(&first) = curled.first() {
        assert_eq!(
            curled,
            (first..n).collect::<Vec<_>>(),
            "curled sections are a run at the tip: {shapes:?}"
        );
        for &i in &curled[1..] {
            let c = side.sign() * shapes[i].signed_curvature_per_m;
            assert!(
                c >= rig.max(i, side) - 1e-12,
                "section {i} distal to the curling one is not at max"
            );
        }
    }
}

/// Fig. 4a / Fig. 6a: curl left from straight (tip first, base last), then push right:
/// uncurl from the base (the reach), then curl right from the tip (the grasp).
fn curl_scenario(n: usize) {
    let mut rig = Rig::new(n, ModeId::CurlingReach);
    let probe = Rig::new(n, ModeId::CurlingReach);
    let full = probe.max(0, Side::Left) / SPEEDS.curvature_rate_per_m_s; // s to curl one section
    let mut order = Vec::new();
    rig.hold_with(-1.0, 0.0, full * n as f64 + 1.0, |shapes, act| {
        assert_eq!(act, Activity::Curl(Side::Left));
        assert_curl_order(&probe, shapes, Side::Left);
        if let Some(i) = (0..n).find(|&i| shapes[i].signed_curvature_per_m != 0.0)
            && order.last() != Some(&i)
        {
            order.push(i);
        }
    });
    assert_eq!(
        order,
        (0..n).rev().collect::<Vec<_>>(),
        "curl proceeds from the tip to the base"
    );
    assert!(
        (0..n).all(|i| rig.at_max(i, Side::Left)),
        "fully curled left"
    );
    assert!(
        (0..n).all(|i| near(rig.len(i), 0.3)),
        "curl never changes lengths"
    );

    // Reach: push right. The base straightens first, then the next toward the tip; once
    // all are straight, the same push curls right from the tip (the grasp).
    let mut phase_curl = false;
    rig.hold_with(1.0, 0.0, full * n as f64 + 0.2, |shapes, act| match act {
        Activity::Uncurl(Side::Left) => {
            assert!(!phase_curl, "no uncurl after the curl began");
            let zero: Vec<usize> = (0..n)
                .filter(|&i| shapes[i].signed_curvature_per_m == 0.0)
                .collect();
            assert_eq!(
                zero,
                (0..zero.len()).collect::<Vec<_>>(),
                "straight sections are a run at the base"
            );
            assert!(
                shapes.iter().all(|s| s.signed_curvature_per_m <= 0.0),
                "uncurl never crosses over"
            );
        }
        Activity::Curl(Side::Right) => {
            phase_curl = true;
            assert_curl_order(&probe, shapes, Side::Right);
        }
        other => panic!("unexpected {other:?}"),
    });
    assert!(phase_curl);
    assert!(
        (0..n - 1).all(|i| rig.k(i) == 0.0) && approx(rig.k(n - 1), 0.4),
        "{:?}",
        rig.shapes
    );
    rig.hold(1.0, 0.0, full);
    assert!(rig.at_max(n - 1, Side::Right) && rig.k(0) == 0.0);
}

#[test]
fn fig4a_curl_three_sections() {
    curl_scenario(3);
}

#[test]
fn fig6a_curl_six_sections() {
    curl_scenario(6);
}

/// Fig. 4b / Fig. 6b: corral left from straight — base and tip together first, the middle
/// last — then push right: uncorral from both ends inward, then corral right.
fn corral_scenario(n: usize) {
    let mut rig = Rig::new(n, ModeId::CorrallingSweep);
    rig.hold(-1.0, 0.0, 1.0);
    assert!(
        near(rig.k(0), -2.0) && near(rig.k(n - 1), -2.0),
        "both ends curve at the commanded rate"
    );
    assert!((1..n - 1).all(|i| rig.k(i) == 0.0), "the middle waits");
    let full = rig.max(0, Side::Left) / SPEEDS.curvature_rate_per_m_s;
    rig.hold(-1.0, 0.0, full - 1.0 + 0.5);
    assert!(rig.at_max(0, Side::Left) && rig.at_max(n - 1, Side::Left));
    if n > 3 {
        assert!(
            approx(rig.k(1), -1.0) && approx(rig.k(n - 2), -1.0),
            "ends moved inward: {:?}",
            rig.shapes
        );
        assert!((2..n - 2).all(|i| rig.k(i) == 0.0));
    } else {
        assert!(
            approx(rig.k(1), -1.0),
            "the last section gets the rate once, not twice: {:?}",
            rig.shapes
        );
    }
    rig.hold(-1.0, 0.0, full * n as f64);
    assert!((0..n).all(|i| rig.at_max(i, Side::Left)), "fully corralled");

    rig.hold_with(1.0, 0.0, 1.0, |_, act| {
        assert_eq!(act, Activity::Uncorral(Side::Left))
    });
    assert!(
        near(rig.k(0), -rig.max(0, Side::Left) + 2.0) && near(rig.k(n - 1), rig.k(0)),
        "both ends straighten"
    );
    assert!(
        (1..n - 1).all(|i| rig.at_max(i, Side::Left)),
        "the middle holds"
    );
    rig.hold(1.0, 0.0, full * n as f64);
    assert!(
        (0..n).all(|i| rig.k(i) >= 0.0),
        "straight, then corralling right"
    );
    assert!(rig.k(0) > 0.0 && rig.k(n - 1) > 0.0);
}

#[test]
fn fig4b_corral_three_sections() {
    corral_scenario(3);
}

#[test]
fn fig6b_corral_six_sections() {
    corral_scenario(6);
}

/// Fig. 5: tip tuned. (a) alpha = 5, right: the tip curves 5× faster (at the speed
/// setting; the others at a fifth of it). (b) alpha = 0, left:
/// the tip does not uncurve at all while the others straighten.
#[test]
fn fig5_tuned_sweep_three_sections() {
    let mut rig = Rig::new(3, ModeId::TunedSweep);
    rig.input.alpha = 5.0;
    rig.hold(0.5, 0.0, 5.0);
    assert!(
        near(rig.k(0), -1.0) && near(rig.k(1), -1.0),
        "untuned sections curve left at x × rate / alpha: {}",
        rig.k(0)
    );
    assert!(
        near(rig.k(2), -5.0),
        "the tuned tip curves 5× faster, at x × rate (the speed bounds the fastest): {}",
        rig.k(2)
    );
    rig.hold(1.0, 0.0, 60.0);
    assert!(
        rig.at_max(2, Side::Left) && rig.at_max(0, Side::Left),
        "each saturates at its own maximum"
    );
    let tip = rig.k(2);
    rig.input.alpha = 0.0;
    rig.hold(-1.0, 0.0, 3.0);
    assert_eq!(rig.k(2), tip, "alpha = 0 locks the tuned tip");
    assert!(rig.k(0) < 0.0 && near(rig.k(0), -rig.max(0, Side::Left) + 6.0));
    rig.hold(-1.0, 0.0, 20.0);
    assert!(
        rig.k(0) == 0.0 && rig.k(1) == 0.0,
        "left straightens and stops at zero"
    );
}

#[test]
fn tuned_sweep_six_sections_two_tuned() {
    let mut rig = Rig::new(6, ModeId::TunedSweep);
    rig.input.tuned = SectionSet::single(0).with(5);
    rig.input.alpha = 0.5;
    rig.hold(1.0, 0.0, 2.0);
    for i in 0..6 {
        let expect = if i == 0 || i == 5 { -2.0 } else { -4.0 };
        assert!(near(rig.k(i), expect), "section {i}: {}", rig.k(i));
    }
}

/// Direct mode sets up an arbitrary shape, one section at a time.
#[test]
fn direct_sets_up_a_shape() {
    let mut rig = Rig::new(3, ModeId::Direct);
    rig.input.direct_section = 1;
    rig.hold(1.0, 0.0, 1.0).hold(0.0, 1.0, 1.0);
    assert!(near(rig.k(1), 2.0) && near(rig.len(1), 0.35));
    assert!(
        rig.shapes[0] == PlanarShape::straight(0.3) && rig.shapes[2] == PlanarShape::straight(0.3)
    );
    rig.hold(-1.0, -1.0, 100.0);
    let s = rig.shapes[1];
    assert!(
        rig.geometry[1].is_planar_feasible(&s)
            && s.signed_curvature_per_m < 0.0
            && s.length_m < 0.35
    );
}

/// Switching modes mid-motion: direct mode curves the base left and the tip right; curl
/// then reads its side from the most distal curved section (right). Pushing right curls
/// right — the base is driven through straight to the right; pushing left then uncurls
/// from the base.
#[test]
fn direct_then_curl_against_its_direction() {
    let mut rig = Rig::new(3, ModeId::Direct);
    rig.input.direct_section = 0;
    rig.hold(-1.0, 0.0, 2.0);
    rig.input.direct_section = 2;
    rig.hold(1.0, 0.0, 1.0);
    assert!(near(rig.k(0), -4.0) && near(rig.k(2), 2.0));

    rig.mode(ModeId::CurlingReach);
    rig.hold_with(1.0, 0.0, 0.05, |_, act| {
        assert_eq!(act, Activity::Curl(Side::Right))
    });
    assert!(
        rig.k(2) > 2.0 && near(rig.k(0), -4.0),
        "the tip continues to curl right, the base waits"
    );
    rig.hold(1.0, 0.0, 60.0);
    assert!(
        (0..3).all(|i| rig.at_max(i, Side::Right)),
        "everything ends curled right, the base included"
    );

    // Same start, but push left: against the latched side, so uncurl from the base first.
    let mut rig = Rig::new(3, ModeId::Direct);
    rig.input.direct_section = 0;
    rig.hold(-1.0, 0.0, 2.0);
    rig.input.direct_section = 2;
    rig.hold(1.0, 0.0, 1.0);
    rig.mode(ModeId::CurlingReach);
    rig.hold_with(-1.0, 0.0, 1.0, |_, act| {
        assert_eq!(act, Activity::Uncurl(Side::Right))
    });
    assert!(
        near(rig.k(0), -2.0) && near(rig.k(2), 2.0),
        "uncurl straightens the base (curved the other way) first"
    );
    rig.hold(-1.0, 0.0, 2.0);
    assert!(rig.k(0) == 0.0 && near(rig.k(2), 0.0) && rig.k(1) == 0.0);
    rig.hold_with(-1.0, 0.0, 0.5, |_, act| {
        assert_eq!(act, Activity::Curl(Side::Left))
    });
    assert!(near(rig.k(2), -1.0), "then curls left from the tip");
}

/// Switching from curl to corral and back continues from the current shape in the
/// latched direction, and an inactive section never moves in either.
#[test]
fn curl_corral_switch_keeps_inactive_section() {
    let mut rig = Rig::new(6, ModeId::CurlingReach);
    rig.input.active = SectionSet::all(6).without(2);
    rig.hold(-1.0, 0.0, 3.0);
    rig.mode(ModeId::CorrallingSweep);
    rig.hold_with(-1.0, 0.0, 3.0, |_, act| {
        assert_eq!(act, Activity::Corral(Side::Left))
    });
    rig.mode(ModeId::CurlingReach);
    rig.hold_with(1.0, 0.0, 2.0, |_, act| {
        assert_eq!(act, Activity::Uncurl(Side::Left))
    });
    assert_eq!(rig.shapes[2], PlanarShape::straight(0.3));
    assert!(
        rig.k(0) > -rig.max(0, Side::Left) + 1e-9 || rig.k(0) == 0.0,
        "uncurl took from the base"
    );
}

/// Re-entering a mode forgets its latched side: curl right, bend the tip left in direct
/// mode, and curl again — the side now comes from the shape (left), so pushing left curls
/// further left instead of "uncurling" a right curl that is no longer there.
#[test]
fn reentering_curl_reads_the_side_from_the_shape() {
    let mut rig = Rig::new(3, ModeId::CurlingReach);
    rig.hold(1.0, 0.0, 1.0);
    assert!(near(rig.k(2), 2.0) && rig.engine.last_mode() == Some(ModeId::CurlingReach));
    rig.mode(ModeId::Direct);
    rig.input.direct_section = 2;
    rig.hold(-1.0, 0.0, 1.5);
    assert!(
        near(rig.k(2), -1.0),
        "direct mode bent the tip left: {}",
        rig.k(2)
    );
    rig.mode(ModeId::CurlingReach);
    rig.hold_with(-1.0, 0.0, 0.5, |_, act| {
        assert_eq!(act, Activity::Curl(Side::Left))
    });
    assert!(
        near(rig.k(2), -2.0),
        "the tip curls on to the left: {}",
        rig.k(2)
    );

    // The same holds for the corral latch: corral left, bend the tip right in direct
    // mode; back in corral the most distal curved section says right.
    let mut rig = Rig::new(3, ModeId::CorrallingSweep);
    rig.hold(-1.0, 0.0, 1.0);
    rig.mode(ModeId::Direct);
    rig.input.direct_section = 2;
    rig.hold(1.0, 0.0, 3.0);
    assert!(
        near(rig.k(0), -2.0) && near(rig.k(2), 4.0),
        "{:?}",
        rig.shapes
    );
    rig.mode(ModeId::CorrallingSweep);
    rig.hold_with(1.0, 0.0, 0.5, |_, act| {
        assert_eq!(act, Activity::Corral(Side::Right))
    });
    assert!(
        near(rig.k(0), -1.0) && near(rig.k(2), 5.0),
        "{:?}",
        rig.shapes
    );
}

/// Changing the active set forgets the latched side: the new set's side comes from its
/// own shape.
#[test]
fn changing_the_active_set_rereads_the_side() {
    let mut rig = Rig::new(3, ModeId::Direct);
    rig.input.direct_section = 0;
    rig.hold(-1.0, 0.0, 1.0);
    assert!(near(rig.k(0), -2.0), "base bent left");
    rig.mode(ModeId::CurlingReach);
    rig.input.active = SectionSet::single(2);
    rig.hold_with(1.0, 0.0, 0.5, |_, act| {
        assert_eq!(act, Activity::Curl(Side::Right))
    });
    assert!(near(rig.k(2), 1.0) && near(rig.k(0), -2.0));
    // Only the base is active now; it curls left, so pushing left curls it further.
    rig.input.active = SectionSet::single(0);
    rig.hold_with(-1.0, 0.0, 0.5, |_, act| {
        assert_eq!(act, Activity::Curl(Side::Left))
    });
    assert!(
        near(rig.k(0), -3.0) && near(rig.k(2), 1.0),
        "{:?}",
        rig.shapes
    );
}

/// The tuned sweep's side is a setting: with `sweep_side = Right`, pushing right curves
/// every section right (the paper's prototype, and the default, curve left).
#[test]
fn tuned_sweep_side_is_a_setting() {
    let mut rig = Rig::new(3, ModeId::TunedSweep);
    rig.input.alpha = 1.0;
    rig.input.sweep_side = Side::Right;
    rig.hold(1.0, 0.0, 0.5);
    assert!((0..3).all(|i| rig.k(i) > 0.0), "all curve right");
    rig.hold(-1.0, 0.0, 5.0);
    assert!(
        (0..3).all(|i| rig.k(i) == 0.0),
        "left straightens and stops at zero"
    );
    rig.input.sweep_side = Side::Left;
    rig.hold(1.0, 0.0, 0.5);
    assert!((0..3).all(|i| rig.k(i) < 0.0), "the default side again");
}
