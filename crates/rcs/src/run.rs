//! The RCS process: set-up ([`prepare`]: plant, key, socket, log), the start-up banner,
//! and the fixed-rate loop thread ([`Prepared::spawn`], [`run_loop`]).
//!
//! One tick of the loop: sleep until the absolute deadline → measure (wake latency,
//! period, skipped deadlines) → drain the socket to the newest authentic command →
//! [`Core::tick`] (state machine, synergy, clamp, lengths, controller, plant) →
//! telemetry at its lower rate → log records by value into the runlog queue (never
//! blocking; overflow counted) → status line every `loop.status_interval_s`.
//! Nothing in the tick allocates or does blocking I/O (the socket is non-blocking, the log
//! is a bounded queue to a writer thread, and the status line is only formatted once
//! per interval).
//!
//! Before the loop, a bare sleep-until loop runs for `loop.baseline_s` at the same rate,
//! on the same thread with the same scheduling, to measure what the machine gives: its
//! wake latency is reported beside the loop's own.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use link::{FaultReason, RcsState, SectionTelemetry, Telemetry};
use octarm_kin::forward;
use runlog::{ChannelId, LogSender, LogStats, RunLog, RunLogBuilder, RunLogError};

use crate::config::{PlantConfig, RcsConfig};
use crate::core::{Core, CoreError};
use crate::logrec::{
    self, ArmRec, CommandRec, LogRecord, RejectRec, SceneRec, StateRec, TimingRec,
};
use crate::net::{DelayGate, KeyInfo, Net, NetError, RejectKind, load_key};
use crate::plant::Plant;
use crate::plant::emulated::EmulatedPlant;
use crate::rt::{self, RealtimeOutcome};
use crate::state::{Fault, State};
use crate::timing::{
    Clock, LoopStats, MonotonicClock, Scheduler, StatsSnapshot, Timestamp, measure_baseline,
};

