//! What a run did, in the figures the what-if comparison prints: tracking error, time at
//! the arm's limits, valve saturation, final shape and tip.

use std::fmt::Write as _;

use octarm_kin::{PlanarShape, SectionGeometry, forward};

use crate::config::RcsConfig;

/// Within this of a limit counts as at it (m or 1/m): the clamp puts setpoints exactly on
/// a limit, so any small tolerance separates "at" from "near".
const AT_LIMIT_TOLERANCE: f64 = 1e-9;

/// One tick's outputs, as [`RunSummary::add`] takes them.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// The control step (ns).
    pub dt_ns: u64,
    /// The state was Moving after the tick.
    pub moving: bool,
    /// Setpoint shape.
    pub setpoint: &'a [PlanarShape],
    /// Measured shape.
    pub measured: &'a [PlanarShape],
    /// Valve commands.
    pub valves: &'a [f64],
}

/// Summary figures of a run (or of a replay of one).
#[derive(Debug, Clone)]
pub struct RunSummary {
    geometry: Vec<SectionGeometry>,
    /// Ticks summarised.
    pub ticks: u64,
    /// Time summarised (s, sum of control steps).
    pub duration_s: f64,
    /// Time in Moving (s).
    pub moving_s: f64,
    sum_sq_curvature: f64,
    sum_sq_length: f64,
    /// Largest |setpoint − measured| curvature of any section (1/m).
    pub max_curvature_error_per_m: f64,
    /// Time with some section's setpoint on a length or curvature limit (s).
    pub at_limits_s: f64,
    /// Time with some valve command saturated at 0 or 1 (s).
    pub valves_saturated_s: f64,
    /// The last measured shape.
    pub final_shape: Vec<PlanarShape>,
}

fn at_limit(g: &SectionGeometry, s: &PlanarShape) -> bool {
    let r = g.length_limits();
    let near = |a: f64, b: f64| (a - b).abs() <= AT_LIMIT_TOLERANCE;
    if near(s.length_m, r.min_m) || near(s.length_m, r.max_m) {
        return true;
    }
    g.planar_curvature_range_per_m(s.length_m)
        .is_ok_and(|(lo, hi)| {
            near(s.signed_curvature_per_m, lo) || near(s.signed_curvature_per_m, hi)
        })
}

impl RunSummary {
    /// An empty summary for the arm of `cfg`.
    #[must_use]
    pub fn new(cfg: &RcsConfig) -> Self {
        Self {
            geometry: cfg.arm.geometries(),
            ticks: 0,
            duration_s: 0.0,
            moving_s: 0.0,
            sum_sq_curvature: 0.0,
            sum_sq_length: 0.0,
            max_curvature_error_per_m: 0.0,
            at_limits_s: 0.0,
            valves_saturated_s: 0.0,
            final_shape: Vec::new(),
        }
    }

    /// Adds one tick.
    pub fn add(&mut self, s: &Sample<'_>) {
        let dt = s.dt_ns as f64 * 1e-9;
        self.ticks += 1;
        self.duration_s += dt;
        if s.moving {
            self.moving_s += dt;
        }
        for (a, b) in s.setpoint.iter().zip(s.measured) {
            let ek = a.signed_curvature_per_m - b.signed_curvature_per_m;
            let el = a.length_m - b.length_m;
            self.sum_sq_curvature += ek * ek;
            self.sum_sq_length += el * el;
            self.max_curvature_error_per_m = self.max_curvature_error_per_m.max(ek.abs());
        }
        if self
            .geometry
            .iter()
            .zip(s.setpoint)
            .any(|(g, p)| at_limit(g, p))
        {
            self.at_limits_s += dt;
        }
        if s.valves.iter().any(|&v| v <= 0.0 || v >= 1.0) {
            self.valves_saturated_s += dt;
        }
        self.final_shape.clear();
        self.final_shape.extend_from_slice(s.measured);
    }

    fn samples(&self) -> f64 {
        (self.ticks as f64 * self.geometry.len() as f64).max(1.0)
    }

    /// RMS of setpoint − measured curvature over all ticks and sections (1/m).
    #[must_use]
    pub fn rms_curvature_error_per_m(&self) -> f64 {
        (self.sum_sq_curvature / self.samples()).sqrt()
    }

    /// RMS of setpoint − measured length over all ticks and sections (m).
    #[must_use]
    pub fn rms_length_error_m(&self) -> f64 {
        (self.sum_sq_length / self.samples()).sqrt()
    }

    /// The tip position of the final shape in the bend plane (x, z in m).
    #[must_use]
    pub fn final_tip_m(&self) -> Option<(f64, f64)> {
        let p = forward::tip_pose(&self.final_shape).ok()?;
        Some((p.translation.vector.x, p.translation.vector.z))
    }

    /// The two summaries as a side-by-side table (Markdown).
    #[must_use]
    pub fn side_by_side(a: &Self, a_name: &str, b: &Self, b_name: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "| | {a_name} | {b_name} |");
        let _ = writeln!(s, "|---|---|---|");
        let mut row = |name: &str, f: &dyn Fn(&Self) -> String| {
            let _ = writeln!(s, "| {name} | {} | {} |", f(a), f(b));
        };
        row("ticks", &|x| x.ticks.to_string());
        row("time (s)", &|x| format!("{:.3}", x.duration_s));
        row("time moving (s)", &|x| format!("{:.3}", x.moving_s));
        row("RMS curvature error (1/m)", &|x| {
            format!("{:.4}", x.rms_curvature_error_per_m())
        });
        row("max curvature error (1/m)", &|x| {
            format!("{:.4}", x.max_curvature_error_per_m)
        });
        row("RMS length error (mm)", &|x| {
            format!("{:.3}", 1e3 * x.rms_length_error_m())
        });
        row("time with a setpoint at a limit (s)", &|x| {
            format!("{:.3}", x.at_limits_s)
        });
        row("time with a valve saturated (s)", &|x| {
            format!("{:.3}", x.valves_saturated_s)
        });
        row("final tip x, z (m)", &|x| {
            x.final_tip_m()
                .map_or_else(|| "-".into(), |(px, pz)| format!("{px:.4}, {pz:.4}"))
        });
        let n = a.final_shape.len().max(b.final_shape.len());
        for i in 0..n {
            row(
                &format!("final section {i}: length (m), curvature (1/m)"),
                &|x| {
                    x.final_shape.get(i).map_or_else(
                        || "-".into(),
                        |p| format!("{:.4}, {:.3}", p.length_m, p.signed_curvature_per_m),
                    )
                },
            );
        }
        s
    }
}
