//! What the RCS writes to its MCAP run log: one `Copy` record type ([`LogRecord`]) sent
//! by value from the tick (no allocation there) and encoded by the runlog writer thread:
//! the RCS's own records as protobuf messages of the `logschema` crate (one conversion
//! function per record below), the 3D view as Foxglove's well-known `FrameTransforms` and
//! `SceneUpdate` (the Foxglove SDK's types and schemas), computed from the measured shape
//! in the writer thread too (forward kinematics there, not in the tick).
//! `docs/log-format.md` specifies every topic.
//!
//! | topic | record | rate |
//! |---|---|---|
//! | `/rcs/command` | `octarm.rcs.v1.Command`: accepted command (all fields + receive time) | each accepted |
//! | `/rcs/reject` | `octarm.rcs.v1.Reject`: rejected datagram: reason, source, length | each rejected |
//! | `/rcs/state` | `octarm.rcs.v1.State`: state or fault change, with causes | each change |
//! | `/rcs/arm` | `octarm.rcs.v1.Arm`: setpoint and measured shape, length setpoints, sensed lengths and pressures, valve commands, tick timing, the tick's time, steps, link input and valve-write time | every tick |
//! | `/rcs/contact` | `octarm.rcs.v1.Contact`: contact of the measured shape with each configured disc: touching / penetrating section masks, smallest clearance, wrap angle (`docs/grasp.md`) | every tick, when the arm file has discs |
//! | `/rcs/timing` | `octarm.rcs.v1.Timing`: loop statistics window (and the start-up baseline), link and bus counters | each status interval |
//! | `/rcs/config` | `octarm.rcs.v1.Config`: both files' text, and the arm's limits as validated | once, at start |
//! | `/tf` | `foxglove.FrameTransforms`: `base` → `section_i` end frames | `log.scene_rate_hz` |
//! | `/arm/scene` | `foxglove.SceneUpdate`: backbone line strips, one colour per section (the OCU's) | `log.scene_rate_hz` |
//! | `/rcs/objects` | `octarm.rcs.v1.Objects`: where the discs were for the contact check ([`crate::physics_rec`]) | every tick, when the plant moves discs |
//! | `/rcs/physics` | `octarm.rcs.v1.Physics`: the simulated rod's true centre line, discs, contact forces | `log.scene_rate_hz`, when the plant simulates |
//! | `/arm/physics` | `foxglove.SceneUpdate`: the same drawn (true centre line, discs, force arrows) | with `/rcs/physics` |
//!
//! Adding a field: the `.proto` field (logschema), the `ArmRec`-style struct field here, and
//! one line in its conversion function.

use std::net::SocketAddr;

use foxglove::Encode as _;
use foxglove::Schema;
use foxglove::messages as fg;
use logschema::rcs;
use prost::Message as _;

use crate::timing::StatsSnapshot;

/// The frame the arm's base is fixed in (the 3D panel's display frame).
pub const BASE_FRAME: &str = "base";
/// Section end frames `section_0` (base section) … `section_15`.
pub const SECTION_FRAMES: [&str; 16] = [
    "section_0",
    "section_1",
    "section_2",
    "section_3",
    "section_4",
    "section_5",
    "section_6",
    "section_7",
    "section_8",
    "section_9",
    "section_10",
    "section_11",
    "section_12",
    "section_13",
    "section_14",
    "section_15",
];

/// Section colours (RGB 0..1): the OCU's terminal palette (`ocu::display::SECTION_COLOURS`:
/// cyan, yellow, magenta, green, light red, light blue, white, light green) in xterm RGB.
pub const SECTION_RGB: [[f64; 3]; 8] = [
    [0.0, 0.80, 0.80],
    [0.80, 0.80, 0.0],
    [0.80, 0.0, 0.80],
    [0.0, 0.80, 0.0],
    [1.0, 0.33, 0.33],
    [0.36, 0.36, 1.0],
    [0.90, 0.90, 0.90],
    [0.33, 1.0, 0.33],
];

