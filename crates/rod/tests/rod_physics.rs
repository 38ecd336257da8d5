//! The rod against closed forms and its own invariants: end moment → arc, Timoshenko
//! tip load, energy conservation, mirror symmetry, determinism, the stability limit,
//! contact with fixed and free discs.

use proptest::prelude::*;
use rod::{Clamp, Disc, Rod, RodParams};

fn arm_params() -> RodParams {
    RodParams::soft_arm()
}

/// Runs `rod` for `t_s` in 1 ms calls of `advance`.
fn run(rod: &mut Rod, t_s: f64) {
    let steps = (t_s / 1e-3).round() as usize;
    for _ in 0..steps {
        rod.advance(1e-3);
    }
}

/// Ramps the tip moment linearly to `m` over `ramp_s`, holds it until `t_s` (1 ms calls).
fn ramp_moment(rod: &mut Rod, m: f64, ramp_s: f64, t_s: f64) {
    let steps = (t_s / 1e-3).round() as usize;
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        rod.set_tip_moment(m * (t / ramp_s).min(1.0))
            .expect("moment");
        rod.advance(1e-3);
    }
}

#[test]
fn end_moment_bends_to_the_closed_form_arc_on_the_staggered_grid() {
    // PyElastica's soft arm, M = θ EI / L for θ = 90°: element 0 is clamped, so the n-1
    // inner bonds turn the rod by (n-1)/n θ, each at κ = M/EI.
    let p = arm_params();
    let n = 40;
    let mut rod = Rod::uniform(p, n, 1.0).expect("rod");
    let ei = p.bend_stiffness_nm2();
    let theta = core::f64::consts::FRAC_PI_2;
    let m = theta * ei;
    ramp_moment(&mut rod, m, 1.0, 8.0);
    let th = rod.angles_rad();
    let turned = th[n - 1];
    let want = theta * (n - 1) as f64 / n as f64;
    assert!((turned - want).abs() < 1e-3, "turned {turned} want {want}");
    for k in 1..n {
        let kappa = (th[k] - th[k - 1]) / (1.0 / n as f64);
        assert!((kappa - m / ei).abs() < 2e-3, "bond {k}: κ {kappa}");
    }
}

#[test]
fn base_frame_clamp_rests_on_the_arc_itself() {
    let mut p = arm_params();
    p.clamp = Clamp::BaseFrame;
    let n = 40;
    let mut rod = Rod::uniform(p, n, 1.0).expect("rod");
    let m = core::f64::consts::FRAC_PI_2 * p.bend_stiffness_nm2();
    ramp_moment(&mut rod, m, 1.0, 8.0);
    let (x, z) = rod.tip();
    let r = 1.0 / core::f64::consts::FRAC_PI_2;
    // Closed form: tip (R, R) for a quarter circle of radius 2/π; polygon of 40 chords.
    assert!(
        (x - r).abs() < 2e-3 && (z - r).abs() < 2e-3,
        "tip ({x}, {z}) vs {r}"
    );
}

#[test]
fn timoshenko_tip_load_matches_the_analytic_deflection() {
    // PyElastica's Timoshenko example: L = 3, r = 0.25, ρ = 5000, E = 1e6, G = 1e4,
    // n = 100, end force 15 N transverse; analytic tip 0.06777 m (35 % shear). PyElastica
    // itself reaches 0.06710 m (-1.0 %) on this grid; we allow 1.5 %.
    let p = RodParams {
        youngs_modulus_pa: 1e6,
        shear_modulus_pa: 1e4,
        density_kg_per_m3: 5000.0,
        radius_m: 0.25,
        damping_per_s: 0.5,
        ..RodParams::soft_arm()
    };
    let n = 100;
    let mut rod = Rod::uniform(p, n, 3.0).expect("rod");
    rod.set_node_force(n, -15.0, 0.0).expect("force");
    let mut t = 0.0;
    while t < 60.0 {
        rod.advance(0.05);
        t += 0.05;
    }
    let (x, _) = rod.tip();
    let a = p.area_m2();
    let s = rod::SHEAR_CORRECTION * p.shear_modulus_pa * a;
    let b = p.bend_stiffness_nm2();
    let (f, l) = (15.0, 3.0);
    let analytic = f * l / s + f * l * l * l / (3.0 * b);
    assert!(
        (-x - analytic).abs() < 0.015 * analytic,
        "tip {x} vs analytic {analytic}"
    );
}

