//! What the RCS writes to its MCAP run log: one `Copy` record type ([`LogRecord`]) sent
//! by value from the tick (no allocation there) and turned into JSON by the runlog
//! writer thread. Foxglove's `FrameTransforms` and `SceneUpdate` are computed from the
//! measured shape in the writer thread too (forward kinematics there, not in the tick).
//!
//! | topic | record | rate |
//! |---|---|---|
//! | `/rcs/command` | accepted command (all fields + receive time) | each accepted |
//! | `/rcs/reject` | rejected datagram: reason, source, length | each rejected |
//! | `/rcs/state` | state change with fault reason | each change |
//! | `/rcs/arm` | per-tick arm state: setpoint and measured shape, length setpoints, sensed lengths and pressures, valve commands, tick timing | every tick |
//! | `/rcs/timing` | loop statistics window (and the start-up baseline) | each status interval |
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
    /// Tick number.
    pub tick: u64,
}

/// Per-tick arm state.
#[derive(Debug, Clone, Copy)]
pub struct ArmRec {
    /// Tick number.
    pub tick: u64,
    /// State name.
    pub state: &'static str,
    /// Sections.
    pub sections: u8,
    /// Setpoint shape: `[length_m, signed_curvature_per_m]` per section.
    pub setpoint: [[f32; 2]; 16],
    /// Measured shape.
    pub measured: [[f32; 2]; 16],
    /// Actuator length setpoints (m).
    pub length_setpoints_m: [f32; MAX_ACTUATORS],
    /// Sensed actuator lengths (m).
    pub lengths_m: [f32; MAX_ACTUATORS],
    /// Sensed pressures (kPa).
    pub pressures_kpa: [f32; MAX_ACTUATORS],
    /// Valve commands (0..1).
    pub valve_commands: [f32; MAX_ACTUATORS],
    /// Wake latency (µs).
    pub wake_latency_us: u32,
    /// Period (µs).
    pub period_us: u32,
    /// dt handed to the synergy (µs).
    pub dt_us: u32,
    /// Deadlines skipped before this tick.
    pub missed: u32,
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
    /// Rejected datagrams so far.
    pub rejected: u32,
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

fn ser_addr<S: serde::Serializer>(a: &SocketAddr, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(a)
}

#[derive(Serialize)]
struct ArmJson<'a> {
    tick: u64,
    state: &'static str,
    setpoint: &'a [[f32; 2]],
    measured: &'a [[f32; 2]],
    length_setpoints_m: &'a [f32],
    lengths_m: &'a [f32],
    pressures_kpa: &'a [f32],
    valve_commands: &'a [f32],
    wake_latency_us: u32,
    period_us: u32,
    dt_us: u32,
    missed: u32,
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
                    },
                )
            }
            Self::Frames(r) => r.frames().write_json(out),
            Self::Scene(r) => r.scene().write_json(out),
        }
    }
}

/// Topic, schema name and JSON schema of every RCS channel, in registration order.
pub const CHANNELS: [(&str, &str, &str); 7] = [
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
];

const COMMAND_SCHEMA: &str = r#"{"type":"object","description":"An accepted operator command","properties":{
"received_mono_ns":{"type":"integer"},"from":{"type":"string"},"sequence":{"type":"integer"},
"sent_at_us":{"type":"integer"},"mode":{"type":"string"},"stick_x":{"type":"number"},"stick_y":{"type":"number"},
"active_sections":{"type":"integer"},"tuned_sections":{"type":"integer"},"wrapping_sections":{"type":"integer"},
"direct_section":{"type":"integer"},"alpha":{"type":"number"},"max_curvature_rate_per_m_s":{"type":"number"},
"max_length_rate_m_s":{"type":"number"},"enable":{"type":"boolean"},"estop":{"type":"boolean"},"rearm":{"type":"boolean"}}}"#;
const REJECT_SCHEMA: &str = r#"{"type":"object","description":"A rejected datagram","properties":{
"reason":{"type":"string"},"excess_delay_us":{"type":["integer","null"]},"from":{"type":"string"},"len":{"type":"integer"},"total":{"type":"integer"}}}"#;
const STATE_SCHEMA: &str = r#"{"type":"object","description":"An RCS state change","properties":{
"from":{"type":"string"},"to":{"type":"string"},"fault":{"type":"string"},"tick":{"type":"integer"}}}"#;
const ARM_SCHEMA: &str = r#"{"type":"object","description":"Per-tick arm state; shapes are [length_m, signed_curvature_per_m] per section, actuator arrays 3 per section base first","properties":{
"tick":{"type":"integer"},"state":{"type":"string"},
"setpoint":{"type":"array","items":{"type":"array","items":{"type":"number"}}},
"measured":{"type":"array","items":{"type":"array","items":{"type":"number"}}},
"length_setpoints_m":{"type":"array","items":{"type":"number"}},"lengths_m":{"type":"array","items":{"type":"number"}},
"pressures_kpa":{"type":"array","items":{"type":"number"}},"valve_commands":{"type":"array","items":{"type":"number"}},
"wake_latency_us":{"type":"integer"},"period_us":{"type":"integer"},"dt_us":{"type":"integer"},"missed":{"type":"integer"}}}"#;
const TIMING_SCHEMA: &str = r#"{"type":"object","description":"Loop statistics (us) of a window, the whole run, or the start-up baseline","properties":{
"kind":{"type":"string"},"stats":{"type":"object"},"log_dropped":{"type":"integer"},"rejected":{"type":"integer"}}}"#;
