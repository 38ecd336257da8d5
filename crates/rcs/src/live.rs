//! The live-loop measurement (`rcs-live-loop`, `scripts/live-loop`): the real RCS loop
//! ([`crate::run::Prepared::spawn`]: the `rcs-loop` thread, its wait,
//! [`crate::tick::LoopTick`], the run log on) at a chosen rate and duration, driven by a
//! scripted OCU on loopback, with a bare sleep-until baseline measured **at the same time,
//! on a second thread**.
//!
//! Why a second thread rather than alternating: the loop must run without pauses (a pause
//! of more than `watchdog.stale_ms` would trip the watchdog and change what is measured),
//! and the machine's noise (other builds, the VM's stalls) changes from minute to minute,
//! so only a baseline taken during the same seconds is comparable. The baseline thread
//! gets the same scheduling policy, priority, CPU affinity and memory locking as the loop
//! thread, runs at the same rate with its deadlines about half a period after the loop's
//! (so the two rarely wake together), always with a plain absolute `clock_nanosleep`
//! (`loop.wait = "sleep"` semantics), and does nothing else. Its cost to the loop is one
//! short wake-up per period on a machine with two or more CPUs.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::config::{ArmConfig, PlantConfig, RcsConfig};
use crate::loopback::{LoopbackOcu, moving_command, synthetic_arm_toml};
use crate::plant::emulated::EmulatedPlant;
use crate::run::{RunError, RunOptions, RunSummary, prepare};
use crate::timing::{Clock, Histogram, MonotonicClock, Scheduler, WaitMode};

/// What to run.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// Base configuration (rate, wait, real-time settings are overridden below if set).
    pub config: RcsConfig,
    /// Loop rate (Hz); `None` = the configuration's.
    pub rate_hz: Option<f64>,
    /// How long to run.
    pub duration: Duration,
    /// Use a synthetic arm of this many sections instead of the configured arm.
    pub sections: Option<usize>,
    /// Wait mode; `None` = the configuration's.
    pub wait: Option<WaitMode>,
    /// SCHED_FIFO priority; `None` = the configuration's.
    pub fifo_priority: Option<i32>,
    /// CPU to pin the loop and baseline threads to; `None` = the configuration's.
    pub cpu: Option<usize>,
    /// Lock memory; `None` = the configuration's.
    pub mlockall: Option<bool>,
    /// Scripted OCU command rate (Hz).
    pub ocu_rate_hz: f64,
}

/// Quantiles of one histogram (µs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Quantiles {
    /// Samples.
    pub count: u64,
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Maximum.
    pub max: u64,
}

impl Quantiles {
    /// From a histogram.
    #[must_use]
    pub fn of(h: &Histogram) -> Self {
        Self {
            count: h.count(),
            p50: h.quantile_us(0.5),
            p99: h.quantile_us(0.99),
            p999: h.quantile_us(0.999),
            max: h.max_us(),
        }
    }
}

/// The bare baseline's figures.
#[derive(Debug, Clone)]
pub struct Baseline {
    /// Wake latency.
    pub wake: Quantiles,
    /// Period.
    pub period: Quantiles,
    /// Deadlines it skipped.
    pub skipped: u64,
}

/// What a live run measured.
#[derive(Debug, Clone)]
pub struct LiveReport {
    /// Rate (Hz).
    pub rate_hz: f64,
    /// Duration.
    pub duration: Duration,
    /// Sections of the arm.
    pub sections: usize,
    /// The wait mode used.
    pub wait: WaitMode,
    /// Real-time settings requested (a description).
    pub realtime: String,
    /// The loop's summary.
    pub run: RunSummary,
    /// Loop wake latency.
    pub wake: Quantiles,
    /// Loop period.
    pub period: Quantiles,
    /// The same-run baseline.
    pub baseline: Baseline,
    /// Process CPU time (user + system) over the run (s), all threads.
    pub process_cpu_s: f64,
    /// CPU time of the loop thread (`rcs-loop`) and the seconds it was sampled over (from
    /// 10 % to 90 % of the run), if `/proc` could be read.
    pub loop_cpu: Option<(f64, f64)>,
    /// Telemetry datagrams the scripted OCU received.
    pub telemetry_received: u64,
    /// Commands the scripted OCU sent.
    pub commands_sent: u64,
}