/// Most actuators of an arm (16 sections × 3).
pub const MAX_ACTUATORS: usize = 48;
/// Backbone points drawn per section.
const POINTS_PER_SECTION: usize = 8;

/// An accepted command: the command itself (converted field by field only in
/// [`command_message`]) and when and from where it came.
#[derive(Debug, Clone, Copy)]
pub struct CommandRec {
    /// Receive time (ns, monotonic clock of the RCS): the wake time of the tick that read it.
    pub received_mono_ns: u64,
    /// Arrival time (ns, same clock): the kernel's receive stamp converted, or the read
    /// time ([`crate::arrival`]).
    pub arrived_mono_ns: u64,
    /// Sender address.
    pub from: SocketAddr,
    /// The command as accepted.
    pub command: link::Command,
    /// Written by a what-if replay (`from` and `sent_at_us` mean nothing then).
    pub replayed: bool,
}

/// A rejected datagram.
#[derive(Debug, Clone, Copy)]
pub struct RejectRec {
    /// Reason name (link's `RejectReason::name`, or `"delayed"`).
    pub reason: &'static str,
    /// For `"delayed"`: how late the command was (µs over the session's best delay).
    pub excess_delay_us: Option<u64>,
    /// Source address.
    pub from: SocketAddr,
    /// Datagram length.
    pub len: usize,
    /// Rejects so far (all reasons).
    pub total: u32,
}

/// A state change.
#[derive(Debug, Clone, Copy)]
pub struct StateRec {
    /// Previous state.
    pub from: &'static str,
    /// New state.
    pub to: &'static str,
    /// Fault reason.
    pub fault: &'static str,
    /// The plant's cause, for plant and valve-write faults (written in words, by the
    /// writer thread).
    pub cause: Option<crate::plant::PlantFault>,
    /// The fault an e-stop superseded ("none" otherwise).
    pub earlier_fault: &'static str,
    /// Tick number.
    pub tick: u64,
}

/// Per-tick arm state, in full (f64) precision, so a log can be checked or replayed.
#[derive(Debug, Clone, Copy)]
pub struct ArmRec {
    /// Tick number.
    pub tick: u64,
    /// State name.
    pub state: &'static str,
    /// Sections.
    pub sections: u8,
    /// Setpoint shape: `[length_m, signed_curvature_per_m]` per section.
    pub setpoint: [[f64; 2]; 16],
    /// Measured shape.
    pub measured: [[f64; 2]; 16],
    /// Actuator length setpoints (m).
    pub length_setpoints_m: [f64; MAX_ACTUATORS],
    /// Sensed actuator lengths (m).
    pub lengths_m: [f64; MAX_ACTUATORS],
    /// Sensed pressures (kPa).
    pub pressures_kpa: [f64; MAX_ACTUATORS],
    /// Estimated actuator lengths (m), what control used.
    pub estimated_lengths_m: [f64; MAX_ACTUATORS],
    /// Estimated pressures (kPa).
    pub estimated_pressures_kpa: [f64; MAX_ACTUATORS],
    /// Bit i: actuator i's reading was valid this tick.
    pub sensor_valid_mask: u64,
    /// Valve commands (0..1).
    pub valve_commands: [f64; MAX_ACTUATORS],
    /// Wake latency (µs).
    pub wake_latency_us: u32,
    /// Period (µs).
    pub period_us: u32,
    /// dt handed to the synergy (µs).
    pub dt_us: u32,
    /// Deadlines skipped before this tick.
    pub missed: u32,
    /// The tick's time as the core saw it (ns, monotonic clock of the RCS).
    pub now_ns: u64,
    /// Time since the previous tick (ns): the plant's step.
    pub period_ns: u64,
    /// The control step (ns): `period_ns` bounded by the scheduler.
    pub dt_ns: u64,
    /// When the tick's valve commands had been handed to the plant (ns, monotonic clock,
    /// read right after the core's tick, whose last step is the valve write).
    pub valves_written_mono_ns: u64,
    /// What the link delivered to this tick (replay feeds it back).
    pub input: crate::core::TickInput,
    /// Written by a what-if replay (the wake and valve-write times mean nothing then).
    pub replayed: bool,
    /// What of this tick goes to the log ([`ArmLogPolicy::of_tick`]).
    pub logged: ArmLogged,
}

