//! The Cosserat-rod plant ([`RodPlant`]): the `rod` crate's pneumatic arm behind the
//! [`Plant`] trait, with the emulator's sensor noise.
//!
//! Valves, static map and start state are the emulator's (`rod::PneumaticArm`
//! reproduces them operation for operation); the arm's mechanics are a planar Cosserat
//! rod with gravity and contact against the arm file's discs (fixed, or free with
//! `mass_kg`). The sensors read the true pressures and the actuators' path lengths along
//! the deformed rod plus the emulator's noise from the same seeded [`SplitMix64`], drawn
//! in the same order (per actuator: pressure, then length). `docs/physics.md` is the
//! model's specification.

use rod::{PneumaticArm, RodError};

use super::physics::{DiscPhysics, PhysicsSnapshot};
use super::rng::SplitMix64;
use super::{Plant, PlantFault, Reading};
use crate::config::ArmConfig;
use crate::config::rod::RodPlantConfig;

/// The rod plant.
#[derive(Debug, Clone)]
pub struct RodPlant {
    arm: PneumaticArm,
    cfg: RodPlantConfig,
    rng: SplitMix64,
    lengths_m: Vec<f64>,
}

impl RodPlant {
    /// The plant of `arm` (its sections and discs) with `cfg`, at rest in its start state.
    pub fn new(arm: &ArmConfig, cfg: &RodPlantConfig) -> Result<Self, RodError> {
        let pa = crate::config::rod::arm_model(arm, cfg)?;
        let e = cfg.emulated;
        Ok(Self {
            lengths_m: vec![0.0; pa.actuator_count()],
            arm: pa,
            cfg: *cfg,
            rng: SplitMix64::new(e.seed),
        })
    }

    /// The simulated arm (rod, discs, pressures).
    #[must_use]
    pub fn arm(&self) -> &PneumaticArm {
        &self.arm
    }
}

impl Plant for RodPlant {
    fn actuator_count(&self) -> usize {
        self.arm.actuator_count()
    }

    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        self.arm
            .write_commands(valve_commands)
            .map_err(|_| PlantFault::SliceLength)
    }

    fn advance(&mut self, dt_s: f64) {
        self.arm.advance(dt_s);
    }

    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        if out.len() != self.arm.actuator_count() {
            return Err(PlantFault::SliceLength);
        }
        self.arm
            .actuator_lengths_m(&mut self.lengths_m)
            .map_err(|_| PlantFault::SliceLength)?;
        let (np, nl) = (
            self.cfg.emulated.pressure_noise_kpa,
            self.cfg.emulated.length_noise_m,
        );
        for ((o, p), l) in out
            .iter_mut()
            .zip(self.arm.pressures_kpa())
            .zip(&self.lengths_m)
        {
            o.pressure_kpa = p + np * self.rng.normal();
            o.length_m = l + nl * self.rng.normal();
        }
        Ok(())
    }

    fn fault(&self) -> Option<PlantFault> {
        None
    }

    fn object_positions_m(&self, out: &mut [[f64; 2]]) -> bool {
        let discs = self.arm.rod().discs();
        if !discs.iter().any(rod::Disc::is_free) {
            return false;
        }
        for (o, d) in out.iter_mut().zip(discs) {
            *o = [d.x_m, d.z_m];
        }
        true
    }

    fn physics(&self, out: &mut PhysicsSnapshot) -> bool {
        let r = self.arm.rod();
        out.set_centre_line(r.elements() + 1, r.nodes());
        let mut n = 0;
        for ((o, d), l) in out.disc.iter_mut().zip(r.discs()).zip(r.disc_loads()) {
            *o = DiscPhysics {
                centre_m: [d.x_m, d.z_m],
                radius_m: d.radius_m,
                velocity_m_per_s: [d.vx_m_per_s, d.vz_m_per_s],
                free: d.is_free(),
                normal_force_n: [l.normal_n.0, l.normal_n.1],
                friction_force_n: [l.friction_n.0, l.friction_n.1],
                normal_magnitude_n: l.normal_magnitude_n,
                contact_point_m: l.point_m.map_or([f64::NAN; 2], |(x, z)| [x, z]),
                contact_elements: l.elements,
            };
            n += 1;
        }
        out.discs = n;
        true
    }

    fn describe(&self) -> String {
        let r = self.arm.rod();
        format!(
            "Cosserat rod ({} valves, {} elements, {} discs, E {} Pa, sub-step {:.2e} s, seed {})",
            self.arm.actuator_count(),
            r.elements(),
            r.discs().len(),
            self.cfg.rod.youngs_modulus_pa,
            r.max_substep_s(),
            self.cfg.emulated.seed
        )
    }
}
