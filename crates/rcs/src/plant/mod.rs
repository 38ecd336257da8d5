//! The one narrow interface between the control loop and the valves: [`Plant`].
//!
//! The loop writes valve commands, advances the plant by the tick's dt (hardware ignores
//! it, the emulator integrates with it), reads sensed pressures and actuator lengths,
//! and asks for faults. It cannot see past this trait: the emulator
//! ([`emulated::EmulatedPlant`]), the Cosserat-rod plant ([`rod::RodPlant`]), the fault injector ([`faulty::FaultyPlant`]) and, in
//! the hardware issue, the SocketCAN driver are interchangeable. A simulating plant also
//! says where the objects it moves are ([`Plant::object_positions_m`], which the core's
//! contact check uses) and what it knows of the physics ([`Plant::physics`], for the log
//! and the 3D view only).

pub mod can;
pub mod emulated;
pub mod faulty;
pub mod kept;
pub mod physics;
pub mod rng;
pub mod rod;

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
    /// CAN node `node` sent no heartbeat within its timeout.
    NodeSilent {
        /// Node id.
        node: u8,
    },
    /// CAN node `node` sent no sensor PDO within its timeout.
    NodeSensorTimeout {
        /// Node id.
        node: u8,
    },
    /// The sensor PDOs of CAN node `node` stopped changing (frozen sensors).
    NodeSensorFrozen {
        /// Node id.
        node: u8,
    },
    /// CAN node `node` is not operational (rebooted, stopped, pre-operational, or being
    /// configured); `state` is its last heartbeat byte (0xFF: none yet).
    NodeNotOperational {
        /// Node id.
        node: u8,
        /// Last heartbeat state byte.
        state: u8,
    },
    /// CAN node `node` reported an emergency that has not been reset.
    NodeEmergency {
        /// Node id.
        node: u8,
        /// Emergency error code (CiA 301).
        code: u16,
    },
    /// The CAN controller went bus-off.
    BusOff,
    /// The CAN controller is error-passive.
    BusErrorPassive,
    /// The CAN transmit queue is full (frames of this tick not sent).
    TxQueueFull,
    /// The CAN interface reported another error.
    BusError,
}

impl fmt::Display for PlantFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Communication => "lost contact with valves or sensors",
            Self::SensorDropout => "sensor readings missing",
            Self::Supply => "supply pressure fault",
            Self::SliceLength => "wrong number of actuators",
            Self::NodeSilent { node } => {
                return write!(f, "CAN node {node}: no heartbeat within its timeout");
            }
            Self::NodeSensorTimeout { node } => {
                return write!(f, "CAN node {node}: no sensor PDO within its timeout");
            }
            Self::NodeSensorFrozen { node } => {
                return write!(f, "CAN node {node}: sensor PDOs frozen (unchanged)");
            }
            Self::NodeNotOperational { node, state } => {
                return match canopen::NmtState::from_code(*state) {
                    Some(s) => write!(f, "CAN node {node}: not operational (heartbeat says {s})"),
                    None => write!(f, "CAN node {node}: not operational (no heartbeat yet)"),
                };
            }
            Self::NodeEmergency { node, code } => {
                return write!(
                    f,
                    "CAN node {node}: emergency 0x{code:04X} ({})",
                    canopen::emcy_code_text(*code)
                );
            }
            Self::BusOff => "CAN controller bus-off",
            Self::BusErrorPassive => "CAN controller error-passive",
            Self::TxQueueFull => "CAN transmit queue full",
            Self::BusError => "CAN interface error",
        })
    }
}

impl core::error::Error for PlantFault {}

/// One bus node's input/output counters ([`Plant::node_io`]), e.g. a CANopen valve node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct NodeIo {
    /// Node id on its bus.
    pub node: u8,
    /// Frames received from the node.
    pub rx_frames: u64,
    /// Frames sent to the node.
    pub tx_frames: u64,
    /// Timeouts (heartbeat or sensor data missing), as edges.
    pub timeouts: u64,
    /// Errors the node caused or reported (emergencies, malformed data, restarts).
    pub errors: u64,
}

/// Most nodes a plant reports ([`Plant::node_io`]): one per section.
pub const MAX_NODES: usize = 16;