fn energy_drift(rod: &mut Rod, steps: usize, h: f64) -> (f64, f64) {
    let e0 = rod.kinetic_energy_j() + rod.potential_energy_j();
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for _ in 0..steps {
        rod.step(h);
        let k = rod.kinetic_energy_j();
        let e = k + rod.potential_energy_j();
        worst = worst.max((e - e0).abs());
        scale = scale.max(k);
    }
    (worst, scale)
}

#[test]
fn undamped_motion_conserves_energy() {
    let mut p = arm_params();
    p.damping_per_s = 0.0;
    p.gravity_m_per_s2 = [-9.81, 0.0, 0.0];
    let mut rod = Rod::uniform(p, 20, 1.0).expect("rod");
    let h = rod.max_substep_s();
    let (worst, scale) = energy_drift(&mut rod, 20_000, h);
    assert!(scale > 1.0, "it moved: {scale} J");
    assert!(worst < 0.01 * scale, "energy error {worst} J of {scale} J");
}

#[test]
fn the_computed_limit_is_stable_and_well_beyond_it_is_not() {
    let mut p = arm_params();
    p.damping_per_s = 0.0;
    p.stability_fraction = 1.0;
    p.gravity_m_per_s2 = [-9.81, 0.0, 0.0];
    let limit = Rod::uniform(p, 40, 1.0).expect("rod").max_substep_s();
    // dl/c = 2.5e-4 s for this rod; the bound sits below it.
    assert!(limit < 2.5e-4 && limit > 0.5e-4, "{limit}");
    let tip_after = |h: f64| {
        let mut rod = Rod::uniform(p, 40, 1.0).expect("rod");
        for _ in 0..(0.5 / h) as usize {
            rod.step(h);
        }
        rod.tip()
    };
    let (x, z) = tip_after(limit);
    assert!(
        x.abs() < 1.0 && (z - 1.0).abs() < 0.5,
        "stable at the limit: {x} {z}"
    );
    let (x, z) = tip_after(2.0 * 2.5e-4);
    assert!(
        !(x.abs() < 10.0 && z.abs() < 10.0),
        "should blow up: {x} {z}"
    );
}

#[test]
fn advance_never_exceeds_the_limit() {
    let mut rod = Rod::uniform(arm_params(), 40, 1.0).expect("rod");
    let h = rod.max_substep_s();
    let steps = rod.advance(2e-3);
    assert!(2e-3 / steps as f64 <= h * (1.0 + 1e-12));
    assert_eq!(rod.advance(0.0), 0);
    assert_eq!(rod.advance(f64::NAN), 0);
    assert_eq!(rod.advance(-1.0), 0);
}

#[test]
fn fixed_disc_stops_the_rod_and_pushes_back() {
    // The rod swings toward +x under gravity onto a fixed disc beside it.
    let mut p = arm_params();
    p.gravity_m_per_s2 = [9.81, 0.0, 0.0];
    p.damping_per_s = 5.0;
    p.contact_stiffness_n_per_m = 1e5;
    p.contact_damping_n_s_per_m = 10.0;
    let mut rod = Rod::uniform(p, 40, 1.0).expect("rod");
    rod.add_disc(Disc::fixed(0.2, 0.8, 0.1).expect("disc"))
        .expect("add");
    run(&mut rod, 3.0);
    // No node passes through the disc (penetration < 1 cm), and the disc carries force.
    for (x, z) in rod.nodes() {
        let d = ((x - 0.2).powi(2) + (z - 0.8).powi(2)).sqrt();
        assert!(d > 0.15 - 0.01, "node at ({x}, {z}) inside the disc");
    }
    assert!(
        rod.disc_contact_force_n(0) > 1.0,
        "{}",
        rod.disc_contact_force_n(0)
    );
    assert!(rod.contact_forces_n().iter().sum::<f64>() > 1.0);
}