/// Which groups of an `/rcs/arm` record a tick writes, and the count resolutions
/// (log format 2, docs/log-format.md "Checkpoints and counts").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmLogged {
    /// The recomputed outputs (shapes, set-points, estimates, valid mask, valve commands).
    pub outputs: bool,
    /// The sensor readings.
    pub readings: bool,
    /// One count of `length_counts` (m; 0 = always doubles).
    pub length_resolution_m: f64,
    /// One count of `pressure_counts` (kPa; 0 = always doubles).
    pub pressure_resolution_kpa: f64,
}

impl ArmLogged {
    /// Everything, readings as doubles (format 1's record).
    pub const FULL: Self = Self {
        outputs: true,
        readings: true,
        length_resolution_m: 0.0,
        pressure_resolution_kpa: 0.0,
    };
}

/// The run's rule for [`ArmLogged`]: checkpoint interval, readings policy, resolutions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmLogPolicy {
    /// Outputs on tick 1 and every multiple of this.
    pub checkpoint_every_ticks: u64,
    /// Readings on every tick (else on checkpoints only).
    pub readings_every_tick: bool,
    /// Length count (m).
    pub length_resolution_m: f64,
    /// Pressure count (kPa).
    pub pressure_resolution_kpa: f64,
}

impl ArmLogPolicy {
    /// The policy of a configuration: `[log]` for the checkpoints and readings; the
    /// resolutions are the plant's (the emulator's `[plant.emulated]` quantisation, the CAN
    /// nodes' scaling; the rod plant uses the emulator's sensors).
    #[must_use]
    pub fn of(cfg: &crate::config::RcsConfig) -> Self {
        use crate::config::PlantConfig;
        let (length_resolution_m, pressure_resolution_kpa) = match &cfg.plant {
            PlantConfig::Emulated(e) => (e.length_resolution_m, e.pressure_resolution_kpa),
            PlantConfig::Rod(r) => (
                r.emulated.length_resolution_m,
                r.emulated.pressure_resolution_kpa,
            ),
            PlantConfig::SocketCan(c) => (c.bus.length_m_per_count, c.bus.pressure_kpa_per_count),
        };
        Self {
            checkpoint_every_ticks: cfg.log.checkpoint_every_ticks.max(1),
            readings_every_tick: cfg.log.readings_every_tick,
            length_resolution_m,
            pressure_resolution_kpa,
        }
    }

    /// Tick 1 and every multiple of the interval are checkpoints.
    #[must_use]
    pub fn is_checkpoint(&self, tick: u64) -> bool {
        tick == 1 || tick.is_multiple_of(self.checkpoint_every_ticks.max(1))
    }

    /// What `tick` writes.
    #[must_use]
    pub fn of_tick(&self, tick: u64) -> ArmLogged {
        let outputs = self.is_checkpoint(tick);
        ArmLogged {
            outputs,
            readings: outputs || self.readings_every_tick,
            length_resolution_m: self.length_resolution_m,
            pressure_resolution_kpa: self.pressure_resolution_kpa,
        }
    }
}

/// `values` as whole counts of `resolution` when every value is exactly
/// `(count as f64) * resolution` (the reader's expression) with the count in `i32`; None
/// otherwise (NaN, out of range, off the grid, or `resolution` not positive and finite).
#[must_use]
pub fn as_counts(values: &[f64], resolution: f64) -> Option<Vec<i32>> {
    if !(resolution > 0.0 && resolution.is_finite()) {
        return None;
    }
    values
        .iter()
        .map(|&v| {
            let c = (v / resolution).round();
            if !(c >= f64::from(i32::MIN) && c <= f64::from(i32::MAX)) {
                return None;
            }
            let c = c as i32;
            ((f64::from(c) * resolution).to_bits() == v.to_bits()).then_some(c)
        })
        .collect()
}