/// Why the RCS could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// A plant that this build does not have.
    #[error(
        "plant.kind = \"{0}\" is not built for this platform (SocketCAN needs Linux); use plant.kind = \"emulated\""
    )]
    PlantNotBuilt(&'static str),
    /// The CAN interface could not be opened.
    #[error(
        "CAN interface {interface}: {source} (bring it up first: `ip link set can0 up type can bitrate 1000000`, or for the emulator `ip link add vcan0 type vcan && ip link set vcan0 up`; README: \"Wiring a real arm\")"
    )]
    CanOpen {
        /// The interface.
        interface: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The CAN bus start-up (identity check, configuration, start) failed.
    #[error("CAN start-up on {interface}: {error}")]
    CanStartup {
        /// The interface.
        interface: String,
        /// What failed, in words.
        error: crate::plant::can::StartupError,
    },
    /// Link set-up failed.
    #[error(transparent)]
    Net(#[from] NetError),
    /// The run log could not be created or finished.
    #[error("run log: {0}")]
    Log(#[from] RunLogError),
    /// Plant and arm do not match.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// The loop thread could not be started or panicked.
    #[error("control loop thread: {0}")]
    Thread(String),
}

/// The plant the configuration selects.
pub fn plant_from_config(cfg: &RcsConfig) -> Result<Box<dyn Plant + Send>, RunError> {
    match cfg.plant {
        PlantConfig::Emulated(e) => Ok(Box::new(EmulatedPlant::new(&cfg.arm, e))),
        #[cfg(target_os = "linux")]
        PlantConfig::SocketCan(c) => {
            use crate::plant::can::{CanOpenPlant, linux};
            let interface = c.interface.to_string();
            let bus = linux::open(&interface).map_err(|source| RunError::CanOpen {
                interface: interface.clone(),
                source,
            })?;
            let mut plant = CanOpenPlant::new(bus, linux::classify, c);
            plant
                .start_up(&MonotonicClock, cfg.loop_.period_ns())
                .map_err(|error| RunError::CanStartup { interface, error })?;
            Ok(Box::new(plant))
        }
        #[cfg(not(target_os = "linux"))]
        PlantConfig::SocketCan(_) => Err(RunError::PlantNotBuilt("socketcan")),
    }
}

/// Run-time options that are not configuration.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Stop by itself after this long (None = until stopped).
    pub duration: Option<Duration>,
}

/// Everything set up, not yet running.
#[derive(Debug)]
pub struct Prepared<P> {
    cfg: RcsConfig,
    core: Core<P>,
    net: Net,
    key: KeyInfo,
    local_addr: SocketAddr,
    log: Option<(RunLog<LogRecord>, [ChannelId; 7])>,
    plant_description: String,
}

/// Sets up the plant, the key, the socket and the run log (in this order; nothing is
/// sent to the plant before the loop runs).
pub fn prepare<P: Plant>(cfg: RcsConfig, plant: P) -> Result<Prepared<P>, RunError> {
    let plant_description = plant.describe();
    let core = Core::new(&cfg, plant)?;
    let (key, key_info) = load_key(cfg.link.key_file.as_deref(), cfg.link.create_key_if_missing)?;
    let n = u8::try_from(cfg.arm.section_count()).unwrap_or(u8::MAX);
    let net = Net::bind(
        cfg.link.bind,
        &key,
        n,
        DelayGate::from_config(&cfg.watchdog),
    )?;
    let local_addr = net.local_addr().unwrap_or(cfg.link.bind);
    let log = if cfg.log.enabled {
        let mut b = RunLogBuilder::<LogRecord>::create(&cfg.log.dir, "rcs")?
            .capacity(cfg.log.channel_capacity);
        let mut ids = [None; 7];
        for (i, (topic, schema, text)) in logrec::CHANNELS.iter().enumerate() {
            ids[i] = Some(b.register_json(topic, schema, text)?);
        }
        let ids = ids.map(|x| x.unwrap_or_else(|| unreachable!("every channel registered above")));
        Some((b.start()?, ids))
    } else {
        None
    };
    Ok(Prepared {
        cfg,
        core,
        net,
        key: key_info,
        local_addr,
        log,
        plant_description,
    })
}

impl<P: Plant> Prepared<P> {
    /// The bound UDP address.
    #[must_use]
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The key file.
    #[must_use]
    pub fn key(&self) -> &KeyInfo {
        &self.key
    }

    /// The log file, if logging.
    #[must_use]
    pub fn log_path(&self) -> Option<PathBuf> {
        self.log.as_ref().map(|(l, _)| l.path().to_path_buf())
    }

    /// The start-up banner (several lines).
    #[must_use]
    pub fn banner(&self) -> String {
        let c = &self.cfg;
        let sections: Vec<String> = c
            .arm
            .sections
            .iter()
            .map(|s| {
                let r = s.geometry.length_limits();
                format!("{} {:.3}-{:.3} m", s.name, r.min_m, r.max_m)
            })
            .collect();
        let key = if self.key.created {
            format!(
                "{} (NEW: created now, owner-only 0600; the OCU on this machine finds it there — copy it to an OCU elsewhere)",
                self.key.path.display()
            )
        } else {
            self.key.path.display().to_string()
        };
        let log = self
            .log_path()
            .map_or_else(|| "off".to_string(), |p| p.display().to_string());
        format!(
            "octarm RCS {}\n  config   {} (arm: {})\n  arm      {}: {} sections, {} valves [{}]\n  plant    {}\n  loop     {} Hz, watchdog stale {} ms / lost {} ms / late command {} ms, e-stop {:?}\n  link     udp://{} (telemetry {} Hz)\n  key      {}\n  log      {}",
            env!("CARGO_PKG_VERSION"),
            c.source.display(),
            c.arm_source.display(),
            c.arm.name,
            c.arm.section_count(),
            c.arm.actuator_count(),
            sections.join(", "),
            self.plant_description,
            c.loop_.rate_hz,
            c.watchdog.stale_ms,
            c.watchdog.lost_ms,
            c.watchdog.max_command_delay_ms,
            c.safety.estop_action,
            self.local_addr,
            c.link.telemetry_rate_hz,
            key,
            log,
        )
    }
}

impl<P: Plant + Send + 'static> Prepared<P> {
    /// Starts the loop thread (`rcs-loop`) with the real clock. It runs until `stop` is
    /// set or `opts.duration` passes, then vents, finishes the log and returns a summary.
    pub fn spawn(self, stop: Arc<AtomicBool>, opts: RunOptions) -> Result<RcsHandle, RunError> {
        let local_addr = self.local_addr;
        let log_path = self.log_path();
        let key = self.key.clone();
        let stop2 = Arc::clone(&stop);
        let (tx, rx) = std::sync::mpsc::sync_channel(64);
        let thread = std::thread::Builder::new()
            .name("rcs-loop".into())
            .spawn(move || {
                run_loop(self, &MonotonicClock, &stop2, &opts, |e| {
                    // Never blocks: a full queue drops the line (the log has it all).
                    let _ = tx.try_send(e);
                })
            })
            .map_err(|e| RunError::Thread(e.to_string()))?;
        Ok(RcsHandle {
            events: rx,
            local_addr,
            log_path,
            key,
            stop,
            thread,
        })
    }
}

