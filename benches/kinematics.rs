//! Kinematics costs: lengths ↔ shape, forward kinematics for 3, 6 and 16 sections, the
//! 3-section Jacobians, and backbone sampling for renderers (closed form vs incremental
//! rotation, points and frames; `Throughput::Elements` = samples, so criterion prints the
//! rate, and time / samples is the cost per point). Run: `cargo bench --bench kinematics`
//! (only the sampling: `cargo bench --bench kinematics -- backbone`).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Point3;
use octarm::kin::Pose;
use octarm::kin::jacobian::{JacobianBlock, tip_jacobian_lengths, tip_jacobian_shape};
use octarm::kin::sample::{
    sample_backbone_incremental, sample_section_frames, sample_section_frames_closed_form,
    sample_sections,
};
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

/// Backbone sampling: 3 and 16 sections, 64 points along the whole arm (`points/*`),
/// and 16 steps per section as the renderers draw it (`sections/*`, `frames/*`).
fn backbone_sampling(c: &mut Criterion) {
    let mut group = c.benchmark_group("backbone");
    for n in [3usize, 16] {
        let shapes = arm(n);
        let mut pts = vec![Point3::origin(); 64];
        group.throughput(Throughput::Elements(64));
        group.bench_function(BenchmarkId::new("points/closed_form", n), |b| {
            b.iter(|| forward::sample_backbone(black_box(shapes.as_slice()), &mut pts))
        });
        group.bench_function(BenchmarkId::new("points/incremental", n), |b| {
            b.iter(|| sample_backbone_incremental(black_box(shapes.as_slice()), &mut pts))
        });
        let m = 16;
        let len = n * (m + 1);
        let mut strips = vec![Point3::origin(); len];
        let mut frames = vec![Pose::identity(); len];
        group.throughput(Throughput::Elements(len as u64));
        // What the renderers did before: one chain walk per point.
        group.bench_function(BenchmarkId::new("sections/closed_form_per_point", n), |b| {
            b.iter(|| {
                let s = black_box(shapes.as_slice());
                let total = forward::total_length_m(s);
                let mut start = 0.0;
                for (i, sh) in s.iter().enumerate() {
                    for j in 0..=m {
                        let arc = (start + sh.length_m * j as f64 / m as f64).min(total);
                        strips[i * (m + 1) + j] =
                            forward::backbone_point(s, arc).unwrap_or(Point3::origin());
                    }
                    start += sh.length_m;
                }
            })
        });
        group.bench_function(BenchmarkId::new("sections/incremental", n), |b| {
            b.iter(|| sample_sections(black_box(shapes.as_slice()), m, &mut strips))
        });
        group.bench_function(BenchmarkId::new("frames/closed_form", n), |b| {
            b.iter(|| {
                sample_section_frames_closed_form(black_box(shapes.as_slice()), m, &mut frames)
            })
        });
        group.bench_function(BenchmarkId::new("frames/incremental", n), |b| {
            b.iter(|| sample_section_frames(black_box(shapes.as_slice()), m, &mut frames))
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    conversions,
    forward_kinematics,
    jacobians,
    float_floor,
    backbone_sampling
);
criterion_main!(benches);
