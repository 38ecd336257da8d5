//! The `rcs` binary: parse arguments, load the config, run the loop until SIGINT/SIGTERM.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use clap::Parser;
use rcs::config::{DEFAULT_CONFIG_PATH, RcsConfig};
use rcs::run::{RunError, RunOptions, plant_from_config, prepare_with_live_view};

/// octarm robot control system: drives the arm (emulated by default) from authenticated
/// operator commands at a fixed rate, with watchdog, limits and an MCAP log of every run.
#[derive(Debug, Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Args {
    /// Something other than running the loop.
    #[command(subcommand)]
    command: Option<Cmd>,
    /// RCS config file. Default: config/rcs.toml if it exists, else the built-in copy
    /// of it (with config/octarm-v.toml).
    #[arg(short, long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Override the config's `arm` file (e.g. config/six-section.toml, the paper's Fig. 6
    /// arm).
    #[arg(long, value_name = "FILE")]
    arm: Option<PathBuf>,
    /// Override link.bind (UDP address:port to listen on).
    #[arg(long, value_name = "ADDR")]
    bind: Option<std::net::SocketAddr>,
    /// Override link.key_file (32-byte pre-shared key; created 0600 if missing).
    #[arg(long, value_name = "FILE")]
    key_file: Option<PathBuf>,
    /// Override log.dir (folder of rcs-<UTC>.mcap).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Do not write a run log.
    #[arg(long)]
    no_log: bool,
    /// Stop by itself after this many seconds (default: run until SIGINT/SIGTERM); a
    /// positive number up to 1e9 (about 31 years).
    #[arg(long, value_name = "SECONDS", value_parser = parse_duration_s)]
    duration_s: Option<Duration>,
    /// Serve the run live to Foxglove over its WebSocket protocol on ADDR (default
    /// 127.0.0.1:8765); off unless given. Open it in Foxglove with
    /// config/foxglove-layout.json (README: "Watching a run in Foxglove").
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = rcs::live_view::DEFAULT_ADDR)]
    foxglove: Option<std::net::SocketAddr>,
    /// Check the configuration, the key and the address, say what a run would create,
    /// and exit without running or writing anything.
    #[arg(long)]
    check: bool,
}

/// Largest `--duration-s` accepted (s).
#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Re-run a recorded run from its log through the same core on the emulated plant and
    /// report the first tick whose setpoints, measured shapes, valve commands or state
    /// differ (exit 1), or that none does (exit 0). With --config or --arm: a what-if
    /// replay of the same operator commands on another configuration, written to a new log
    /// and summarised beside the original.
    Replay {
        /// The RCS log (`logs/rcs-*.mcap`), finished or cut short.
        log: PathBuf,
        /// What-if: this RCS config instead of the logged one (its `arm` file too, unless
        /// --arm is given).
        #[arg(short, long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// What-if: this arm file (same section count) instead of the logged one.
        #[arg(long, value_name = "FILE")]
        arm: Option<PathBuf>,
        /// Where the what-if log goes (default: the config's log.dir).
        #[arg(long, value_name = "DIR")]
        log_dir: Option<PathBuf>,
        /// Write no what-if log.
        #[arg(long)]
        no_log: bool,
        /// Feed the logged sensor readings back instead of re-running the emulated plant
        /// (the default for runs on real hardware): checks the control path only.
        #[arg(long, conflicts_with_all = ["config", "arm"])]
        from_sensors: bool,
    },
    /// Write the valve bus's DBC file (docs/can-protocol.md) for the configured node ids,
    /// manager id, PDO mappings and scaling of [plant.socketcan] (the shipped
    /// config/octarm-valves.dbc is the one for the default configuration).
    Dbc {
        /// RCS configuration (default: config/rcs.toml if present, else the built-in one).
        #[arg(short, long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Where to write it (default: standard output).
        #[arg(short, long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
}