/// `values` (doubles) or `counts` × `resolution`, as a log-format-2 reader computes them.
#[must_use]
pub fn from_counts(doubles: &[f64], counts: &[i32], resolution: f64) -> Vec<f64> {
    if doubles.is_empty() {
        counts.iter().map(|&c| f64::from(c) * resolution).collect()
    } else {
        doubles.to_vec()
    }
}

/// Most discs a contact record carries (the arm file allows no more).
pub const MAX_CONTACT_DISCS: usize = crate::config::MAX_DISCS;

/// Per-tick contact of the measured shape with the arm file's discs.
#[derive(Debug, Clone, Copy)]
pub struct ContactRec {
    /// Tick number.
    pub tick: u64,
    /// Discs in use (the rest of the arrays is unused).
    pub discs: u8,
    /// Per disc: sections touching (bit i = section i).
    pub touching: [u32; MAX_CONTACT_DISCS],
    /// Per disc: sections penetrating beyond the tolerance.
    pub penetrating: [u32; MAX_CONTACT_DISCS],
    /// Per disc: smallest clearance (m; negative = penetration depth).
    pub min_clearance_m: [f64; MAX_CONTACT_DISCS],
    /// Per disc: signed wrap angle (rad).
    pub wrap_rad: [f64; MAX_CONTACT_DISCS],
}

/// `/rcs/contact` (only the discs in use).
#[must_use]
pub fn contact_message(r: &ContactRec) -> rcs::Contact {
    let n = usize::from(r.discs).min(MAX_CONTACT_DISCS);
    rcs::Contact {
        tick: r.tick,
        touching_sections: r.touching[..n].to_vec(),
        penetrating_sections: r.penetrating[..n].to_vec(),
        min_clearance_m: r.min_clearance_m[..n].to_vec(),
        wrap_rad: r.wrap_rad[..n].to_vec(),
    }
}

/// Timing statistics.
#[derive(Debug, Clone, Copy)]
pub struct TimingRec {
    /// "window", "run" or "baseline".
    pub kind: &'static str,
    /// The figures (for "baseline": wake latency of a bare sleep-until loop).
    pub stats: StatsSnapshot,
    /// Log records dropped so far.
    pub log_dropped: u64,
    /// Rejected datagrams so far (the link's reject reasons).
    pub rejected: u32,
    /// Authentic commands dropped as late so far.
    pub delayed: u32,
    /// Valve writes the plant refused so far.
    pub valve_write_failures: u64,
    /// Sensor reads the plant refused so far.
    pub sensor_read_failures: u64,
    /// The plant's bus totals (zero for a plant without a bus).
    pub bus: crate::plant::IoTotals,
    /// Per-node counters; entries with node id 0 (not a bus node id) are unused.
    pub nodes: [crate::plant::NodeIo; crate::plant::MAX_NODES],
    /// The live view's drops (None without `--foxglove`).
    pub live: Option<crate::live_view::LiveSnapshot>,
}

/// The measured shape, for the Foxglove topics.
#[derive(Debug, Clone, Copy)]
pub struct SceneRec {
    /// Timestamp (ns, Unix).
    pub time_ns: u64,
    /// Sections.
    pub sections: u8,
    /// `[length_m, signed_curvature_per_m]` per section.
    pub shapes: [[f64; 2]; 16],
}

