//! What the RCS writes to its MCAP run log: one `Copy` record type ([`LogRecord`]) sent
//! by value from the tick (no allocation there) and turned into JSON by the runlog
//! writer thread. Foxglove's `FrameTransforms` and `SceneUpdate` are computed from the
//! measured shape in the writer thread too (forward kinematics there, not in the tick).
//!
//! | topic | record | rate |
//! |---|---|---|
//! | `/rcs/command` | accepted command (all fields + receive time) | each accepted |
//! | `/rcs/reject` | rejected datagram: reason, source, length | each rejected |
//! | `/rcs/state` | state or fault change: fault reason, the plant's cause in words, the fault an e-stop superseded | each change |
//! | `/rcs/arm` | per-tick arm state: setpoint and measured shape, length setpoints, sensed lengths and pressures, valve commands, tick timing, the tick's wake and valve-write times and the command it applied | every tick |
//! | `/rcs/timing` | loop statistics window (and the start-up baseline) | each status interval |
//! | `/rcs/config` | the configuration the run used: both files' text, and the arm's limits as validated | once, at start |
//! | `/tf` | `foxglove.FrameTransforms`: `base` → `section_i` end frames | `log.scene_rate_hz` |
//! | `/arm/scene` | `foxglove.SceneUpdate`: backbone line strips, one colour per section | `log.scene_rate_hz` |

use std::net::SocketAddr;

use octarm_kin::PlanarShape;
use octarm_kin::{forward, sample};
use runlog::foxglove::{self, FrameTransforms, Pose, SceneUpdate};
use serde::Serialize;

use crate::timing::StatsSnapshot;

/// Most actuators of an arm (16 sections × 3).
pub const MAX_ACTUATORS: usize = 48;
/// Backbone points drawn per section.
const POINTS_PER_SECTION: usize = 8;

/// An accepted command.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CommandRec {
    /// Receive time (ns, monotonic clock of the RCS).
    pub received_mono_ns: u64,
    /// Sender address.
    #[serde(serialize_with = "ser_addr")]
    pub from: SocketAddr,
    /// Sequence.
    pub sequence: u64,
    /// Sender clock (µs).
    pub sent_at_us: u64,
    /// Mode name.
    pub mode: &'static str,
    /// Stick x.
    pub stick_x: f32,
    /// Stick y.
    pub stick_y: f32,
    /// Active mask.
    pub active_sections: u32,
    /// Tuned mask.
    pub tuned_sections: u32,
    /// Wrapping mask.
    pub wrapping_sections: u32,
    /// Direct-mode section.
    pub direct_section: u8,
    /// Alpha.
    pub alpha: f32,
    /// Requested curvature rate.
    pub max_curvature_rate_per_m_s: f32,
    /// Requested length rate.
    pub max_length_rate_m_s: f32,
    /// Enable flag.
    pub enable: bool,
    /// E-stop flag.
    pub estop: bool,
    /// Re-arm flag.
    pub rearm: bool,
}

/// A rejected datagram.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RejectRec {
    /// Reason name (link's `RejectReason::name`, or `"delayed"`).
    pub reason: &'static str,
    /// For `"delayed"`: how late the command was (µs over the session's best delay).
    pub excess_delay_us: Option<u64>,
    /// Source address.
    #[serde(serialize_with = "ser_addr")]
    pub from: SocketAddr,
    /// Datagram length.
    pub len: usize,
    /// Rejects so far (all reasons).
    pub total: u32,
}

/// A state change.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StateRec {
    /// Previous state.
    pub from: &'static str,
    /// New state.
    pub to: &'static str,
    /// Fault reason.
    pub fault: &'static str,
    /// The plant's cause, for plant and valve-write faults (written in words, by the
    /// writer thread).
    #[serde(serialize_with = "ser_cause")]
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
    /// The tick's wake time (ns, RCS monotonic clock): the `received_mono_ns` of the
    /// commands it accepted.
    pub tick_mono_ns: u64,
    /// When the tick's valve commands had been handed to the plant (ns, monotonic clock,
    /// read right after the core's tick, whose last step is the valve write).
    pub valves_written_mono_ns: u64,
    /// Sequence of the command this tick applied (the newest it accepted), 0 if none.
    pub command_sequence: u64,
}

