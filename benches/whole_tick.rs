//! One whole RCS tick as the loop runs it ([`LoopTick::step`], the very code of
//! `rcs::run::run_loop`), from a signed command waiting in a real loopback UDP socket to
//! the valve command written and the log record enqueued, for 1, 3, 6 and 16 sections
//! (synthetic tapered arms, `rcs::loopback::synthetic_arm_toml`), while moving (curling
//! reach, full stick, a fresh command every tick):
//!
//! - `whole/at_rate`: consecutive ticks, so telemetry (every `rate / telemetry_rate_hz`
//!   ticks) and the Foxglove scene (every `rate / scene_rate_hz`) come at their rates;
//! - `whole/emitting`: every tick also fills, signs and sends telemetry and enqueues the
//!   transforms and the scene (the worst tick between status lines);
//! - `whole/status`: as `emitting`, and every tick also closes the statistics window (the
//!   status line, once per `loop.status_interval_s`);
//! - `whole/no_log`: `at_rate` with the run log off (the log's share, by difference);
//! - `whole/rod_at_rate`: `at_rate` on the Cosserat-rod plant of `config/rod.toml` (3 and
//!   6 sections, 8 elements each, one free disc beside the arm, so contact, the disc
//!   positions every tick and the physics record at the scene rate are in the tick).
//!
//! Each part of the tick is also timed alone, in the same run: `net_drain` (recvmsg of
//! one datagram + verify + session/sequence + delay gate + the `WouldBlock` recvmsg that
//! ends the drain), `link_accept` (parse + HMAC verify + session checks from bytes),
//! `delay_gate`, `safety_step`, `synergy_step`, `clamp_lengths` (clamp to feasible,
//! shape → lengths), `controller`, `sensors_estimate` (plausibility, model gate and
//! Kalman filter of every actuator, issue 19), `plant` (emulator advance + read + valve write),
//! `core_tick` (all of the core), `telemetry_sign` (fill + emit + HMAC sign),
//! `telemetry_send` (the same plus the sendto), `log_enqueue` (build the arm record +
//! enqueue). Baselines in the same run: `baseline/clock_read` and `baseline/clock_pair`
//! (the two clock reads every `iter_custom` figure includes: `whole/*` and `net_drain`).
//!
//! The command is signed and sent outside the timed region (that is the OCU's work); the
//! run log's writer thread runs as in the RCS and competes for the CPU. When the writer
//! falls behind, records are dropped (counted, never blocking): the figure printed at the
//! end says how many, since a dropped enqueue is slightly cheaper than a queued one.
//!
//! Run: `cargo bench --bench whole_tick` (about 4 minutes; add
//! `-- 'whole/at_rate'` to select, `--warm-up-time 1 --measurement-time 3` to lengthen).
use std::hint::black_box;
use std::time::Duration;

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use octarm::link::{Command, CommandAcceptor, Key, MAX_DATAGRAM_LEN, Telemetry, TelemetryReceiver};
use octarm::rcs::config::{ArmConfig, PlantConfig, RcsConfig};
use octarm::rcs::control::{Controller, shapes_to_setpoints};
use octarm::rcs::core::Core;
use octarm::rcs::logrec::{self, LogRecord};
use octarm::rcs::loopback::{LoopbackOcu, moving_command, synthetic_arm_toml};
use octarm::rcs::net::{DelayGate, LinkCounters, Net};
use octarm::rcs::plant::emulated::EmulatedPlant;
use octarm::rcs::plant::rod::RodPlant;
use octarm::rcs::plant::{Plant, Reading};
use octarm::rcs::run::{arm_record, fill_telemetry, prepare};
use octarm::rcs::state::{Heard, OperatorFlags, Safety};
use octarm::rcs::tick::LoopTick;
use octarm::rcs::timing::{Clock, MonotonicClock, StatsSnapshot, TickTiming, Timestamp};
use octarm::synergy::{Engine, Input, ModeId, SectionSet, Speeds};

const SECTIONS: [usize; 4] = [1, 3, 6, 16];
/// The tick's period as the loop would report it (1 kHz).
const PERIOD_NS: u64 = 1_000_000;

fn timing(now: Timestamp) -> TickTiming {
    timing_at(now, PERIOD_NS)
}