/// Every record of the RCS log.
#[derive(Debug, Clone, Copy)]
#[allow(clippy::large_enum_variant)]
pub enum LogRecord {
    /// `/rcs/command`.
    Command(CommandRec),
    /// `/rcs/reject`.
    Reject(RejectRec),
    /// `/rcs/state`.
    State(StateRec),
    /// `/rcs/arm`.
    Arm(ArmRec),
    /// `/rcs/timing`.
    Timing(TimingRec),
    /// `/tf`.
    Frames(SceneRec),
    /// `/arm/scene`.
    Scene(SceneRec),
    /// `/rcs/contact`.
    Contact(ContactRec),
    /// `/rcs/objects`.
    Objects(crate::physics_rec::ObjectsRec),
    /// `/rcs/physics`.
    Physics(crate::physics_rec::PhysicsRec),
    /// `/arm/physics`.
    PhysicsScene(crate::physics_rec::PhysicsRec),
}

/// `/rcs/arm`: the per-tick record (only the arm's sections and actuators).
#[must_use]
pub fn arm_message(r: &ArmRec) -> rcs::Arm {
    let n = usize::from(r.sections).min(16);
    let a = 3 * n;
    let w = r.logged;
    let out = |v: &[f64]| if w.outputs { v.to_vec() } else { Vec::new() };
    let shape = |s: &[[f64; 2]; 16], k: usize| {
        if w.outputs {
            s[..n].iter().map(|s| s[k]).collect()
        } else {
            Vec::new()
        }
    };
    // A reading group as counts when exact, else as doubles (never both).
    let reading = |v: &[f64], resolution: f64| match w.readings {
        false => (Vec::new(), Vec::new()),
        true => match as_counts(v, resolution) {
            Some(c) => (Vec::new(), c),
            None => (v.to_vec(), Vec::new()),
        },
    };
    let (lengths_m, length_counts) = reading(&r.lengths_m[..a], w.length_resolution_m);
    let (pressures_kpa, pressure_counts) =
        reading(&r.pressures_kpa[..a], w.pressure_resolution_kpa);
    rcs::Arm {
        tick: r.tick,
        state: r.state.to_owned(),
        setpoint_length_m: shape(&r.setpoint, 0),
        setpoint_curvature_per_m: shape(&r.setpoint, 1),
        measured_length_m: shape(&r.measured, 0),
        measured_curvature_per_m: shape(&r.measured, 1),
        length_setpoints_m: out(&r.length_setpoints_m[..a]),
        lengths_m,
        pressures_kpa,
        estimated_lengths_m: out(&r.estimated_lengths_m[..a]),
        estimated_pressures_kpa: out(&r.estimated_pressures_kpa[..a]),
        sensor_valid_mask: if w.outputs { r.sensor_valid_mask } else { 0 },
        valve_commands: out(&r.valve_commands[..a]),
        wake_latency_us: r.wake_latency_us,
        // Format 2 leaves these out: they are `period_ns / 1000` and `dt_ns / 1000`.
        period_us: 0,
        dt_us: 0,
        missed: r.missed,
        now_ns: r.now_ns,
        period_ns: r.period_ns,
        // Format 2: absent (0) when equal to `period_ns` (a control step is never 0).
        dt_ns: if r.dt_ns == r.period_ns { 0 } else { r.dt_ns },
        valves_written_mono_ns: r.valves_written_mono_ns,
        command: r.input.command.as_ref().map(applied_command),
        late: r.input.late,
        estop: r.input.estop,
        new_session: r.input.new_session,
        replayed: r.replayed,
        omitted: u32::from(!w.outputs) | (u32::from(!w.readings) << 1),
        length_counts,
        pressure_counts,
    }
}

/// The command a tick applied, as `/rcs/arm` stores it. Its inverse is
/// [`command_of_applied`]; a property test checks the round trip.
#[must_use]
pub fn applied_command(c: &link::Command) -> rcs::AppliedCommand {
    rcs::AppliedCommand {
        sequence: c.sequence,
        mode: u32::from(c.mode.code()),
        flags: u32::from(c.flags.bits()),
        direct_section: u32::from(c.direct_section),
        stick_x: c.stick_x,
        stick_y: c.stick_y,
        active_sections: c.active_sections,
        tuned_sections: c.tuned_sections,
        wrapping_sections: c.wrapping_sections,
        alpha: c.alpha,
        max_curvature_rate_per_m_s: c.max_curvature_rate_per_m_s,
        max_length_rate_m_s: c.max_length_rate_m_s,
    }
}