/// Timing statistics.
#[derive(Debug, Clone, Copy, Serialize)]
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
    #[serde(serialize_with = "ser_nodes")]
    pub nodes: [crate::plant::NodeIo; crate::plant::MAX_NODES],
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
}

fn ser_nodes<S: serde::Serializer>(
    n: &[crate::plant::NodeIo; crate::plant::MAX_NODES],
    s: S,
) -> Result<S::Ok, S::Error> {
    // Entries with node 0 (not a CANopen node id) are the unused tail.
    s.collect_seq(n.iter().filter(|x| x.node != 0))
}

fn ser_cause<S: serde::Serializer>(
    c: &Option<crate::plant::PlantFault>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match c {
        Some(c) => s.collect_str(c),
        None => s.serialize_str(""),
    }
}

fn ser_addr<S: serde::Serializer>(a: &SocketAddr, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(a)
}

#[derive(Serialize)]
struct ArmJson<'a> {
    tick: u64,
    state: &'static str,
    setpoint: &'a [[f64; 2]],
    measured: &'a [[f64; 2]],
    length_setpoints_m: &'a [f64],
    lengths_m: &'a [f64],
    pressures_kpa: &'a [f64],
    valve_commands: &'a [f64],
    wake_latency_us: u32,
    period_us: u32,
    dt_us: u32,
    missed: u32,
    tick_mono_ns: u64,
    valves_written_mono_ns: u64,
    command_sequence: u64,
}

impl SceneRec {
    fn planar(&self) -> Vec<PlanarShape> {
        self.shapes[..usize::from(self.sections).min(16)]
            .iter()
            .map(|s| PlanarShape {
                length_m: s[0],
                signed_curvature_per_m: s[1],
            })
            .collect()
    }

    fn frames(&self) -> FrameTransforms {
        let shapes = self.planar();
        let mut poses = vec![forward::Pose::identity(); shapes.len()];
        if forward::section_end_poses(&shapes, &mut poses).is_err() {
            return FrameTransforms::default();
        }
        let poses: Vec<Pose> = poses.iter().map(to_pose).collect();
        FrameTransforms::section_ends_from_base(self.time_ns, foxglove::BASE_FRAME, &poses)
    }

    fn scene(&self) -> SceneUpdate {
        let shapes = self.planar();
        let m = POINTS_PER_SECTION;
        // Sections up to the first refused shape are drawn (later ones hang off it).
        let valid = shapes
            .iter()
            .take_while(|s| s.to_spatial().check().is_ok())
            .count();
        let mut pts = vec![sample::Point::origin(); valid * (m + 1)];
        // Cannot fail: the length matches and every shape was checked above.
        let _ = sample::sample_sections(&shapes[..valid], m, &mut pts);
        let mut strips: Vec<Vec<[f64; 3]>> = pts
            .chunks(m + 1)
            .map(|c| c.iter().map(|p| [p.x, p.y, p.z]).collect())
            .collect();
        strips.resize(shapes.len(), Vec::new());
        SceneUpdate::backbone(self.time_ns, foxglove::BASE_FRAME, "arm", strips, 0.02)
    }
}

fn to_pose(p: &forward::Pose) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    Pose {
        translation_m: [t[0], t[1], t[2]],
        rotation_xyzw: [q[0], q[1], q[2], q[3]],
    }
}

