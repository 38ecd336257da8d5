//! The OCU application loop: sources → operator state → link, display and log.
//!
//! One thread. Each iteration: gather input events (gamepad, keyboard, script), advance the
//! operator state (pure), receive telemetry, send a Hello if due, send the command if the
//! [`CommandPacer`] says so (at once on a change of the intent, rate-limited by
//! `link.min_command_interval_s`, else as a heartbeat at `link.command_rate_hz`), redraw or
//! print status, log everything. The loop sleeps until the earliest of: the pacer's next
//! deadline, the script's next event, the display's next frame, and — with a gamepad in use —
//! the next pad poll ([`PAD_POLL_PERIOD`]: gilrs has no handle to wait on beside the
//! display's key wait), so input is read and sent when it happens, not on a 20 ms clock. On the way out — script end,
//! `q`, SIGINT/SIGTERM, `--duration-s` — a few zero commands with enable released are sent so
//! the RCS sees a clean stop rather than a watchdog timeout, and the log is finished.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use link::Telemetry;

use crate::config::OcuConfig;
use crate::display::{PadStatus, Snapshot, terminal::Tui};
use crate::gamepad::GamepadSource;
use crate::input::{Action, InputEvent};
use crate::keyboard::{KeyOutcome, KeyboardSource};
use crate::link_client::{LinkClient, LinkError, LinkEvent, LinkState};
use crate::log::{InputRec, LinkLogEvent, OcuLog, OcuRecord, RunRec};
use crate::operator::{OperatorConfig, OperatorState};
use crate::pacer::CommandPacer;
use crate::script::{Script, ScriptError, ScriptPlayer};
use crate::time::{Clock, MonoTime, SuspendWatch};

/// How often the loop polls a gamepad in use (gilrs is polled; it has no wait handle the
/// loop could sleep on beside the display's key wait). Bounds the input-to-send latency of
/// pad events; costs one short wake-up per period.
pub const PAD_POLL_PERIOD: Duration = Duration::from_millis(1);

/// How a run is set up (the validated config plus command-line choices).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The validated configuration (command-line overrides already applied).
    pub config: OcuConfig,
    /// Where the configuration came from, for the run log (a path, or `<built-in>`).
    pub config_path: String,
    /// Replay this script instead of (in addition to, with the display) live input.
    pub script: Option<PathBuf>,
    /// No terminal UI; periodic status lines via tracing.
    pub headless: bool,
    /// Do not open the gamepad.
    pub no_gamepad: bool,
    /// Do not write a run log.
    pub no_log: bool,
    /// Stop after this long (default: until quit / signal); with a script, the earlier of
    /// this and the script's end.
    pub duration: Option<Duration>,
    /// Wait at most this long for the RCS's Welcome before giving up (`None` = forever).
    pub connect_timeout: Option<Duration>,
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Commands sent.
    pub commands_sent: u64,
    /// Telemetry accepted.
    pub telemetry_received: u64,
    /// Telemetry lost (sequence gaps).
    pub telemetry_lost: u64,
    /// Datagrams rejected.
    pub rejected: u64,
    /// Non-zero reject counters by reason.
    pub rejects: Vec<(&'static str, u64)>,
    /// Smoothed round-trip time, µs.
    pub rtt_smoothed_us: Option<u64>,
    /// The last telemetry received.
    pub last_telemetry: Option<Box<Telemetry>>,
    /// The final operator state.
    pub final_state: OperatorState,
    /// The run-log file, if one was written.
    pub log_path: Option<PathBuf>,
    /// Log messages dropped (queue full).
    pub log_dropped: u64,
    /// A fault that kept the RCS from following the run: one that began during the run, or
    /// the fault the RCS was still in when the run ended. E-stops are left out (the operator
    /// or the script asked for them).
    pub rcs_fault: Option<link::FaultReason>,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} commands sent, {} telemetry received ({} lost), {} rejected {:?}",
            self.commands_sent,
            self.telemetry_received,
            self.telemetry_lost,
            self.rejected,
            self.rejects
        )?;
        if let Some(r) = self.rtt_smoothed_us {
            write!(f, ", rtt {:.2} ms", r as f64 / 1000.0)?;
        }
        Ok(())
    }
}

