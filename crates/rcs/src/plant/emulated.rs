//! The emulated plant: per actuator an electro-pneumatic valve driving an extensor
//! actuator.
//!
//! - **Valve**: command `u ∈ [0,1]` → target pressure `u · supply_pressure_kpa`; the
//!   pressure follows with a first-order lag (`valve_time_constant_s`) whose rate is
//!   limited to `valve_flow_limit_kpa_per_s` (the valve's flow capacity).
//! - **Actuator**: pressure → steady length through the static map of its section
//!   (linear, `length_min_m` at 0 kPa to `length_max_m` at `full_stroke_pressure_kpa`),
//!   scaled by `1 + stroke_gain_error` so the controller's model is not exact; the length
//!   follows with a first-order lag (`actuator_time_constant_s`) and is held by hard
//!   stops at the configured length limits.
//! - **Initial state** (`initial_stroke_fraction`, default 0.5): every actuator starts at
//!   that fraction of its stroke, with the pressure that holds it there in the plant's own
//!   (gain-error) map and the valve command that holds that pressure, i.e. a straight,
//!   pre-pressurised arm as in the paper (which curls from straight at once). 0 = fully
//!   contracted and vented, where no curvature is feasible.
//! - **Sensors**: true pressure and length plus Gaussian-like noise from a seeded
//!   [`SplitMix64`], so a run is deterministic for a seed and a sequence of dt, then
//!   quantised as the CAN nodes' counts: the reading is `round(v / r) · r` for the
//!   resolution `r` (`pressure_resolution_kpa`, default 0.1 kPa; `length_resolution_m`,
//!   default 0.1 mm; `r = 0` leaves it unquantised), rounding half away from zero.
//!
//! [`EmulatedPlant::advance`] integrates in sub-steps of at most 1 ms with the exact
//! exponential update, so a long dt (a scheduling stall) is integrated accurately and
//! never goes unstable.

use super::rng::SplitMix64;
use super::{Plant, PlantFault, Reading};
use crate::config::{ArmConfig, EmulatedConfig};

/// Largest integration sub-step (s).
const MAX_SUBSTEP_S: f64 = 1e-3;

#[derive(Debug, Clone, Copy)]
struct Actuator {
    length_min_m: f64,
    length_max_m: f64,
    /// Steady length gain (m/kPa) of the real actuator.
    stroke_m_per_kpa: f64,
    command: f64,
    pressure_kpa: f64,
    length_m: f64,
}

/// The emulated valves and actuators of an arm.
#[derive(Debug, Clone)]
pub struct EmulatedPlant {
    params: EmulatedConfig,
    supply_pressure_kpa: f64,
    actuators: Vec<Actuator>,
    rng: SplitMix64,
    time_s: f64,
}

impl EmulatedPlant {
    /// A plant for `arm` in its initial state: every actuator at
    /// `params.initial_stroke_fraction` of its stroke, in equilibrium (the pressure that
    /// holds it there, and the valve command that holds that pressure). If the supply
    /// cannot reach that pressure, the actuator starts where full supply holds it.
    #[must_use]
    pub fn new(arm: &ArmConfig, params: EmulatedConfig) -> Self {
        let mut actuators = Vec::with_capacity(arm.actuator_count());
        let supply = arm.supply_pressure_kpa;
        let frac = if params.initial_stroke_fraction.is_finite() {
            params.initial_stroke_fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
        for s in &arm.sections {
            let r = s.geometry.length_limits();
            let stroke =
                (r.max_m - r.min_m) / s.full_stroke_pressure_kpa * (1.0 + params.stroke_gain_error);
            let wanted_m = r.min_m + frac * (r.max_m - r.min_m);
            let pressure_kpa = ((wanted_m - r.min_m) / stroke).clamp(0.0, supply);
            let length_m = (r.min_m + stroke * pressure_kpa).clamp(r.min_m, r.max_m);
            for _ in 0..3 {
                actuators.push(Actuator {
                    length_min_m: r.min_m,
                    length_max_m: r.max_m,
                    stroke_m_per_kpa: stroke,
                    command: pressure_kpa / supply,
                    pressure_kpa,
                    length_m,
                });
            }
        }
        Self {
            params,
            supply_pressure_kpa: arm.supply_pressure_kpa,
            actuators,
            rng: SplitMix64::new(params.seed),
            time_s: 0.0,
        }
    }

    /// True (noise-free) actuator lengths (m), for tests and the emulator's own checks.
    pub fn true_lengths_m(&self) -> impl Iterator<Item = f64> + '_ {
        self.actuators.iter().map(|a| a.length_m)
    }