impl runlog::Record for LogRecord {
    fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        match self {
            Self::Command(r) => serde_json::to_writer(out, r),
            Self::Reject(r) => serde_json::to_writer(out, r),
            Self::State(r) => serde_json::to_writer(out, r),
            Self::Timing(r) => serde_json::to_writer(out, r),
            Self::Arm(r) => {
                let n = usize::from(r.sections).min(16);
                let a = 3 * n;
                serde_json::to_writer(
                    out,
                    &ArmJson {
                        tick: r.tick,
                        state: r.state,
                        setpoint: &r.setpoint[..n],
                        measured: &r.measured[..n],
                        length_setpoints_m: &r.length_setpoints_m[..a],
                        lengths_m: &r.lengths_m[..a],
                        pressures_kpa: &r.pressures_kpa[..a],
                        valve_commands: &r.valve_commands[..a],
                        wake_latency_us: r.wake_latency_us,
                        period_us: r.period_us,
                        dt_us: r.dt_us,
                        missed: r.missed,
                        tick_mono_ns: r.tick_mono_ns,
                        valves_written_mono_ns: r.valves_written_mono_ns,
                        command_sequence: r.command_sequence,
                    },
                )
            }
            Self::Frames(r) => r.frames().write_json(out),
            Self::Scene(r) => r.scene().write_json(out),
        }
    }
}

/// Topic, schema name and JSON schema of every RCS channel, in registration order.
pub const CHANNELS: [(&str, &str, &str); 8] = [
    ("/rcs/command", "octarm.rcs.Command", COMMAND_SCHEMA),
    ("/rcs/reject", "octarm.rcs.Reject", REJECT_SCHEMA),
    ("/rcs/state", "octarm.rcs.State", STATE_SCHEMA),
    ("/rcs/arm", "octarm.rcs.Arm", ARM_SCHEMA),
    ("/rcs/timing", "octarm.rcs.Timing", TIMING_SCHEMA),
    (
        "/tf",
        foxglove::WellKnown::FrameTransforms.name(),
        foxglove::FRAME_TRANSFORMS_SCHEMA,
    ),
    (
        "/arm/scene",
        foxglove::WellKnown::SceneUpdate.name(),
        foxglove::SCENE_UPDATE_SCHEMA,
    ),
    ("/rcs/config", "octarm.rcs.Config", CONFIG_SCHEMA),
];

const CONFIG_SCHEMA: &str = r#"{"type":"object","description":"The configuration a run used: the RCS and arm files as read, and the arm's limits as validated (lengths m, curvatures 1/m)","properties":{
"rcs_source":{"type":"string"},"arm_source":{"type":"string"},"rcs_toml":{"type":"string"},"arm_toml":{"type":"string"},
"arm":{"type":"object","properties":{"name":{"type":"string"},"supply_pressure_kpa":{"type":"number"},
"sections":{"type":"array","items":{"type":"object","properties":{"name":{"type":"string"},
"actuator_radius_m":{"type":"number"},"actuator_angles_rad":{"type":"array","items":{"type":"number"}},
"length_min_m":{"type":"number"},"length_max_m":{"type":"number"},"curvature_cap_per_m":{"type":["number","null"]},
"max_curvature_per_m_at_mid_length":{"type":"number"},"full_stroke_pressure_kpa":{"type":"number"}}}}}},
"loop_rate_hz":{"type":"number"},"plant":{"type":"string"}}}"#;

#[derive(Serialize)]
struct SectionLimits<'a> {
    name: &'a str,
    actuator_radius_m: f64,
    actuator_angles_rad: [f64; 3],
    length_min_m: f64,
    length_max_m: f64,
    curvature_cap_per_m: Option<f64>,
    max_curvature_per_m_at_mid_length: f64,
    full_stroke_pressure_kpa: f64,
}

#[derive(Serialize)]
struct ArmLimits<'a> {
    name: &'a str,
    supply_pressure_kpa: f64,
    sections: Vec<SectionLimits<'a>>,
}

#[derive(Serialize)]
struct ConfigJson<'a> {
    rcs_source: String,
    arm_source: String,
    rcs_toml: &'a str,
    arm_toml: &'a str,
    arm: ArmLimits<'a>,
    loop_rate_hz: f64,
    plant: &'a str,
}