/// Why a run could not start or had to stop.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The key file could not be used.
    #[error("{source}{hint}")]
    Key {
        /// The link crate's error.
        source: link::keyfile::KeyFileError,
        /// A hint on what to do.
        hint: &'static str,
    },
    /// The script could not be read.
    #[error("cannot read script {path}: {source}")]
    ScriptRead {
        /// The script.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The script does not parse.
    #[error("script {path}: {source}")]
    Script {
        /// The script.
        path: PathBuf,
        /// The parse error (with line).
        source: ScriptError,
    },
    /// The link failed.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The command pacer's settings are inconsistent (the config validates them; this is for
    /// configs built in code).
    #[error("link.min_command_interval_s: {0}")]
    Pacer(#[from] crate::pacer::PacerError),
    /// The run log could not be created.
    #[error("run log: {0}")]
    Log(#[from] runlog::RunLogError),
    /// The terminal failed.
    #[error("terminal: {0}")]
    Terminal(std::io::Error),
    /// No Welcome within the connect timeout.
    #[error(
        "no answer from the RCS at {addr} within {secs:.1} s (is it running, with the same key?)"
    )]
    NoRcs {
        /// The RCS address.
        addr: std::net::SocketAddr,
        /// The timeout.
        secs: f64,
    },
}

/// Read and parse a script file.
pub fn load_script(path: &std::path::Path) -> Result<Script, AppError> {
    let text = std::fs::read_to_string(path).map_err(|source| AppError::ScriptRead {
        path: path.to_path_buf(),
        source,
    })?;
    Script::parse(&text).map_err(|source| AppError::Script {
        path: path.to_path_buf(),
        source,
    })
}

/// Load the key the config names (or the default path).
pub fn load_key(config: &OcuConfig) -> Result<(link::Key, PathBuf), AppError> {
    let path = match &config.key_file {
        Some(p) => p.clone(),
        None => {
            link::keyfile::default_path().map_err(|source| AppError::Key { source, hint: "" })?
        }
    };
    match link::keyfile::load(&path) {
        Ok(k) => Ok((k, path)),
        Err(source) => {
            let hint = match &source {
                link::keyfile::KeyFileError::Io { source: e, .. }
                    if e.kind() == std::io::ErrorKind::NotFound =>
                {
                    " — start the RCS once on this machine (it creates the key), or copy the \
                     RCS's key file here with mode 0600, or pass --key-file"
                }
                _ => "",
            };
            Err(AppError::Key { source, hint })
        }
    }
}