/// `rcs dbc`: the DBC of the configured bus, to `out` or standard output.
fn write_dbc(config: Option<&std::path::Path>, out: Option<&std::path::Path>) -> ExitCode {
    let cfg = match config {
        Some(p) => RcsConfig::load(p),
        None if std::path::Path::new(DEFAULT_CONFIG_PATH).exists() => {
            RcsConfig::load(DEFAULT_CONFIG_PATH.as_ref())
        }
        None => RcsConfig::builtin(),
    };
    let cfg = match cfg {
        Ok(c) => c,
        Err(e) => {
            eprintln!("rcs dbc: error: {e}");
            return ExitCode::from(2);
        }
    };
    let bus = match cfg.plant {
        rcs::config::PlantConfig::SocketCan(c) => c,
        rcs::config::PlantConfig::Emulated(e) => {
            rcs::config::can::SocketCanConfig::default_for(cfg.arm.section_count(), e)
        }
        rcs::config::PlantConfig::Rod(r) => {
            rcs::config::can::SocketCanConfig::default_for(cfg.arm.section_count(), r.emulated)
        }
    };
    let bus = bus.bus;
    let text = valvebus::dbc::dbc(&bus);
    match out {
        Some(p) => match std::fs::write(p, text) {
            Ok(()) => {
                println!(
                    "wrote {} (nodes {:?}, manager {})",
                    p.display(),
                    bus.node_ids(),
                    bus.manager_id
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("rcs dbc: error: writing {}: {e}", p.display());
                ExitCode::from(1)
            }
        },
        None => {
            print!("{text}");
            ExitCode::SUCCESS
        }
    }
}

const MAX_DURATION_S: f64 = 1e9;

/// `--duration-s`: a positive, finite number of seconds up to [`MAX_DURATION_S`]; clap
/// reports anything else as a usage error (exit 2) instead of panicking in the
/// float-to-`Duration` conversion.
fn parse_duration_s(s: &str) -> Result<Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("not a number of seconds: {s:?}"))?;
    if !(v > 0.0 && v <= MAX_DURATION_S) {
        return Err(format!(
            "must be a positive number of seconds up to {MAX_DURATION_S:e}, got {s}"
        ));
    }
    Duration::try_from_secs_f64(v).map_err(|e| format!("{s}: {e}"))
}

fn load(args: &Args) -> Result<RcsConfig, RunError> {
    let mut cfg = match &args.config {
        Some(p) => RcsConfig::load(p)?,
        None if std::path::Path::new(DEFAULT_CONFIG_PATH).exists() => {
            RcsConfig::load(DEFAULT_CONFIG_PATH.as_ref())?
        }
        None => {
            tracing::warn!("no {DEFAULT_CONFIG_PATH} here: using the built-in copy of it");
            RcsConfig::builtin()?
        }
    };
    if let Some(a) = &args.arm {
        cfg.arm = rcs::config::ArmConfig::load(a)?;
        cfg.arm_source.clone_from(a);
    }
    if let Some(b) = args.bind {
        cfg.link.bind = b;
    }
    if let Some(k) = &args.key_file {
        cfg.link.key_file = Some(k.clone());
    }
    if let Some(d) = &args.log_dir {
        cfg.log.dir.clone_from(d);
    }
    if args.no_log {
        cfg.log.enabled = false;
    }
    Ok(cfg)
}

