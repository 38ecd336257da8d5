//! `octarm-figures`: record a scripted run and draw it as a filmstrip in the style of the
//! paper's Figs. 3–6 (see the crate docs; `scripts/figures` makes every figure).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

/// Draws RCS run logs as filmstrips in the style of the paper's Figs. 3–6.
#[derive(Debug, Parser)]
#[command(version)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Record a run: a fresh RCS (emulated plant) driven by the OCU replaying a script,
    /// on loopback; prints the RCS log's path.
    Record(RecordArgs),
    /// Draw a filmstrip from an RCS log.
    Draw {
        /// The RCS run log (logs/rcs-YYYYMMDDTHHMMSSZ.mcap).
        log: PathBuf,
        #[command(flatten)]
        draw: DrawArgs,
    },
    /// Print the log's frames every STEP seconds (time, state, mode, stick, each section's
    /// length and curvature), to choose a figure's times.
    Frames {
        /// The RCS run log.
        log: PathBuf,
        /// Seconds between printed frames.
        #[arg(long, default_value_t = 0.5, value_parser = parse_step_s)]
        step_s: f64,
    },
    /// Record, then draw (what scripts/figures runs per figure).
    Make {
        #[command(flatten)]
        record: RecordArgs,
        #[command(flatten)]
        draw: DrawArgs,
    },
}

#[derive(Debug, Args)]
struct RecordArgs {
    /// The arm file (default: the built-in three-section arm, config/octarm-v.toml).
    #[arg(long)]
    arm: Option<PathBuf>,
    /// The OCU script to replay (docs/ocu-script.md).
    #[arg(long)]
    script: PathBuf,
    /// Folder for the RCS log.
    #[arg(long, default_value = "logs/figures")]
    log_dir: PathBuf,
}

#[derive(Debug, Args)]
struct DrawArgs {
    /// Panel times, seconds from the run's first command (as in OCU scripts), comma
    /// separated and increasing, e.g. 6.5,8.5,10.5,12.5.
    #[arg(long, value_delimiter = ',', required = true, value_parser = parse_time_s)]
    times: Vec<f64>,
    /// The figure's title (default: the log's arm name).
    #[arg(long)]
    title: Option<String>,
    /// The SVG file to write.
    #[arg(long)]
    out: PathBuf,
    /// Width of one panel in pixels (default: the strip 880 px wide, the README's width,
    /// panels at least 140 px).
    #[arg(long)]
    panel_width_px: Option<u32>,
    /// Height of the figure in pixels.
    #[arg(long, default_value_t = 420)]
    height_px: u32,
}

fn parse_time_s(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!("`{s}` is not a time in seconds (a number ≥ 0)")),
    }
}

fn parse_step_s(s: &str) -> Result<f64, String> {
    match parse_time_s(s) {
        Ok(t) if t > 0.0 => Ok(t),
        _ => Err(format!("`{s}` is not a positive number of seconds")),
    }
}

fn print_frames(log: &std::path::Path, step_s: f64) -> anyhow::Result<()> {
    let run = figures::read_run(log)?;
    println!(
        "# {}: {} ({} frames)",
        log.display(),
        run.arm_name,
        run.frames.len()
    );
    println!("# t_s state mode stick [length_m curvature_per_m] per section, base first");
    let mut next = f64::NEG_INFINITY;
    for f in &run.frames {
        if f.t_s < next {
            continue;
        }
        next = f.t_s + step_s;
        let (mode, stick) = f.command.as_ref().map_or(("-", "-"), |c| {
            (
                c.mode.as_str(),
                figures::StickDirection::of(c.stick_x, c.stick_y, c.enable).words(),
            )
        });
        let shape: Vec<String> = f
            .shape
            .iter()
            .map(|s| format!("[{:.3} {:+.2}]", s.length_m, s.signed_curvature_per_m))
            .collect();
        println!(
            "{:7.2} {} {mode} {stick} {}",
            f.t_s,
            f.state,
            shape.join(" ")
        );
    }
    Ok(())
}

fn draw(log: &std::path::Path, a: &DrawArgs) -> anyhow::Result<()> {
    let run = figures::read_run(log)?;
    let title = a.title.clone().unwrap_or_else(|| run.arm_name.clone());
    let default = figures::FilmstripSpec::new(title, a.times.clone());
    let spec = figures::FilmstripSpec {
        panel_width_px: a.panel_width_px.unwrap_or(default.panel_width_px),
        height_px: a.height_px,
        ..default
    };
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    }
    let strip = figures::draw_filmstrip(&run.frames, &spec, &a.out)
        .map_err(|e| anyhow::anyhow!("{}: {e}", log.display()))?;
    println!(
        "{}: {} panels from {}",
        a.out.display(),
        strip.panels.len(),
        log.display()
    );
    Ok(())
}

fn record(a: &RecordArgs) -> anyhow::Result<PathBuf> {
    Ok(figures::record::record(
        a.arm.as_deref(),
        &a.script,
        &a.log_dir,
    )?)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Cmd::Record(r) => record(r).map(|p| println!("{}", p.display())),
        Cmd::Draw { log, draw: d } => draw(log, d),
        Cmd::Frames { log, step_s } => print_frames(log, *step_s),
        Cmd::Make { record: r, draw: d } => record(r).and_then(|log| draw(&log, d)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Each error already says what went wrong and where; its sources repeat it.
            eprintln!("octarm-figures: {e}");
            ExitCode::FAILURE
        }
    }
}
