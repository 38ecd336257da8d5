//! The OCU's MCAP run log (via the shared `runlog` crate): raw input events, the operator
//! state, every command sent, the telemetry received, and link events.
//!
//! Topics (all JSON with a JSON schema):
//! - [`TOPIC_RUN`]: once, at start: the configuration text the run used, whether a script
//!   drove it, the start time and the clock's `CLOCK_MONOTONIC` origin ([`RunRec`]),
//! - [`TOPIC_INPUT`]: every [`InputEvent`] as it arrived (before mapping), with the time it
//!   was applied (`at_us`) and the time it happened (`event_us`: a script event's due time,
//!   else the time it was read) ([`InputRec`]),
//! - [`TOPIC_OPERATOR`]: the [`OperatorState`] after each event (and every few ticks),
//! - [`TOPIC_COMMAND`]: every command sent (session, sequence, all fields, and why it was
//!   sent: `first`, `change` or `heartbeat`),
//! - [`TOPIC_TELEMETRY`]: every authentic telemetry datagram received,
//! - [`TOPIC_LINK`]: Welcome (with its time), rejects, and the link statistics.
//!
//! Times named `_us` are the OCU's monotonic clock ([`crate::time::MonoTime`], µs since its
//! origin); `RunRec::mono_origin_ns` places that origin on the host's `CLOCK_MONOTONIC`,
//! which the RCS's `_mono_ns` times use, so the two logs join on one machine. Everything
//! `ocu replay` needs is here: the configuration, the events with their times, the Welcomes
//! (they set the section count) and the commands to compare with.

use std::path::{Path, PathBuf};

use link::{Command, Telemetry};
use runlog::{ChannelId, LogSender, Record, RunLog, RunLogBuilder, RunLogError};
use serde::{Deserialize, Serialize};

use crate::input::InputEvent;
use crate::link_client::LinkStats;
use crate::modes::mode_name;
use crate::operator::OperatorState;
use crate::pacer::SendReason;

/// The run's configuration and clock origin (once).
pub const TOPIC_RUN: &str = "/ocu/run";
/// Raw input events.
pub const TOPIC_INPUT: &str = "/ocu/input";
/// Operator state.
pub const TOPIC_OPERATOR: &str = "/ocu/operator";
/// Commands sent.
pub const TOPIC_COMMAND: &str = "/ocu/command";
/// Telemetry received.
pub const TOPIC_TELEMETRY: &str = "/ocu/telemetry";
/// Link events and statistics.
pub const TOPIC_LINK: &str = "/ocu/link";

/// Every topic the OCU writes.
pub const TOPICS: [&str; 6] = [
    TOPIC_RUN,
    TOPIC_INPUT,
    TOPIC_OPERATOR,
    TOPIC_COMMAND,
    TOPIC_TELEMETRY,
    TOPIC_LINK,
];

/// A link event worth logging.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "snake_case", tag = "event")]
pub enum LinkLogEvent {
    /// Welcomed by the RCS.
    Welcomed {
        /// The RCS's section count.
        section_count: u8,
        /// When (OCU monotonic clock, µs).
        at_us: u64,
    },
    /// A datagram was rejected.
    Rejected {
        /// The reason's name.
        reason: &'static str,
    },
    /// The OCU started a new session by itself.
    NewSession {
        /// Why.
        reason: crate::link_client::NewSessionReason,
    },
    /// Periodic statistics.
    Stats {
        /// The statistics (boxed: they are large).
        stats: Box<LinkStats>,
    },
}

/// How the run was set up (the first record of a log).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRec {
    /// The configuration file's path as given (or `<built-in …>`).
    pub config_path: String,
    /// The configuration text the run parsed (`OcuConfig::source_text`).
    pub config_toml: String,
    /// A script drove the run (the inactivity rule is then off).
    pub script: bool,
    /// The operator state's start time (OCU monotonic clock, µs).
    pub start_us: u64,
    /// Sections assumed until the first Welcome.
    pub sections: u8,
    /// The OCU clock's origin on the host's `CLOCK_MONOTONIC`, ns (`None`: not known).
    pub mono_origin_ns: Option<u64>,
}

/// An input event and its times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputRec {
    /// When the operator state took it (OCU monotonic clock, µs).
    pub at_us: u64,
    /// When it happened, as far as the OCU knows: a script event's due time, else the time
    /// its source was read (µs).
    pub event_us: u64,
    /// The event.
    #[serde(flatten)]
    pub event: InputEvent,
}