/// The applied command of an `/rcs/arm` record back as the link command the tick applied
/// (what replay feeds the core). The session and send time are not stored: default and 0.
/// A mode, flags or section out of range names the field.
pub fn command_of_applied(c: &rcs::AppliedCommand) -> Result<link::Command, String> {
    use link::{CommandFlags, Mode, SessionId};
    let small =
        |what: &str, v: u32| u8::try_from(v).map_err(|_| format!("{what} {v} out of range"));
    let mode = small("mode", c.mode)?;
    let flags = small("flags", c.flags)?;
    Ok(link::Command {
        session: SessionId::default(),
        sequence: c.sequence,
        sent_at_us: 0,
        mode: Mode::from_code(mode).map_err(|e| format!("mode {mode}: {e:?}"))?,
        flags: CommandFlags::from_bits(flags).map_err(|e| format!("flags {flags:#x}: {e:?}"))?,
        direct_section: small("direct_section", c.direct_section)?,
        stick_x: c.stick_x,
        stick_y: c.stick_y,
        active_sections: c.active_sections,
        tuned_sections: c.tuned_sections,
        wrapping_sections: c.wrapping_sections,
        alpha: c.alpha,
        max_curvature_rate_per_m_s: c.max_curvature_rate_per_m_s,
        max_length_rate_m_s: c.max_length_rate_m_s,
    })
}

/// `/rcs/command`.
#[must_use]
pub fn command_message(r: &CommandRec) -> rcs::Command {
    let c = &r.command;
    rcs::Command {
        received_mono_ns: r.received_mono_ns,
        arrived_mono_ns: r.arrived_mono_ns,
        from: if r.replayed {
            "replay".to_owned()
        } else {
            r.from.to_string()
        },
        sequence: c.sequence,
        sent_at_us: c.sent_at_us,
        mode: synergy::ModeId::from_index(c.mode.code())
            .map_or("?", synergy::ModeId::name)
            .to_owned(),
        stick_x: c.stick_x,
        stick_y: c.stick_y,
        active_sections: c.active_sections,
        tuned_sections: c.tuned_sections,
        wrapping_sections: c.wrapping_sections,
        direct_section: u32::from(c.direct_section),
        alpha: c.alpha,
        max_curvature_rate_per_m_s: c.max_curvature_rate_per_m_s,
        max_length_rate_m_s: c.max_length_rate_m_s,
        enable: c.flags.enable,
        estop: c.flags.estop,
        rearm: c.flags.rearm,
        replayed: r.replayed,
    }
}

/// `/rcs/reject`.
#[must_use]
pub fn reject_message(r: &RejectRec) -> rcs::Reject {
    rcs::Reject {
        reason: r.reason.to_owned(),
        excess_delay_us: r.excess_delay_us,
        from: r.from.to_string(),
        len: r.len as u64,
        total: r.total,
    }
}

/// `/rcs/state` (the plant's cause written in words here, in the writer thread).
#[must_use]
pub fn state_message(r: &StateRec) -> rcs::State {
    rcs::State {
        from: r.from.to_owned(),
        to: r.to.to_owned(),
        fault: r.fault.to_owned(),
        cause: r.cause.map(|c| c.to_string()).unwrap_or_default(),
        earlier_fault: r.earlier_fault.to_owned(),
        tick: r.tick,
    }
}

fn bus_io(node: u8, rx: u64, tx: u64, timeouts: u64, errors: u64) -> rcs::BusIo {
    rcs::BusIo {
        node: u32::from(node),
        rx_frames: rx,
        tx_frames: tx,
        timeouts,
        errors,
    }
}