/// A running RCS.
#[derive(Debug)]
pub struct RcsHandle {
    /// Bound UDP address.
    pub local_addr: SocketAddr,
    /// Log file.
    pub log_path: Option<PathBuf>,
    /// Key file.
    pub key: KeyInfo,
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Result<RunSummary, RunError>>,
    events: std::sync::mpsc::Receiver<Event>,
}

impl RcsHandle {
    /// Asks the loop to stop.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Waits for the loop to end.
    ///
    /// Status lines and state changes are printed here (via tracing, on this thread):
    /// the loop thread never does terminal I/O.
    pub fn join(self) -> Result<RunSummary, RunError> {
        while !self.thread.is_finished() {
            if let Ok(e) = self.events.recv_timeout(Duration::from_millis(100)) {
                e.trace();
            }
        }
        while let Ok(e) = self.events.try_recv() {
            e.trace();
        }
        self.thread
            .join()
            .map_err(|_| RunError::Thread("panicked".into()))?
    }

    /// Stops and waits.
    pub fn stop_and_join(self) -> Result<RunSummary, RunError> {
        self.stop();
        self.join()
    }
}

/// Something the operator should see, sent by value from the loop thread to the thread
/// that prints (see [`RcsHandle::join`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A session was offered to an OCU.
    Offered(SocketAddr),
    /// The state changed.
    StateChanged {
        /// Before.
        from: State,
        /// After.
        to: State,
        /// The fault after.
        fault: Fault,
    },
    /// The periodic status line.
    Status {
        /// State.
        state: State,
        /// The window's figures.
        window: StatsSnapshot,
        /// Baseline wake latency p99 (µs).
        baseline_wake_p99_us: Option<u64>,
        /// Rejected datagrams so far (all reasons, delayed included).
        rejected: u32,
        /// Authentic commands dropped as delayed so far.
        delayed: u32,
        /// Log records dropped so far.
        log_dropped: u64,
    },
}

impl Event {
    /// Prints the event via tracing.
    pub fn trace(&self) {
        match *self {
            Self::Offered(to) => tracing::info!("session offered to {to}"),
            Self::StateChanged {
                from,
                to: State::Fault,
                fault,
            } => {
                tracing::warn!(
                    "state {} -> fault ({})",
                    state_name(from),
                    fault_name(fault)
                );
            }
            Self::StateChanged { from, to, .. } => {
                tracing::info!("state {} -> {}", state_name(from), state_name(to))
            }
            Self::Status {
                state,
                window: w,
                baseline_wake_p99_us,
                rejected,
                delayed,
                log_dropped,
            } => tracing::info!(
                "status: {} | {:.1} Hz, period p50/p99/max {}/{}/{} us, wake p99 {} us (bare-loop baseline {}), work p99 {} us, overruns {} | rejects {} (delayed {}) | log dropped {}",
                state_name(state),
                w.rate_hz,
                w.period_p50_us,
                w.period_p99_us,
                w.period_max_us,
                w.wake_p99_us,
                baseline_wake_p99_us.map_or_else(|| "-".to_string(), |b| format!("{b} us")),
                w.work_p99_us,
                w.overruns,
                rejected,
                delayed,
                log_dropped
            ),
        }
    }
}