/// One OCU log record (encoded to JSON in the writer thread).
#[derive(Debug, Clone)]
pub enum OcuRecord {
    /// How the run was set up.
    Run(Box<RunRec>),
    /// An input event.
    Input(InputRec),
    /// The operator state.
    Operator(OperatorState),
    /// A command as sent, and why.
    Command(Command, SendReason),
    /// Telemetry as received (boxed: it is large).
    Telemetry(Box<Telemetry>),
    /// A link event.
    Link(LinkLogEvent),
}

fn hex16(b: &[u8; 16]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// A command as logged on [`TOPIC_COMMAND`] (what `ocu replay` reads back).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandView {
    /// Session id, hex.
    pub session: String,
    /// Sequence.
    pub sequence: u64,
    /// Send time (OCU monotonic clock, µs).
    pub sent_at_us: u64,
    /// Why it was sent (absent in logs older than send-on-change).
    #[serde(default)]
    pub reason: Option<SendReason>,
    /// Mode name.
    pub mode: String,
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
    /// Requested curvature rate, 1/(m·s).
    pub max_curvature_rate_per_m_s: f32,
    /// Requested length rate, m/s.
    pub max_length_rate_m_s: f32,
    /// Enable flag.
    pub enable: bool,
    /// E-stop flag.
    pub estop: bool,
    /// Re-arm flag.
    pub rearm: bool,
    /// Sweep-right flag (absent in older logs).
    #[serde(default)]
    pub sweep_right: bool,
}

impl CommandView {
    /// The view of `c`, sent for `reason`.
    #[must_use]
    pub fn of(c: &Command, reason: Option<SendReason>) -> Self {
        Self {
            session: hex16(&c.session.0),
            sequence: c.sequence,
            sent_at_us: c.sent_at_us,
            reason,
            mode: mode_name(c.mode).to_string(),
            stick_x: c.stick_x,
            stick_y: c.stick_y,
            active_sections: c.active_sections,
            tuned_sections: c.tuned_sections,
            wrapping_sections: c.wrapping_sections,
            direct_section: c.direct_section,
            alpha: c.alpha,
            max_curvature_rate_per_m_s: c.max_curvature_rate_per_m_s,
            max_length_rate_m_s: c.max_length_rate_m_s,
            enable: c.flags.enable,
            estop: c.flags.estop,
            rearm: c.flags.rearm,
            sweep_right: c.flags.sweep_right,
        }
    }
}

#[derive(Serialize)]
struct SectionView {
    length_m: f32,
    signed_curvature_per_m: f32,
    actuator_lengths_m: [f32; 3],
    pressures_kpa: [f32; 3],
    valve_commands: [f32; 3],
}

#[derive(Serialize)]
struct TelemetryView<'a> {
    sequence: u64,
    rcs_time_us: u64,
    last_applied_command: u64,
    echo_sent_at_us: u64,
    state: String,
    fault: String,
    mode: &'a str,
    active_sections: u32,
    tuned_sections: u32,
    wrapping_sections: u32,
    direct_section: u8,
    alpha: f32,
    max_curvature_rate_per_m_s: f32,
    max_length_rate_m_s: f32,
    period_p50_us: u32,
    period_p99_us: u32,
    period_max_us: u32,
    overruns: u32,
    wake_latency_p99_us: u32,
    rejected: u32,
    commands_late: bool,
    delayed: u32,
    last_excess_delay_us: u32,
    valve_write_failures: u32,
    sensor_read_failures: u32,
    bus_rx_frames: u32,
    bus_tx_frames: u32,
    bus_timeouts: u32,
    bus_errors: u32,
    sweep_right: bool,
    reject_counts: Vec<(&'static str, u32)>,
    tip_m: [f32; 3],
    sections: Vec<SectionView>,
}

