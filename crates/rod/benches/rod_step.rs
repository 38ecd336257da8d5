//! Cost of the rod plant: one 2 ms control tick of the pneumatic arm (valves, rest
//! shape, every stable sub-step, sensed lengths) for 3, 6 and 16 sections of 8 elements
//! with the shipped parameters (`config/rod.toml`) and a free disc in reach; and one
//! position-Verlet step of PyElastica's 40-element soft arm at dt = 1e-4 s (gravity,
//! damping, clamped base), the unit of the speed comparison in `docs/physics.md`.
//!
//! Run: `cargo bench -p rod --bench rod_step`.
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rod::{Disc, PneumaticArm, Rod, RodParams, SectionSpec, ValveParams};

/// The shipped rod parameters (config/rod.toml).
fn shipped() -> RodParams {
    RodParams {
        youngs_modulus_pa: 1e7,
        shear_modulus_pa: 1e7 / 3.0,
        density_kg_per_m3: 1000.0,
        radius_m: 0.04,
        damping_per_s: 15.0,
        gravity_m_per_s2: [0.0, -9.80665, 0.0],
        buoyancy_factor: 1.0,
        contact_stiffness_n_per_m: 2e4,
        contact_damping_n_s_per_m: 10.0,
        friction_coefficient: 0.5,
        friction_damping_n_s_per_m: 10.0,
        ..RodParams::soft_arm()
    }
}

fn arm(sections: usize) -> PneumaticArm {
    let a = 2.0 * core::f64::consts::PI / 3.0;
    let base = [
        (0.030, 0.30, 0.40, 400.0),
        (0.025, 0.25, 0.34, 380.0),
        (0.020, 0.20, 0.28, 350.0),
    ];
    let specs: Vec<SectionSpec> = (0..sections)
        .map(|q| {
            let (d, lmin, lmax, p) = base[q * 3 / sections];
            SectionSpec {
                actuator_radius_m: d,
                actuator_angles_rad: [0.0, a, 2.0 * a],
                length_min_m: lmin,
                length_max_m: lmax,
                full_stroke_pressure_kpa: p,
            }
        })
        .collect();
    let valves = ValveParams {
        supply_pressure_kpa: 450.0,
        valve_time_constant_s: 0.05,
        valve_flow_limit_kpa_per_s: 2000.0,
        stroke_gain_error: 0.05,
        initial_stroke_fraction: 0.5,
    };
    let mut arm = PneumaticArm::new(shipped(), 8, &specs, valves).expect("arm");
    arm.rod_mut()
        .add_disc(Disc::free(0.2, 0.6, 0.08, Some(0.5), 0.3).expect("disc"))
        .expect("add");
    arm
}

fn bench(c: &mut Criterion) {
    for sections in [3, 6, 16] {
        let mut a = arm(sections);
        let n = a.actuator_count();
        let mut u = vec![0.5; n];
        for (i, x) in u.iter_mut().enumerate() {
            *x = if i % 3 == 0 { 0.2 } else { 0.8 };
        }
        a.write_commands(&u).expect("write");
        let mut lengths = vec![0.0; n];
        c.bench_function(&format!("rod_tick_2ms/{sections}_sections"), |b| {
            b.iter(|| {
                a.advance(black_box(2e-3));
                a.actuator_lengths_m(&mut lengths).expect("read");
                black_box(&lengths);
            });
        });
    }
    let mut p = RodParams::soft_arm();
    p.gravity_m_per_s2 = [-9.80665, 0.0, 0.0];
    let mut rod = Rod::uniform(p, 40, 1.0).expect("rod");
    c.bench_function("pyelastica_case1_step/40_elements_dt_1e-4", |b| {
        b.iter(|| rod.step(black_box(1e-4)));
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