/// `rcs replay`: exit 0 identical (or what-if done; also for a log cut short, up to its last
/// intact chunk), 1 a difference, 2 bad input, 3 a corrupted log (nothing replayed).
fn replay(
    log: &std::path::Path,
    config: Option<&std::path::Path>,
    arm: Option<&std::path::Path>,
    log_dir: Option<&std::path::Path>,
    no_log: bool,
    from_sensors: bool,
) -> ExitCode {
    use rcs::replay::{ReplayPlant, RunSummary, verify, verify_from_sensors, what_if_logged};
    let rec = match rcs::replay::Recording::read(log) {
        Ok(r) => r,
        Err(e @ rcs::replay::ReadError::Corrupted { .. }) => {
            eprintln!("rcs replay: error: {e}");
            return ExitCode::from(3);
        }
        Err(e) => {
            eprintln!("rcs replay: error: {e}");
            return ExitCode::from(2);
        }
    };
    let replayable = rec.replayable().len();
    let extent = match (rec.first_gap, rec.complete) {
        (Some(g), _) => format!(
            "the log lacks tick {g} (records dropped): ticks 1..={} can be replayed",
            g - 1
        ),
        (None, true) => format!("finished log, intact (every CRC checked), {replayable} ticks"),
        (None, false) => {
            format!(
                "log cut short (not finished, no footer): {replayable} ticks up to its last \
                 intact chunk"
            )
        }
    };
    println!("{}: {extent}", log.display());
    if !rec.config_matches_text {
        println!(
            "warning: the run's control settings were edited in code after its files were \
             read; replay uses the file texts in the log, so it may differ"
        );
    }
    if config.is_none() && arm.is_none() {
        let verified = if from_sensors {
            verify_from_sensors(&rec)
        } else {
            verify(&rec)
        };
        return match verified {
            Ok(v) => match v.divergence {
                None => {
                    let on = match v.plant {
                        ReplayPlant::Emulated => "a fresh emulated plant",
                        ReplayPlant::Rod => "a fresh Cosserat-rod plant",
                        ReplayPlant::RecordedSensors => "the logged sensor readings",
                    };
                    let objects = if rec.ticks.iter().any(|t| t.objects.is_some()) {
                        ", disc positions"
                    } else {
                        ""
                    };
                    println!(
                        "replayed {} ticks on {on}: identical bit for bit (state, setpoints, \
                         measured shapes, valve commands{objects})",
                        v.ticks
                    );
                    ExitCode::SUCCESS
                }
                Some(d) => {
                    println!("replay differs from the log; first difference: {d}");
                    ExitCode::from(1)
                }
            },
            Err(e) => {
                eprintln!("rcs replay: error: {e}");
                ExitCode::from(2)
            }
        };
    }
    let other = (|| -> Result<RcsConfig, String> {
        let mut cfg = match config {
            Some(p) => RcsConfig::load(p).map_err(|e| e.to_string())?,
            None => rcs::replay::rerun::logged_config(&rec).map_err(|e| e.to_string())?,
        };
        if let Some(a) = arm {
            cfg.arm = rcs::config::ArmConfig::load(a).map_err(|e| e.to_string())?;
            cfg.arm_source = a.to_path_buf();
        }
        if let Some(d) = log_dir {
            cfg.log.dir = d.to_path_buf();
        }
        if no_log {
            cfg.log.enabled = false;
        }
        Ok(cfg)
    })();
    let other = match other {
        Ok(c) => c,
        Err(e) => {
            eprintln!("rcs replay: error: {e}");
            return ExitCode::from(2);
        }
    };
    match what_if_logged(&rec, &other) {
        Ok(run) => {
            let name = config
                .or(arm)
                .map_or_else(String::new, |p| p.display().to_string());
            println!(
                "what-if: the logged operator commands on {name} (open loop: the operator \
                 watched the original arm)\n"
            );
            print!(
                "{}",
                RunSummary::side_by_side(
                    &run.what_if.logged,
                    "logged run",
                    &run.what_if.replayed,
                    &format!("what-if ({name})"),
                )
            );
            if let Some(p) = run.log_path {
                println!("\nwhat-if log written: {}", p.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("rcs replay: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<(), RunError> {
    let cfg = load(args)?;
    if args.check {
        // Only a plant without hardware is built for the check: opening the CAN bus
        // would start the valve nodes.
        let plant = match cfg.plant {
            rcs::config::PlantConfig::Emulated(_) | rcs::config::PlantConfig::Rod(_) => {
                Some(plant_from_config(&cfg)?)
            }
            _ => None,
        };
        println!("{}", rcs::run::check(&cfg, plant)?);
        return Ok(());
    }
    let plant = plant_from_config(&cfg)?;
    let (prepared, live) = prepare_with_live_view(cfg, plant, args.foxglove)?;
    tracing::info!("{}", prepared.banner());
    if let Some(l) = &live {
        tracing::info!(
            "foxglove live view: ws://{} (Foxglove: Open connection → Foxglove WebSocket)",
            l.addr()
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(|e| RunError::Thread(format!("signal handler: {e}")))?;
    }
    // Under systemd ($NOTIFY_SOCKET): READY=1 after the loop's first tick, WATCHDOG=1 while
    // it ticks, STOPPING=1 at shutdown, from the rcs-notify thread (docs/deploy.md).
    let progress = rcs::notify::LoopProgress::new();
    let notifier = rcs::notify::Notifier::from_env(progress.clone(), Arc::clone(&stop))
        .map_err(|e| RunError::Thread(format!("sd_notify thread: {e}")))?;
    if notifier.is_some() {
        tracing::info!(
            "systemd notify socket found: READY=1 after the first tick{}",
            sd_notify::watchdog_enabled().map_or_else(String::new, |w| format!(
                ", watchdog pings every {} ms while the loop ticks (WatchdogSec {} ms)",
                w.as_millis() / 2,
                w.as_millis()
            ))
        );
    }
    let prepared = prepared.with_progress(progress);
    let handle = prepared.spawn(
        stop,
        RunOptions {
            duration: args.duration_s,
        },
    )?;
    let summary = handle.join();
    if let Some(n) = notifier {
        n.finish();
    }
    let summary = summary?;
    tracing::info!("stopped: {summary}");
    if let Some(l) = live {
        let (sent, dropped) = l.counts();
        let clients = l
            .client_drops()
            .map(|c| rcs::live_view::client_summary(&c))
            .unwrap_or_default();
        tracing::info!(
            "foxglove live view: {sent} messages served, {dropped} dropped by the RCS (queue \
             full); {clients}"
        );
        l.stop();
    }
    for r in &summary.realtime.refused {
        tracing::warn!("{r}");
    }
    if let Some(p) = &summary.log_path {
        tracing::info!("log written: {}", p.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_target(false)
        .init();
    let args = Args::parse();
    if let Some(Cmd::Dbc { config, out }) = &args.command {
        return write_dbc(config.as_deref(), out.as_deref());
    }
    if let Some(Cmd::Replay {
        log,
        config,
        arm,
        log_dir,
        no_log,
        from_sensors,
    }) = &args.command
    {
        return replay(
            log,
            config.as_deref(),
            arm.as_deref(),
            log_dir.as_deref(),
            *no_log,
            *from_sensors,
        );
    }
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rcs: error: {e}");
            ExitCode::from(match e {
                RunError::Config(_)
                | RunError::PlantNotBuilt(_)
                | RunError::CanOpen { .. }
                | RunError::CanStartup { .. } => 2,
                _ => 1,
            })
        }
    }
}
