//! `rcs-live-loop`: runs the real RCS loop at a chosen rate and duration, logging on, under
//! a scripted OCU on loopback, and prints period and wake-latency p50/p99/p99.9/max,
//! skipped deadlines and late ticks next to a bare sleep-until baseline measured on a
//! second thread during the same seconds (see `rcs::live`). Usually run through
//! `scripts/live-loop`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, ValueEnum};
use rcs::config::RcsConfig;
use rcs::live::{LiveOptions, run_live};
use rcs::timing::WaitMode;

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Wait {
    Sleep,
    Hybrid,
}

/// Live-loop latency measurement of the RCS against a same-run bare baseline.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// RCS configuration file (default: config/rcs.toml, else the built-in copy).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Loop rate (Hz) (default: loop.rate_hz of the configuration).
    #[arg(long, value_name = "HZ")]
    rate_hz: Option<f64>,
    /// Seconds to run.
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0)]
    duration_s: f64,
    /// A synthetic arm of this many sections (1..=16) instead of the configured arm.
    #[arg(long, value_name = "N")]
    sections: Option<usize>,
    /// Wait mode (default: loop.wait of the configuration).
    #[arg(long, value_enum)]
    wait: Option<Wait>,
    /// Spin time of the hybrid wait (µs) (default: loop.spin_us's default, 200 µs capped
    /// at half a period).
    #[arg(long, value_name = "US")]
    spin_us: Option<f64>,
    /// SCHED_FIFO priority (1..=99) for the loop and baseline threads.
    #[arg(long, value_name = "PRIO")]
    fifo: Option<i32>,
    /// Pin the loop and baseline threads to this CPU.
    #[arg(long, value_name = "CPU")]
    cpu: Option<usize>,
    /// mlockall the process.
    #[arg(long)]
    mlockall: bool,
    /// Override log.dir.
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Scripted OCU command rate (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    ocu_rate_hz: f64,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_target(false)
        .init();
    let a = Args::parse();
    let config = match &a.config {
        Some(p) => RcsConfig::load(p),
        None if std::path::Path::new("config/rcs.toml").exists() => {
            RcsConfig::load("config/rcs.toml".as_ref())
        }
        None => RcsConfig::builtin(),
    };
    let mut config = match config {
        Ok(c) => c,
        Err(e) => {
            eprintln!("rcs-live-loop: error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(d) = &a.log_dir {
        config.log.dir.clone_from(d);
    }
    let bad = |m: &str| {
        eprintln!("rcs-live-loop: error: {m}");
        ExitCode::from(2)
    };
    if !(a.duration_s.is_finite() && a.duration_s > 0.0) {
        return bad("--duration-s must be > 0");
    }
    if a.rate_hz
        .is_some_and(|r| !(r.is_finite() && (1.0..=20_000.0).contains(&r)))
    {
        return bad("--rate-hz must be within [1, 20000]");
    }
    if a.sections.is_some_and(|n| !(1..=16).contains(&n)) {
        return bad("--sections must be within [1, 16]");
    }
    let rate = a.rate_hz.unwrap_or(config.loop_.rate_hz);
    let spin_us = a
        .spin_us
        .unwrap_or(rcs::config::DEFAULT_SPIN_US.min(0.5e6 / rate));
    if !(spin_us.is_finite() && spin_us >= 0.0 && spin_us <= 1e6 / rate) {
        return bad("--spin-us must be within [0, one period]");
    }
    let opts = LiveOptions {
        config,
        rate_hz: a.rate_hz,
        duration: Duration::from_secs_f64(a.duration_s),
        sections: a.sections,
        wait: a.wait.map(|w| match w {
            Wait::Sleep => WaitMode::Sleep,
            Wait::Hybrid => WaitMode::Hybrid {
                spin_ns: (spin_us * 1000.0) as u64,
            },
        }),
        fifo_priority: a.fifo,
        cpu: a.cpu,
        mlockall: a.mlockall.then_some(true),
        ocu_rate_hz: a.ocu_rate_hz,
    };
    match run_live(&opts) {
        Ok(r) => {
            println!("{r}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("rcs-live-loop: error: {e}");
            ExitCode::FAILURE
        }
    }
}