/// What a run achieved.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Whole-run loop statistics.
    pub stats: StatsSnapshot,
    /// The bare sleep-until baseline (wake latency figures), if measured.
    pub baseline: Option<StatsSnapshot>,
    /// Rejected datagrams by reason name (non-zero only).
    pub rejects: Vec<(&'static str, u32)>,
    /// Rejected datagrams in total.
    pub rejected_total: u32,
    /// Commands accepted.
    pub accepted: u64,
    /// Final state.
    pub final_state: State,
    /// Final fault.
    pub final_fault: Fault,
    /// Real-time settings applied.
    pub realtime: RealtimeOutcome,
    /// Log counters after finishing (None when logging is off).
    pub log: Option<LogStats>,
    /// Log file.
    pub log_path: Option<PathBuf>,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.stats;
        write!(
            f,
            "{} ticks at {:.1} Hz; period p50 {} us, p99 {} us, max {} us; overruns {}; wake latency p50 {} us, p99 {} us, max {} us; work p99 {} us, max {} us",
            s.ticks,
            s.rate_hz,
            s.period_p50_us,
            s.period_p99_us,
            s.period_max_us,
            s.overruns,
            s.wake_p50_us,
            s.wake_p99_us,
            s.wake_max_us,
            s.work_p99_us,
            s.work_max_us
        )?;
        if let Some(b) = &self.baseline {
            write!(
                f,
                "; bare-loop baseline wake latency p50 {} us, p99 {} us, max {} us",
                b.wake_p50_us, b.wake_p99_us, b.wake_max_us
            )?;
        }
        write!(
            f,
            "; accepted {} commands, rejected {}",
            self.accepted, self.rejected_total
        )?;
        if let Some(l) = &self.log {
            write!(f, "; log {} records, {} dropped", l.written, l.dropped)?;
        }
        Ok(())
    }
}

/// Wire state of a [`State`].
#[must_use]
pub fn wire_state(s: State) -> RcsState {
    match s {
        State::Idle => RcsState::Idle,
        State::Armed => RcsState::Armed,
        State::Moving => RcsState::Moving,
        State::Holding => RcsState::Holding,
        State::Fault => RcsState::Fault,
    }
}

/// Wire fault of a [`Fault`].
#[must_use]
pub fn wire_fault(f: Fault) -> FaultReason {
    match f {
        Fault::None => FaultReason::None,
        Fault::LinkLost => FaultReason::LinkLost,
        Fault::Plant(_) => FaultReason::PlantFault,
        Fault::EStop => FaultReason::EStop,
    }
}

fn state_name(s: State) -> &'static str {
    match s {
        State::Idle => "idle",
        State::Armed => "armed",
        State::Moving => "moving",
        State::Holding => "holding",
        State::Fault => "fault",
    }
}

fn fault_name(f: Fault) -> &'static str {
    match f {
        Fault::None => "none",
        Fault::LinkLost => "link-lost",
        Fault::Plant(_) => "plant-fault",
        Fault::EStop => "e-stop",
    }
}

fn sat_u32(v: u64) -> u32 {
    u32::try_from(v).unwrap_or(u32::MAX)
}

