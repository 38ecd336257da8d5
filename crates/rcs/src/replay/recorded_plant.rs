//! A plant that plays a recording's sensor readings back in order: replaying a run on it
//! checks the whole control path (state machine, synergy, clamp, controller) against the
//! log for any plant, real hardware included, since nothing of the plant is re-simulated.

use crate::plant::{Plant, PlantFault, Reading};
use crate::replay::recording::Recording;

/// The readings of a [`Recording`], one set per [`Plant::advance`].
#[derive(Debug, Clone)]
pub struct RecordedPlant {
    /// `frames[0]`: before tick 1; `frames[k]`: tick k's.
    frames: Vec<Vec<Reading>>,
    /// `objects[k]`: tick k's disc positions, if logged.
    objects: Vec<Option<Vec<[f64; 2]>>>,
    at: usize,
    actuators: usize,
}

impl RecordedPlant {
    /// The readings of `rec`'s replayable ticks.
    #[must_use]
    pub fn new(rec: &Recording) -> Self {
        let mut frames = vec![rec.initial_readings.clone()];
        frames.extend(rec.replayable().iter().map(|t| t.readings.clone()));
        let mut objects = vec![None];
        objects.extend(rec.replayable().iter().map(|t| t.objects.clone()));
        let actuators = rec.initial_readings.len();
        Self {
            frames,
            objects,
            at: 0,
            actuators,
        }
    }
}

impl Plant for RecordedPlant {
    fn actuator_count(&self) -> usize {
        self.actuators
    }

    fn write_valves(&mut self, _valve_commands: &[f64]) -> Result<(), PlantFault> {
        Ok(())
    }

    fn advance(&mut self, _dt_s: f64) {
        self.at = (self.at + 1).min(self.frames.len() - 1);
    }

    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        let frame = &self.frames[self.at];
        for (i, o) in out.iter_mut().enumerate() {
            *o = frame.get(i).copied().unwrap_or(Reading::MISSING);
        }
        Ok(())
    }

    fn fault(&self) -> Option<PlantFault> {
        None
    }

    fn object_positions_m(&self, out: &mut [[f64; 2]]) -> bool {
        let Some(Some(objects)) = self.objects.get(self.at) else {
            return false;
        };
        for (o, p) in out.iter_mut().zip(objects) {
            *o = *p;
        }
        true
    }

    fn describe(&self) -> String {
        format!("recorded sensor readings ({} actuators)", self.actuators)
    }
}