/// The plant's input/output totals over all its nodes and its bus ([`Plant::io_totals`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct IoTotals {
    /// Frames received.
    pub rx_frames: u64,
    /// Frames sent.
    pub tx_frames: u64,
    /// Timeouts of every node.
    pub timeouts: u64,
    /// Errors: the nodes' and the bus's (bus-off, error-passive, full transmit queue,
    /// overruns, interface errors).
    pub errors: u64,
}

/// The plant: valves and sensors of `actuator_count()` actuators, ordered section by
/// section from the base (actuator `3*i + j` is actuator `j` of section `i`).
pub trait Plant {
    /// Number of actuators (= valves).
    fn actuator_count(&self) -> usize;
    /// Commands every valve; each command is in `[0, 1]` (0 = vent / closed, 1 = fully
    /// open to supply). Values outside are clamped by the plant, NaN means 0.
    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault>;
    /// This tick sends no valve command: every valve keeps what it has (the RCS calls
    /// this until every actuator has delivered a valid reading, `docs/sensing.md`). A
    /// plant with a bus still runs it (SYNC, heartbeats); an error is counted like a
    /// refused write. Default: nothing to do.
    fn keep_valves(&mut self) -> Result<(), PlantFault> {
        Ok(())
    }
    /// Lets `dt_s` seconds pass (the emulator integrates; hardware ignores it).
    fn advance(&mut self, dt_s: f64);
    /// Reads every actuator's sensors into `out` (missing values are NaN).
    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault>;
    /// A fault the plant itself detected, if any.
    fn fault(&self) -> Option<PlantFault>;
    /// A short human description for the banner.
    fn describe(&self) -> String;
    /// The plant's own counters in one line, for the status line (e.g. per CAN node:
    /// frames, timeouts, errors); `None` for a plant without any. Called at the status
    /// interval, not every tick.
    fn counters(&self) -> Option<String> {
        None
    }
    /// Input/output totals for telemetry and the log (zero for a plant without a bus).
    /// Cheap: called on telemetry ticks.
    fn io_totals(&self) -> IoTotals {
        IoTotals::default()
    }
    /// Per-node counters into `out` (at most [`MAX_NODES`]); returns how many were written
    /// (0 for a plant without nodes). Called at the status interval.
    fn node_io(&self, out: &mut [NodeIo; MAX_NODES]) -> usize {
        let _ = out;
        0
    }
    /// The loop is about to run its first tick: whatever kept the plant alive while the
    /// RCS set up (see [`kept::Kept`]) stops, and the plant is the loop's alone. Called
    /// once, by the loop thread, before the loop (not in a tick).
    fn take_over(&mut self) {}
    /// Where the arm file's discs are now: `[x_m, z_m]` of disc `i` (arm-file order) into
    /// `out[i]`, and `true`, for a plant that moves them (the rod plant with a free disc);
    /// the core then judges contact against these positions. `false` (the default, and
    /// hardware, the emulator, a plant of fixed discs only): the arm file's positions
    /// stand, `out` is left alone. Cheap: called every tick, after [`Plant::read`].
    fn object_positions_m(&self, out: &mut [[f64; 2]]) -> bool {
        let _ = out;
        false
    }
    /// The plant's physical truth (a simulator's centre line, discs, contact forces) into
    /// `out`, and `true`; `false` (default) for a plant that has none. For the log and
    /// the 3D view only (never for control); called at the scene rate, not every tick.
    fn physics(&self, out: &mut physics::PhysicsSnapshot) -> bool {
        let _ = out;
        false
    }
}

impl<P: Plant + ?Sized> Plant for Box<P> {
    fn actuator_count(&self) -> usize {
        (**self).actuator_count()
    }
    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        (**self).write_valves(valve_commands)
    }
    fn keep_valves(&mut self) -> Result<(), PlantFault> {
        (**self).keep_valves()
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
    fn counters(&self) -> Option<String> {
        (**self).counters()
    }
    fn io_totals(&self) -> IoTotals {
        (**self).io_totals()
    }
    fn node_io(&self, out: &mut [NodeIo; MAX_NODES]) -> usize {
        (**self).node_io(out)
    }
    fn take_over(&mut self) {
        (**self).take_over();
    }
    fn object_positions_m(&self, out: &mut [[f64; 2]]) -> bool {
        (**self).object_positions_m(out)
    }
    fn physics(&self, out: &mut physics::PhysicsSnapshot) -> bool {
        (**self).physics(out)
    }
}
