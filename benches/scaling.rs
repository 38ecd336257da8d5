//! Scaling of the RCS with the number of sections, 1..=16: the whole-tick cost (the real
//! per-tick path, `rcs::tick::LoopTick::step`, from a signed command waiting in a loopback
//! socket to the log record enqueued; median and p99 of individually timed ticks) and the
//! live loop's headroom at a chosen rate (`rcs::live::run_live`: the real loop thread with
//! logging on, a scripted OCU, and the same-run bare baseline; headroom = 1 − work p99 /
//! period, the share of the period the tick leaves free; the wake latency p99, which on a
//! shared machine is the OS's and not the loop's, is tabulated beside its same-run
//! baseline). Writes a Markdown table and an SVG plot (plotters, SVG backend).
//!
//! Run: `cargo bench --bench scaling -- [--rate-hz 1000] [--live-s 3] [--ticks 20000]
//! [--out docs/figures]` (about 16 × (live-s + 1) seconds; a bench target so that it
//! builds with the benchmarks' profile and CI compiles it).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

use octarm::link::keyfile;
use octarm::rcs::config::{ArmConfig, PlantConfig, RcsConfig};
use octarm::rcs::live::{LiveOptions, run_live};
use octarm::rcs::loopback::{LoopbackOcu, moving_command, synthetic_arm_toml};
use octarm::rcs::plant::emulated::EmulatedPlant;
use octarm::rcs::run::prepare;
use octarm::rcs::tick::LoopTick;
use octarm::rcs::timing::{Clock, MonotonicClock, TickTiming, Timestamp};
use plotters::prelude::*;

struct Row {
    sections: usize,
    tick_p50_ns: u64,
    tick_p99_ns: u64,
    live_work_p99_us: u64,
    live_wake_p99_us: u64,
    baseline_wake_p99_us: u64,
    headroom: f64,
}

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn config(n: usize, dir: &std::path::Path) -> RcsConfig {
    let mut cfg = RcsConfig::builtin().expect("built-in config");
    cfg.arm = ArmConfig::parse("synthetic.toml".as_ref(), &synthetic_arm_toml(n)).expect("arm");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.log.dir = dir.join("logs");
    cfg
}

/// Median and p99 (ns) of `ticks` whole ticks of an `n`-section arm, moving.
fn whole_tick(n: usize, ticks: usize) -> (u64, u64) {
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = config(n, dir.path());
    let key_path = cfg.link.key_file.clone().expect("key");
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated")
    };
    let plant = EmulatedPlant::new(&cfg.arm, e);
    let p = prepare(cfg, plant).expect("prepare");
    let addr = p.local_addr();
    let key = keyfile::load(&key_path).expect("key");
    let clock = MonotonicClock;
    let (mut body, log) = LoopTick::from_prepared(p, clock.now());
    let mut ocu = LoopbackOcu::new(&key, addr).expect("ocu");
    let timing = |now: Timestamp| TickTiming {
        deadline: now,
        wake_latency_ns: 0,
        period_ns: 1_000_000,
        missed: 0,
        dt_ns: 1_000_000,
    };
    let step = |body: &mut LoopTick<EmulatedPlant>| {
        let now = clock.now();
        let out = body.step(&clock, now, &timing(now), &mut |_| {});
        (clock.now().as_nanos() - now.as_nanos(), out.command)
    };
    ocu.send_hello([5; 16], 0).expect("hello");
    for _ in 0..2000 {
        step(&mut body);
        if ocu.poll() {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut cmd = moving_command(n, false);
    let mut times = Vec::with_capacity(ticks);
    for k in 0..ticks + 2000 {
        cmd.flags.enable = k > 1;
        cmd.sent_at_us = clock.now().as_nanos() / 1000;
        ocu.send(&mut cmd).expect("send");
        if k % 64 == 0 {
            ocu.poll();
        }
        let (ns, got) = step(&mut body);
        assert!(got, "the command waiting in the socket was accepted");
        if k >= 2000 {
            times.push(ns);
        }
    }
    drop(body);
    if let Some(l) = log {
        let _ = l.finish();
    }
    times.sort_unstable();
    (times[times.len() / 2], times[times.len() * 99 / 100])
}

fn plot(
    rows: &[Row],
    rate_hz: f64,
    path: &std::path::Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(350);
    let max_us = rows
        .iter()
        .map(|r| r.tick_p99_ns as f64 / 1000.0)
        .fold(0.0, f64::max)
        * 1.15;
    let mut c = ChartBuilder::on(&top)
        .caption(
            "Whole RCS tick vs sections (median and p99, µs)",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.5f64..16.5, 0.0..max_us.max(1.0))?;
    c.configure_mesh()
        .x_desc("sections")
        .y_desc("µs per tick")
        .draw()?;
    let p50: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.sections as f64, r.tick_p50_ns as f64 / 1000.0))
        .collect();
    let p99: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.sections as f64, r.tick_p99_ns as f64 / 1000.0))
        .collect();
    c.draw_series(LineSeries::new(p50.clone(), &BLUE))?
        .label("median")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    c.draw_series(p50.iter().map(|p| Circle::new(*p, 3, BLUE.filled())))?;
    c.draw_series(LineSeries::new(p99.clone(), &RED))?
        .label("p99")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    c.draw_series(p99.iter().map(|p| Circle::new(*p, 3, RED.filled())))?;
    c.configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;

    let mut h = ChartBuilder::on(&bottom)
        .caption(
            format!("Live-loop headroom at {rate_hz} Hz: 1 − work p99 / period (%)"),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.5f64..16.5, 0.0..100.0)?;
    h.configure_mesh()
        .x_desc("sections")
        .y_desc("% of the period free")
        .draw()?;
    let hr: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.sections as f64, 100.0 * r.headroom))
        .collect();
    h.draw_series(LineSeries::new(hr.clone(), &GREEN))?;
    h.draw_series(hr.iter().map(|p| Circle::new(*p, 3, GREEN.filled())))?;
    root.present()?;
    Ok(())
}