    /// The valve commands in force (0..1), for the CAN valve node built on this model.
    pub fn commands(&self) -> impl Iterator<Item = f64> + '_ {
        self.actuators.iter().map(|a| a.command)
    }

    /// True pressures (kPa).
    pub fn true_pressures_kpa(&self) -> impl Iterator<Item = f64> + '_ {
        self.actuators.iter().map(|a| a.pressure_kpa)
    }

    /// Emulated time (s) advanced so far.
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    fn substep(&mut self, h: f64) {
        let p = &self.params;
        let kv = 1.0 - (-h / p.valve_time_constant_s).exp();
        let ka = 1.0 - (-h / p.actuator_time_constant_s).exp();
        let max_dp = p.valve_flow_limit_kpa_per_s * h;
        for a in &mut self.actuators {
            let target = a.command * self.supply_pressure_kpa;
            let dp = ((target - a.pressure_kpa) * kv).clamp(-max_dp, max_dp);
            a.pressure_kpa = (a.pressure_kpa + dp).max(0.0);
            let steady = a.length_min_m + a.stroke_m_per_kpa * a.pressure_kpa;
            let l = a.length_m + (steady - a.length_m) * ka;
            a.length_m = l.clamp(a.length_min_m, a.length_max_m);
        }
    }
}

/// `v` as the nearest whole multiple of `resolution` (a sensor's count times its scaling);
/// `v` itself when `resolution` is 0. Count 0 gives +0.0 (as a CAN node's 0 count does),
/// never -0.0, so every quantised reading is logged as counts (`logrec::as_counts`).
pub(crate) fn quantise(v: f64, resolution: f64) -> f64 {
    if resolution > 0.0 {
        (v / resolution).round() * resolution + 0.0
    } else {
        v
    }
}