fn timing_at(now: Timestamp, period_ns: u64) -> TickTiming {
    TickTiming {
        deadline: now,
        wake_latency_ns: 0,
        period_ns,
        missed: 0,
        dt_ns: period_ns,
    }
}

/// The rod plant's tick: `config/rod.toml`'s 500 Hz (the plant integrates over it).
const ROD_PERIOD_NS: u64 = 2_000_000;

fn config(n: usize, dir: &std::path::Path) -> RcsConfig {
    let mut cfg = RcsConfig::builtin().expect("built-in config");
    cfg.arm = ArmConfig::parse("synthetic.toml".as_ref(), &synthetic_arm_toml(n)).expect("arm");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.link.create_key_if_missing = true;
    cfg.log.dir = dir.join("logs");
    cfg
}

/// The rod plant's configuration on the synthetic arm of `n` sections, with a free disc
/// beside the arm's middle.
fn rod_config(n: usize, dir: &std::path::Path) -> RcsConfig {
    let arm = format!(
        "{}\n[[disc]]\ncentre_x_m = 0.2\ncentre_z_m = {}\nradius_m = 0.1\nmass_kg = 0.5\nfriction = 0.3\n",
        synthetic_arm_toml(n),
        0.15 * n as f64
    );
    let mut cfg =
        RcsConfig::from_strs(include_str!("../config/rod.toml"), &arm).expect("rod config");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.join("link.key"));
    cfg.link.create_key_if_missing = true;
    cfg.log.dir = dir.join("logs");
    cfg
}

fn rod(cfg: &RcsConfig) -> RodPlant {
    let PlantConfig::Rod(r) = cfg.plant else {
        panic!("rod plant")
    };
    RodPlant::new(&cfg.arm, &r).expect("rod plant")
}

fn emulated(cfg: &RcsConfig) -> EmulatedPlant {
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated plant")
    };
    EmulatedPlant::new(&cfg.arm, e)
}

#[derive(Clone, Copy, PartialEq)]
enum Variant {
    AtRate,
    Emitting,
    Status,
    NoLog,
}

/// A prepared RCS (real socket, key file, run log) as its loop holds it, with a scripted
/// OCU on loopback that has completed the handshake and armed the arm: moving.
struct Rig<P: Plant = EmulatedPlant> {
    body: LoopTick<P>,
    log: Option<runlog::RunLog<LogRecord>>,
    ocu: LoopbackOcu,
    cmd: Command,
    missed_commands: u64,
    /// The tick's period handed to the plant and the controller (ns).
    period_ns: u64,
    /// Every timed tick (ns): the per-tick median and p99 printed at the end are robust
    /// to the preemptions that inflate criterion's per-sample means on a shared machine.
    samples: Vec<u64>,
    _dir: tempfile::TempDir,
}

impl Rig {
    fn new(n: usize, variant: Variant) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = config(n, dir.path());
        Rig::with(n, variant, dir, cfg, emulated, PERIOD_NS)
    }
}

impl Rig<RodPlant> {
    fn rod(n: usize) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = rod_config(n, dir.path());
        Rig::with(n, Variant::AtRate, dir, cfg, rod, ROD_PERIOD_NS)
    }
}