/// CPU time (user + system, s) of this process's thread named `name`, from
/// `/proc/self/task/*/stat` (clock-tick resolution, usually 10 ms).
fn thread_cpu_s(name: &str) -> Option<f64> {
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    for t in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let comm = std::fs::read_to_string(t.path().join("comm")).unwrap_or_default();
        if comm.trim() != name {
            continue;
        }
        let stat = std::fs::read_to_string(t.path().join("stat")).ok()?;
        // Fields after the parenthesised name: state is field 3; utime 14, stime 15.
        let rest = &stat[stat.rfind(')')? + 2..];
        let f: Vec<&str> = rest.split_whitespace().collect();
        let utime: f64 = f.get(11)?.parse().ok()?;
        let stime: f64 = f.get(12)?.parse().ok()?;
        return Some((utime + stime) / hz);
    }
    None
}

fn process_cpu_s() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: valid pointer to a rusage; RUSAGE_SELF always exists.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

/// Runs the live measurement.
pub fn run_live(opts: &LiveOptions) -> Result<LiveReport, RunError> {
    let mut cfg = opts.config.clone();
    if let Some(r) = opts.rate_hz {
        cfg.loop_.rate_hz = r;
    }
    if let Some(n) = opts.sections {
        cfg.arm = ArmConfig::parse("synthetic.toml".as_ref(), &synthetic_arm_toml(n))?;
    }
    if let Some(w) = opts.wait {
        cfg.loop_.wait = w;
    }
    if let Some(p) = opts.fifo_priority {
        cfg.realtime.sched_fifo_priority = Some(p);
    }
    if let Some(c) = opts.cpu {
        cfg.realtime.cpu_affinity = vec![c];
    }
    if let Some(m) = opts.mlockall {
        cfg.realtime.mlockall = m;
    }
    // The concurrent baseline below replaces the start-up one.
    cfg.loop_.baseline_s = 0.0;
    cfg.link.bind = SocketAddr::from(([127, 0, 0, 1], 0));
    let key_path: PathBuf =
        std::env::temp_dir().join(format!("octarm-live-loop-{}.key", std::process::id()));
    cfg.link.key_file = Some(key_path.clone());
    cfg.link.create_key_if_missing = true;
    cfg.log.enabled = true;
    let sections = cfg.arm.section_count();
    let rate_hz = cfg.loop_.rate_hz;
    let period_ns = cfg.loop_.period_ns();
    let realtime = cfg.realtime.clone();
    let realtime_text = format!(
        "SCHED_FIFO {}, CPU {}, mlockall {}",
        realtime
            .sched_fifo_priority
            .map_or_else(|| "off".to_string(), |p| p.to_string()),
        if realtime.cpu_affinity.is_empty() {
            "any".to_string()
        } else {
            format!("{:?}", realtime.cpu_affinity)
        },
        if realtime.mlockall { "on" } else { "off" }
    );
    let wait = cfg.loop_.wait;
    let PlantConfig::Emulated(e) = cfg.plant else {
        return Err(RunError::PlantNotBuilt("socketcan"));
    };
    let plant = EmulatedPlant::new(&cfg.arm, e);
    let prepared = prepare(cfg, plant)?;
    let addr = prepared.local_addr();
    let key = link::keyfile::load(&key_path).map_err(crate::net::NetError::Key)?;
    let _ = std::fs::remove_file(&key_path);

    let done = Arc::new(AtomicBool::new(false));
    // The scripted OCU: handshake, then moving commands at its rate, deadman held.
    let ocu = {
        let done = Arc::clone(&done);
        let rate = opts.ocu_rate_hz.max(1.0);
        std::thread::Builder::new()
            .name("live-ocu".into())
            .spawn(move || -> (u64, u64) {
                let Ok(mut ocu) = LoopbackOcu::new(&key, addr) else {
                    return (0, 0);
                };
                let clock = MonotonicClock;
                let mut sched = Scheduler::new(clock.now(), (1e9 / rate) as u64, 2.0);
                let mut cmd = moving_command(sections, false);
                let mut sent = 0u64;
                let mut hello_at = 0u64;
                let mut k = 0u64;
                while !done.load(Ordering::Relaxed) {
                    clock.sleep_until(sched.deadline());
                    let now = clock.now();
                    sched.on_wake(now);
                    if !ocu.poll() {
                        if hello_at.is_multiple_of(25) {
                            let _ = ocu.send_hello([(hello_at / 25) as u8 + 1; 16], 0);
                        }
                        hello_at += 1;
                        continue;
                    }
                    k += 1;
                    // Release the deadman once after arming (re-arm needs it), then hold.
                    cmd.flags.enable = k > 2;
                    let phase = k as f64 / rate;
                    cmd.stick_x = (phase * 0.7).sin() as f32;
                    cmd.stick_y = (phase * 0.3).cos() as f32;
                    cmd.sent_at_us = now.as_nanos() / 1000;
                    if ocu.send(&mut cmd).is_ok() {
                        sent += 1;
                    }
                }
                ocu.poll();
                (sent, ocu.telemetry_received())
            })
            .map_err(|e| RunError::Thread(e.to_string()))?
    };

    let cpu0 = process_cpu_s();
    let stop = Arc::new(AtomicBool::new(false));
    let t_spawn = MonotonicClock.now();
    let handle = prepared.spawn(
        Arc::clone(&stop),
        RunOptions {
            duration: Some(opts.duration),
        },
    )?;
    // The bare baseline, concurrently, half a period after the loop's grid.
    let baseline = {
        let duration_ns = u64::try_from(opts.duration.as_nanos()).unwrap_or(u64::MAX);
        std::thread::Builder::new()
            .name("live-baseline".into())
            .spawn(move || {
                let _ = crate::rt::apply(&realtime);
                let clock = MonotonicClock;
                let start = t_spawn.plus_nanos(period_ns / 2);
                let end = t_spawn.plus_nanos(duration_ns);
                let mut sched = Scheduler::new(start, period_ns, 2.0);
                let (mut wake, mut period) = (Histogram::new(), Histogram::new());
                while clock.now() < end {
                    clock.sleep_until(sched.deadline());
                    let t = sched.on_wake(clock.now());
                    wake.record_ns(t.wake_latency_ns);
                    period.record_ns(t.period_ns);
                }
                Baseline {
                    wake: Quantiles::of(&wake),
                    period: Quantiles::of(&period),
                    skipped: sched.overruns(),
                }
            })
            .map_err(|e| RunError::Thread(e.to_string()))?
    };
    // The loop thread's own CPU time, sampled inside the run.
    let window = opts.duration.mul_f64(0.8);
    std::thread::sleep(opts.duration.mul_f64(0.1));
    let c0 = thread_cpu_s("rcs-loop");
    std::thread::sleep(window);
    let c1 = thread_cpu_s("rcs-loop");
    let loop_cpu = c0.zip(c1).map(|(a, b)| (b - a, window.as_secs_f64()));
    let run = handle.join()?;
    let process_cpu = process_cpu_s() - cpu0;
    let baseline = baseline
        .join()
        .map_err(|_| RunError::Thread("baseline thread panicked".into()))?;
    done.store(true, Ordering::SeqCst);
    let (commands_sent, telemetry_received) = ocu
        .join()
        .map_err(|_| RunError::Thread("OCU thread panicked".into()))?;
    Ok(LiveReport {
        rate_hz,
        duration: opts.duration,
        sections,
        wait,
        realtime: realtime_text,
        wake: Quantiles::of(&run.wake),
        period: Quantiles::of(&run.period),
        run,
        baseline,
        process_cpu_s: process_cpu,
        loop_cpu,
        telemetry_received,
        commands_sent,
    })
}

