//! Why the RCS is in [`State::Fault`](super::State::Fault): the [`Fault`] reasons (link,
//! late commands, plant, valve writes, sensors, time step, e-stop) with their stable names
//! and texts, and the [`TimeFault`] a step outside the core's time contract raises.

use core::fmt;

use crate::plant::PlantFault;
use crate::sensors::SensorReason;

/// A time step outside the core's contract (`now` monotonic, steps bounded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimeFault {
    /// `now` went back by `by_us` microseconds.
    Backward {
        /// How far back (us).
        by_us: u64,
    },
    /// The step (since the previous tick, or a dt handed in) was `step_us` long, more than
    /// `safety.max_tick_gap_ms`.
    TooLong {
        /// The step (us).
        step_us: u64,
    },
    /// A dt handed in was negative or not finite.
    BadDt,
}

impl fmt::Display for TimeFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Backward { by_us } => write!(f, "the clock went back by {by_us} us"),
            Self::TooLong { step_us } => {
                write!(f, "a step of {step_us} us exceeds safety.max_tick_gap_ms")
            }
            Self::BadDt => f.write_str("a dt that is negative or not finite"),
        }
    }
}

/// Why the RCS is in [`State::Fault`](super::State::Fault).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// No fault.
    None,
    /// No authentic command for `lost_ms`.
    LinkLost,
    /// Authentic commands keep arriving, but later than `watchdog.max_command_delay_ms`.
    CommandsLate,
    /// The plant reported a fault or its sensors dropped out.
    Plant(PlantFault),
    /// The plant refused `safety.valve_write_failure_ticks` valve writes in a row (the
    /// newest refusal's cause).
    ValveWrites(PlantFault),
    /// The plant refused more than `safety.valve_write_failure_percent` % of the valve
    /// writes of the last `safety.failure_window_ticks` ticks.
    ValveWriteRate {
        /// Refused writes in the window.
        refused: u32,
        /// Window length (ticks).
        window: u32,
        /// The newest refusal's cause.
        cause: PlantFault,
    },
    /// Actuator `actuator`'s reading was invalid `safety.sensor_dropout_ticks` ticks in a
    /// row (`docs/sensing.md`).
    Sensor {
        /// Actuator index, base first (3 per section).
        actuator: u16,
        /// Why the first reading of the invalid run was invalid.
        reason: SensorReason,
    },
    /// Actuator `actuator`'s reading was invalid in more than
    /// `safety.sensor_invalid_percent` % of the last `safety.failure_window_ticks` ticks.
    SensorRate {
        /// Actuator index.
        actuator: u16,
        /// Invalid ticks in the window.
        invalid: u32,
        /// Window length (ticks).
        window: u32,
    },
    /// Some actuators delivered no valid reading within `safety.sensor_startup_timeout_ms`
    /// of the first tick.
    SensorsAbsent {
        /// How many had not.
        missing: u16,
        /// The first of them (base first).
        first: u16,
    },
    /// The core was handed a time step outside its contract (`crate::core`).
    TimeStep(TimeFault),
    /// The operator pressed e-stop.
    EStop,
}

impl Fault {
    /// A stable kebab-case name for logs and status lines.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::LinkLost => "link-lost",
            Self::CommandsLate => "commands-late",
            Self::Plant(_) => "plant-fault",
            Self::ValveWrites(_) => "valve-writes-refused",
            Self::ValveWriteRate { .. } => "valve-write-rate",
            Self::Sensor { .. } => "sensor-invalid",
            Self::SensorRate { .. } => "sensor-invalid-rate",
            Self::SensorsAbsent { .. } => "sensors-absent",
            Self::TimeStep(_) => "time-step",
            Self::EStop => "e-stop",
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => f.write_str("no fault"),
            Self::LinkLost => f.write_str("operator link lost (no command for the lost timeout)"),
            Self::CommandsLate => f.write_str(
                "operator commands arrive later than the delay bound (network delay grew, or the OCU's clock jumped)",
            ),
            Self::Plant(p) => write!(f, "plant fault: {p}"),
            Self::ValveWrites(p) => write!(f, "valve commands refused repeatedly: {p}"),
            Self::ValveWriteRate {
                refused,
                window,
                cause,
            } => write!(
                f,
                "valve commands refused in {refused} of the last {window} ticks: {cause}"
            ),
            Self::Sensor { actuator, reason } => {
                write!(f, "sensor of actuator {actuator}: {reason}")
            }
            Self::SensorRate {
                actuator,
                invalid,
                window,
            } => write!(
                f,
                "sensor of actuator {actuator}: invalid in {invalid} of the last {window} ticks"
            ),
            Self::SensorsAbsent { missing, first } => write!(
                f,
                "no valid reading from {missing} actuator(s) within the start-up timeout (first: actuator {first})"
            ),
            Self::TimeStep(t) => write!(f, "time step refused: {t}"),
            Self::EStop => f.write_str("e-stop pressed"),
        }
    }
}