/// `/rcs/timing` (unused node entries, node id 0, left out).
#[must_use]
pub fn timing_message(r: &TimingRec) -> rcs::Timing {
    let s = &r.stats;
    rcs::Timing {
        kind: r.kind.to_owned(),
        stats: Some(rcs::LoopStats {
            ticks: s.ticks,
            rate_hz: s.rate_hz,
            period_p50_us: s.period_p50_us,
            period_p99_us: s.period_p99_us,
            period_max_us: s.period_max_us,
            wake_p50_us: s.wake_p50_us,
            wake_p99_us: s.wake_p99_us,
            wake_max_us: s.wake_max_us,
            work_p99_us: s.work_p99_us,
            work_max_us: s.work_max_us,
            overruns: s.overruns,
        }),
        log_dropped: r.log_dropped,
        live_dropped: r.live.map_or(0, |l| l.queue_dropped),
        live_client_dropped: r.live.map_or(0, |l| l.client_dropped),
        live_clients: r.live.map_or_else(Vec::new, |l| {
            l.clients
                .iter()
                .flatten()
                .map(|c| rcs::LiveClient {
                    addr: c.addr.to_string(),
                    dropped: c.dropped,
                    connected: c.connected,
                })
                .collect()
        }),
        rejected: r.rejected,
        delayed: r.delayed,
        valve_write_failures: r.valve_write_failures,
        sensor_read_failures: r.sensor_read_failures,
        bus: Some(bus_io(
            0,
            r.bus.rx_frames,
            r.bus.tx_frames,
            r.bus.timeouts,
            r.bus.errors,
        )),
        nodes: r
            .nodes
            .iter()
            .filter(|n| n.node != 0)
            .map(|n| bus_io(n.node, n.rx_frames, n.tx_frames, n.timeouts, n.errors))
            .collect(),
    }
}

mod scene;

const PROTOBUF: runlog::EncodeError = runlog::EncodeError {
    encoding: "protobuf",
};

impl runlog::Record for LogRecord {
    fn encode(&self, out: &mut Vec<u8>) -> Result<(), runlog::EncodeError> {
        match self {
            Self::Command(r) => command_message(r).encode(out).map_err(|_| PROTOBUF),
            Self::Reject(r) => reject_message(r).encode(out).map_err(|_| PROTOBUF),
            Self::State(r) => state_message(r).encode(out).map_err(|_| PROTOBUF),
            Self::Timing(r) => timing_message(r).encode(out).map_err(|_| PROTOBUF),
            Self::Arm(r) => arm_message(r).encode(out).map_err(|_| PROTOBUF),
            Self::Frames(r) => foxglove::Encode::encode(&r.frames(), out).map_err(|_| PROTOBUF),
            Self::Scene(r) => foxglove::Encode::encode(&r.scene(), out).map_err(|_| PROTOBUF),
            Self::Contact(r) => contact_message(r).encode(out).map_err(|_| PROTOBUF),
            Self::Objects(r) => crate::physics_rec::objects_message(r)
                .encode(out)
                .map_err(|_| PROTOBUF),
            Self::Physics(r) => crate::physics_rec::physics_message(r)
                .encode(out)
                .map_err(|_| PROTOBUF),
            Self::PhysicsScene(r) => {
                foxglove::Encode::encode(&r.scene(), out).map_err(|_| PROTOBUF)
            }
        }
    }
}

/// The schema of an RCS channel: the compact descriptor set (no comments), but for
/// `/rcs/config`, which carries the commented one (docs/log-format.md, "Container").
fn own_schema(full_name: &str) -> Schema {
    use logschema::LogTopic as _;
    let data = if full_name == rcs::Config::FULL_NAME {
        logschema::DESCRIPTOR_SET
    } else {
        logschema::DESCRIPTOR_SET_COMPACT
    };
    Schema::new(full_name, logschema::ENCODING, data)
}

