//! The `ocu` binary: parse arguments, load the config, run the operator loop.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use clap::{Parser, Subcommand};
use ocu::app::{AppError, RunOptions, run};
use ocu::config::{ConfigError, DEFAULT_CONFIG_PATH, OcuConfig};
use ocu::time::SystemClock;

/// octarm operator control unit: drive the RCS from a gamepad, the keyboard or a script,
/// through the octopus-inspired grasp synergies, with a live terminal display of the arm.
#[derive(Debug, Parser)]
#[command(version, about, after_help = AFTER_HELP, args_conflicts_with_subcommands = true)]
struct Args {
    /// Offline tools over run logs (without one, the OCU runs).
    #[command(subcommand)]
    tool: Option<Tool>,
    /// OCU config file (mapping, rates, speeds, alpha). Default: config/ocu.toml if it
    /// exists, else the built-in copy of it.
    #[arg(short, long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Replay a time-stamped script of stick positions and button presses (format: see
    /// docs/ocu-script.md). The run ends at the script's end.
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    /// Run without the terminal display (scripts, CI); status is printed every 2 s.
    #[arg(long)]
    headless: bool,
    /// Do not open a gamepad (keyboard or script only).
    #[arg(long)]
    no_gamepad: bool,
    /// Override link.rcs_address (the RCS's UDP address:port).
    #[arg(long, value_name = "ADDR")]
    rcs: Option<SocketAddr>,
    /// Override link.key_file (the 32-byte pre-shared key, mode 0600).
    #[arg(long, value_name = "FILE")]
    key_file: Option<PathBuf>,
    /// Override log.folder (where ocu-<UTC>.mcap is written).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Do not write a run log.
    #[arg(long)]
    no_log: bool,
    /// Stop after this many seconds (default: until quit/SIGINT). With --script, the
    /// earlier of this and the script's `end` ends the run.
    #[arg(long, value_name = "SECONDS")]
    duration_s: Option<f64>,
    /// Give up if the RCS has not answered the handshake within this many seconds
    /// (default: keep trying).
    #[arg(long, value_name = "SECONDS")]
    connect_timeout_s: Option<f64>,
    /// Check the configuration and exit.
    #[arg(long)]
    check: bool,
}