/// Fills the telemetry message from the core's state (no allocation).
pub fn fill_telemetry<P: Plant>(
    t: &mut Telemetry,
    core: &Core<P>,
    now_us: u64,
    stats: &StatsSnapshot,
    rejected: u32,
) {
    t.rcs_time_us = now_us;
    t.state = wire_state(core.state());
    t.fault = wire_fault(core.fault());
    if let Some(c) = core.command() {
        t.last_applied_command = c.sequence;
        t.echo_sent_at_us = c.sent_at_us;
        t.mode = c.mode;
    }
    let input = core.input();
    t.active_sections = input.active.bits();
    t.tuned_sections = input.tuned.bits();
    t.wrapping_sections = input.wrapping.bits();
    t.direct_section = input.direct_section;
    t.alpha = input.alpha as f32;
    t.max_curvature_rate_per_m_s = input.speeds.curvature_rate_per_m_s as f32;
    t.max_length_rate_m_s = input.speeds.length_rate_m_s as f32;
    t.loop_stats = link::LoopStats {
        period_p50_us: sat_u32(stats.period_p50_us),
        period_p99_us: sat_u32(stats.period_p99_us),
        period_max_us: sat_u32(stats.period_max_us),
        overruns: sat_u32(stats.overruns),
        wake_latency_p99_us: sat_u32(stats.wake_p99_us),
    };
    t.rejected = rejected;
    let measured = core.measured();
    let tip = forward::tip_pose(measured)
        .map(|p| p.translation.vector)
        .ok();
    t.tip_m = tip.map_or([f32::NAN; 3], |v| [v[0] as f32, v[1] as f32, v[2] as f32]);
    let n = measured.len().min(link::MAX_SECTIONS);
    t.section_count = n as u8;
    let (r, v) = (core.readings(), core.valves());
    for (i, s) in t.sections.iter_mut().take(n).enumerate() {
        let a = |j: usize| 3 * i + j;
        *s = SectionTelemetry {
            length_m: measured[i].length_m as f32,
            signed_curvature_per_m: measured[i].signed_curvature_per_m as f32,
            actuator_lengths_m: [0, 1, 2].map(|j| r[a(j)].length_m as f32),
            pressures_kpa: [0, 1, 2].map(|j| r[a(j)].pressure_kpa as f32),
            valve_commands: [0, 1, 2].map(|j| v[a(j)] as f32),
        };
    }
}

fn arm_record<P: Plant>(core: &Core<P>, tick: u64, t: &crate::timing::TickTiming) -> ArmRec {
    let mut rec = ArmRec {
        tick,
        state: state_name(core.state()),
        sections: core.measured().len() as u8,
        setpoint: [[0.0; 2]; 16],
        measured: [[0.0; 2]; 16],
        length_setpoints_m: [0.0; logrec::MAX_ACTUATORS],
        lengths_m: [0.0; logrec::MAX_ACTUATORS],
        pressures_kpa: [0.0; logrec::MAX_ACTUATORS],
        valve_commands: [0.0; logrec::MAX_ACTUATORS],
        wake_latency_us: sat_u32(t.wake_latency_ns / 1000),
        period_us: sat_u32(t.period_ns / 1000),
        dt_us: sat_u32(t.dt_ns / 1000),
        missed: sat_u32(t.missed),
    };
    for (d, s) in rec.setpoint.iter_mut().zip(core.setpoint()) {
        *d = [s.length_m as f32, s.signed_curvature_per_m as f32];
    }
    for (d, s) in rec.measured.iter_mut().zip(core.measured()) {
        *d = [s.length_m as f32, s.signed_curvature_per_m as f32];
    }
    for (i, r) in core
        .readings()
        .iter()
        .enumerate()
        .take(logrec::MAX_ACTUATORS)
    {
        rec.lengths_m[i] = r.length_m as f32;
        rec.pressures_kpa[i] = r.pressure_kpa as f32;
        rec.length_setpoints_m[i] = core.length_setpoints_m()[i] as f32;
        rec.valve_commands[i] = core.valves()[i] as f32;
    }
    rec
}

fn scene_record<P: Plant>(core: &Core<P>, time_ns: u64) -> SceneRec {
    let mut rec = SceneRec {
        time_ns,
        sections: core.measured().len() as u8,
        shapes: [[0.0; 2]; 16],
    };
    for (d, s) in rec.shapes.iter_mut().zip(core.measured()) {
        *d = [s.length_m, s.signed_curvature_per_m];
    }
    rec
}

/// Sends to the log if there is one (never blocks).
struct Log {
    tx: Option<(LogSender<LogRecord>, [ChannelId; 7])>,
    unix0_ns: u64,
    mono0: Timestamp,
}