/// Topic and schema of every RCS channel, in registration order (the `CH_*` indices of
/// `records.rs`); all protobuf. The live view advertises the same.
#[must_use]
pub fn channels() -> [(&'static str, Schema); CHANNEL_COUNT] {
    use logschema::LogTopic;
    let wk =
        |s: Option<Schema>| s.unwrap_or_else(|| unreachable!("well-known types have a schema"));
    [
        (rcs::Command::TOPIC, own_schema(rcs::Command::FULL_NAME)),
        (rcs::Reject::TOPIC, own_schema(rcs::Reject::FULL_NAME)),
        (rcs::State::TOPIC, own_schema(rcs::State::FULL_NAME)),
        (rcs::Arm::TOPIC, own_schema(rcs::Arm::FULL_NAME)),
        (rcs::Timing::TOPIC, own_schema(rcs::Timing::FULL_NAME)),
        ("/tf", wk(fg::FrameTransforms::get_schema())),
        ("/arm/scene", wk(fg::SceneUpdate::get_schema())),
        (rcs::Config::TOPIC, own_schema(rcs::Config::FULL_NAME)),
        (rcs::Contact::TOPIC, own_schema(rcs::Contact::FULL_NAME)),
        (rcs::Objects::TOPIC, own_schema(rcs::Objects::FULL_NAME)),
        (rcs::Physics::TOPIC, own_schema(rcs::Physics::FULL_NAME)),
        ("/arm/physics", wk(fg::SceneUpdate::get_schema())),
    ]
}

/// Number of RCS channels.
pub const CHANNEL_COUNT: usize = 12;

/// The log format this build writes (`Config.log_format`): 2 = checkpoints and counts.
pub const LOG_FORMAT: u32 = 2;

/// The `/rcs/config` record (protobuf), made once before the loop starts.
#[must_use]
///
/// `initial` is the plant's first reading, taken when the core was built (before tick 1):
/// with the per-tick readings it lets a replay feed a run's sensors back in order.
pub fn config_bytes(
    cfg: &crate::config::RcsConfig,
    plant_description: &str,
    initial: &[crate::plant::Reading],
) -> Vec<u8> {
    let p = ArmLogPolicy::of(cfg);
    let sections = cfg
        .arm
        .sections
        .iter()
        .map(|s| {
            let g = &s.geometry;
            let r = g.length_limits();
            let cap = g.curvature_cap_per_m();
            rcs::SectionLimits {
                name: s.name.clone(),
                actuator_radius_m: g.actuator_radius_m(),
                actuator_angles_rad: g.actuator_angles_rad().to_vec(),
                length_min_m: r.min_m,
                length_max_m: r.max_m,
                curvature_cap_per_m: cap.is_finite().then_some(cap),
                max_curvature_per_m_at_mid_length: g
                    .max_curvature_per_m(0.5 * (r.min_m + r.max_m), 0.0)
                    .unwrap_or(f64::NAN),
                full_stroke_pressure_kpa: s.full_stroke_pressure_kpa,
            }
        })
        .collect();
    rcs::Config {
        rcs_source: cfg.source.display().to_string(),
        arm_source: cfg.arm_source.display().to_string(),
        rcs_toml: cfg.source_text.clone(),
        arm_toml: cfg.arm.source_text.clone(),
        arm: Some(rcs::ArmLimits {
            name: cfg.arm.name.clone(),
            supply_pressure_kpa: cfg.arm.supply_pressure_kpa,
            sections,
        }),
        loop_rate_hz: cfg.loop_.rate_hz,
        plant: plant_description.to_owned(),
        control_path_matches_text: cfg.control_path_matches_text(),
        initial_lengths_m: initial.iter().map(|r| r.length_m).collect(),
        initial_pressures_kpa: initial.iter().map(|r| r.pressure_kpa).collect(),
        log_format: LOG_FORMAT,
        checkpoint_every_ticks: p.checkpoint_every_ticks,
        length_resolution_m: p.length_resolution_m,
        pressure_resolution_kpa: p.pressure_resolution_kpa,
        readings_every_tick: p.readings_every_tick,
    }
    .encode_to_vec()
}

#[cfg(test)]
mod tests;
