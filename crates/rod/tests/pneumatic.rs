//! The pneumatic arm: an unloaded, gravity-free rod settles on the emulator's steady
//! lengths and the constant-curvature shape; gravity and contact make the sensed lengths
//! differ from the static map (the model mismatch the RCS meets).

use proptest::prelude::*;
use rod::{Disc, PneumaticArm, RodParams, SectionSpec, ValveParams};

const ANGLES: [f64; 3] = [
    0.0,
    2.0 * core::f64::consts::PI / 3.0,
    4.0 * core::f64::consts::PI / 3.0,
];

/// The OctArm V-like arm file (config/octarm-v.toml).
fn sections() -> [SectionSpec; 3] {
    let s = |d, lmin, lmax, p| SectionSpec {
        actuator_radius_m: d,
        actuator_angles_rad: ANGLES,
        length_min_m: lmin,
        length_max_m: lmax,
        full_stroke_pressure_kpa: p,
    };
    [
        s(0.030, 0.30, 0.40, 400.0),
        s(0.025, 0.25, 0.34, 380.0),
        s(0.020, 0.20, 0.28, 350.0),
    ]
}

fn valves() -> ValveParams {
    ValveParams {
        supply_pressure_kpa: 450.0,
        valve_time_constant_s: 0.05,
        valve_flow_limit_kpa_per_s: 2000.0,
        stroke_gain_error: 0.05,
        initial_stroke_fraction: 0.5,
    }
}

fn rod_params() -> RodParams {
    RodParams {
        youngs_modulus_pa: 1e7,
        shear_modulus_pa: 1e7 / 3.0,
        density_kg_per_m3: 1000.0,
        radius_m: 0.04,
        damping_per_s: 15.0,
        ..RodParams::soft_arm()
    }
}

fn arm() -> PneumaticArm {
    PneumaticArm::new(rod_params(), 8, &sections(), valves()).expect("arm")
}

/// Constant-curvature tip of planar sections `(length, curvature)` (closed form).
fn cc_tip(shapes: &[(f64, f64)]) -> (f64, f64) {
    let (mut x, mut z, mut th) = (0.0, 0.0, 0.0f64);
    for &(s, k) in shapes {
        let (dx, dz) = if k.abs() < 1e-12 {
            (0.0, s)
        } else {
            ((1.0 - (k * s).cos()) / k, (k * s).sin() / k)
        };
        x += dx * th.cos() + dz * th.sin();
        z += -dx * th.sin() + dz * th.cos();
        th += k * s;
    }
    (x, z)
}

/// The emulator's steady length for command `u` of section `q`.
fn steady_length(q: usize, u: f64) -> f64 {
    let s = sections()[q];
    let v = valves();
    let stroke = (s.length_max_m - s.length_min_m) / s.full_stroke_pressure_kpa
        * (1.0 + v.stroke_gain_error);
    (s.length_min_m + stroke * u * v.supply_pressure_kpa).clamp(s.length_min_m, s.length_max_m)
}

#[test]
fn starts_straight_at_mid_stroke_and_stays() {
    let mut a = arm();
    let mut l = [0.0; 9];
    a.actuator_lengths_m(&mut l).expect("lengths");
    for (i, x) in l.iter().enumerate() {
        let s = sections()[i / 3];
        let mid = 0.5 * (s.length_min_m + s.length_max_m);
        assert!((x - mid).abs() < 1e-9, "{i}: {x} vs {mid}");
    }
    for _ in 0..500 {
        a.advance(2e-3);
    }
    let mut l2 = [0.0; 9];
    a.actuator_lengths_m(&mut l2).expect("lengths");
    for (x, y) in l.iter().zip(&l2) {
        assert!((x - y).abs() < 1e-9);
    }
}

fn settle(commands: &[f64; 9]) -> PneumaticArm {
    let mut a = arm();
    a.write_commands(commands).expect("write");
    for _ in 0..1500 {
        a.advance(2e-3);
    }
    a
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// Planar commands (actuators 2 and 3 equal): the sensed path lengths are the
    /// emulator's steady lengths within 1 µm, the tip the constant-curvature tip within
    /// 1 µm (the rest shape is the chord polygon of the arc, sensed exactly).
    #[test]
    fn unloaded_rod_reaches_the_emulators_steady_lengths_and_cc_shape(
        u in proptest::array::uniform6(0.05f64..0.95)
    ) {
        let c = [u[0], u[1], u[1], u[2], u[3], u[3], u[4], u[5], u[5]];
        let a = settle(&c);
        let mut l = [0.0; 9];
        a.actuator_lengths_m(&mut l).expect("lengths");
        let mut shapes = Vec::new();
        for q in 0..3 {
            let want = [0, 1, 2].map(|i| steady_length(q, c[3 * q + i]));
            for i in 0..3 {
                prop_assert!((l[3 * q + i] - want[i]).abs() < 1e-6,
                    "section {} actuator {}: {} vs {}", q, i, l[3 * q + i], want[i]);
            }
            let d = sections()[q].actuator_radius_m;
            let s = (want[0] + want[1] + want[2]) / 3.0;
            // l1 = s (1 - κ d), l2 = l3 = s (1 + κ d / 2).
            let kappa = (want[1] - want[0]) / (1.5 * d * s);
            shapes.push((s, kappa));
        }
        let (x, z) = a.rod().tip();
        let (cx, cz) = cc_tip(&shapes);
        prop_assert!((x - cx).hypot(z - cz) < 1e-6, "tip ({}, {}) vs cc ({}, {})", x, z, cx, cz);
    }
}

#[test]
fn gravity_and_contact_make_the_sensed_lengths_differ_from_the_map() {
    let c = [0.2, 0.8, 0.8, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5];
    let free = settle(&c);
    let mut l_free = [0.0; 9];
    free.actuator_lengths_m(&mut l_free).expect("lengths");

    let mut p = rod_params();
    p.gravity_m_per_s2 = [-9.81, 0.0, 0.0];
    let mut a = PneumaticArm::new(p, 8, &sections(), valves()).expect("arm");
    a.rod_mut()
        .add_disc(Disc::fixed(0.35, 0.75, 0.1).expect("disc"))
        .expect("add");
    a.write_commands(&c).expect("write");
    for _ in 0..1500 {
        a.advance(2e-3);
    }
    let mut l = [0.0; 9];
    a.actuator_lengths_m(&mut l).expect("lengths");
    let diff: f64 = l.iter().zip(&l_free).map(|(a, b)| (a - b).abs()).sum();
    assert!(diff > 1e-3, "sensed lengths barely changed: {diff}");
    assert!(l.iter().all(|x| x.is_finite() && *x > 0.1 && *x < 0.5));
}

#[test]
fn valve_commands_are_clamped_and_checked() {
    let mut a = arm();
    assert!(a.write_commands(&[0.0; 3]).is_err());
    a.write_commands(&[f64::NAN, 2.0, -1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
        .expect("write");
    assert_eq!(&a.commands()[..3], &[0.0, 1.0, 0.0]);
    a.advance(0.01);
    // Mid-stroke start: 0.05 m / (0.1 m / 400 kPa · 1.05); then the flow limit allows
    // at most 2000 kPa/s · 10 ms = 20 kPa of change either way.
    let p0 = 0.05 / (0.1 / 400.0 * 1.05);
    let p = a.pressures_kpa();
    assert!((p[0] - (p0 - 20.0)).abs() < 1e-9, "{}", p[0]);
    assert!((p[1] - (p0 + 20.0)).abs() < 1e-9, "{}", p[1]);
    let mut short = [0.0; 2];
    assert!(a.actuator_lengths_m(&mut short).is_err());
}
