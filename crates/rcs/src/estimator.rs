//! The state estimate of every actuator: a linear Kalman filter in pressure/length space
//! whose process model is the emulator's valve/actuator model (`plant::emulated`,
//! `docs/sensing.md` §3), and the model gate that catches a stuck or drifting sensor.
//!
//! Per actuator the state is `x = [p, l, b]`: pressure (kPa), length (m) and the offset
//! `b` (m) between the length the static map predicts and the real one (stroke-gain error,
//! load). Over a tick of `dt` with valve command `u`:
//!
//! ```text
//! kv = 1 − exp(−dt/τv)        ka = 1 − exp(−dt/τa)
//! p⁻ = max(0, p + clamp((u·supply − p)·kv, ±flow·dt))
//! l⁻ = clamp(l + (l_min + k·p⁻ + b − l)·ka, l_min, l_max)      k = stroke / full_stroke_pressure
//! b⁻ = b
//! P⁻ = F P Fᵀ + diag(qp²·dt + (t·Δp)², ql²·dt + (t·Δl)², qb²·dt + (g·k·Δp)²)
//! ```
//!
//! with `Δp = |p⁻ − p|`, `Δl = |l⁻ − l|` the step the model predicts, `t` =
//! `transient_uncertainty` and `g` = `stroke_gain_uncertainty`: a floor of random walks
//! plus process noise in proportion to the motion, so a still arm is averaged long and a
//! moving one followed closely.
//!
//! `F` is the Jacobian of the step (∂p⁻/∂p = 1 while the flow limit binds). The
//! measurement is `z = [p, l]` with `R = diag(σp², σl²)`; the update is the textbook
//! one, with `|b| ≤ offset_limit_m` after it. An invalid reading (`crate::sensors`) is
//! not fed in: the estimate then follows the model alone.
//!
//! **Model gate.** Beside the filter, an open-loop model of each actuator runs from the
//! valve commands alone (pressure) and from the estimated pressure (length, no offset).
//! A sensed length further than `gate_length_m` from the model's, or a sensed pressure
//! further than `gate_pressure_kpa`, counts one disagreeing tick; `gate_ticks` in a row
//! make the reading invalid. A sensor stuck at a plausible value while its valve moves
//! the actuator, or one drifting away, is caught so; noise and the model's own error are
//! not (the gate must exceed both).
//!
//! Nothing here allocates after [`Estimator::new`].

use crate::config::{ArmConfig, EstimatorConfig};
use crate::plant::Reading;

type M3 = [[f64; 3]; 3];

#[derive(Debug, Clone, Copy)]
struct Model {
    length_min_m: f64,
    length_max_m: f64,
    stroke_m_per_kpa: f64,
}

#[derive(Debug, Clone, Copy)]
struct Filter {
    x: [f64; 3],
    p: M3,
    model_pressure_kpa: f64,
    model_length_m: f64,
    length_disagree: u32,
    pressure_disagree: u32,
}

/// Which channel of an actuator disagrees with the model, if any, after [`Estimator::gate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GateState {
    /// Ticks in a row the sensed length disagreed with the model.
    pub length_ticks: u32,
    /// Ticks in a row the sensed pressure disagreed with the model.
    pub pressure_ticks: u32,
}

/// Kalman filters and model gates of every actuator of an arm.
#[derive(Debug, Clone)]
pub struct Estimator {
    cfg: EstimatorConfig,
    supply_kpa: f64,
    models: Vec<Model>,
    filters: Vec<Filter>,
    estimates: Vec<Reading>,
}