impl Log {
    fn send(&self, ch: usize, now: Timestamp, rec: LogRecord) {
        if let Some((tx, ids)) = &self.tx {
            tx.send(ids[ch], self.unix_ns(now), rec);
        }
    }
    fn unix_ns(&self, now: Timestamp) -> u64 {
        self.unix0_ns
            .saturating_add(now.as_nanos().saturating_sub(self.mono0.as_nanos()))
    }
    fn dropped(&self) -> u64 {
        self.tx.as_ref().map_or(0, |(tx, _)| tx.dropped())
    }
}

const CH_COMMAND: usize = 0;
const CH_REJECT: usize = 1;
const CH_STATE: usize = 2;
const CH_ARM: usize = 3;
const CH_TIMING: usize = 4;
const CH_TF: usize = 5;
const CH_SCENE: usize = 6;

/// The loop itself, on any [`Clock`] (the real one in [`Prepared::spawn`]; a mock one in
/// tests). Returns when `stop` is set or `opts.duration` has passed on `clock`.
pub fn run_loop<P: Plant, C: Clock>(
    p: Prepared<P>,
    clock: &C,
    stop: &AtomicBool,
    opts: &RunOptions,
    mut events: impl FnMut(Event),
) -> Result<RunSummary, RunError> {
    let Prepared {
        cfg,
        mut core,
        mut net,
        log: runlog_,
        ..
    } = p;
    let realtime = rt::apply(&cfg.realtime);
    let period_ns = cfg.loop_.period_ns();
    let (log_handle, ids) = match runlog_ {
        Some((l, ids)) => (Some(l), Some(ids)),
        None => (None, None),
    };
    let log = Log {
        tx: log_handle
            .as_ref()
            .zip(ids)
            .map(|(l, ids)| (l.sender(), ids)),
        unix0_ns: runlog::unix_time_ns(),
        mono0: clock.now(),
    };

    let baseline = (cfg.loop_.baseline_s > 0.0).then(|| {
        let h = measure_baseline(clock, period_ns, (cfg.loop_.baseline_s * 1e9) as u64);
        let snap = StatsSnapshot {
            ticks: h.count(),
            wake_p50_us: h.quantile_us(0.5),
            wake_p99_us: h.quantile_us(0.99),
            wake_max_us: h.max_us(),
            ..StatsSnapshot::default()
        };
        tracing::info!(
            "baseline: bare sleep-until loop at {} Hz for {} s: wake latency p50 {} us, p99 {} us, max {} us",
            cfg.loop_.rate_hz,
            cfg.loop_.baseline_s,
            snap.wake_p50_us,
            snap.wake_p99_us,
            snap.wake_max_us
        );
        log.send(CH_TIMING, clock.now(), LogRecord::Timing(TimingRec { kind: "baseline", stats: snap, log_dropped: 0, rejected: 0 }));
        snap
    });

    let start = clock.now();
    let end = opts
        .duration
        .map(|d| start.plus_nanos(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)));
    let mut sched = Scheduler::new(start, period_ns, cfg.loop_.max_dt_periods);
    let mut stats = LoopStats::new();
    let rate = cfg.loop_.rate_hz;
    let every = |hz: f64| ((rate / hz).round() as u64).max(1);
    let telemetry_every = every(cfg.link.telemetry_rate_hz);
    let scene_every = every(cfg.log.scene_rate_hz);
    let status_every = ((cfg.loop_.status_interval_s * rate).round() as u64).max(1);
    let mut telemetry = Telemetry::default();
    let mut tick: u64 = 0;
    let mut accepted: u64 = 0;

    while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| clock.now() < e) {
        clock.sleep_until(sched.deadline());
        let now = clock.now();
        let t = sched.on_wake(now);
        stats.record_wake(t.period_ns, t.wake_latency_ns, t.missed);
        tick += 1;

        let mut rejected_now = net.rejected_total();
        let cmd = net.drain(
            now.as_nanos() / 1000,
            |r| {
                rejected_now = rejected_now.saturating_add(1);
                log.send(
                    CH_REJECT,
                    now,
                    LogRecord::Reject(RejectRec {
                        reason: r.reason.name(),
                        excess_delay_us: match r.reason {
                            RejectKind::Delayed { excess_delay_us } => Some(excess_delay_us),
                            RejectKind::Link(_) => None,
                        },
                        from: r.from,
                        len: r.len,
                        total: rejected_now,
                    }),
                );
            },
            |c, from| {
                accepted += 1;
                log.send(
                    CH_COMMAND,
                    now,
                    LogRecord::Command(command_record(c, from, now)),
                );
            },
            |o| events(Event::Offered(o.to)),
        );

        let out = core.tick(now, t.period_ns as f64 * 1e-9, t.dt_s(), cmd.as_ref());
        if let Some(prev) = out.decision.changed_from {
            log.send(
                CH_STATE,
                now,
                LogRecord::State(StateRec {
                    from: state_name(prev),
                    to: state_name(out.decision.state),
                    fault: fault_name(out.decision.fault),
                    tick,
                }),
            );
            events(Event::StateChanged {
                from: prev,
                to: out.decision.state,
                fault: out.decision.fault,
            });
        }
        log.send(CH_ARM, now, LogRecord::Arm(arm_record(&core, tick, &t)));
        if tick % scene_every == 0 {
            let rec = scene_record(&core, log.unix_ns(now));
            log.send(CH_TF, now, LogRecord::Frames(rec));
            log.send(CH_SCENE, now, LogRecord::Scene(rec));
        }
        if tick % telemetry_every == 0 {
            let now_us = now.as_nanos() / 1000;
            fill_telemetry(
                &mut telemetry,
                &core,
                now_us,
                &stats.last_window(),
                net.rejected_total(),
            );
            net.send_telemetry(&mut telemetry);
        }
        if tick % status_every == 0 {
            let w = stats.close_window();
            if let Some(c) = core.plant().counters() {
                tracing::info!("plant: {c}");
            }
            log.send(
                CH_TIMING,
                now,
                LogRecord::Timing(TimingRec {
                    kind: "window",
                    stats: w,
                    log_dropped: log.dropped(),
                    rejected: net.rejected_total(),
                }),
            );
            events(Event::Status {
                state: core.state(),
                window: w,
                baseline_wake_p99_us: baseline.map(|b| b.wake_p99_us),
                rejected: net.rejected_total(),
                delayed: net.delayed(),
                log_dropped: log.dropped(),
            });
        }
        stats.record_work(clock.now().as_nanos().saturating_sub(now.as_nanos()));
    }

    // Shutdown vents: every valve to 0. The emulated arm, like a real one, then relaxes to
    // its fully contracted rest shape (a real arm sags under gravity on the way), so park
    // it where it can relax safely before stopping. Idle, armed, holding and faults never
    // vent (only e-stop with `safety.estop_action = "vent"` does); a killed process writes
    // nothing, and real valves then keep their last command unless their driver has its
    // own timeout (the hardware issue).
    let n = core.plant().actuator_count();
    let _ = core.plant_mut().write_valves(&vec![0.0; n]);
    let run = stats.run();
    let rejected_total = net.rejected_total();
    log.send(
        CH_TIMING,
        clock.now(),
        LogRecord::Timing(TimingRec {
            kind: "run",
            stats: run,
            log_dropped: log.dropped(),
            rejected: rejected_total,
        }),
    );
    let log_path = log_handle.as_ref().map(|l| l.path().to_path_buf());
    drop(log);
    let log_stats = match log_handle {
        Some(l) => Some(l.finish()?),
        None => None,
    };
    Ok(RunSummary {
        stats: run,
        baseline,
        rejects: net.reject_counts().collect(),
        rejected_total,
        accepted,
        final_state: core.state(),
        final_fault: core.fault(),
        realtime,
        log: log_stats,
        log_path,
    })
}

fn command_record(c: &link::Command, from: SocketAddr, now: Timestamp) -> CommandRec {
    CommandRec {
        received_mono_ns: now.as_nanos(),
        from,
        sequence: c.sequence,
        sent_at_us: c.sent_at_us,
        mode: synergy::ModeId::from_index(c.mode.code()).map_or("?", synergy::ModeId::name),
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
    }
}
