//! The per-actuator controller and the shape → length-setpoint path.
//!
//! Per tick: the synergy's shape setpoints are clamped to the feasible set
//! ([`SectionGeometry::clamp_planar`]), turned into actuator lengths
//! ([`SectionGeometry::planar_to_lengths`], then clamped into the length limits against
//! rounding), and each actuator's [`Controller`] computes a valve command:
//!
//! ```text
//! u = u_ff(l_ref) + kp · e + I,      e = l_ref − l_sensed,   u ∈ [0, u_max]
//! u_ff = static_pressure(l_ref) / supply,   u_max = full_stroke_pressure / supply
//! ```
//!
//! `u_ff` inverts the plant's static map (length → pressure → valve command), so the PI
//! only corrects model error and disturbances. Anti-windup is conditional integration:
//! the integrator only moves when the output is not saturated or the error drives it out
//! of saturation, and `|I| ≤ integral_limit`. A missing reading (NaN) leaves the
//! integrator alone and uses feedforward plus the held integral.

use octarm_kin::{PlanarShape, SectionGeometry};

use crate::config::{ArmConfig, ControllerGains};
use crate::plant::Reading;

/// Static map of one actuator, as the controller models it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorModel {
    /// Rest length at 0 kPa (m).
    pub length_min_m: f64,
    /// Full-stroke length (m).
    pub length_max_m: f64,
    /// Pressure at full stroke (kPa).
    pub full_stroke_pressure_kpa: f64,
    /// Pressure at valve command 1 (kPa).
    pub supply_pressure_kpa: f64,
}

impl ActuatorModel {
    /// Feedforward valve command holding `length_m` in steady state.
    #[must_use]
    pub fn feedforward(&self, length_m: f64) -> f64 {
        let frac = (length_m - self.length_min_m) / (self.length_max_m - self.length_min_m);
        frac.clamp(0.0, 1.0) * self.full_stroke_pressure_kpa / self.supply_pressure_kpa
    }

    /// Largest valve command: the one whose steady pressure is the full-stroke pressure.
    #[must_use]
    pub fn max_command(&self) -> f64 {
        (self.full_stroke_pressure_kpa / self.supply_pressure_kpa).min(1.0)
    }
}

/// PI + feedforward controllers of every actuator of an arm.
#[derive(Debug, Clone)]
pub struct Controller {
    gains: ControllerGains,
    models: Vec<ActuatorModel>,
    integral: Vec<f64>,
    last_ref_m: Vec<f64>,
    steady_s: Vec<f64>,
    held: Vec<Option<f64>>,
    mean_u: Vec<f64>,
}

impl Controller {
    /// Controllers for every actuator of `arm` (3 per section, base first).
    #[must_use]
    pub fn new(arm: &ArmConfig, gains: ControllerGains) -> Self {
        let mut models = Vec::with_capacity(arm.actuator_count());
        for s in &arm.sections {
            let r = s.geometry.length_limits();
            let m = ActuatorModel {
                length_min_m: r.min_m,
                length_max_m: r.max_m,
                full_stroke_pressure_kpa: s.full_stroke_pressure_kpa,
                supply_pressure_kpa: arm.supply_pressure_kpa,
            };
            models.extend([m; 3]);
        }
        let n = models.len();
        Self {
            gains,
            models,
            integral: vec![0.0; n],
            last_ref_m: vec![f64::NAN; n],
            steady_s: vec![0.0; n],
            held: vec![None; n],
            mean_u: vec![f64::NAN; n],
        }
    }

    /// The actuator models.
    #[must_use]
    pub fn models(&self) -> &[ActuatorModel] {
        &self.models
    }

    /// Clears the integrators and ends every valve hold (after venting, so the next hold
    /// starts clean).
    pub fn reset(&mut self) {
        self.integral.fill(0.0);
        self.release_holds();
    }

    /// Ends every hold and restarts every setpoint's steady time.
    fn release_holds(&mut self) {
        self.held.fill(None);
        self.steady_s.fill(0.0);
        self.last_ref_m.fill(f64::NAN);
    }

    /// Bumpless start: sets each integrator so that the output for `setpoints_m` equals
    /// the valve command that holds the *sensed* pressure (`pressure / supply`), so taking
    /// over an arm that is already pressurised (at start-up, or when arming resynchronises
    /// the setpoint to the measured shape) does not move it while the integrator would
    /// otherwise relearn the model error. The integrator limit still applies; a missing
    /// reading leaves that integrator at 0. Every valve hold ends.
    pub fn start_bumpless(&mut self, setpoints_m: &[f64], readings: &[Reading]) {
        for (i, m) in self.models.iter().enumerate() {
            let (Some(&l_ref), Some(r)) = (setpoints_m.get(i), readings.get(i)) else {
                break;
            };
            let held = r.pressure_kpa / m.supply_pressure_kpa;
            let ff = m.feedforward(l_ref.clamp(m.length_min_m, m.length_max_m));
            let lim = self.gains.integral_limit;
            self.integral[i] = if (held - ff).is_finite() {
                (held - ff).clamp(-lim, lim)
            } else {
                0.0
            };
        }
        self.release_holds();
    }