impl<P: Plant> Rig<P> {
    fn with(
        n: usize,
        variant: Variant,
        dir: tempfile::TempDir,
        mut cfg: RcsConfig,
        plant: fn(&RcsConfig) -> P,
        period_ns: u64,
    ) -> Self {
        let rate = cfg.loop_.rate_hz;
        match variant {
            Variant::AtRate => {}
            Variant::NoLog => cfg.log.enabled = false,
            Variant::Emitting => {
                cfg.link.telemetry_rate_hz = rate;
                cfg.log.scene_rate_hz = rate;
            }
            Variant::Status => {
                cfg.link.telemetry_rate_hz = rate;
                cfg.log.scene_rate_hz = rate;
                cfg.loop_.status_interval_s = 1.0 / rate;
            }
        }
        let key_path = cfg.link.key_file.clone().expect("key path");
        let plant = plant(&cfg);
        let p = prepare(cfg, plant).expect("prepare");
        let addr = p.local_addr();
        let key = octarm::link::keyfile::load(&key_path).expect("key");
        let clock = MonotonicClock;
        let (body, log) = LoopTick::from_prepared(p, clock.now());
        let mut rig = Self {
            body,
            log,
            ocu: LoopbackOcu::new(&key, addr).expect("ocu socket"),
            cmd: moving_command(n, false),
            missed_commands: 0,
            period_ns,
            samples: Vec::with_capacity(1 << 20),
            _dir: dir,
        };
        rig.ocu.send_hello([7; 16], 0).expect("hello");
        for _ in 0..2000 {
            rig.tick_untimed();
            if rig.ocu.poll() {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(rig.ocu.poll(), "no Welcome on loopback");
        for enable in [false, true, true] {
            rig.cmd.flags.enable = enable;
            rig.send_command();
            rig.tick_untimed();
        }
        assert_eq!(
            rig.body.core().state(),
            octarm::rcs::state::State::Moving,
            "armed and moving"
        );
        rig
    }

    fn send_command(&mut self) {
        self.cmd.sent_at_us = MonotonicClock.now().as_nanos() / 1000;
        self.ocu.send(&mut self.cmd).expect("send");
    }

    fn tick_untimed(&mut self) {
        let now = MonotonicClock.now();
        self.body.step(
            &MonotonicClock,
            now,
            &timing_at(now, self.period_ns),
            &mut |_| {},
        );
    }

    /// `iters` ticks, each with a fresh command waiting; the time of the ticks alone.
    fn run(&mut self, iters: u64) -> Duration {
        let clock = MonotonicClock;
        let mut total_ns = 0u64;
        for k in 0..iters {
            self.send_command();
            if k % 64 == 0 {
                self.ocu.poll(); // the OCU reads its telemetry (untimed)
            }
            let now = clock.now();
            let out = self
                .body
                .step(&clock, now, &timing_at(now, self.period_ns), &mut |_| {});
            let ns = clock.now().as_nanos() - now.as_nanos();
            total_ns += ns;
            if self.samples.len() < self.samples.capacity() {
                self.samples.push(ns);
            }
            if !out.command {
                self.missed_commands += 1;
            }
            black_box(out);
        }
        Duration::from_nanos(total_ns)
    }
}

fn whole(c: &mut Criterion) {
    let mut group = c.benchmark_group("whole");
    let mut notes = Vec::new();
    for (name, variant) in [
        ("at_rate", Variant::AtRate),
        ("emitting", Variant::Emitting),
        ("status", Variant::Status),
        ("no_log", Variant::NoLog),
    ] {
        for n in SECTIONS {
            let mut rig = Rig::new(n, variant);
            group.bench_function(BenchmarkId::new(name, n), |b| b.iter_custom(|i| rig.run(i)));
            let ticks = rig.body.ticks();
            let dropped = rig.body.log_dropped();
            let accepted = rig.body.accepted();
            let s = &mut rig.samples;
            s.sort_unstable();
            // A benchmark left out by a criterion filter timed nothing: no note.
            if let (Some(p50), Some(p90), Some(p99)) = (
                quantile_us(s, 0.5),
                quantile_us(s, 0.9),
                quantile_us(s, 0.99),
            ) {
                notes.push(format!(
                    "whole/{name}/{n}: per-tick median {p50:.2} us, p90 {p90:.2} us, p99 {p99:.2} us over {} timed ticks; {ticks} ticks, {accepted} commands accepted, {} ticks without a command, {dropped} log records dropped, {} telemetry datagrams received",
                    s.len(),
                    rig.missed_commands,
                    rig.ocu.telemetry_received(),
                ));
            }
            if let Some(l) = rig.log.take() {
                let _ = l.finish();
            }
        }
    }
    for n in [3, 6] {
        let mut rig = Rig::rod(n);
        group.bench_function(BenchmarkId::new("rod_at_rate", n), |b| {
            b.iter_custom(|i| rig.run(i))
        });
        let s = &mut rig.samples;
        s.sort_unstable();
        if let (Some(p50), Some(p99)) = (quantile_us(s, 0.5), quantile_us(s, 0.99)) {
            notes.push(format!(
                "whole/rod_at_rate/{n}: per-tick median {p50:.2} us, p99 {p99:.2} us over {} timed ticks; {} log records dropped",
                s.len(),
                rig.body.log_dropped(),
            ));
        }
        if let Some(l) = rig.log.take() {
            let _ = l.finish();
        }
    }
    group.finish();
    for n in notes {
        println!("{n}");
    }
}

/// The `f` quantile (0..1) of sorted nanosecond samples, in µs; `None` when nothing was
/// timed (the benchmark was left out by a criterion filter).
fn quantile_us(sorted_ns: &[u64], f: f64) -> Option<f64> {
    let last = sorted_ns.len().checked_sub(1)?;
    let i = ((sorted_ns.len() as f64 * f) as usize).min(last);
    Some(sorted_ns[i] as f64 / 1000.0)
}

/// An in-memory link: an acceptor with a current session and the OCU end that feeds it.
fn memory_link(key: &Key, n: u8) -> (CommandAcceptor, TelemetryReceiver) {
    let mut acc = CommandAcceptor::new(key, n).expect("acceptor");
    let mut ocu = TelemetryReceiver::new(key);
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let len = ocu.hello([1; 16], 0, &mut b).expect("hello");
    let w = acc.on_hello(&b[..len], [2; 16]).expect("welcome");
    ocu.on_welcome(w.as_bytes()).expect("welcome ok");
    let mut c = moving_command(usize::from(n), true);
    let len = ocu.emit_command(&mut c, &mut b).expect("emit");
    acc.accept_command(&b[..len]).expect("first command");
    (acc, ocu)
}

/// A moving core, as in the loop after arming.
fn moving_core(cfg: &RcsConfig) -> (Core<EmulatedPlant>, Command) {
    let n = cfg.arm.section_count();
    let mut core = Core::new(cfg, emulated(cfg)).expect("core");
    let mut c = moving_command(n, false);
    c.sequence = 1;
    core.tick(Timestamp::from_nanos(PERIOD_NS), 0.001, 0.001, Some(&c));
    c.flags.enable = true;
    c.sequence = 2;
    core.tick(Timestamp::from_nanos(2 * PERIOD_NS), 0.001, 0.001, Some(&c));
    (core, c)
}

fn parts(c: &mut Criterion) {
    let mut group = c.benchmark_group("part");
    let clock = MonotonicClock;
    for n in SECTIONS {
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = config(n, dir.path());
        let key = Key::from_bytes([9; 32]);
        let n8 = u8::try_from(n).expect("n");

        // net_drain: a real socket, one signed datagram waiting per tick.
        {
            let gate = DelayGate::from_config(&cfg.watchdog);
            let mut net = Net::bind(cfg.link.bind, &key, n8, gate).expect("bind");
            let mut ocu = LoopbackOcu::new(&key, net.local_addr().expect("addr")).expect("ocu");
            ocu.send_hello([3; 16], 0).expect("hello");
            for _ in 0..2000 {
                net.drain(&clock, |_| {}, |_, _, _| {}, |_| {});
                if ocu.poll() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            assert!(ocu.poll(), "no Welcome");
            let mut cmd = moving_command(n, true);
            let mut missed = 0u64;
            let mut samples: Vec<u64> = Vec::with_capacity(1 << 20);
            group.bench_function(BenchmarkId::new("net_drain", n), |b| {
                b.iter_custom(|iters| {
                    let mut total = 0u64;
                    for _ in 0..iters {
                        cmd.sent_at_us = clock.now().as_nanos() / 1000;
                        ocu.send(&mut cmd).expect("send");
                        let t0 = clock.now();
                        let got = net.drain(&clock, |_| {}, |_, _, _| {}, |_| {});
                        let ns = clock.now().as_nanos() - t0.as_nanos();
                        total += ns;
                        if samples.len() < samples.capacity() {
                            samples.push(ns);
                        }
                        missed += u64::from(got.command.is_none());
                    }
                    Duration::from_nanos(total)
                })
            });
            samples.sort_unstable();
            if let (Some(p50), Some(p99)) =
                (quantile_us(&samples, 0.5), quantile_us(&samples, 0.99))
            {
                println!(
                    "part/net_drain/{n}: per-drain median {p50:.2} us, p99 {p99:.2} us over {} timed drains; {missed} drains found no command",
                    samples.len()
                );
            }

            // telemetry_send: fill + sign + sendto to the peer of the drain above.
            let (core, _) = moving_core(&cfg);
            let mut t = Telemetry::default();
            let stats = StatsSnapshot::default();
            group.bench_function(BenchmarkId::new("telemetry_send", n), |b| {
                b.iter(|| {
                    fill_telemetry(&mut t, &core, 1, &stats, &LinkCounters::default());
                    black_box(net.send_telemetry(&mut t))
                })
            });
        }

        // link_accept: parse + verify from bytes (signed outside the timed routine).
        {
            let (mut acc, mut ocu) = memory_link(&key, n8);
            let mut cmd = moving_command(n, true);
            group.bench_function(BenchmarkId::new("link_accept", n), |b| {
                b.iter_batched(
                    || {
                        let mut buf = [0u8; MAX_DATAGRAM_LEN];
                        let len = ocu.emit_command(&mut cmd, &mut buf).expect("emit");
                        (buf, len)
                    },
                    |(buf, len)| black_box(acc.accept_command(&buf[..len])),
                    BatchSize::SmallInput,
                )
            });
            let (core, _) = moving_core(&cfg);
            let mut t = Telemetry::default();
            let stats = StatsSnapshot::default();
            let mut out = [0u8; MAX_DATAGRAM_LEN];
            group.bench_function(BenchmarkId::new("telemetry_sign", n), |b| {
                b.iter(|| {
                    fill_telemetry(&mut t, &core, 1, &stats, &LinkCounters::default());
                    black_box(acc.emit_telemetry(&mut t, &mut out))
                })
            });
        }

        // delay_gate
        {
            let mut gate = DelayGate::from_config(&cfg.watchdog);
            let mut c = moving_command(n, true);
            let mut k = 0u64;
            group.bench_function(BenchmarkId::new("delay_gate", n), |b| {
                b.iter(|| {
                    k += 1_000;
                    c.sent_at_us = k;
                    let late = gate.observe(black_box(&c), k + 150);
                    black_box(gate.is_late(late))
                })
            });
        }

        // safety_step: a fresh command every tick, moving.
        {
            let mut s = Safety::new(cfg.watchdog, cfg.safety.estop_action);
            let mut k = 0u64;
            let off = OperatorFlags {
                enable: false,
                estop: false,
                rearm: false,
            };
            s.step(Timestamp::from_nanos(1), Heard::fresh(Some(off)), None);
            let on = OperatorFlags {
                enable: true,
                ..off
            };
            group.bench_function(BenchmarkId::new("safety_step", n), |b| {
                b.iter(|| {
                    k += PERIOD_NS;
                    black_box(s.step(
                        Timestamp::from_nanos(k),
                        Heard::fresh(Some(black_box(on))),
                        None,
                    ))
                })
            });
        }

        let (mut core, _) = moving_core(&cfg);
        let geometry = core.geometry().to_vec();
        // synergy_step from the loop's own mid-motion setpoint (restored every step).
        {
            let shapes = core.setpoint().to_vec();
            let mut s = shapes.clone();
            let input = Input {
                stick_x: -1.0,
                stick_y: 0.5,
                dt_s: 0.001,
                active: SectionSet::all(n),
                speeds: Speeds {
                    curvature_rate_per_m_s: 2.0,
                    length_rate_m_s: 0.05,
                },
                ..Input::new(ModeId::CurlingReach, n)
            };
            let mut engine = Engine::new();
            let _ = engine.step(&geometry, &mut s, &input);
            group.bench_function(BenchmarkId::new("synergy_step", n), |b| {
                b.iter(|| {
                    s.copy_from_slice(&shapes);
                    black_box(engine.step(&geometry, black_box(s.as_mut_slice()), &input))
                })
            });
        }

        // clamp_lengths: clamp to feasible + shape -> actuator lengths.
        {
            let shapes = core.setpoint().to_vec();
            let mut s = shapes.clone();
            let mut lengths = vec![0.0; 3 * n];
            group.bench_function(BenchmarkId::new("clamp_lengths", n), |b| {
                b.iter(|| {
                    s.copy_from_slice(&shapes);
                    shapes_to_setpoints(&geometry, black_box(s.as_mut_slice()), &mut lengths);
                    black_box(lengths[0])
                })
            });
        }

        // controller
        {
            let mut ctl = Controller::new(&cfg.arm, cfg.controller);
            let set = core.length_setpoints_m().to_vec();
            let readings: Vec<Reading> = core.readings().to_vec();
            ctl.start_bumpless(&set, &readings);
            let mut valves = vec![0.0; 3 * n];
            group.bench_function(BenchmarkId::new("controller", n), |b| {
                b.iter(|| {
                    ctl.update(black_box(&set), black_box(&readings), 0.001, &mut valves);
                    black_box(valves[0])
                })
            });
        }

        // sensors_estimate: plausibility, model gate and Kalman update of every
        // actuator (`rcs::sensors::Sensors::assess`), on fresh noisy readings each tick.
        {
            let mut plant = emulated(&cfg);
            let mut readings = vec![Reading::MISSING; 3 * n];
            let _ = plant.read(&mut readings);
            let mut sensors = octarm::rcs::sensors::Sensors::new(
                &cfg.arm,
                cfg.safety.sensing,
                cfg.safety.sensor_dropout_ticks,
                cfg.estimator,
            );
            sensors.prime(&readings);
            let applied: Vec<f64> = plant.commands().collect();
            let mut now = Timestamp::from_nanos(0);
            group.bench_function(BenchmarkId::new("sensors_estimate", n), |b| {
                b.iter_batched_ref(
                    || {
                        plant.advance(0.001);
                        let _ = plant.read(&mut readings);
                        readings.clone()
                    },
                    |r| {
                        now = now.plus_nanos(PERIOD_NS);
                        black_box(sensors.assess(now, 0.001, r, &applied))
                    },
                    BatchSize::SmallInput,
                )
            });
        }

        // plant: emulator advance + read + valve write.
        {
            let mut plant = emulated(&cfg);
            let mut readings = vec![Reading::MISSING; 3 * n];
            let valves = core.valves().to_vec();
            group.bench_function(BenchmarkId::new("plant", n), |b| {
                b.iter(|| {
                    plant.advance(0.001);
                    let r = plant.read(&mut readings);
                    let w = plant.write_valves(black_box(&valves));
                    black_box((r, w))
                })
            });
        }

        // core_tick: everything of Core::tick.
        {
            let (mut c2, mut cmd) = moving_core(&cfg);
            let mut k = 3u64;
            group.bench_function(BenchmarkId::new("core_tick", n), |b| {
                b.iter(|| {
                    k += 1;
                    cmd.sequence = k;
                    black_box(c2.tick(
                        Timestamp::from_nanos(k * PERIOD_NS),
                        0.001,
                        0.001,
                        Some(black_box(&cmd)),
                    ))
                })
            });
        }

        // log_enqueue: the arm record built from the core and enqueued to a running log.
        {
            let mut b = runlog::RunLogBuilder::<LogRecord>::create(dir.path(), "bench")
                .expect("log")
                .capacity(cfg.log.channel_capacity);
            let mut ids = Vec::new();
            for (topic, schema) in logrec::channels() {
                let id = b.register(
                    topic,
                    &schema.name,
                    &schema.encoding,
                    &schema.data,
                    "protobuf",
                );
                ids.push(id.expect("channel"));
            }
            let log = b.start().expect("start");
            let tx = log.sender();
            let t = timing(Timestamp::from_nanos(0));
            let mut k = 0u64;
            core.tick(Timestamp::from_nanos(3 * PERIOD_NS), 0.001, 0.001, None);
            group.bench_function(BenchmarkId::new("log_enqueue", n), |bch| {
                bch.iter(|| {
                    k += 1;
                    let rec = arm_record(
                        &core,
                        rcs::logrec::ArmLogged::FULL,
                        k,
                        t.deadline,
                        &t,
                        Default::default(),
                    );
                    black_box(tx.send(ids[3], k, LogRecord::Arm(rec)))
                })
            });
            if k > 0 {
                println!(
                    "part/log_enqueue/{n}: {} records sent, {} dropped (queue full: the writer thread was behind)",
                    k,
                    tx.dropped()
                );
            }
            drop(tx);
            let _ = log.finish();
        }
    }
    group.finish();
}

fn baselines(c: &mut Criterion) {
    let clock = MonotonicClock;
    c.bench_function("baseline/clock_read", |b| b.iter(|| black_box(clock.now())));
    c.bench_function("baseline/clock_pair", |b| {
        b.iter_custom(|iters| {
            let mut total = 0u64;
            for _ in 0..iters {
                let t0 = clock.now();
                total += clock.now().as_nanos() - t0.as_nanos();
            }
            Duration::from_nanos(total)
        })
    });
}

fn quick() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50)
}

criterion_group! {
    name = benches;
    config = quick();
    targets = baselines, whole, parts
}
criterion_main!(benches);