/// Run the OCU until the script ends, the operator quits, `stop` is set, or the duration
/// passes.
pub fn run(
    opts: &RunOptions,
    clock: &dyn Clock,
    stop: &Arc<AtomicBool>,
) -> Result<RunSummary, AppError> {
    let cfg = &opts.config;
    let script = opts.script.as_deref().map(load_script).transpose()?;
    for w in script.iter().flat_map(|s| &s.warnings) {
        tracing::warn!("script: {w}");
    }
    let (key, key_path) = load_key(cfg)?;
    let op_cfg = operator_config(cfg, script.is_some());
    let mut pacer = CommandPacer::new(cfg.command_period, cfg.min_command_interval)?;
    let mut link = LinkClient::new(
        cfg.bind_address,
        cfg.rcs_address,
        &key,
        cfg.hello_retry,
        cfg.telemetry_timeout,
    )?;
    let log = if opts.no_log {
        None
    } else {
        Some(OcuLog::create(&cfg.log_folder)?)
    };
    let log_path = log.as_ref().map(OcuLog::path);
    let mut pad = if opts.no_gamepad || script.is_some() {
        GamepadSource::disabled(if script.is_some() {
            "script run"
        } else {
            "--no-gamepad"
        })
    } else {
        GamepadSource::new(cfg.pad_name.clone())
    };
    let mut keyboard = KeyboardSource::new(cfg.keyboard.hold_timeout, cfg.keyboard.deflection);
    let mut tui = if opts.headless {
        None
    } else {
        Some(Tui::start().map_err(AppError::Terminal)?)
    };
    let source = match (&opts.script, tui.is_some()) {
        (Some(p), true) => format!("script {} + keyboard", p.display()),
        (Some(p), false) => format!("script {}", p.display()),
        (None, true) if pad.unavailable_reason().is_none() => "gamepad + keyboard".to_string(),
        (None, true) => "keyboard".to_string(),
        (None, false) if pad.unavailable_reason().is_none() => "gamepad".to_string(),
        (None, false) => "none (headless without gamepad or script)".to_string(),
    };
    tracing::info!(
        rcs = %cfg.rcs_address,
        local = %link.local_addr().map_or_else(|_| "?".to_string(), |a| a.to_string()),
        key = %key_path.display(),
        log = %log_path.as_ref().map_or_else(|| "off".to_string(), |p| p.display().to_string()),
        input = %source,
        "octarm OCU starting"
    );
    if let Some(why) = pad.unavailable_reason() {
        tracing::info!("gamepad: {why}");
    }

    tight_timer_slack();
    let start = clock.now();
    if let Some(l) = &log {
        l.record(OcuRecord::Run(Box::new(RunRec {
            config_path: opts.config_path.clone(),
            config_toml: cfg.source_text.clone(),
            script: script.is_some(),
            start_us: start.as_micros(),
            sections: cfg.sections,
            mono_origin_ns: clock.mono_ns(MonoTime::ZERO),
        })));
    }
    let mut player = script.map(ScriptPlayer::new);
    let mut state = OperatorState::new(&op_cfg, cfg.sections, start);
    let mut latest: Option<Box<Telemetry>> = None;
    let mut view_reach_m = 0.0_f64;
    let mut disc_origins_m: Vec<[f32; 2]> = Vec::new();
    let mut rcs_fault: Option<link::FaultReason> = None;
    let mut next_draw = start;
    let mut next_status = start;
    let mut show_help = false;
    let mut script_start: Option<MonoTime> = None;
    let mut quit = false;
    let record = |r: OcuRecord| {
        if let Some(l) = &log {
            l.record(r);
        }
    };
    // (event, when it happened)
    let mut events: Vec<(InputEvent, MonoTime)> = Vec::new();
    let mut suspend = SuspendWatch::new();
    suspend.observe(clock.suspended());

    loop {
        let now = clock.now();
        if let Some(slept) = suspend.observe(clock.suspended()) {
            // Our command stamps stood still while the RCS's clock ran on: every command
            // of this session now looks late to it. Start a new session at once.
            let reason = crate::link_client::NewSessionReason::HostSuspended;
            if link.monitor.request_new_session(reason) {
                tracing::warn!(
                    "this computer was suspended for {:.1} s: starting a new session (re-arm when it is up)",
                    slept.as_secs_f64()
                );
                record(OcuRecord::Link(LinkLogEvent::NewSession { reason }));
            }
        }
        let elapsed = now.saturating_since(start);
        if stop.load(Ordering::Relaxed) || opts.duration.is_some_and(|d| elapsed >= d) {
            break;
        }
        // A script's clock starts when the RCS first welcomes us, so its timing does not
        // depend on how long the handshake took.
        let script_elapsed = script_start.map(|t| now.saturating_since(t));
        if let (Some(p), Some(se)) = (&player, script_elapsed) {
            // The earlier of the script's end and `--duration-s` ends the run.
            if p.finished(se) {
                break;
            }
        }
        if let Some(limit) = opts.connect_timeout
            && !link.has_session()
            && elapsed >= limit
        {
            return Err(AppError::NoRcs {
                addr: cfg.rcs_address,
                secs: limit.as_secs_f64(),
            });
        }

        // 1. Input. The passage of time first (inactivity, re-arm pulse), then the events:
        // `ocu replay` ticks at each event's time before applying it, as here.
        advance(&mut state, &op_cfg, now, &record);
        events.clear();
        events.extend(pad.poll().into_iter().map(|e| (e, now)));
        if let (Some(p), Some(se), Some(t0)) = (&mut player, script_elapsed, script_start) {
            while let Some((due, e)) = p.next_due_at(se) {
                events.push((e, t0.saturating_add(due)));
            }
        }
        let mut kev = Vec::new();
        keyboard.tick(now, &mut kev);
        events.extend(kev.into_iter().map(|e| (e, now)));
        for (ev, happened) in events.drain(..) {
            record(OcuRecord::Input(InputRec {
                at_us: now.as_micros(),
                event_us: happened.as_micros(),
                event: ev.clone(),
            }));
            match &ev {
                InputEvent::PadConnected { name } => tracing::info!("gamepad connected: {name}"),
                InputEvent::PadDisconnected => {
                    tracing::warn!("gamepad disconnected: stick zeroed, enable dropped");
                }
                _ => {}
            }
            state = state.apply(&op_cfg, &ev, now);
            record(OcuRecord::Operator(state));
        }

        // 2. Link in.
        for ev in link.poll(now)? {
            match ev {
                LinkEvent::Welcomed { section_count } => {
                    tracing::info!(section_count, "welcomed by the RCS");
                    state = state.with_section_count(&op_cfg, section_count);
                    if script_start.is_none() {
                        script_start = Some(now);
                    }
                    // A new session: its first command goes out at once.
                    pacer.reset();
                    record(OcuRecord::Link(LinkLogEvent::Welcomed {
                        section_count,
                        at_us: now.as_micros(),
                    }));
                }
                LinkEvent::Telemetry(t) => {
                    record(OcuRecord::Telemetry(t.clone()));
                    let was_fault = latest
                        .as_ref()
                        .is_some_and(|l| l.state == link::RcsState::Fault);
                    if t.state == link::RcsState::Fault
                        && !was_fault
                        && latest.is_some()
                        && t.fault != link::FaultReason::EStop
                    {
                        tracing::warn!("RCS fault: {}", crate::display::fault_words(t.fault));
                        rcs_fault.get_or_insert(t.fault);
                    }
                    let length: f64 = t
                        .active_section_slice()
                        .iter()
                        .map(|s| f64::from(s.length_m))
                        .filter(|l| l.is_finite() && *l > 0.0)
                        .sum();
                    view_reach_m = view_reach_m.max(length);
                    let discs = t.active_disc_slice();
                    if discs.len() != disc_origins_m.len() {
                        disc_origins_m =
                            discs.iter().map(|d| [d.centre_x_m, d.centre_z_m]).collect();
                    }
                    latest = Some(t);
                }
                LinkEvent::Rejected(r) => {
                    tracing::debug!(reason = r.name(), "datagram rejected");
                    record(OcuRecord::Link(LinkLogEvent::Rejected { reason: r.name() }));
                }
                LinkEvent::NewSession(reason) => {
                    tracing::warn!(
                        "starting a new session: {} (re-arm when it is up)",
                        reason.words()
                    );
                    record(OcuRecord::Link(LinkLogEvent::NewSession { reason }));
                }
            }
        }
        link.service(now)?;

        // 3. Command out: on a change (rate-limited) or as the heartbeat. A send attempted
        // before the first Welcome counts too, so the loop does not spin while connecting.
        let intent = state.intent(now);
        if let Some(reason) = pacer.due(now, &intent) {
            if let Some(cmd) = link.send_command(&intent, now)? {
                record(OcuRecord::Command(cmd, reason));
            }
            pacer.on_sent(now, intent);
        }
        let next_command = pacer
            .next_deadline(&state.intent(now))
            .unwrap_or(now)
            .max(now);

        // 4. Display / status.
        if now >= next_status {
            next_status = now.saturating_add(Duration::from_secs(2));
            let s = &link.monitor.stats;
            record(OcuRecord::Link(LinkLogEvent::Stats {
                stats: Box::new(*s),
            }));
            if tui.is_none() {
                let rcs = match latest.as_ref() {
                    None => "no telemetry".to_string(),
                    Some(t) if t.state == link::RcsState::Fault => {
                        format!("FAULT ({})", crate::display::fault_words(t.fault))
                    }
                    Some(t) => crate::display::rcs_state_short(t.state).to_string(),
                };
                let tip = latest.as_ref().map_or_else(String::new, |t| {
                    format!("x {:+.3} z {:+.3} m", t.tip_m[0], t.tip_m[2])
                });
                tracing::info!(
                    link = ?link.monitor.state(now),
                    rcs = %rcs,
                    tip = %tip,
                    mode = crate::modes::mode_name(state.mode),
                    gate = %crate::display::gate_words(state.gate()),
                    stick = %format!("{:+.2},{:+.2}", state.stick_x, state.stick_y),
                    sent = s.commands_sent,
                    rx = s.telemetry_received,
                    lost = s.telemetry_lost,
                    rtt_ms = s.rtt_smoothed_us.map(|r| r as f64 / 1000.0),
                    "status"
                );
            }
        }
        let mut next_wake = next_command;
        if tui.is_some() {
            next_wake = next_wake.min(next_draw);
        }
        if let (Some(p), Some(t0)) = (&player, script_start) {
            next_wake = next_wake.min(t0.saturating_add(p.next_at()));
        }
        if pad.unavailable_reason().is_none() {
            next_wake = next_wake.min(now.saturating_add(PAD_POLL_PERIOD));
        }
        match &mut tui {
            Some(t) => {
                if now >= next_draw {
                    next_draw = now.saturating_add(cfg.display_period);
                    let mut snap = snapshot(
                        &state, &op_cfg, &link, now, &pad, &source, &latest, &log_path, show_help,
                    );
                    snap.view_reach_m = view_reach_m;
                    snap.disc_origins_m.clone_from(&disc_origins_m);
                    t.draw(&snap).map_err(AppError::Terminal)?;
                }
                let wait = clock.now().saturating_since(now);
                let timeout = next_wake.saturating_since(now).saturating_sub(wait);
                let keys = t
                    .keys(timeout.min(Duration::from_millis(50)))
                    .map_err(AppError::Terminal)?;
                let now = clock.now();
                let mut kev = Vec::new();
                for k in keys {
                    match keyboard.on_key(k, now, state.enable_held, &mut kev) {
                        KeyOutcome::Quit => quit = true,
                        KeyOutcome::ToggleHelp => show_help = !show_help,
                        KeyOutcome::None => {}
                    }
                }
                if !kev.is_empty() {
                    advance(&mut state, &op_cfg, now, &record);
                }
                for ev in kev {
                    record(OcuRecord::Input(InputRec {
                        at_us: now.as_micros(),
                        event_us: now.as_micros(),
                        event: ev.clone(),
                    }));
                    state = state.apply(&op_cfg, &ev, now);
                    record(OcuRecord::Operator(state));
                }
                if quit {
                    break;
                }
            }
            None => {
                let wait = next_wake.saturating_since(clock.now());
                if !wait.is_zero() {
                    pace(wait.min(Duration::from_millis(50)));
                }
            }
        }
    }

    // Clean stop: release enable, zero the stick, and tell the RCS a few times. The two
    // events are logged as inputs (they are the stop's input; `ocu replay` re-feeds them).
    let now = clock.now();
    advance(&mut state, &op_cfg, now, &record);
    for ev in [
        InputEvent::Action {
            action: Action::Enable,
            pressed: false,
        },
        InputEvent::Stick { x: 0.0, y: 0.0 },
    ] {
        record(OcuRecord::Input(InputRec {
            at_us: now.as_micros(),
            event_us: now.as_micros(),
            event: ev.clone(),
        }));
        state = state.apply(&op_cfg, &ev, now);
    }
    record(OcuRecord::Operator(state));
    for _ in 0..3 {
        let now = clock.now();
        advance(&mut state, &op_cfg, now, &record);
        if let Some(cmd) = link.send_command(&state.intent(now), now)? {
            record(OcuRecord::Command(cmd, crate::pacer::SendReason::Heartbeat));
        }
        pace(cfg.command_period.min(Duration::from_millis(20)));
    }
    drop(tui);
    if let Some(t) = latest.as_ref()
        && t.state == link::RcsState::Fault
        && t.fault != link::FaultReason::EStop
    {
        rcs_fault.get_or_insert(t.fault);
    }
    let stats = link.monitor.stats;
    let log_dropped = match log {
        Some(l) => {
            let d = l.dropped();
            l.finish()?;
            d
        }
        None => 0,
    };
    Ok(RunSummary {
        commands_sent: stats.commands_sent,
        telemetry_received: stats.telemetry_received,
        telemetry_lost: stats.telemetry_lost,
        rejected: stats.rejected,
        rejects: stats.rejects(),
        rtt_smoothed_us: stats.rtt_smoothed_us,
        last_telemetry: latest,
        final_state: state,
        log_path,
        log_dropped,
        rcs_fault,
    })
}

