//! One control tick of the RCS — state machine, synergy step, clamp to feasible, shape →
//! actuator lengths, per-actuator feedforward + PI, emulated plant step (valves and
//! actuators integrated over the 2 ms tick) and sensor read — for the three-section
//! OctArm V arm and the six-section arm, while moving (curling reach, full stick).
//!
//! A bare baseline runs in the same process: `baseline/clock_read` is one read of the
//! monotonic clock, the cheapest thing the loop does every tick, so the tick's own cost
//! can be told from the machine's noise in the same run.
//!
//! Run: `cargo bench --bench control_loop`.
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use octarm::link::{Command, CommandFlags, Mode};
use octarm::rcs::config::{ArmConfig, PlantConfig, RcsConfig};
use octarm::rcs::core::Core;
use octarm::rcs::plant::emulated::EmulatedPlant;
use octarm::rcs::timing::{Clock, MonotonicClock, Timestamp};

const DT_NS: u64 = 2_000_000;

fn moving_core(cfg: &RcsConfig) -> (Core<EmulatedPlant>, Command) {
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated")
    };
    let mut core = Core::new(cfg, EmulatedPlant::new(&cfg.arm, e)).expect("core");
    let n = cfg.arm.section_count();
    let mut c = Command {
        mode: Mode::CurlingReach,
        stick_x: -1.0,
        stick_y: 0.5,
        active_sections: (1u32 << n) - 1,
        max_curvature_rate_per_m_s: 2.0,
        max_length_rate_m_s: 0.05,
        alpha: 1.0,
        flags: CommandFlags {
            enable: false,
            ..CommandFlags::default()
        },
        ..Command::default()
    };
    c.sequence = 1;
    core.tick(Timestamp::from_nanos(DT_NS), 0.002, 0.002, Some(&c));
    c.flags.enable = true;
    c.sequence = 2;
    core.tick(Timestamp::from_nanos(2 * DT_NS), 0.002, 0.002, Some(&c));
    (core, c)
}

fn control_tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("control_tick");
    let three = RcsConfig::builtin().expect("valid");
    let mut six = three.clone();
    six.arm = ArmConfig::parse(
        "six-section.toml".as_ref(),
        include_str!("../config/six-section.toml"),
    )
    .expect("valid");
    for (name, cfg) in [("3_sections", &three), ("6_sections", &six)] {
        let (mut core, mut cmd) = moving_core(cfg);
        let mut k = 3u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                // A fresh command every tick keeps the watchdog happy and the arm moving;
                // the shape wanders between its limits, so every branch is exercised.
                cmd.sequence = k;
                let out = core.tick(
                    Timestamp::from_nanos(k * DT_NS),
                    0.002,
                    0.002,
                    Some(black_box(&cmd)),
                );
                black_box(out)
            });
        });
    }
    group.finish();
    let clock = MonotonicClock;
    c.bench_function("baseline/clock_read", |b| b.iter(|| black_box(clock.now())));
}

criterion_group!(benches, control_tick);
criterion_main!(benches);
