//! Kinematics costs: lengths ↔ shape, forward kinematics for 3, 6 and 16 sections, and
//! the 3-section Jacobians. Run: `cargo bench --bench kinematics`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use octarm::kin::jacobian::{JacobianBlock, tip_jacobian_lengths, tip_jacobian_shape};
use octarm::kin::{LengthRange, SectionGeometry, SectionShape, forward};

fn geometry() -> SectionGeometry {
    SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4).expect("limits")).expect("geometry")
}

fn arm(n: usize) -> Vec<SectionShape> {
    (0..n)
        .map(|i| SectionShape::new(0.3, 1.0 + 0.5 * i as f64, 0.3 * i as f64).expect("shape"))
        .collect()
}

fn conversions(c: &mut Criterion) {
    let g = geometry();
    c.bench_function("lengths_to_shape", |b| {
        b.iter(|| g.lengths_to_shape(black_box([0.27, 0.31, 0.32])))
    });
    let shape = SectionShape::new(0.3, 5.0, 0.5).expect("shape");
    c.bench_function("shape_to_lengths", |b| {
        b.iter(|| g.shape_to_lengths(black_box(&shape)))
    });
}

fn forward_kinematics(c: &mut Criterion) {
    let mut group = c.benchmark_group("tip_pose");
    for n in [3, 6, 16] {
        let shapes = arm(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &shapes, |b, s| {
            b.iter(|| forward::tip_pose(black_box(s.as_slice())))
        });
    }
    group.finish();
}

fn jacobians(c: &mut Criterion) {
    let shapes = arm(3);
    let mut out = [JacobianBlock::zeros(); 3];
    c.bench_function("jacobian_shape/3", |b| {
        b.iter(|| tip_jacobian_shape(black_box(shapes.as_slice()), &mut out))
    });
    let g = [geometry(); 3];
    let lengths: Vec<[f64; 3]> = shapes
        .iter()
        .map(|s| g[0].shape_to_lengths(s).expect("lengths"))
        .collect();
    c.bench_function("jacobian_lengths/3", |b| {
        b.iter(|| tip_jacobian_lengths(&g, black_box(&lengths), &mut out))
    });
}

/// The floor under the figures above: the float functions they cannot avoid, measured in
/// the same run (lengths → shape needs one `atan2` and one `sqrt`; each section of a tip
/// pose needs two `sin_cos`).
fn float_floor(c: &mut Criterion) {
    c.bench_function("floor/atan2", |b| {
        b.iter(|| black_box(0.31f64).atan2(black_box(-0.12)))
    });
    c.bench_function("floor/sin_cos", |b| b.iter(|| black_box(0.7f64).sin_cos()));
}

criterion_group!(
    benches,
    conversions,
    forward_kinematics,
    jacobians,
    float_floor
);
criterion_main!(benches);
