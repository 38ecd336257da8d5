//! Shared generators and checks for the synergy property tests (random arms of 1..=16
//! sections with random limits, active sets and starting shapes).
#![allow(dead_code)]

use octarm::kin::{LengthRange, PlanarShape, SectionGeometry, Side};
use octarm::synergy::{Engine, Input, ModeId, SectionSet, Speeds, StepReport};
use proptest::prelude::*;

/// One random arm: geometry and a starting shape per section, plus an active set.
#[derive(Debug, Clone)]
pub struct Fixture {
    pub geometry: Vec<SectionGeometry>,
    pub shapes: Vec<PlanarShape>,
    pub active: SectionSet,
}

impl Fixture {
    pub fn n(&self) -> usize {
        self.shapes.len()
    }
}

/// How a section's starting curvature is chosen.
#[derive(Debug, Clone, Copy)]
pub enum Start {
    Straight,
    Random,
    MaxRight,
    MaxLeft,
}

fn start_strategy(straight_only: bool) -> BoxedStrategy<Start> {
    if straight_only {
        Just(Start::Straight).boxed()
    } else {
        prop_oneof![
            2 => Just(Start::Straight),
            4 => Just(Start::Random),
            1 => Just(Start::MaxRight),
            1 => Just(Start::MaxLeft),
        ]
        .boxed()
    }
}

pub fn geometry(radius_m: f64, min_m: f64, span_m: f64, cap: Option<f64>) -> SectionGeometry {
    let g = SectionGeometry::new(
        radius_m,
        LengthRange::new(min_m, min_m + span_m).expect("range"),
    )
    .expect("geometry");
    match cap {
        Some(c) => g.with_curvature_cap(c).expect("cap"),
        None => g,
    }
}

/// A feasible planar shape of `g`: length at fraction `u_len` of the limits, curvature
/// as `start` says (`u_k` in [-1, 1] picks a random one).
pub fn shape(g: &SectionGeometry, u_len: f64, u_k: f64, start: Start) -> PlanarShape {
    let lim = g.length_limits();
    let length_m = lim.min_m + u_len * (lim.max_m - lim.min_m);
    let (neg, pos) = g
        .planar_curvature_range_per_m(length_m)
        .expect("length within limits");
    let k = match start {
        Start::Straight => 0.0,
        Start::Random => {
            if u_k >= 0.0 {
                u_k * pos
            } else {
                -u_k * neg
            }
        }
        Start::MaxRight => pos,
        Start::MaxLeft => neg,
    };
    PlanarShape {
        length_m,
        signed_curvature_per_m: k,
    }
}

/// Random arms of 1..=16 sections. `straight_only` starts them straight.
pub fn fixture(straight_only: bool) -> impl Strategy<Value = Fixture> {
    (1usize..=16)
        .prop_flat_map(move |n| {
            let section = (
                0.005..0.03f64,
                0.1..0.3f64,
                0.02..0.3f64,
                prop::option::weighted(0.3, 2.0..30.0f64),
                0.0..=1.0f64,
                -1.0..=1.0f64,
                start_strategy(straight_only),
            );
            (
                prop::collection::vec(section, n),
                any::<u32>(),
                prop::bool::weighted(0.3),
            )
        })
        .prop_map(|(sections, bits, all)| {
            let n = sections.len();
            let mut geometry = Vec::with_capacity(n);
            let mut shapes = Vec::with_capacity(n);
            for (d, lmin, span, cap, u_len, u_k, start) in sections {
                let g = geometry_of(d, lmin, span, cap);
                shapes.push(shape(&g, u_len, u_k, start));
                geometry.push(g);
            }
            let active = if all {
                SectionSet::all(n)
            } else {
                SectionSet(bits).within(n)
            };
            Fixture {
                geometry,
                shapes,
                active,
            }
        })
}

fn geometry_of(d: f64, lmin: f64, span: f64, cap: Option<f64>) -> SectionGeometry {
    geometry(d, lmin, span, cap)
}

/// A command for `f`'s arm.
pub fn input(mode: ModeId, f: &Fixture, x: f64, y: f64, dt_s: f64) -> Input {
    Input {
        stick_x: x,
        stick_y: y,
        dt_s,
        active: f.active,
        ..Input::new(mode, f.n())
    }
}

/// Speeds used by the property tests: fast enough that a few seconds saturate sections.
pub const SPEEDS: Speeds = Speeds {
    curvature_rate_per_m_s: 8.0,
    length_rate_m_s: 0.1,
};

/// Runs `engine` for `ticks` ticks of `input`, returning the last report.
pub fn run(engine: &mut Engine, f: &mut Fixture, input: &Input, ticks: usize) -> StepReport {
    let mut last = StepReport::IDLE;
    for _ in 0..ticks {
        last = engine
            .step(&f.geometry, &mut f.shapes, input)
            .expect("valid arm");
    }
    last
}

/// Curvature toward `side`.
pub fn toward(s: &PlanarShape, side: Side) -> f64 {
    side.sign() * s.signed_curvature_per_m
}

/// Maximum curvature toward `side` at the shape's length (0 if the length is infeasible).
pub fn max_toward(g: &SectionGeometry, s: &PlanarShape, side: Side) -> f64 {
    g.max_planar_curvature_per_m(s.length_m, side)
        .unwrap_or(0.0)
}

pub fn at_max(g: &SectionGeometry, s: &PlanarShape, side: Side) -> bool {
    toward(s, side) >= max_toward(g, s, side)
}

/// How far a shape lies outside its section's feasible set: summed actuator-length
/// excess over the limits (m) plus curvature excess over the cap (scaled to metres by
/// the radius). 0 when feasible.
pub fn violation(g: &SectionGeometry, s: &PlanarShape) -> f64 {
    let lim = g.length_limits();
    let lengths = g.planar_to_lengths(s).unwrap_or([f64::INFINITY; 3]);
    let mut v = 0.0;
    for l in lengths {
        v += (lim.min_m - l).max(0.0) + (l - lim.max_m).max(0.0);
    }
    v + (s.signed_curvature_per_m.abs() - g.curvature_cap_per_m()).max(0.0) * g.actuator_radius_m()
}

/// `true` if `a` and `b` agree within `tol` (absolute, per field).
pub fn close(a: &[PlanarShape], b: &[PlanarShape], tol: f64) -> bool {
    a.iter().zip(b).all(|(a, b)| {
        (a.length_m - b.length_m).abs() <= tol
            && (a.signed_curvature_per_m - b.signed_curvature_per_m).abs() <= tol
    })
}

/// Every mode.
pub fn mode_strategy() -> impl Strategy<Value = ModeId> {
    prop::sample::select(ModeId::ALL.to_vec())
}