impl Plant for EmulatedPlant {
    fn actuator_count(&self) -> usize {
        self.actuators.len()
    }

    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        if valve_commands.len() != self.actuators.len() {
            return Err(PlantFault::SliceLength);
        }
        for (a, &u) in self.actuators.iter_mut().zip(valve_commands) {
            a.command = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
        }
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) {
        if !(dt_s > 0.0) || !dt_s.is_finite() {
            return;
        }
        // A stall of more than 10 s is not emulated in detail: the state has settled.
        let mut remaining = dt_s.min(10.0);
        while remaining > 0.0 {
            let h = remaining.min(MAX_SUBSTEP_S);
            self.substep(h);
            remaining -= h;
        }
        self.time_s += dt_s;
    }

    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        if out.len() != self.actuators.len() {
            return Err(PlantFault::SliceLength);
        }
        let (np, nl) = (self.params.pressure_noise_kpa, self.params.length_noise_m);
        let (rp, rl) = (
            self.params.pressure_resolution_kpa,
            self.params.length_resolution_m,
        );
        for (o, a) in out.iter_mut().zip(&self.actuators) {
            o.pressure_kpa = quantise(a.pressure_kpa + np * self.rng.normal(), rp);
            o.length_m = quantise(a.length_m + nl * self.rng.normal(), rl);
        }
        Ok(())
    }

    fn fault(&self) -> Option<PlantFault> {
        None
    }

    fn describe(&self) -> String {
        format!(
            "emulated ({} valves, seed {}, valve tau {} s, actuator tau {} s)",
            self.actuators.len(),
            self.params.seed,
            self.params.valve_time_constant_s,
            self.params.actuator_time_constant_s
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{PlantConfig, RcsConfig};

    fn plant_at(seed: u64, initial_stroke_fraction: f64) -> (RcsConfig, EmulatedPlant) {
        let c = RcsConfig::builtin().expect("valid");
        let PlantConfig::Emulated(mut e) = c.plant else {
            panic!("emulated")
        };
        e.seed = seed;
        e.initial_stroke_fraction = initial_stroke_fraction;
        let p = EmulatedPlant::new(&c.arm, e);
        (c, p)
    }

    fn plant(seed: u64) -> (RcsConfig, EmulatedPlant) {
        plant_at(seed, 0.0)
    }

    #[test]
    fn default_start_is_mid_stroke_in_equilibrium() {
        let (c, mut p) = plant_at(1, 0.5);
        let PlantConfig::Emulated(e) = c.plant else {
            panic!("emulated")
        };
        assert_eq!(e.initial_stroke_fraction, 0.5, "the shipped default");
        let start: Vec<f64> = p.true_lengths_m().collect();
        for (i, l) in start.iter().enumerate() {
            let r = c.arm.sections[i / 3].geometry.length_limits();
            assert!(
                (l - (r.min_m + r.max_m) / 2.0).abs() < 1e-12,
                "actuator {i} at {l}"
            );
        }
        // Pressurised (not vented), and left alone it stays there: the valves hold the
        // pressure that holds the length (the plant's own map, gain error included).
        assert!(p.true_pressures_kpa().all(|x| x > 100.0));
        for _ in 0..1000 {
            p.advance(0.002);
        }
        for (l, l0) in p.true_lengths_m().zip(&start) {
            assert!((l - l0).abs() < 1e-9, "drifted from {l0} to {l}");
        }
        // The sensors see it (three equal lengths per section: straight).
        let mut r = vec![Reading::MISSING; 9];
        p.read(&mut r).expect("read");
        for (x, l0) in r.iter().zip(&start) {
            assert!((x.length_m - l0).abs() < 0.002);
        }
    }

    #[test]
    fn initial_fraction_beyond_the_supply_starts_at_full_supply() {
        let c = RcsConfig::builtin().expect("valid");
        let PlantConfig::Emulated(mut e) = c.plant else {
            panic!("emulated")
        };
        e.initial_stroke_fraction = 1.0;
        e.stroke_gain_error = -0.3; // full stroke would need 400/0.7 > 450 kPa
        let p = EmulatedPlant::new(&c.arm, e);
        for (i, (l, pr)) in p.true_lengths_m().zip(p.true_pressures_kpa()).enumerate() {
            let r = c.arm.sections[i / 3].geometry.length_limits();
            assert!(
                pr <= 450.0 + 1e-9 && l < r.max_m && l > r.min_m,
                "{i}: {l} m {pr} kPa"
            );
        }
    }

    #[test]
    fn rests_at_min_length_and_full_command_hits_the_stop() {
        let (c, mut p) = plant(1);
        let mut r = vec![Reading::MISSING; 9];
        p.read(&mut r).expect("read");
        for (i, x) in r.iter().enumerate() {
            let lim = c.arm.sections[i / 3].geometry.length_limits();
            assert!((x.length_m - lim.min_m).abs() < 0.002);
        }
        p.write_valves(&[1.0; 9]).expect("write");
        for _ in 0..3000 {
            p.advance(0.002);
        }
        for (i, l) in p.true_lengths_m().enumerate() {
            let lim = c.arm.sections[i / 3].geometry.length_limits();
            assert_eq!(l, lim.max_m, "hard stop at max");
        }
        for pr in p.true_pressures_kpa() {
            assert!((pr - 450.0).abs() < 1e-6);
        }
    }

    #[test]
    fn flow_limit_bounds_pressure_rate() {
        let (_, mut p) = plant(1);
        p.write_valves(&[1.0; 9]).expect("write");
        p.advance(0.01);
        for pr in p.true_pressures_kpa() {
            assert!(pr <= 2000.0 * 0.01 + 1e-9, "{pr}");
        }
    }

    #[test]
    fn deterministic_for_a_seed() {
        let run = |seed| {
            let (_, mut p) = plant(seed);
            let mut out = vec![Reading::MISSING; 9];
            let mut trace = Vec::new();
            for k in 0..200 {
                let u = (k as f64 * 0.01).sin().abs();
                p.write_valves(&[u; 9]).expect("write");
                p.advance(0.002);
                p.read(&mut out).expect("read");
                trace.extend(out.iter().map(|r| r.length_m));
            }
            trace
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn wrong_slice_is_refused_and_nan_is_zero() {
        let (_, mut p) = plant(1);
        assert_eq!(p.write_valves(&[0.0; 3]), Err(PlantFault::SliceLength));
        let mut short = [Reading::MISSING; 2];
        assert_eq!(p.read(&mut short), Err(PlantFault::SliceLength));
        p.write_valves(&[f64::NAN; 9]).expect("write");
        p.advance(1.0);
        assert!(p.true_pressures_kpa().all(|x| x == 0.0));
    }
}