impl Record for OcuRecord {
    fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        match self {
            OcuRecord::Run(r) => serde_json::to_writer(out, r),
            OcuRecord::Input(e) => serde_json::to_writer(out, e),
            OcuRecord::Operator(s) => serde_json::to_writer(out, s),
            OcuRecord::Link(l) => serde_json::to_writer(out, l),
            OcuRecord::Command(c, reason) => {
                serde_json::to_writer(out, &CommandView::of(c, Some(*reason)))
            }
            OcuRecord::Telemetry(t) => serde_json::to_writer(
                out,
                &TelemetryView {
                    sequence: t.sequence,
                    rcs_time_us: t.rcs_time_us,
                    last_applied_command: t.last_applied_command,
                    echo_sent_at_us: t.echo_sent_at_us,
                    state: format!("{:?}", t.state),
                    fault: format!("{:?}", t.fault),
                    mode: mode_name(t.mode),
                    active_sections: t.active_sections,
                    tuned_sections: t.tuned_sections,
                    wrapping_sections: t.wrapping_sections,
                    direct_section: t.direct_section,
                    alpha: t.alpha,
                    max_curvature_rate_per_m_s: t.max_curvature_rate_per_m_s,
                    max_length_rate_m_s: t.max_length_rate_m_s,
                    period_p50_us: t.loop_stats.period_p50_us,
                    period_p99_us: t.loop_stats.period_p99_us,
                    period_max_us: t.loop_stats.period_max_us,
                    overruns: t.loop_stats.overruns,
                    wake_latency_p99_us: t.loop_stats.wake_latency_p99_us,
                    rejected: t.rejected,
                    commands_late: t.link_status.commands_late,
                    delayed: t.link_status.delayed,
                    last_excess_delay_us: t.link_status.last_excess_delay_us,
                    valve_write_failures: t.plant_io.valve_write_failures,
                    sensor_read_failures: t.plant_io.sensor_read_failures,
                    bus_rx_frames: t.plant_io.bus_rx_frames,
                    bus_tx_frames: t.plant_io.bus_tx_frames,
                    bus_timeouts: t.plant_io.bus_timeouts,
                    bus_errors: t.plant_io.bus_errors,
                    sweep_right: t.sweep_right,
                    reject_counts: link::RejectReason::ALL
                        .iter()
                        .map(|r| (r.name(), t.reject_counts[r.index()]))
                        .filter(|(_, n)| *n > 0)
                        .collect(),
                    tip_m: t.tip_m,
                    sections: t
                        .active_section_slice()
                        .iter()
                        .map(|s| SectionView {
                            length_m: s.length_m,
                            signed_curvature_per_m: s.signed_curvature_per_m,
                            actuator_lengths_m: s.actuator_lengths_m,
                            pressures_kpa: s.pressures_kpa,
                            valve_commands: s.valve_commands,
                        })
                        .collect(),
                },
            ),
        }
    }
}

const OBJECT_SCHEMA: &str = r#"{"type":"object"}"#;

/// The OCU's open run log and its channel handles.
#[derive(Debug)]
pub struct OcuLog {
    log: RunLog<OcuRecord>,
    tx: LogSender<OcuRecord>,
    run: ChannelId,
    input: ChannelId,
    operator: ChannelId,
    command: ChannelId,
    telemetry: ChannelId,
    link: ChannelId,
}

impl OcuLog {
    /// Create `<folder>/ocu-<UTC>.mcap` and start the writer thread.
    pub fn create(folder: &Path) -> Result<Self, RunLogError> {
        let mut b = RunLogBuilder::<OcuRecord>::create(folder, "ocu")?;
        let run = b.register_json(TOPIC_RUN, "octarm.ocu.Run", OBJECT_SCHEMA)?;
        let input = b.register_json(TOPIC_INPUT, "octarm.ocu.InputEvent", OBJECT_SCHEMA)?;
        let operator =
            b.register_json(TOPIC_OPERATOR, "octarm.ocu.OperatorState", OBJECT_SCHEMA)?;
        let command = b.register_json(TOPIC_COMMAND, "octarm.link.Command", OBJECT_SCHEMA)?;
        let telemetry = b.register_json(TOPIC_TELEMETRY, "octarm.link.Telemetry", OBJECT_SCHEMA)?;
        let link = b.register_json(TOPIC_LINK, "octarm.ocu.LinkEvent", OBJECT_SCHEMA)?;
        let log = b.start()?;
        let tx = log.sender();
        Ok(Self {
            log,
            tx,
            run,
            input,
            operator,
            command,
            telemetry,
            link,
        })
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> PathBuf {
        self.log.path().to_path_buf()
    }

    /// Log one record (never blocks; overflow is counted by runlog).
    pub fn record(&self, rec: OcuRecord) {
        let ch = match &rec {
            OcuRecord::Run(_) => self.run,
            OcuRecord::Input(_) => self.input,
            OcuRecord::Operator(_) => self.operator,
            OcuRecord::Command(..) => self.command,
            OcuRecord::Telemetry(_) => self.telemetry,
            OcuRecord::Link(_) => self.link,
        };
        self.tx.send(ch, runlog::unix_time_ns(), rec);
    }

    /// Messages dropped so far (queue full).
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.log.dropped()
    }

    /// Write the summary and footer.
    pub fn finish(self) -> Result<runlog::LogStats, RunLogError> {
        drop(self.tx);
        self.log.finish()
    }
}