fn ratio(a: u64, b: u64) -> String {
    if b == 0 {
        "-".into()
    } else {
        format!("{:.2}", a as f64 / b as f64)
    }
}

impl std::fmt::Display for LiveReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.run;
        let secs = self.duration.as_secs_f64();
        writeln!(
            f,
            "live loop: {} Hz for {:.1} s, {} sections, wait {}, {}, log {}",
            self.rate_hz,
            secs,
            self.sections,
            self.wait.describe(),
            self.realtime,
            r.log_path
                .as_ref()
                .map_or_else(|| "off".to_string(), |p| p.display().to_string())
        )?;
        if !r.realtime.refused.is_empty() {
            writeln!(f, "  REFUSED: {}", r.realtime.refused.join("; "))?;
        }
        writeln!(
            f,
            "  {:<32} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "(us)", "ticks", "p50", "p99", "p99.9", "max"
        )?;
        let row = |f: &mut std::fmt::Formatter<'_>, name: &str, q: &Quantiles| {
            writeln!(
                f,
                "  {:<32} {:>8} {:>8} {:>8} {:>8} {:>8}",
                name, q.count, q.p50, q.p99, q.p999, q.max
            )
        };
        row(f, "loop wake latency", &self.wake)?;
        row(f, "baseline wake latency (bare)", &self.baseline.wake)?;
        writeln!(
            f,
            "  {:<32} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "ratio loop / baseline",
            "",
            ratio(self.wake.p50, self.baseline.wake.p50),
            ratio(self.wake.p99, self.baseline.wake.p99),
            ratio(self.wake.p999, self.baseline.wake.p999),
            ratio(self.wake.max, self.baseline.wake.max)
        )?;
        row(f, "loop period", &self.period)?;
        row(f, "baseline period (bare)", &self.baseline.period)?;
        let period_us = 1e6 / self.rate_hz;
        writeln!(
            f,
            "  loop: skipped deadlines {}, ticks finished after the next deadline {}, work p99 {} us / max {} us ({:.1} % / {:.1} % of the period); baseline skipped deadlines {}",
            r.stats.overruns,
            r.late_finishes,
            r.stats.work_p99_us,
            r.stats.work_max_us,
            100.0 * r.stats.work_p99_us as f64 / period_us,
            100.0 * r.stats.work_max_us as f64 / period_us,
            self.baseline.skipped
        )?;
        writeln!(
            f,
            "  CPU: loop thread {}; time spent spinning (wall) {:.3} s ({:.1} % of the run); process (all threads: loop, log writer, OCU, baseline) {:.3} s ({:.1} % of one CPU)",
            self.loop_cpu.map_or_else(
                || "-".to_string(),
                |(c, w)| format!("{:.1} % of one CPU", 100.0 * c / w)
            ),
            r.wait_spun_ns as f64 * 1e-9,
            100.0 * r.wait_spun_ns as f64 * 1e-9 / secs,
            self.process_cpu_s,
            100.0 * self.process_cpu_s / secs
        )?;
        write!(
            f,
            "  link: {} commands sent, {} accepted, {} rejected; {} telemetry received; watchdog holds {}, faults {}; final state {:?} (fault {:?}); log {}",
            self.commands_sent,
            r.accepted,
            r.rejected_total,
            self.telemetry_received,
            r.holds,
            r.faults,
            r.final_state,
            r.final_fault,
            r.log.as_ref().map_or_else(
                || "off".to_string(),
                |l| format!("{} records written, {} dropped", l.written, l.dropped)
            )
        )
    }
}
