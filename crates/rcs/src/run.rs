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
//!
//! Under systemd the loop also bumps a tick counter after each tick
//! ([`Prepared::with_progress`]); the `rcs-notify` thread turns it into `READY=1` and
//! watchdog pings ([`crate::notify`]).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use runlog::{ChannelId, LogSender, LogStats, RunLog, RunLogBuilder, RunLogError};

use crate::config::{PlantConfig, RcsConfig};
use crate::core::{Core, CoreError};
pub use crate::event::Event;
use crate::live_view::{LiveView, LiveViewError};
use crate::logrec::{self, LogRecord};
use crate::net::{DelayGate, KeyInfo, Net, NetError, load_key};
use crate::notify::LoopProgress;
use crate::plant::Plant;
use crate::plant::emulated::EmulatedPlant;
use crate::records::{CH_CONFIG, CH_TIMING, CHANNEL_COUNT, Log, timing_record};
pub use crate::records::{arm_record, contact_record};
use crate::rt::{self, RealtimeOutcome};
use crate::state::{Fault, State};
pub use crate::telemetry::{fill_telemetry, wire_fault, wire_state};
use crate::tick::LoopTick;
use crate::timing::{
    Clock, Histogram, MonotonicClock, Scheduler, StatsSnapshot, Timestamp, measure_baseline,
};

/// Why the RCS could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// `--foxglove` with the run log off.
    #[error(
        "the foxglove live view is fed from the run log: enable it (drop --no-log, or log.enabled = true)"
    )]
    LiveNeedsLog,
    /// The live view could not start.
    #[error(transparent)]
    LiveView(#[from] LiveViewError),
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
        error: valvebus::StartupError,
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
    /// The rod plant refused its parameters (validated already: not expected).
    #[error("rod plant: {0}")]
    Rod(rod::RodError),
    /// The loop thread could not be started or panicked.
    #[error("control loop thread: {0}")]
    Thread(String),
}

