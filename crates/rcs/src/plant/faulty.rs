//! A seeded fault-injecting wrapper around any [`Plant`], for tests: stuck valves,
//! sensor dropout (readings become NaN), extra sensor noise, refused valve writes, and a
//! plant-reported fault from a given emulated time on. Faults are chosen by the caller (deterministic), and
//! random dropout/noise comes from a seeded [`SplitMix64`].

use super::rng::SplitMix64;
use super::{Plant, PlantFault, Reading};

/// Which faults to inject.
#[derive(Debug, Clone, Default)]
pub struct FaultPlan {
    /// Valves (actuator indices) frozen at their last command from `stuck_after_s` on.
    pub stuck_valves: Vec<usize>,
    /// Time (s) from which stuck valves ignore new commands.
    pub stuck_after_s: f64,
    /// Probability per read that every reading is missing.
    pub dropout_probability: f64,
    /// All readings missing during `[start, end)` seconds.
    pub dropout_window_s: Option<(f64, f64)>,
    /// Extra length noise (m, standard deviation).
    pub extra_length_noise_m: f64,
    /// The plant reports this fault from the given time on.
    pub reported_fault: Option<(f64, PlantFault)>,
    /// Every valve write during `[start, end)` seconds is refused (as a dead bus
    /// would), with [`PlantFault::Communication`]; the valves keep their last command.
    pub refuse_writes_window_s: Option<(f64, f64)>,
    /// Probability per write that it is refused.
    pub refuse_write_probability: f64,
    /// One actuator's sensor misbehaving from a given time on (plausibility tests).
    pub sensor: Option<SensorInjection>,
    /// `(k, n)`: of every `n` valve writes, the first `k` are refused (a bus that mostly
    /// fails, never `n` in a row).
    pub refuse_writes_of_every: Option<(u32, u32)>,
}

/// One actuator's sensor misbehaving from `from_s` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorInjection {
    /// Actuator index (base first).
    pub actuator: usize,
    /// Emulated time (s) from which it misbehaves.
    pub from_s: f64,
    /// How.
    pub kind: SensorMisbehaviour,
}

/// How an injected sensor misbehaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorMisbehaviour {
    /// The length reads this value (full scale, 0, negative, out of range, a jump).
    Length(f64),
    /// The pressure reads this value.
    Pressure(f64),
    /// The length reads the value it had at `from_s`, exactly, from then on.
    StuckLength,
    /// The length drifts away from the truth at this rate (m/s).
    LengthDrift(f64),
}

/// Wraps a plant and injects the faults of a [`FaultPlan`].
#[derive(Debug)]
pub struct FaultyPlant<P> {
    inner: P,
    plan: FaultPlan,
    rng: SplitMix64,
    time_s: f64,
    held: Vec<f64>,
    passed: Vec<f64>,
    stuck_length_m: Option<f64>,
    writes: u64,
}

impl<P: Plant> FaultyPlant<P> {
    /// Wraps `inner`.
    pub fn new(inner: P, plan: FaultPlan, seed: u64) -> Self {
        let n = inner.actuator_count();
        Self {
            inner,
            plan,
            rng: SplitMix64::new(seed),
            time_s: 0.0,
            held: vec![0.0; n],
            passed: vec![0.0; n],
            stuck_length_m: None,
            writes: 0,
        }
    }

    /// The wrapped plant.
    pub fn inner(&self) -> &P {
        &self.inner
    }
}