#[test]
fn disc_loads_report_normal_friction_and_the_contact_point() {
    // The rod leans on a fixed disc under gravity toward +x and comes to rest there.
    let mut p = arm_params();
    p.gravity_m_per_s2 = [9.81, 0.0, 0.0];
    p.damping_per_s = 5.0;
    p.contact_stiffness_n_per_m = 1e5;
    let mut rod = Rod::uniform(p, 40, 1.0).expect("rod");
    rod.add_disc(Disc::fixed(0.2, 0.8, 0.1).expect("disc"))
        .expect("add");
    run(&mut rod, 3.0);
    let [load] = rod.disc_loads() else {
        panic!("one load per disc")
    };
    // The rod pushes the disc toward +x (away from the rod, which is on its left).
    assert!(load.normal_n.0 > 1.0, "{load:?}");
    assert!(load.elements >= 1);
    assert!((load.normal_magnitude_n - rod.disc_contact_force_n(0)).abs() < 1e-12);
    assert!(load.normal_n.0.hypot(load.normal_n.1) <= load.normal_magnitude_n * (1.0 + 1e-12));
    // Friction is bounded by Coulomb's μ|F_n|.
    let mu = p.friction_coefficient;
    assert!(
        load.friction_n.0.hypot(load.friction_n.1) <= mu * load.normal_magnitude_n + 1e-9,
        "{load:?}"
    );
    // The contact point is on the rim (to the penetration depth), on the rod's side.
    let (px, pz) = load.point_m.expect("a contact point");
    let d = (px - 0.2).hypot(pz - 0.8);
    assert!(
        (d - 0.1).abs() < 0.01,
        "point ({px}, {pz}) at {d} m from the centre"
    );
    assert!(px < 0.2, "on the rod's side: {px}");
    // Without contact: nothing, and no point.
    let mut clear = Rod::uniform(arm_params(), 10, 1.0).expect("rod");
    clear
        .add_disc(Disc::fixed(2.0, 0.5, 0.1).expect("disc"))
        .expect("add");
    clear.advance(2e-3);
    assert_eq!(clear.disc_loads()[0], rod::DiscLoad::default());
}

#[test]
fn a_free_disc_is_pushed_and_ground_friction_stops_it() {
    let mut p = arm_params();
    p.gravity_m_per_s2 = [0.0, -9.81, 0.0];
    p.contact_stiffness_n_per_m = 1e5;
    let mut rod = Rod::uniform(p, 40, 1.0).expect("rod");
    let m = 0.8 * core::f64::consts::FRAC_PI_2 * p.bend_stiffness_nm2();
    rod.set_tip_moment(m).expect("moment");
    rod.add_disc(Disc::free(0.2, 0.9, 0.08, Some(0.5), 0.3).expect("disc"))
        .expect("add");
    run(&mut rod, 4.0);
    let d = rod.discs()[0];
    assert!(d.x_m > 0.3, "pushed toward +x: {}", d.x_m);
    let speed = d.vx_m_per_s.hypot(d.vz_m_per_s);
    assert!(speed < 0.05, "friction brought it to rest: {speed}");
}

#[test]
fn bad_parameters_are_refused() {
    let mut p = arm_params();
    p.youngs_modulus_pa = f64::NAN;
    assert!(Rod::uniform(p, 10, 1.0).is_err());
    let mut p = arm_params();
    p.buoyancy_factor = 2.0;
    assert!(Rod::uniform(p, 10, 1.0).is_err());
    assert!(Rod::uniform(arm_params(), 0, 1.0).is_err());
    assert!(Rod::new(arm_params(), &[0.1, -0.1]).is_err());
    assert!(Disc::free(0.0, 0.0, 0.1, Some(0.0), 0.1).is_err());
    let mut rod = Rod::uniform(arm_params(), 4, 1.0).expect("rod");
    assert!(rod.set_tip_moment(f64::INFINITY).is_err());
    assert!(rod.set_node_force(5, 0.0, 0.0).is_err());
    assert!(rod.set_rest_turn(4, 0.1).is_err());
}

fn trace(m: f64, g: f64) -> Vec<(f64, f64)> {
    let mut p = arm_params();
    p.gravity_m_per_s2 = [g, 0.0, -3.0];
    let mut rod = Rod::uniform(p, 12, 1.0).expect("rod");
    rod.set_tip_moment(m).expect("moment");
    for _ in 0..200 {
        rod.advance(2e-3);
    }
    rod.nodes().collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Mirror loads give the mirror shape, bit for bit in z and exactly negated in x.
    #[test]
    fn mirror_symmetry(m in -60.0f64..60.0, g in -9.0f64..9.0) {
        let a = trace(m, g);
        let b = trace(-m, -g);
        for ((xa, za), (xb, zb)) in a.iter().zip(&b) {
            prop_assert!((xa + xb).abs() < 1e-12 && (za - zb).abs() < 1e-12);
        }
    }

    /// The same inputs and dt sequence give the same state, bit for bit.
    #[test]
    fn deterministic(m in -60.0f64..60.0, g in -9.0f64..9.0) {
        prop_assert_eq!(trace(m, g), trace(m, g));
    }
}