fn main() {
    let rate_hz: f64 = arg("--rate-hz").map_or(1000.0, |s| s.parse().expect("--rate-hz"));
    let live_s: f64 = arg("--live-s").map_or(3.0, |s| s.parse().expect("--live-s"));
    let ticks: usize = arg("--ticks")
        .map_or(20_000, |s| s.parse().expect("--ticks"))
        .max(1);
    let out = PathBuf::from(arg("--out").unwrap_or_else(|| "docs/figures".into()));
    std::fs::create_dir_all(&out).expect("output folder");
    let logs = tempfile::tempdir().expect("tempdir");
    let mut rows = Vec::new();
    for n in 1..=16usize {
        let (p50, p99) = whole_tick(n, ticks);
        let mut base = RcsConfig::builtin().expect("config");
        base.log.dir = logs.path().to_path_buf();
        let r = run_live(&LiveOptions {
            config: base,
            rate_hz: Some(rate_hz),
            duration: Duration::from_secs_f64(live_s),
            sections: Some(n),
            wait: None,
            fifo_priority: None,
            cpu: None,
            mlockall: None,
            ocu_rate_hz: 50.0,
        })
        .expect("live run");
        let period_us = 1e6 / rate_hz;
        let used = r.run.stats.work_p99_us as f64;
        let row = Row {
            sections: n,
            tick_p50_ns: p50,
            tick_p99_ns: p99,
            live_work_p99_us: r.run.stats.work_p99_us,
            live_wake_p99_us: r.wake.p99,
            baseline_wake_p99_us: r.baseline.wake.p99,
            headroom: (1.0 - used / period_us).max(0.0),
        };
        eprintln!(
            "{n:2} sections: tick p50 {:.2} us, p99 {:.2} us; live work p99 {} us, wake p99 {} us (baseline {} us), headroom {:.1} %",
            p50 as f64 / 1000.0,
            p99 as f64 / 1000.0,
            row.live_work_p99_us,
            row.live_wake_p99_us,
            row.baseline_wake_p99_us,
            100.0 * row.headroom
        );
        rows.push(row);
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| sections | whole tick p50 (µs) | whole tick p99 (µs) | live work p99 (µs) | live wake p99 (µs) | baseline wake p99 (µs) | headroom at {rate_hz} Hz |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.2} | {} | {} | {} | {:.1} % |",
            r.sections,
            r.tick_p50_ns as f64 / 1000.0,
            r.tick_p99_ns as f64 / 1000.0,
            r.live_work_p99_us,
            r.live_wake_p99_us,
            r.baseline_wake_p99_us,
            100.0 * r.headroom
        );
    }
    print!("{md}");
    std::fs::write(out.join("scaling.md"), &md).expect("write table");
    let svg = out.join("scaling.svg");
    plot(&rows, rate_hz, &svg).expect("plot");
    eprintln!(
        "wrote {} and {}",
        out.join("scaling.md").display(),
        svg.display()
    );
}