    /// One control step: setpoints (m) and readings in, valve commands out (all slices
    /// of the actuator count; extra elements are ignored, missing ones left untouched).
    /// An actuator on hold (module doc) outputs its held command.
    pub fn update(
        &mut self,
        setpoints_m: &[f64],
        readings: &[Reading],
        dt_s: f64,
        valves: &mut [f64],
    ) {
        let dt = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s
        } else {
            0.0
        };
        let g = self.gains;
        for (i, m) in self.models.iter().enumerate() {
            let (Some(&l_ref), Some(r), Some(out)) =
                (setpoints_m.get(i), readings.get(i), valves.get_mut(i))
            else {
                break;
            };
            let l_ref = l_ref.clamp(m.length_min_m, m.length_max_m);
            let ff = m.feedforward(l_ref);
            let u_max = m.max_command();
            let integ = &mut self.integral[i];
            let steady = &mut self.steady_s[i];
            let held = &mut self.held[i];
            if (l_ref - self.last_ref_m[i]).abs() <= SETPOINT_STILL_M {
                *steady += dt;
            } else {
                *steady = 0.0;
                *held = None;
            }
            self.last_ref_m[i] = l_ref;
            let e = l_ref - r.length_m;
            if let Some(u_h) = *held {
                if e.abs() <= g.hold_release_m || !e.is_finite() {
                    *out = u_h;
                    continue;
                }
                *held = None;
            }
            let u = if r.length_m.is_finite() {
                let raw = ff + g.kp_per_m * e + *integ;
                let winding_up = (raw >= u_max && e > 0.0) || (raw <= 0.0 && e < 0.0);
                if !winding_up {
                    *integ =
                        (*integ + g.ki_per_m_s * e * dt).clamp(-g.integral_limit, g.integral_limit);
                }
                ff + g.kp_per_m * e + *integ
            } else {
                ff + *integ
            };
            *out = if u.is_finite() {
                u.clamp(0.0, u_max)
            } else {
                0.0
            };
            let avg = &mut self.mean_u[i];
            if *steady == 0.0 || !avg.is_finite() {
                *avg = *out;
            } else {
                *avg += (*out - *avg) * (3.0 * dt / g.hold_after_s).min(1.0);
            }
            if g.hold_engage_m > 0.0 && *steady >= g.hold_after_s && e.abs() <= g.hold_engage_m {
                *out = self.mean_u[i];
                *held = Some(*out);
            }
        }
    }
}

/// A length setpoint that moved less than this since the last tick counts as unchanged.
const SETPOINT_STILL_M: f64 = 1e-12;

/// Clamps each shape into its section's feasible set (in place) and writes the actuator
/// length setpoints (3 per section) into `lengths_m`. Never fails: an infeasible or
/// non-finite shape is clamped first, and lengths are clamped into the limits.
pub fn shapes_to_setpoints(
    geometry: &[SectionGeometry],
    shapes: &mut [PlanarShape],
    lengths_m: &mut [f64],
) {
    for (i, (g, s)) in geometry.iter().zip(shapes.iter_mut()).enumerate() {
        *s = g.clamp_planar(s);
        let r = g.length_limits();
        let l = g.planar_to_lengths(s).unwrap_or([r.min_m; 3]);
        for (j, lj) in l.iter().enumerate() {
            if let Some(out) = lengths_m.get_mut(3 * i + j) {
                *out = r.clamp(*lj);
            }
        }
    }
}