impl<P: Plant> Plant for FaultyPlant<P> {
    fn actuator_count(&self) -> usize {
        self.inner.actuator_count()
    }

    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        if valve_commands.len() != self.passed.len() {
            return Err(PlantFault::SliceLength);
        }
        let in_window = self
            .plan
            .refuse_writes_window_s
            .is_some_and(|(a, b)| self.time_s >= a && self.time_s < b);
        let random = self.plan.refuse_write_probability > 0.0
            && self.rng.uniform() < self.plan.refuse_write_probability;
        let pattern = self
            .plan
            .refuse_writes_of_every
            .is_some_and(|(k, n)| n > 0 && (self.writes % u64::from(n)) < u64::from(k));
        self.writes += 1;
        if in_window || random || pattern {
            return Err(PlantFault::Communication);
        }
        let stuck_now = self.time_s >= self.plan.stuck_after_s;
        for (i, &u) in valve_commands.iter().enumerate() {
            let stuck = stuck_now && self.plan.stuck_valves.contains(&i);
            if !stuck {
                self.held[i] = u;
            }
            self.passed[i] = self.held[i];
        }
        self.inner.write_valves(&self.passed)
    }

    fn keep_valves(&mut self) -> Result<(), PlantFault> {
        self.inner.keep_valves()
    }

    fn advance(&mut self, dt_s: f64) {
        self.inner.advance(dt_s);
        if dt_s.is_finite() && dt_s > 0.0 {
            self.time_s += dt_s;
        }
    }

    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        self.inner.read(out)?;
        let in_window = self
            .plan
            .dropout_window_s
            .is_some_and(|(a, b)| self.time_s >= a && self.time_s < b);
        let random = self.plan.dropout_probability > 0.0
            && self.rng.uniform() < self.plan.dropout_probability;
        if in_window || random {
            out.fill(Reading::MISSING);
            return Ok(());
        }
        if self.plan.extra_length_noise_m > 0.0 {
            for r in out.iter_mut() {
                r.length_m += self.plan.extra_length_noise_m * self.rng.normal();
            }
        }
        if let Some(inj) = self.plan.sensor
            && self.time_s >= inj.from_s
            && let Some(r) = out.get_mut(inj.actuator)
        {
            match inj.kind {
                SensorMisbehaviour::Length(v) => r.length_m = v,
                SensorMisbehaviour::Pressure(v) => r.pressure_kpa = v,
                SensorMisbehaviour::StuckLength => {
                    r.length_m = *self.stuck_length_m.get_or_insert(r.length_m);
                }
                SensorMisbehaviour::LengthDrift(rate) => {
                    r.length_m += rate * (self.time_s - inj.from_s);
                }
            }
        }
        Ok(())
    }

    fn fault(&self) -> Option<PlantFault> {
        match self.plan.reported_fault {
            Some((t, f)) if self.time_s >= t => Some(f),
            _ => self.inner.fault(),
        }
    }

    fn describe(&self) -> String {
        format!("fault-injecting wrapper over {}", self.inner.describe())
    }

    fn counters(&self) -> Option<String> {
        self.inner.counters()
    }

    fn io_totals(&self) -> super::IoTotals {
        self.inner.io_totals()
    }

    fn node_io(&self, out: &mut [super::NodeIo; super::MAX_NODES]) -> usize {
        self.inner.node_io(out)
    }

    fn take_over(&mut self) {
        self.inner.take_over();
    }

    fn object_positions_m(&self, out: &mut [[f64; 2]]) -> bool {
        self.inner.object_positions_m(out)
    }

    fn physics(&self, out: &mut super::physics::PhysicsSnapshot) -> bool {
        self.inner.physics(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{PlantConfig, RcsConfig};
    use crate::plant::emulated::EmulatedPlant;

    fn base() -> EmulatedPlant {
        let c = RcsConfig::builtin().expect("valid");
        let PlantConfig::Emulated(e) = c.plant else {
            panic!("emulated")
        };
        EmulatedPlant::new(&c.arm, e)
    }

    #[test]
    fn stuck_valve_ignores_commands() {
        let plan = FaultPlan {
            stuck_valves: vec![4],
            stuck_after_s: 0.0,
            ..FaultPlan::default()
        };
        let mut p = FaultyPlant::new(base(), plan, 1);
        // Stuck before any command went through the wrapper: stuck closed (0), so the
        // pre-pressurised emulated actuator vents while its neighbours fill.
        p.write_valves(&[1.0; 9]).expect("write");
        p.advance(2.0);
        let p4: Vec<f64> = p.inner().true_pressures_kpa().collect();
        assert!(p4[4] < 1e-6, "{}", p4[4]);
        assert!(p4[3] > 400.0);
    }

    #[test]
    fn dropout_window_and_reported_fault() {
        let plan = FaultPlan {
            dropout_window_s: Some((0.1, 0.2)),
            reported_fault: Some((0.5, PlantFault::Supply)),
            ..FaultPlan::default()
        };
        let mut p = FaultyPlant::new(base(), plan, 1);
        let mut r = [Reading::MISSING; 9];
        p.advance(0.05);
        p.read(&mut r).expect("read");
        assert!(r.iter().all(Reading::is_valid));
        p.advance(0.1);
        p.read(&mut r).expect("read");
        assert!(r.iter().all(|x| !x.is_valid()));
        assert_eq!(p.fault(), None);
        p.advance(0.4);
        assert_eq!(p.fault(), Some(PlantFault::Supply));
    }
}