/// The plant the configuration selects.
pub fn plant_from_config(cfg: &RcsConfig) -> Result<Box<dyn Plant + Send>, RunError> {
    match cfg.plant {
        PlantConfig::Emulated(e) => Ok(Box::new(EmulatedPlant::new(&cfg.arm, e))),
        PlantConfig::Rod(r) => Ok(Box::new(
            crate::plant::rod::RodPlant::new(&cfg.arm, &r).map_err(RunError::Rod)?,
        )),
        #[cfg(target_os = "linux")]
        PlantConfig::SocketCan(c) => {
            use crate::plant::can::CanOpenPlant;
            use valvebus::socket as linux;
            let interface = c.bus.interface.to_string();
            let bus = linux::open(&interface).map_err(|source| RunError::CanOpen {
                interface: interface.clone(),
                source,
            })?;
            let mut plant = CanOpenPlant::new(bus, linux::classify, c.bus);
            let period_ns = cfg.loop_.period_ns();
            plant
                .start_up(&MonotonicClock, period_ns)
                .map_err(|error| RunError::CanStartup { interface, error })?;
            // From here the nodes' command timeout is armed: heartbeat and SYNC go on
            // every period, on a keeper thread, until the loop takes over (after the
            // key, socket, log and baseline; docs/can-protocol.md §6).
            let kept = crate::plant::kept::Kept::start(plant, period_ns, |p, dt_s| {
                let _ = p.keep_alive(dt_s);
            })
            .map_err(|(_, e)| RunError::Thread(format!("CAN keep-alive thread: {e}")))?;
            Ok(Box::new(kept))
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
    pub(crate) cfg: RcsConfig,
    pub(crate) core: Core<P>,
    pub(crate) net: Net,
    key: KeyInfo,
    local_addr: SocketAddr,
    pub(crate) log: Option<(RunLog<LogRecord>, [ChannelId; CHANNEL_COUNT])>,
    /// The live view's counters, for `/rcs/timing` (None without `--foxglove`).
    pub(crate) live: Option<crate::live_view::LiveStats>,
    plant_description: String,
    progress: Option<LoopProgress>,
}

/// What `rcs --check` found: the configuration is valid, the arm fits the plant, the key
/// and the address are usable, and what a run would create. Writes nothing: no key, no
/// log, no folder.
///
/// A plant that talks to hardware is not opened: `plant` is `None` then, and the report
/// says the bus was left alone (opening it would start the valve nodes).
pub fn check<P: Plant>(cfg: &RcsConfig, plant: Option<P>) -> Result<String, RunError> {
    let plant_description = match plant {
        Some(plant) => {
            let d = plant.describe();
            Core::new(cfg, plant)?;
            d
        }
        None => match &cfg.plant {
            PlantConfig::SocketCan(c) => format!(
                "SocketCAN on {} (not opened by --check: the bus and its valve nodes are left alone)",
                c.bus.interface
            ),
            PlantConfig::Emulated(_) => "emulated (not built)".to_string(),
            PlantConfig::Rod(_) => "Cosserat rod (not built)".to_string(),
        },
    };
    let key_path = match cfg.link.key_file.clone() {
        Some(p) => p,
        None => link::keyfile::default_path().map_err(NetError::Key)?,
    };
    let key = if key_path.exists() {
        link::keyfile::load(&key_path).map_err(NetError::Key)?;
        format!("{} (exists, usable)", key_path.display())
    } else if cfg.link.create_key_if_missing {
        format!(
            "{} does not exist: a run would create it (owner-only, 0600)",
            key_path.display()
        )
    } else {
        return Err(NetError::NoKey { path: key_path }.into());
    };
    // Binding and closing a socket creates nothing; it shows the address is free.
    let bound = std::net::UdpSocket::bind(cfg.link.bind)
        .map_err(|source| NetError::Bind {
            addr: cfg.link.bind,
            source,
        })?
        .local_addr()
        .map_or_else(|_| cfg.link.bind.to_string(), |a| a.to_string());
    let log = if cfg.log.enabled {
        format!(
            "a run would write {}/rcs-<UTC time>.mcap{}",
            cfg.log.dir.display(),
            if cfg.log.dir.exists() {
                ""
            } else {
                " (creating the folder)"
            }
        )
    } else {
        "off".to_string()
    };
    Ok(format!(
        "configuration OK: {} (arm: {})
  arm      {}: {} sections, {} valves
  plant    {}
  link     udp://{} is free
  key      {}
  log      {}
  nothing was written",
        cfg.source.display(),
        cfg.arm_source.display(),
        cfg.arm.name,
        cfg.arm.section_count(),
        cfg.arm.actuator_count(),
        plant_description,
        bound,
        key,
        log,
    ))
}

/// Sets up the plant, the key, the socket and the run log (in this order; nothing is
/// sent to the plant before the loop runs).
///
/// # Errors
/// Any [`RunError`] of the set-up.
pub fn prepare<P: Plant>(cfg: RcsConfig, plant: P) -> Result<Prepared<P>, RunError> {
    prepare_with_live_view(cfg, plant, None).map(|(p, _)| p)
}

/// [`prepare`], and the Foxglove live view on `live` if given (`rcs --foxglove`), fed from
/// the run log's writer thread. Keep the [`LiveView`] until the run has finished; stop it
/// after.
///
/// # Errors
/// As [`prepare`]; [`RunError::LiveNeedsLog`] if the log is off; [`RunError::LiveView`] if
/// the server cannot start (e.g. the port is taken).
pub fn prepare_with_live_view<P: Plant>(
    cfg: RcsConfig,
    plant: P,
    live: Option<SocketAddr>,
) -> Result<(Prepared<P>, Option<LiveView>), RunError> {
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
    let (log, live) = open_log(&cfg, &plant_description, "rcs", core.readings(), live)?;
    Ok((
        Prepared {
            cfg,
            core,
            net,
            key: key_info,
            local_addr,
            log,
            live: live.as_ref().map(LiveView::stats),
            plant_description,
            progress: None,
        },
        live,
    ))
}

type StartedLog = (
    Option<(RunLog<LogRecord>, [ChannelId; CHANNEL_COUNT])>,
    Option<LiveView>,
);

/// Creates the run log `<log.dir>/<prefix>-<UTC>.mcap` with every channel, the live view on
/// `live` if asked (fed by a tap on the log), and writes the configuration record first
/// (`initial`: the plant's reading taken when the core was built).
pub(crate) fn open_log(
    cfg: &RcsConfig,
    plant_description: &str,
    prefix: &str,
    initial: &[crate::plant::Reading],
    live: Option<SocketAddr>,
) -> Result<StartedLog, RunError> {
    if !cfg.log.enabled {
        return match live {
            Some(_) => Err(RunError::LiveNeedsLog),
            None => Ok((None, None)),
        };
    }
    let mut b = RunLogBuilder::<LogRecord>::create(&cfg.log.dir, prefix)?
        .capacity(cfg.log.channel_capacity);
    let channels = logrec::channels();
    let mut ids = [None; CHANNEL_COUNT];
    for (i, (topic, schema)) in channels.iter().enumerate() {
        ids[i] = Some(b.register(
            topic,
            &schema.name,
            &schema.encoding,
            &schema.data,
            logschema::ENCODING,
        )?);
    }
    let ids = ids.map(|x| x.unwrap_or_else(|| unreachable!("every channel registered above")));
    let live = match live {
        Some(addr) => {
            let with_ids: Vec<_> = ids
                .iter()
                .zip(&channels)
                .map(|(id, (topic, schema))| (*id, *topic, schema.clone()))
                .collect();
            let (view, tap) = LiveView::start(addr, &with_ids)?;
            b = b.tap(Box::new(tap));
            Some(view)
        }
        None => None,
    };
    let log = b.start()?;
    // The configuration goes in first (encoded here, once, never in the loop).
    let config = logrec::config_bytes(cfg, plant_description, initial);
    log.sender()
        .send_bytes(ids[CH_CONFIG], runlog::unix_time_ns(), config);
    Ok((Some((log, ids)), live))
}

impl<P: Plant> Prepared<P> {
    /// The bound UDP address.
    #[must_use]
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The loop bumps `progress` after every tick (for the systemd watchdog:
    /// [`crate::notify`]).
    #[must_use]
    pub fn with_progress(mut self, progress: LoopProgress) -> Self {
        self.progress = Some(progress);
        self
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
    /// Time the hybrid wait spent spinning, whole run (ns; 0 with `loop.wait = "sleep"`).
    pub wait_spun_ns: u64,
    /// Ticks that finished after the next deadline (wake latency + work > period).
    pub late_finishes: u64,
    /// Entries into Holding (no fresh command for `watchdog.stale_ms`).
    pub holds: u64,
    /// Entries into Fault.
    pub faults: u64,
    /// Whole-run wake latency histogram.
    pub wake: Histogram,
    /// Whole-run period histogram.
    pub period: Histogram,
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

// Set-up meets the loop here (not in `tick.rs`, which knows nothing of set-up).
impl<P: Plant> LoopTick<P> {
    /// Takes a prepared RCS apart into the loop's state (`mono0`: the monotonic time the
    /// log's wall-clock origin is taken at) and the run log handle to finish at the end.
    pub fn from_prepared(p: Prepared<P>, mono0: Timestamp) -> (Self, Option<RunLog<LogRecord>>) {
        let Prepared {
            cfg,
            core,
            net,
            log: runlog_,
            live,
            ..
        } = p;
        let (handle, ids) = match runlog_ {
            Some((l, ids)) => (Some(l), Some(ids)),
            None => (None, None),
        };
        let tx: Option<(LogSender<LogRecord>, [ChannelId; CHANNEL_COUNT])> =
            handle.as_ref().zip(ids).map(|(l, ids)| (l.sender(), ids));
        let log = Log {
            tx,
            unix0_ns: runlog::unix_time_ns(),
            mono0,
            live,
        };
        (Self::new(&cfg, core, net, log), handle)
    }
}

/// The loop itself, on any [`Clock`] (the real one in [`Prepared::spawn`]; a mock one in
/// tests). Returns when `stop` is set or `opts.duration` has passed on `clock`.
pub fn run_loop<P: Plant, C: Clock>(
    p: Prepared<P>,
    clock: &C,
    stop: &AtomicBool,
    opts: &RunOptions,
    mut events: impl FnMut(Event),
) -> Result<RunSummary, RunError> {
    let realtime = rt::apply(&p.cfg.realtime);
    let loop_cfg = p.cfg.loop_;
    let period_ns = loop_cfg.period_ns();
    let progress = p.progress.clone();
    let (mut body, log_handle) = LoopTick::from_prepared(p, clock.now());

    let baseline = (loop_cfg.baseline_s > 0.0).then(|| {
        let h = measure_baseline(clock, period_ns, (loop_cfg.baseline_s * 1e9) as u64);
        let snap = StatsSnapshot {
            ticks: h.count(),
            wake_p50_us: h.quantile_us(0.5),
            wake_p99_us: h.quantile_us(0.99),
            wake_max_us: h.max_us(),
            ..StatsSnapshot::default()
        };
        tracing::info!(
            "baseline: bare sleep-until loop at {} Hz for {} s: wake latency p50 {} us, p99 {} us, max {} us",
            loop_cfg.rate_hz,
            loop_cfg.baseline_s,
            snap.wake_p50_us,
            snap.wake_p99_us,
            snap.wake_max_us
        );
        body.set_baseline(clock.now(), snap);
        snap
    });
    // The plant is the loop's from here (a CAN plant's keep-alive thread stops; the
    // first tick follows within one period).
    body.core.plant_mut().take_over();

    let start = clock.now();
    let end = opts
        .duration
        .map(|d| start.plus_nanos(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)));
    let mut sched = Scheduler::new(start, period_ns, loop_cfg.max_dt_periods);

    while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| clock.now() < e) {
        let waited = loop_cfg.wait.wait_until(clock, sched.deadline());
        let now = clock.now();
        let t = sched.on_wake(now);
        body.note_wait(waited);
        body.step(clock, now, &t, &mut events);
        if let Some(p) = &progress {
            p.bump();
        }
    }
    let wait_spun_ns = body.spun_ns();
    let late_finishes = body.late_finishes();
    let (holds, faults) = body.holds_and_faults();

    let LoopTick {
        mut core,
        net,
        log,
        stats,
        accepted,
        ..
    } = body;
    let wake = stats.run_wake().clone();
    let period = stats.run_period().clone();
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
        LogRecord::Timing(timing_record("run", run, &log, &net, &core)),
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
        wait_spun_ns,
        late_finishes,
        holds,
        faults,
        wake,
        period,
    })
}