/// The `/rcs/config` record (JSON), made once before the loop starts.
#[must_use]
pub fn config_json(cfg: &crate::config::RcsConfig, plant_description: &str) -> Vec<u8> {
    let sections = cfg
        .arm
        .sections
        .iter()
        .map(|s| {
            let g = &s.geometry;
            let r = g.length_limits();
            let cap = g.curvature_cap_per_m();
            SectionLimits {
                name: &s.name,
                actuator_radius_m: g.actuator_radius_m(),
                actuator_angles_rad: g.actuator_angles_rad(),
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
    let rec = ConfigJson {
        rcs_source: cfg.source.display().to_string(),
        arm_source: cfg.arm_source.display().to_string(),
        rcs_toml: &cfg.source_text,
        arm_toml: &cfg.arm.source_text,
        arm: ArmLimits {
            name: &cfg.arm.name,
            supply_pressure_kpa: cfg.arm.supply_pressure_kpa,
            sections,
        },
        loop_rate_hz: cfg.loop_.rate_hz,
        plant: plant_description,
    };
    serde_json::to_vec(&rec).unwrap_or_default()
}

const COMMAND_SCHEMA: &str = r#"{"type":"object","description":"An accepted operator command","properties":{
"received_mono_ns":{"type":"integer"},"from":{"type":"string"},"sequence":{"type":"integer"},
"sent_at_us":{"type":"integer"},"mode":{"type":"string"},"stick_x":{"type":"number"},"stick_y":{"type":"number"},
"active_sections":{"type":"integer"},"tuned_sections":{"type":"integer"},"wrapping_sections":{"type":"integer"},
"direct_section":{"type":"integer"},"alpha":{"type":"number"},"max_curvature_rate_per_m_s":{"type":"number"},
"max_length_rate_m_s":{"type":"number"},"enable":{"type":"boolean"},"estop":{"type":"boolean"},"rearm":{"type":"boolean"}}}"#;
const REJECT_SCHEMA: &str = r#"{"type":"object","description":"A rejected datagram","properties":{
"reason":{"type":"string"},"excess_delay_us":{"type":["integer","null"]},"from":{"type":"string"},"len":{"type":"integer"},"total":{"type":"integer"}}}"#;
const STATE_SCHEMA: &str = r#"{"type":"object","description":"An RCS state change","properties":{
"from":{"type":"string"},"to":{"type":"string"},"fault":{"type":"string"},"cause":{"type":"string"},"earlier_fault":{"type":"string"},"tick":{"type":"integer"}}}"#;
const ARM_SCHEMA: &str = r#"{"type":"object","description":"Per-tick arm state; shapes are [length_m, signed_curvature_per_m] per section, actuator arrays 3 per section base first","properties":{
"tick":{"type":"integer"},"state":{"type":"string"},
"setpoint":{"type":"array","items":{"type":"array","items":{"type":"number"}}},
"measured":{"type":"array","items":{"type":"array","items":{"type":"number"}}},
"length_setpoints_m":{"type":"array","items":{"type":"number"}},"lengths_m":{"type":"array","items":{"type":"number"}},
"pressures_kpa":{"type":"array","items":{"type":"number"}},"valve_commands":{"type":"array","items":{"type":"number"}},
"wake_latency_us":{"type":"integer"},"period_us":{"type":"integer"},"dt_us":{"type":"integer"},"missed":{"type":"integer"},
"tick_mono_ns":{"type":"integer"},"valves_written_mono_ns":{"type":"integer"},"command_sequence":{"type":"integer","description":"the command applied this tick, 0 if none"}}}"#;
const TIMING_SCHEMA: &str = r#"{"type":"object","description":"Loop statistics (us) of a window, the whole run, or the start-up baseline","properties":{
"kind":{"type":"string"},"stats":{"type":"object"},"log_dropped":{"type":"integer"},"rejected":{"type":"integer"},
"delayed":{"type":"integer"},"valve_write_failures":{"type":"integer"},"sensor_read_failures":{"type":"integer"},
"bus":{"type":"object","description":"plant bus totals: rx_frames, tx_frames, timeouts, errors"},
"nodes":{"type":"array","items":{"type":"object","description":"per bus node: node, rx_frames, tx_frames, timeouts, errors"}}}}"#;