impl Estimator {
    /// Filters for every actuator of `arm` (3 per section, base first), not yet started.
    #[must_use]
    pub fn new(arm: &ArmConfig, cfg: EstimatorConfig) -> Self {
        let mut models = Vec::with_capacity(arm.actuator_count());
        for s in &arm.sections {
            let r = s.geometry.length_limits();
            let m = Model {
                length_min_m: r.min_m,
                length_max_m: r.max_m,
                stroke_m_per_kpa: (r.max_m - r.min_m) / s.full_stroke_pressure_kpa,
            };
            models.extend([m; 3]);
        }
        let n = models.len();
        let f = Filter {
            x: [0.0; 3],
            p: [[0.0; 3]; 3],
            model_pressure_kpa: 0.0,
            model_length_m: 0.0,
            length_disagree: 0,
            pressure_disagree: 0,
        };
        Self {
            cfg,
            supply_kpa: arm.supply_pressure_kpa,
            models,
            filters: vec![f; n],
            estimates: vec![Reading::MISSING; n],
        }
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    /// Starts actuator `i`'s filter and model at the valid reading `r`.
    pub fn start(&mut self, i: usize, r: &Reading) {
        let c = &self.cfg;
        let Some(f) = self.filters.get_mut(i) else {
            return;
        };
        f.x = [r.pressure_kpa, r.length_m, 0.0];
        f.p = [
            [c.pressure_noise_kpa.powi(2), 0.0, 0.0],
            [0.0, c.length_noise_m.powi(2), 0.0],
            [0.0, 0.0, c.offset_limit_m.powi(2).max(1e-12)],
        ];
        f.model_pressure_kpa = r.pressure_kpa;
        f.model_length_m = r.length_m;
        f.length_disagree = 0;
        f.pressure_disagree = 0;
        self.estimates[i] = *r;
    }

    /// Predicts actuator `i` over `dt_s` under valve command `u` (the one the valve holds).
    pub fn predict(&mut self, i: usize, u: f64, dt_s: f64) {
        let (Some(f), Some(m)) = (self.filters.get_mut(i), self.models.get(i)) else {
            return;
        };
        if !(dt_s > 0.0) || !dt_s.is_finite() {
            return;
        }
        let c = &self.cfg;
        let u = if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let target = u * self.supply_kpa;
        let kv = 1.0 - (-dt_s / c.valve_time_constant_s).exp();
        let ka = 1.0 - (-dt_s / c.actuator_time_constant_s).exp();
        let max_dp = c.valve_flow_limit_kpa_per_s * dt_s;
        let valve = |p: f64| {
            let want = (target - p) * kv;
            let dp = want.clamp(-max_dp, max_dp);
            ((p + dp).max(0.0), want.abs() > max_dp)
        };
        let (p1, limited) = valve(f.x[0]);
        let steady = m.length_min_m + m.stroke_m_per_kpa * p1 + f.x[2];
        let l1 = (f.x[1] + (steady - f.x[1]) * ka).clamp(m.length_min_m, m.length_max_m);
        let dpdp = if limited { 1.0 } else { 1.0 - kv };
        let fm: M3 = [
            [dpdp, 0.0, 0.0],
            [ka * m.stroke_m_per_kpa * dpdp, 1.0 - ka, ka],
            [0.0, 0.0, 1.0],
        ];
        // Process noise: a floor (the random walks of `*_process_noise_*`) plus what the
        // model gets wrong in proportion to the step it predicts: the valve and actuator
        // transients (`transient_uncertainty`) and the static map's stroke gain
        // (`stroke_gain_uncertainty` of the length the pressure change should move). An
        // arm whose valves hold still is then averaged over a long window; one that moves
        // is followed closely.
        let dp = (p1 - f.x[0]).abs();
        let dl = (l1 - f.x[1]).abs();
        let mut p = mul(&mul(&fm, &f.p), &transpose(&fm));
        p[0][0] +=
            c.pressure_process_noise_kpa.powi(2) * dt_s + (c.transient_uncertainty * dp).powi(2);
        p[1][1] += c.length_process_noise_m.powi(2) * dt_s + (c.transient_uncertainty * dl).powi(2);
        p[2][2] += c.offset_process_noise_m.powi(2) * dt_s
            + (c.stroke_gain_uncertainty * m.stroke_m_per_kpa * dp).powi(2);
        f.p = p;
        f.x = [p1, l1, f.x[2]];
        // The open-loop model: pressure from the valve command, length from the
        // estimated pressure (no offset).
        f.model_pressure_kpa = valve(f.model_pressure_kpa).0;
        let steady = m.length_min_m + m.stroke_m_per_kpa * f.x[0];
        f.model_length_m = (f.model_length_m + (steady - f.model_length_m) * ka)
            .clamp(m.length_min_m, m.length_max_m);
        self.estimates[i] = Reading {
            pressure_kpa: f.x[0],
            length_m: f.x[1],
        };
    }

    /// Compares the finite reading `r` of actuator `i` with the open-loop model and
    /// returns the disagreement runs (a non-finite reading resets nothing and counts
    /// nothing).
    pub fn gate(&mut self, i: usize, r: &Reading) -> GateState {
        let c = &self.cfg;
        let Some(f) = self.filters.get_mut(i) else {
            return GateState::default();
        };
        if r.length_m.is_finite() {
            f.length_disagree = if (r.length_m - f.model_length_m).abs() > c.gate_length_m {
                f.length_disagree.saturating_add(1)
            } else {
                0
            };
        }
        if r.pressure_kpa.is_finite() {
            f.pressure_disagree =
                if (r.pressure_kpa - f.model_pressure_kpa).abs() > c.gate_pressure_kpa {
                    f.pressure_disagree.saturating_add(1)
                } else {
                    0
                };
        }
        GateState {
            length_ticks: f.length_disagree,
            pressure_ticks: f.pressure_disagree,
        }
    }

    /// Feeds the valid reading `r` of actuator `i` into its filter.
    // Matrix algebra by index reads as the formulas in the module docs.
    #[allow(clippy::needless_range_loop)]
    pub fn update(&mut self, i: usize, r: &Reading) {
        let c = &self.cfg;
        let Some(f) = self.filters.get_mut(i) else {
            return;
        };
        let (rp, rl) = (c.pressure_noise_kpa.powi(2), c.length_noise_m.powi(2));
        // S = H P Hᵀ + R, H selects p and l.
        let s = [[f.p[0][0] + rp, f.p[0][1]], [f.p[1][0], f.p[1][1] + rl]];
        let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
        if !(det > 0.0) || !det.is_finite() {
            return;
        }
        let si = [
            [s[1][1] / det, -s[0][1] / det],
            [-s[1][0] / det, s[0][0] / det],
        ];
        let nu = [r.pressure_kpa - f.x[0], r.length_m - f.x[1]];
        // K = P Hᵀ S⁻¹ (3×2).
        let mut k = [[0.0; 2]; 3];
        for (row, kr) in k.iter_mut().enumerate() {
            for (col, kc) in kr.iter_mut().enumerate() {
                *kc = f.p[row][0] * si[0][col] + f.p[row][1] * si[1][col];
            }
        }
        for (row, kr) in k.iter().enumerate() {
            f.x[row] += kr[0] * nu[0] + kr[1] * nu[1];
        }
        f.x[2] = f.x[2].clamp(-c.offset_limit_m, c.offset_limit_m);
        // P = (I − K H) P, symmetrised.
        let mut p = f.p;
        for (row, kr) in k.iter().enumerate() {
            for col in 0..3 {
                p[row][col] = f.p[row][col] - kr[0] * f.p[0][col] - kr[1] * f.p[1][col];
            }
        }
        for a in 0..3 {
            for b in 0..a {
                let v = 0.5 * (p[a][b] + p[b][a]);
                p[a][b] = v;
                p[b][a] = v;
            }
        }
        f.p = p;
        self.estimates[i] = Reading {
            pressure_kpa: f.x[0],
            length_m: f.x[1],
        };
    }

    /// The estimate of every actuator (NaN before its filter started).
    #[must_use]
    pub fn estimates(&self) -> &[Reading] {
        &self.estimates
    }

    /// Actuator `i`'s estimated length offset `b` (m).
    #[must_use]
    pub fn offset_m(&self, i: usize) -> f64 {
        self.filters.get(i).map_or(f64::NAN, |f| f.x[2])
    }
}

fn mul(a: &M3, b: &M3) -> M3 {
    let mut o = [[0.0; 3]; 3];
    for (r, orow) in o.iter_mut().enumerate() {
        for (c, v) in orow.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    o
}

fn transpose(a: &M3) -> M3 {
    let mut o = [[0.0; 3]; 3];
    for (r, row) in a.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            o[c][r] = *v;
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{PlantConfig, RcsConfig};
    use crate::plant::Plant;
    use crate::plant::emulated::EmulatedPlant;

    /// On the noisy emulator, holding a mid-stroke command, the estimate is closer to the
    /// true length than the raw reading (RMS over 2 s), and no gate trips.
    #[test]
    fn estimate_beats_raw_reading_and_gate_stays_quiet() {
        let c = RcsConfig::builtin().expect("valid");
        let PlantConfig::Emulated(e) = c.plant else {
            panic!("emulated")
        };
        let mut plant = EmulatedPlant::new(&c.arm, e);
        let mut est = Estimator::new(&c.arm, c.estimator);
        let mut r = vec![Reading::MISSING; 9];
        plant.read(&mut r).expect("read");
        for (i, x) in r.iter().enumerate() {
            est.start(i, x);
        }
        let u: Vec<f64> = plant.commands().collect();
        let (mut raw2, mut est2, mut n) = (0.0, 0.0, 0.0);
        for k in 0..1000 {
            plant.advance(0.002);
            plant.read(&mut r).expect("read");
            let truth: Vec<f64> = plant.true_lengths_m().collect();
            for i in 0..9 {
                est.predict(i, u[i], 0.002);
                let g = est.gate(i, &r[i]);
                assert_eq!(g, GateState::default(), "tick {k} actuator {i}");
                est.update(i, &r[i]);
                if k > 200 {
                    raw2 += (r[i].length_m - truth[i]).powi(2);
                    est2 += (est.estimates()[i].length_m - truth[i]).powi(2);
                    n += 1.0;
                }
            }
        }
        let (raw, est) = ((raw2 / n).sqrt(), (est2 / n).sqrt());
        assert!(est < 0.5 * raw, "estimate RMS {est} m vs raw {raw} m");
    }
}
