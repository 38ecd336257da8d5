//! One `Engine::step` of each mode for 3, 6 and 16 sections (issue 3 targets: ≤ 100 ns
//! per step for 3 sections, ≤ 500 ns for 16), from a mid-motion shape so that the step
//! does real work: the distal half of the arm curled to its maximum, the rest straight,
//! full stick, a 1 kHz tick. `idle` is a step with the stick centred: the fixed cost
//! every mode pays (validating the arm, sanitising the input, dispatch).
//!
//! Run: `cargo bench --bench synergy_step` (on a shared machine add
//! `-- --warm-up-time 1 --measurement-time 3` and compare runs made back to back).
use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use octarm::kin::{LengthRange, PlanarShape, SectionGeometry, Side};
use octarm::synergy::{Engine, Input, ModeId, SectionSet};

fn arm(n: usize) -> (Vec<SectionGeometry>, Vec<PlanarShape>) {
    let g =
        SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4).expect("range")).expect("geometry");
    let max = g
        .max_planar_curvature_per_m(0.3, Side::Left)
        .expect("feasible");
    let shapes = (0..n)
        .map(|i| PlanarShape {
            length_m: 0.3,
            signed_curvature_per_m: if i >= n / 2 { -max } else { 0.0 },
        })
        .collect();
    (vec![g; n], shapes)
}

fn synergy_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("synergy_step");
    for n in [3usize, 6, 16] {
        for mode in ModeId::ALL {
            let (geometry, shapes) = arm(n);
            let input = Input {
                stick_x: -1.0,
                stick_y: 1.0,
                dt_s: 0.001,
                tuned: SectionSet::tip(n),
                alpha: 0.5,
                direct_section: 0,
                ..Input::new(mode, n)
            };
            let mut engine = Engine::new();
            // Enter the mode once, so the benchmark measures a steady-state tick.
            let mut warm = shapes.clone();
            engine
                .step(&geometry, &mut warm, &input)
                .expect("valid arm");
            group.bench_with_input(BenchmarkId::new(mode.name(), n), &n, |b, _| {
                // Restore the start shape before every step: a plain copy of n × 16 bytes
                // costs far less than `iter_batched_ref`'s per-iteration bookkeeping, which
                // used to add ~25 ns to every figure.
                let mut s = shapes.clone();
                b.iter(|| {
                    s.copy_from_slice(&shapes);
                    engine.step(
                        black_box(&geometry),
                        black_box(s.as_mut_slice()),
                        black_box(&input),
                    )
                });
            });
        }
        // The fixed cost of a step: validation, sanitising, dispatch, report (zero stick).
        let (geometry, mut shapes) = arm(n);
        let input = Input {
            dt_s: 0.001,
            ..Input::new(ModeId::CurlingReach, n)
        };
        let mut engine = Engine::new();
        group.bench_with_input(BenchmarkId::new("idle", n), &n, |b, _| {
            b.iter(|| {
                engine.step(
                    black_box(&geometry),
                    black_box(shapes.as_mut_slice()),
                    black_box(&input),
                )
            });
        });
    }
    group.finish();
}

criterion_group!(benches, synergy_step);
criterion_main!(benches);