/// The operator core's configuration for a run: a script cannot freeze, so the inactivity
/// rule is off for scripted runs (the RCS watchdog and enable gating still apply).
/// `ocu replay` rebuilds a session's with this too.
#[must_use]
pub fn operator_config(cfg: &OcuConfig, scripted: bool) -> OperatorConfig {
    let mut op = cfg.operator;
    if scripted {
        op.inactivity_timeout = None;
    }
    op
}

/// The passage of time alone (inactivity rule, re-arm pulse), logged if it changed the state.
fn advance(
    state: &mut OperatorState,
    cfg: &OperatorConfig,
    now: MonoTime,
    record: &impl Fn(OcuRecord),
) {
    let ticked = state.tick(cfg, now);
    if ticked != *state {
        if ticked.inactive_tripped && !state.inactive_tripped {
            tracing::warn!("no input for the inactivity timeout: stick zeroed, enable dropped");
        }
        *state = ticked;
        record(OcuRecord::Operator(*state));
    }
}

/// The loop's pacing: a real sleep of `d` (the loop calls it only with a non-zero wait, so
/// it never spins). The clock read for all decisions is the `Clock` passed to [`run`].
fn pace(d: Duration) {
    std::thread::sleep(d.max(Duration::from_micros(10)));
}

/// Ask Linux to wake this thread's sleeps on time: the default timer slack lets a sleep end
/// up to 50 µs late, which would delay every scripted event and pad poll by as much.
fn tight_timer_slack() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: PR_SET_TIMERSLACK takes one integer and changes only this thread's slack.
        let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1_u64, 0_u64, 0_u64, 0_u64) };
        if rc != 0 {
            tracing::debug!("timer slack unchanged: {}", std::io::Error::last_os_error());
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn snapshot(
    state: &OperatorState,
    op_cfg: &OperatorConfig,
    link: &LinkClient,
    now: MonoTime,
    pad: &GamepadSource,
    source: &str,
    latest: &Option<Box<Telemetry>>,
    log_path: &Option<PathBuf>,
    show_help: bool,
) -> Snapshot {
    let pad_status = match (pad.active_name(), pad.unavailable_reason()) {
        (Some(n), _) => PadStatus::Connected(n.to_string()),
        (None, Some(why)) => PadStatus::Unavailable(why.to_string()),
        (None, None) => PadStatus::NoPad,
    };
    Snapshot {
        operator: *state,
        intent: state.intent(now),
        alpha_range: (
            op_cfg.alpha.range.min() as f32,
            op_cfg.alpha.range.max() as f32,
        ),
        link: if link.has_session() {
            link.monitor.state(now)
        } else {
            LinkState::Connecting
        },
        link_stats: link.monitor.stats,
        rcs_addr: link.rcs_addr().to_string(),
        pad: pad_status,
        source: source.to_string(),
        telemetry: latest.as_deref().copied(),
        telemetry_age: link.monitor.telemetry_age(now),
        view_reach_m: 0.0,
        disc_origins_m: Vec::new(),
        log_path: log_path
            .as_ref()
            .map_or_else(|| "off".to_string(), |p| p.display().to_string()),
        show_help,
    }
}
