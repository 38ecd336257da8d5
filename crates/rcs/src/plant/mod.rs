//! The one narrow interface between the control loop and the valves: [`Plant`].
//!
//! The loop writes valve commands, advances the plant by the tick's dt (hardware ignores
//! it, the emulator integrates with it), reads sensed pressures and actuator lengths,
//! and asks for faults. It cannot see past this trait: the emulator
//! ([`emulated::EmulatedPlant`]), the fault injector ([`faulty::FaultyPlant`]) and, in
//! the hardware issue, the SocketCAN driver are interchangeable.

pub mod emulated;
pub mod faulty;
pub mod rng;

use core::fmt;

/// One actuator's sensors. A missing reading (sensor dropout) is NaN.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Sensed pressure (kPa).
    pub pressure_kpa: f64,
    /// Sensed actuator length (m).
    pub length_m: f64,
}

impl Reading {
    /// A reading with no data.
    pub const MISSING: Self = Self {
        pressure_kpa: f64::NAN,
        length_m: f64::NAN,
    };

    /// `true` if both values are finite.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.pressure_kpa.is_finite() && self.length_m.is_finite()
    }
}

/// A fault the plant reports (small, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PlantFault {
    /// The plant lost contact with its valves or sensors (bus off, timeout).
    Communication,
    /// Sensors stopped delivering readings.
    SensorDropout,
    /// The supply pressure is gone or out of range.
    Supply,
    /// The loop handed the plant a slice of the wrong length.
    SliceLength,
}

impl PlantFault {
    /// The cause in words (for logs, status lines and the operator).
    #[must_use]
    pub const fn text(self) -> &'static str {
        match self {
            Self::Communication => "lost contact with valves or sensors",
            Self::SensorDropout => "sensor readings missing",
            Self::Supply => "supply pressure fault",
            Self::SliceLength => "wrong number of actuators",
        }
    }
}

impl fmt::Display for PlantFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.text())
    }
}

impl core::error::Error for PlantFault {}

/// The plant: valves and sensors of `actuator_count()` actuators, ordered section by
/// section from the base (actuator `3*i + j` is actuator `j` of section `i`).
pub trait Plant {
    /// Number of actuators (= valves).
    fn actuator_count(&self) -> usize;
    /// Commands every valve; each command is in `[0, 1]` (0 = vent / closed, 1 = fully
    /// open to supply). Values outside are clamped by the plant, NaN means 0.
    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault>;
    /// Lets `dt_s` seconds pass (the emulator integrates; hardware ignores it).
    fn advance(&mut self, dt_s: f64);
    /// Reads every actuator's sensors into `out` (missing values are NaN).
    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault>;
    /// A fault the plant itself detected, if any.
    fn fault(&self) -> Option<PlantFault>;
    /// A short human description for the banner.
    fn describe(&self) -> String;
}

impl<P: Plant + ?Sized> Plant for Box<P> {
    fn actuator_count(&self) -> usize {
        (**self).actuator_count()
    }
    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        (**self).write_valves(valve_commands)
    }
    fn advance(&mut self, dt_s: f64) {
        (**self).advance(dt_s);
    }
    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        (**self).read(out)
    }
    fn fault(&self) -> Option<PlantFault> {
        (**self).fault()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
}