/// The planar shape of each section from sensed lengths (out-of-plane part dropped).
/// A section with a missing or non-positive reading keeps its previous shape.
pub fn measured_shapes(
    geometry: &[SectionGeometry],
    readings: &[Reading],
    shapes: &mut [PlanarShape],
) {
    for (i, (g, s)) in geometry.iter().zip(shapes.iter_mut()).enumerate() {
        let Some(r) = readings.get(3 * i..3 * i + 3) else {
            break;
        };
        let l = [r[0].length_m, r[1].length_m, r[2].length_m];
        if let Ok(shape) = g.lengths_to_shape(l) {
            *s = shape.to_planar();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RcsConfig;

    #[test]
    fn output_is_clamped_and_integral_does_not_wind_up() {
        let c = RcsConfig::builtin().expect("valid");
        let mut ctl = Controller::new(&c.arm, c.controller);
        let set = vec![0.5; 9]; // beyond every max: clamped to max
        let rd = vec![
            Reading {
                pressure_kpa: 0.0,
                length_m: 0.1
            };
            9
        ];
        let mut u = vec![0.0; 9];
        for _ in 0..10_000 {
            ctl.update(&set, &rd, 0.002, &mut u);
        }
        for (m, &x) in ctl.models().iter().zip(&u) {
            assert!((x - m.max_command()).abs() < 1e-12);
        }
        // Saturated the whole time: the integrator never moved.
        assert!(ctl.integral.iter().all(|&i| i == 0.0));
        // NaN readings: feedforward only, finite.
        let nan = vec![Reading::MISSING; 9];
        ctl.update(&[0.3; 9], &nan, 0.002, &mut u);
        assert!(u.iter().all(|x| x.is_finite() && *x >= 0.0));
    }

    /// Readings at `set` plus `offset_m`.
    fn reading(set: &[f64], offset_m: f64) -> Vec<Reading> {
        set.iter()
            .map(|l| Reading {
                pressure_kpa: 0.0,
                length_m: l + offset_m,
            })
            .collect()
    }

    #[test]
    fn a_still_setpoint_holds_the_valves_until_it_moves_or_the_error_grows() {
        let c = RcsConfig::builtin().expect("valid");
        let g = c.controller;
        assert!(g.hold_engage_m > 0.0 && g.hold_release_m > g.hold_engage_m);
        let mut ctl = Controller::new(&c.arm, g);
        let set: Vec<f64> = c
            .arm
            .sections
            .iter()
            .flat_map(|s| {
                let r = s.geometry.length_limits();
                [0.5 * (r.min_m + r.max_m); 3]
            })
            .collect();
        let moved: Vec<f64> = set.iter().map(|l| l + 1e-3).collect();
        let mut u = vec![0.0; 9];
        let dt = 0.002;
        // Before hold_after_s the PI follows a slowly drifting estimate.
        let steps = (g.hold_after_s / dt).ceil() as usize + 5;
        for k in 0..steps {
            let drift = g.hold_engage_m * 0.5 * (k as f64 / steps as f64);
            ctl.update(&set, &reading(&set, drift), dt, &mut u);
        }
        let held = u.clone();
        // Held: a drift inside hold_release_m no longer moves the valves.
        for k in 0..1000 {
            let drift = g.hold_release_m * 0.9 * (k as f64 / 1000.0);
            ctl.update(&set, &reading(&set, -drift), dt, &mut u);
            assert_eq!(u, held);
        }
        // A missing reading keeps the hold.
        ctl.update(&set, &[Reading::MISSING; 9], dt, &mut u);
        assert_eq!(u, held);
        // An error beyond hold_release_m hands the actuator back to the PI.
        ctl.update(&set, &reading(&set, -2.0 * g.hold_release_m), dt, &mut u);
        assert!(u.iter().zip(&held).all(|(a, b)| a > b));
        // A new setpoint ends a hold at once.
        let mut ctl = Controller::new(&c.arm, g);
        for _ in 0..steps {
            ctl.update(&set, &reading(&set, 0.0), dt, &mut u);
        }
        let held = u.clone();
        ctl.update(&moved, &reading(&set, 0.0), dt, &mut u);
        assert!(u.iter().zip(&held).all(|(a, b)| a > b));
        // hold_engage_m = 0: never held.
        let mut off = g;
        off.hold_engage_m = 0.0;
        let mut ctl = Controller::new(&c.arm, off);
        for _ in 0..steps {
            ctl.update(&set, &reading(&set, 0.0), dt, &mut u);
        }
        let before = u.clone();
        ctl.update(&set, &reading(&set, -0.5 * g.hold_release_m), dt, &mut u);
        assert!(u.iter().zip(&before).all(|(a, b)| a > b));
    }

    #[test]
    fn setpoints_respect_limits() {
        let c = RcsConfig::builtin().expect("valid");
        let g = c.arm.geometries();
        let mut shapes = vec![
            PlanarShape {
                length_m: 9.0,
                signed_curvature_per_m: -50.0
            };
            3
        ];
        let mut l = vec![0.0; 9];
        shapes_to_setpoints(&g, &mut shapes, &mut l);
        for (i, s) in shapes.iter().enumerate() {
            assert!(g[i].is_planar_feasible(s));
            let r = g[i].length_limits();
            assert!(l[3 * i..3 * i + 3].iter().all(|x| r.contains(*x)));
        }
    }
}