/// Offline tools over run logs.
#[derive(Debug, Subcommand)]
enum Tool {
    /// Re-feed a recorded session's raw input events (with their logged times) through the
    /// mapping and the operator logic, and check that the same commands come out. Prints
    /// "N commands identical" or the first difference (exit status 4).
    Replay {
        /// The OCU run log (logs/ocu-<UTC>.mcap).
        log: PathBuf,
        /// Replay under this config instead of the one the session ran with (checks a
        /// mapping change against the session).
        #[arg(short, long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Input-to-valve latency of a run: joins the OCU log with the RCS log of the same run
    /// (one machine) and prints p50/p99/max of each stage and end to end
    /// (scripts/latency runs a measurement).
    Latency {
        /// The OCU run log.
        ocu_log: PathBuf,
        /// The RCS run log of the same run.
        rcs_log: PathBuf,
    },
}

const AFTER_HELP: &str = "\
Input: a gamepad (hold the enable button to move; mapping in config/ocu.toml), the keyboard \
in the display (e enable, arrows stick, Tab mode, x e-stop, r re-arm, h all keys, q quit), \
or --script FILE.

Environment:
  OCTARM_KEY_FILE  key file used when link.key_file is \"\" and --key-file is not given
                   (else ${XDG_CONFIG_HOME:-$HOME/.config}/octarm/link.key, where the RCS
                   creates it)
  RUST_LOG         log filter for the messages on stderr (default: info headless, warn
                   with the display)

Exit status:
  0  the run ended normally (script end, q, SIGINT/SIGTERM, --duration-s)
  1  the run failed (socket, terminal, run log, no answer within --connect-timeout-s)
  2  bad arguments, config, key file or script (the message names file, key and line)
  3  a script run ended, but the RCS faulted during it (or was left in a fault), so the
     arm did not follow the script
  4  ocu replay: a command came out differently";

#[derive(Debug, thiserror::Error)]
enum MainError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    App(#[from] AppError),
    #[error("{0}")]
    Args(String),
    #[error(
        "the RCS faulted during the script ({0}): the arm did not follow it \
         (scripts should start with `0.00 rearm`)"
    )]
    ScriptFault(&'static str),
    #[error(transparent)]
    Session(#[from] ocu::session::SessionError),
    #[error(transparent)]
    RcsLog(#[from] ocu::rcs_log::RcsLogError),
    #[error(transparent)]
    Join(#[from] ocu::latency::JoinError),
    #[error("{log}: {diff}")]
    ReplayDiffers {
        log: PathBuf,
        diff: ocu::replay::Difference,
    },
}

fn run_tool(tool: &Tool) -> Result<(), MainError> {
    match tool {
        Tool::Replay { log, config } => {
            let session = ocu::session::read(log)?;
            let cfg = match config {
                Some(p) => OcuConfig::load(p)?,
                None => OcuConfig::parse(
                    &session.run.config_toml,
                    &PathBuf::from(format!(
                        "{} (/ocu/run: {})",
                        log.display(),
                        session.run.config_path
                    )),
                )?,
            };
            match ocu::replay::replay(&session, &cfg) {
                ocu::replay::ReplayOutcome::Identical { commands, inputs } => {
                    println!(
                        "{commands} commands identical ({inputs} input events re-fed) in {}",
                        log.display()
                    );
                    Ok(())
                }
                ocu::replay::ReplayOutcome::Differs(diff) => Err(MainError::ReplayDiffers {
                    log: log.clone(),
                    diff,
                }),
            }
        }
        Tool::Latency { ocu_log, rcs_log } => {
            let session = ocu::session::read(ocu_log)?;
            let rcs = ocu::rcs_log::read(rcs_log)?;
            let report = ocu::latency::join(&session, &rcs)?;
            println!("{report}");
            Ok(())
        }
    }
}

fn secs(name: &str, v: Option<f64>) -> Result<Option<Duration>, MainError> {
    match v {
        None => Ok(None),
        Some(s) if s.is_finite() && s > 0.0 && s < 1e7 => Ok(Some(Duration::from_secs_f64(s))),
        Some(s) => Err(MainError::Args(format!(
            "--{name} must be a positive number of seconds, got {s}"
        ))),
    }
}

fn load(args: &Args) -> Result<OcuConfig, MainError> {
    let mut cfg = match &args.config {
        Some(p) => OcuConfig::load(p)?,
        None if Path::new(DEFAULT_CONFIG_PATH).exists() => {
            OcuConfig::load(Path::new(DEFAULT_CONFIG_PATH))?
        }
        None => OcuConfig::default(),
    };
    if let Some(a) = args.rcs {
        cfg.rcs_address = a;
    }
    if let Some(k) = &args.key_file {
        cfg.key_file = Some(k.clone());
    }
    if let Some(d) = &args.log_dir {
        cfg.log_folder.clone_from(d);
    }
    Ok(cfg)
}

fn run_main(args: &Args) -> Result<(), MainError> {
    if let Some(tool) = &args.tool {
        return run_tool(tool);
    }
    let config = load(args)?;
    let config_path = match &args.config {
        Some(p) => p.display().to_string(),
        None if Path::new(DEFAULT_CONFIG_PATH).exists() => DEFAULT_CONFIG_PATH.to_string(),
        None => "<built-in config/ocu.toml>".to_string(),
    };
    let opts = RunOptions {
        config,
        config_path,
        script: args.script.clone(),
        headless: args.headless,
        no_gamepad: args.no_gamepad,
        no_log: args.no_log,
        duration: secs("duration-s", args.duration_s)?,
        connect_timeout: secs("connect-timeout-s", args.connect_timeout_s)?,
    };
    if args.check {
        let (_, key_path) = ocu::app::load_key(&opts.config)?;
        println!("config OK; key {} OK", key_path.display());
        if let Some(p) = &opts.script {
            let s = ocu::app::load_script(p)?;
            println!(
                "script {} OK: {} events, ends at {:.2} s",
                p.display(),
                s.events.len(),
                s.end.as_secs_f64()
            );
            for w in &s.warnings {
                println!("script warning: {w}");
            }
        }
        if opts.no_log {
            println!("log off");
        } else {
            println!(
                "a run would write {}/ocu-<UTC time>.mcap",
                opts.config.log_folder.display()
            );
        }
        println!("nothing was written");
        return Ok(());
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // In the display, Ctrl-C arrives as a key (raw mode); this covers headless runs.
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            tracing::warn!("cannot install signal handler: {e}");
        }
    }
    let summary = run(&opts, &SystemClock::new(), &stop)?;
    tracing::info!("stopped: {summary}");
    if let Some(p) = &summary.log_path {
        tracing::info!("log written: {}", p.display());
    }
    if let Some(f) = summary.rcs_fault {
        let words = ocu::display::fault_words(f);
        if opts.script.is_some() {
            return Err(MainError::ScriptFault(words));
        }
        tracing::warn!("the RCS faulted during the run: {words}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    // In the display the terminal belongs to the UI: log warnings only, to stderr.
    let default_level = if args.headless || args.check {
        "info"
    } else {
        "warn"
    };
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_level)),
        )
        .with_target(false)
        .with_writer(std::io::stderr)
        .init();
    match run_main(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ocu: error: {e}");
            ExitCode::from(match e {
                MainError::Config(_) | MainError::Args(_) => 2,
                MainError::App(
                    AppError::Key { .. } | AppError::Script { .. } | AppError::ScriptRead { .. },
                ) => 2,
                MainError::App(_)
                | MainError::Session(_)
                | MainError::RcsLog(_)
                | MainError::Join(_) => 1,
                MainError::ScriptFault(_) => 3,
                MainError::ReplayDiffers { .. } => 4,
            })
        }
    }
}
