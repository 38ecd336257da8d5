//! The control path in simulated time: the [`Core`] driven tick by tick with a mock
//! clock (timestamps and dt passed in), over the emulated plant and the fault injector.

use link::{Command, CommandFlags, Mode};
use octarm_kin::{PlanarShape, Side};
use proptest::prelude::*;
use rcs::config::RcsConfig;
use rcs::core::{Arrivals, Core};
use rcs::plant::Plant;
use rcs::plant::emulated::EmulatedPlant;
use rcs::plant::faulty::{FaultPlan, FaultyPlant};
use rcs::state::{Fault, Motion, State};
use rcs::timing::Timestamp;

#[path = "tools/core_rig.rs"]
mod core_rig;
use core_rig::{DT_NS, DT_S, Sim, config, emulated};

impl<P: Plant> Sim<P> {
    fn run(&mut self, ticks: u64, cmd: Option<Command>, every: u64) {
        for i in 0..ticks {
            let c = if i % every == 0 { cmd } else { None };
            self.tick(c);
        }
    }
}

fn cmd(mode: Mode, x: f32, y: f32, enable: bool) -> Command {
    Command {
        mode,
        stick_x: x,
        stick_y: y,
        active_sections: 0b111,
        tuned_sections: 0b100,
        wrapping_sections: 0b100,
        direct_section: 2,
        alpha: 1.0,
        max_curvature_rate_per_m_s: 100.0,
        max_length_rate_m_s: 100.0,
        flags: CommandFlags {
            enable,
            estop: false,
            rearm: false,
            sweep_right: false,
        },
        ..Command::default()
    }
}

/// Documented tolerance: from rest, every actuator's true length is within 2 mm of its
/// setpoint 1.5 s (simulated) after a step to a curved shape, and within 0.5 mm after 3 s.
#[test]
fn controller_reaches_shape_setpoint_within_tolerance_and_time() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    let target = [
        PlanarShape {
            length_m: 0.35,
            signed_curvature_per_m: 2.0,
        },
        PlanarShape {
            length_m: 0.30,
            signed_curvature_per_m: -2.5,
        },
        PlanarShape {
            length_m: 0.24,
            signed_curvature_per_m: 3.0,
        },
    ];
    sim.core.set_setpoint(&target);
    let err = |sim: &Sim<EmulatedPlant>| {
        let sp = sim.core.length_setpoints_m().to_vec();
        sim.core
            .plant()
            .true_lengths_m()
            .zip(sp)
            .map(|(l, s)| (l - s).abs())
            .fold(0.0, f64::max)
    };
    sim.run(750, None, 1);
    assert_eq!(sim.core.state(), State::Idle, "idle holds the setpoint");
    assert!(err(&sim) < 2e-3, "after 1.5 s: max error {} m", err(&sim));
    sim.run(750, None, 1);
    assert!(err(&sim) < 5e-4, "after 3 s: max error {} m", err(&sim));
    // The measured shape matches the target.
    for (m, t) in sim.core.measured().iter().zip(&target) {
        assert!((m.length_m - t.length_m).abs() < 1e-3, "{m:?} vs {t:?}");
        assert!(
            (m.signed_curvature_per_m - t.signed_curvature_per_m).abs() < 0.15,
            "{m:?} vs {t:?}"
        );
    }
}

#[test]
fn direct_mode_stick_right_curves_the_tip_right() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    // Arm, release, wait for the estimate to settle (motion waits for it,
    // docs/sensing.md §6a), then move with the stick right for 1 s (commands at 50 Hz).
    // The emulated arm starts straight at mid-stroke, so it can bend at once.
    sim.run(
        settle_ticks(&cfg),
        Some(cmd(Mode::Direct, 0.0, 0.0, false)),
        10,
    );
    assert_eq!(sim.core.state(), State::Armed);
    let before = sim.core.setpoint().to_vec();
    sim.run(500, Some(cmd(Mode::Direct, 1.0, 0.0, true)), 10);
    assert_eq!(sim.core.state(), State::Moving);
    let after = sim.core.setpoint().to_vec();
    assert!(
        after[2].signed_curvature_per_m > before[2].signed_curvature_per_m + 0.5,
        "{after:?}"
    );
    assert_eq!(
        after[0], before[0],
        "direct mode drives only the direct section"
    );
    assert_eq!(after[1], before[1]);
    // Let the plant follow; the measured tip section curves right too.
    sim.run(500, Some(cmd(Mode::Direct, 0.0, 0.0, true)), 10);
    assert!(
        sim.core.measured()[2].signed_curvature_per_m > 0.5,
        "{:?}",
        sim.core.measured()
    );
    // Stick left: curvature decreases.
    let k = sim.core.setpoint()[2].signed_curvature_per_m;
    sim.run(100, Some(cmd(Mode::Direct, -1.0, 0.0, true)), 10);
    assert!(sim.core.setpoint()[2].signed_curvature_per_m < k);
}

/// The emulated arm starts straight at mid-stroke, pre-pressurised (the default
/// `plant.emulated.initial_stroke_fraction = 0.5`), and the RCS holds it there through
/// idle, arming, armed and holding: no venting, no bump.
#[test]
fn pre_pressurised_arm_is_held_where_it_is_until_the_operator_moves_it() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    let start: Vec<f64> = sim.core.plant().true_lengths_m().collect();
    for (i, l) in start.iter().enumerate() {
        let r = cfg.arm.sections[i / 3].geometry.length_limits();
        assert!((l - (r.min_m + r.max_m) / 2.0).abs() < 1e-9, "mid-stroke");
    }
    for s in sim.core.setpoint() {
        assert!(
            s.signed_curvature_per_m.abs() < 0.1,
            "starts straight: {s:?}"
        );
    }
    let mut worst = 0.0f64;
    let mut check = |sim: &Sim<EmulatedPlant>| {
        for (l, l0) in sim.core.plant().true_lengths_m().zip(&start) {
            worst = worst.max((l - l0).abs());
        }
        assert!(
            sim.core.valves().iter().all(|&u| u > 0.1),
            "not vented: {:?}",
            sim.core.valves()
        );
    };
    // Idle for 1 s.
    for _ in 0..500 {
        sim.tick(None);
        check(&sim);
    }
    assert_eq!(sim.core.state(), State::Idle);
    // Arm (resynchronise to the measured shape), stay armed 1 s, then go stale.
    for i in 0..500 {
        let c = (i % 10 == 0).then(|| cmd(Mode::CurlingReach, -1.0, 0.0, false));
        sim.tick(c);
        check(&sim);
    }
    assert_eq!(sim.core.state(), State::Armed);
    for _ in 0..200 {
        sim.tick(None);
        check(&sim);
    }
    assert_eq!(sim.core.state(), State::Holding);
    // Sensor noise is 0.2 mm (the PI follows it a little: ~0.3 mm here). Without the
    // bumpless take-over the controller's model error (5 % stroke gain) moved the arm
    // ~1 mm before the integrator caught up.
    assert!(worst < 5e-4, "the held arm moved {worst} m");
}

/// The paper's Fig. 4 from rest: curling reach with the stick left curls the tip section
/// left first; the base and middle sections do not change until the tip is at its
/// maximum curvature, then the middle section follows.
#[test]
fn curling_reach_from_start_curls_the_tip_left_first() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    // Past the estimator's settling (estimator.settle_ms), when the setpoint stops
    // following the estimate.
    sim.run(300, Some(cmd(Mode::CurlingReach, 0.0, 0.0, false)), 10);
    assert_eq!(sim.core.state(), State::Armed);
    let start = sim.core.setpoint().to_vec();
    let g = sim.core.geometry().to_vec();
    let tip_max = |s: &PlanarShape| {
        g[2].max_planar_curvature_per_m(s.length_m, Side::Left)
            .expect("valid length")
    };
    let mut tip_saturated_at = None;
    for k in 0..2500u64 {
        let c = (k % 10 == 0).then(|| cmd(Mode::CurlingReach, -1.0, 0.0, true));
        sim.tick(c);
        let sp = sim.core.setpoint();
        let tip_left = -sp[2].signed_curvature_per_m;
        if tip_saturated_at.is_none() {
            if tip_left >= tip_max(&sp[2]) - 1e-9 {
                tip_saturated_at = Some(k);
            } else {
                assert_eq!(
                    (sp[0], sp[1]),
                    (start[0], start[1]),
                    "tick {k}: base and middle unchanged while the tip is not saturated"
                );
            }
        }
    }
    assert_eq!(sim.core.state(), State::Moving);
    let k_sat = tip_saturated_at.expect("the tip saturated within 5 s at 3 1/(m s)");
    assert!(
        k_sat > 100,
        "the tip curled gradually (saturated at tick {k_sat})"
    );
    let end = sim.core.setpoint();
    assert!(
        end[2].signed_curvature_per_m < -1.0,
        "tip curls left: {end:?}"
    );
    assert!(
        end[1].signed_curvature_per_m < start[1].signed_curvature_per_m - 0.1,
        "then the middle section curls left: {end:?}"
    );
    // The emulated arm follows: the measured tip is curved left.
    assert!(
        sim.core.measured()[2].signed_curvature_per_m < -1.0,
        "{:?}",
        sim.core.measured()
    );
}

#[test]
fn enable_released_holds_the_shape() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    sim.run(300, Some(cmd(Mode::CurlingReach, 0.0, 0.0, false)), 10);
    sim.run(100, Some(cmd(Mode::CurlingReach, -1.0, 0.0, false)), 10);
    assert_eq!(sim.core.state(), State::Armed);
    let held = sim.core.setpoint().to_vec();
    sim.run(200, Some(cmd(Mode::CurlingReach, -1.0, 1.0, false)), 10);
    assert_eq!(
        sim.core.setpoint(),
        &held[..],
        "no motion without the deadman"
    );
}

#[test]
fn stale_holds_within_one_tick_then_lost_faults_and_rearm_works() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    sim.run(10, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 10);
    sim.tick(Some(cmd(Mode::Direct, 1.0, 0.0, true)));
    let last_cmd_at = sim.now();
    assert_eq!(sim.core.state(), State::Moving);
    // No more commands: still moving up to 100 ms, holding at the first tick after.
    let mut held_at = None;
    for _ in 0..100 {
        let out = sim.tick(None);
        if out.decision.state == State::Holding {
            held_at = Some(sim.now());
            break;
        }
    }
    let held_at = held_at.expect("went to holding");
    let age_ms = held_at.saturating_since(last_cmd_at).as_secs_f64() * 1e3;
    assert!(
        age_ms > 100.0 && age_ms <= 100.0 + 2.0,
        "hold at {age_ms} ms, within one tick of 100 ms"
    );
    let shape = sim.core.setpoint().to_vec();
    sim.run(100, None, 1);
    assert_eq!(sim.core.setpoint(), &shape[..], "holding keeps the shape");
    // Lost at 500 ms.
    let mut faulted_at = None;
    for _ in 0..400 {
        let out = sim.tick(None);
        if out.decision.state == State::Fault {
            faulted_at = Some(sim.now());
            break;
        }
    }
    let age_ms = faulted_at
        .expect("faulted")
        .saturating_since(last_cmd_at)
        .as_secs_f64()
        * 1e3;
    assert!(age_ms > 500.0 && age_ms <= 502.0, "fault at {age_ms} ms");
    assert_eq!(sim.core.fault(), Fault::LinkLost);
    // Latched: fresh commands with enable do not move it.
    sim.run(50, Some(cmd(Mode::Direct, 1.0, 0.0, true)), 5);
    assert_eq!(sim.core.state(), State::Fault);
    assert_eq!(sim.core.setpoint(), &shape[..]);
    // Re-arm (enable released), then move again.
    let mut rearm = cmd(Mode::Direct, 0.0, 0.0, false);
    rearm.flags.rearm = true;
    sim.tick(Some(rearm));
    assert_eq!(
        (sim.core.state(), sim.core.fault()),
        (State::Armed, Fault::None)
    );
    sim.run(100, Some(cmd(Mode::Direct, 1.0, 0.0, true)), 5);
    assert_eq!(sim.core.state(), State::Moving);
}

#[test]
fn estop_vent_relaxes_the_arm() {
    let mut cfg = config();
    cfg.safety.estop_action = rcs::config::EstopAction::Vent;
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    sim.core.set_setpoint(&[
        PlanarShape::straight(0.38),
        PlanarShape::straight(0.32),
        PlanarShape::straight(0.26),
    ]);
    sim.run(1000, None, 1);
    sim.tick(Some(cmd(Mode::Direct, 0.0, 0.0, false)));
    let mut e = cmd(Mode::Direct, 0.0, 0.0, false);
    e.flags.estop = true;
    sim.tick(Some(e));
    assert_eq!(
        (sim.core.state(), sim.core.fault()),
        (State::Fault, Fault::EStop)
    );
    assert!(sim.core.valves().iter().all(|&u| u == 0.0));
    sim.run(1500, None, 1);
    for (i, l) in sim.core.plant().true_lengths_m().enumerate() {
        let min = cfg.arm.sections[i / 3].geometry.length_limits().min_m;
        assert!(l - min < 2e-3, "vented actuator {i} at {l}");
    }
    // Re-arm resynchronises the setpoint to the (relaxed) measured shape: no jump.
    let mut rearm = cmd(Mode::Direct, 0.0, 0.0, false);
    rearm.flags.rearm = true;
    sim.tick(Some(rearm));
    assert_eq!(sim.core.state(), State::Armed);
    assert!(
        (sim.core.setpoint()[0].length_m - 0.30).abs() < 3e-3,
        "{:?}",
        sim.core.setpoint()
    );
}

#[test]
fn sensor_dropout_becomes_a_plant_fault() {
    let cfg = config();
    let plan = FaultPlan {
        dropout_window_s: Some((0.2, 10.0)),
        ..FaultPlan::default()
    };
    let mut sim = Sim::new(&cfg, FaultyPlant::new(emulated(&cfg), plan, 9));
    sim.run(90, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 5);
    assert_eq!(sim.core.state(), State::Armed);
    sim.run(60, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 5);
    assert_eq!(sim.core.state(), State::Fault);
    // Every reading is missing: the first actuator is named, with the reason.
    assert_eq!(
        sim.core.fault(),
        Fault::Sensor {
            actuator: 0,
            reason: rcs::sensors::SensorReason::Missing
        }
    );
    assert!(sim.core.valves().iter().all(|u| u.is_finite()));
}

fn limits_hold<P: Plant>(cfg: &RcsConfig, core: &Core<P>) -> Result<(), TestCaseError> {
    for (g, s) in core.geometry().iter().zip(core.setpoint()) {
        prop_assert!(g.is_planar_feasible(s), "setpoint {s:?} infeasible");
    }
    for (i, l) in core.length_setpoints_m().iter().enumerate() {
        let r = cfg.arm.sections[i / 3].geometry.length_limits();
        prop_assert!(r.contains(*l), "length setpoint {l} outside {r:?}");
    }
    for (i, u) in core.valves().iter().enumerate() {
        let s = &cfg.arm.sections[i / 3];
        let max = s.full_stroke_pressure_kpa / cfg.arm.supply_pressure_kpa;
        prop_assert!((0.0..=max + 1e-12).contains(u), "valve {i} command {u}");
    }
    Ok(())
}

fn any_mode() -> impl Strategy<Value = Mode> {
    (0u8..5).prop_map(|c| Mode::from_code(c).expect("valid code"))
}

fn any_command() -> impl Strategy<Value = Option<Command>> {
    let c = (
        any_mode(),
        -1.0f32..=1.0,
        -1.0f32..=1.0,
        0u32..0x1_0000,
        0u32..0x1_0000,
        0u32..0x1_0000,
        0u8..16,
        0.0f32..20.0,
        0.0f32..1e3,
        0.0f32..10.0,
        any::<[bool; 3]>(),
    );
    prop_oneof![
        1 => Just(None),
        6 => c.prop_map(|(mode, x, y, a, t, w, d, alpha, kr, lr, [en, es, re])| Some(Command {
            mode,
            stick_x: x,
            stick_y: y,
            active_sections: a,
            tuned_sections: t,
            wrapping_sections: w,
            direct_section: d,
            alpha,
            max_curvature_rate_per_m_s: kr,
            max_length_rate_m_s: lr,
            // E-stop rarely, so that sequences also move for long stretches.
            flags: CommandFlags { enable: en || re, estop: es && re && en, rearm: re && !en, sweep_right: false },
            ..Command::default()
        })),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Whatever the commands (modes, masks, speeds far above the caps, flags), stalls
    /// (dt up to 60 ms) and a six-section arm or three: the setpoint stays feasible, the
    /// length setpoints and valve commands within limits, and the emulated actuators
    /// within their stops.
    #[test]
    fn limits_hold_under_random_command_sequences(
        six in any::<bool>(),
        steps in proptest::collection::vec((any_command(), 1u64..30, 1u64..=30), 1..40),
    ) {
        let mut cfg = config();
        if six {
            cfg.arm = rcs::config::ArmConfig::parse(
                std::path::Path::new("six-section.toml"),
                include_str!("../../../config/six-section.toml"),
            ).expect("valid");
        }
        let mut core = Core::new(&cfg, emulated(&cfg)).expect("core");
        let mut now = 0u64;
        let mut seq = 0;
        for (c, hold_ticks, dt_ms) in steps {
            for k in 0..hold_ticks {
                let dt_ns = dt_ms * 1_000_000 / 15; // 66 µs .. 2 ms, and stalls below
                let dt_ns = if k == 0 { dt_ms * 2_000_000 } else { dt_ns.max(100_000) };
                now += dt_ns;
                let cmd = if k % 5 == 0 {
                    c.map(|mut c| { seq += 1; c.sequence = seq; c })
                } else { None };
                let dt_s = dt_ns as f64 * 1e-9;
                core.tick(Timestamp::from_nanos(now), dt_s, dt_s.min(0.004), cmd.as_ref());
                limits_hold(&cfg, &core)?;
            }
        }
        for (i, l) in core.plant().true_lengths_m().enumerate() {
            let r = cfg.arm.sections[i / 3].geometry.length_limits();
            prop_assert!(r.contains(l));
        }
    }
}

/// A stall of the RCS itself (no tick for 300 ms) with a fresh command waiting when it
/// wakes does not trip the watchdog: command age is measured from the drain.
#[test]
fn own_stall_with_fresh_command_waiting_does_not_trip_the_watchdog() {
    let cfg = config();
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    sim.run(
        settle_ticks(&cfg),
        Some(cmd(Mode::Direct, 0.0, 0.0, false)),
        5,
    );
    sim.run(10, Some(cmd(Mode::Direct, 0.0, 1.0, true)), 5);
    assert_eq!(sim.core.state(), State::Moving);
    let before = sim.core.setpoint()[2].length_m;
    sim.k += 150; // 300 ms without a tick
    let mut c = cmd(Mode::Direct, 0.0, 1.0, true);
    sim.seq += 1;
    c.sequence = sim.seq;
    sim.k += 1;
    // The loop bounds the synergy dt to 2 periods, however long the stall.
    let out = sim.core.tick(sim.now(), 0.302, 0.004, Some(&c));
    assert_eq!(out.decision.state, State::Moving);
    let moved = sim.core.setpoint()[2].length_m - before;
    assert!(
        moved > 0.0 && moved <= 0.06 * 0.004 + 1e-9,
        "bounded step {moved}"
    );
}

/// A plant that refuses every valve write for 4 s faults the RCS after
/// `safety.valve_write_failure_ticks` refusals in a row, with the cause; the refusals are
/// counted; re-arm is refused while the writes still fail and works once they succeed.
#[test]
fn a_plant_that_refuses_valve_writes_faults_the_rcs() {
    let cfg = config();
    let limit = u64::from(cfg.safety.valve_write_failure_ticks);
    let plan = FaultPlan {
        refuse_writes_window_s: Some((0.801, 4.801)),
        ..FaultPlan::default()
    };
    let mut sim = Sim::new(&cfg, FaultyPlant::new(emulated(&cfg), plan, 3));
    // Past the estimate's settling (no valve write before it), then moving.
    assert!(settle_ticks(&cfg) < 300);
    sim.run(300, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 5);
    sim.run(100, Some(cmd(Mode::Direct, 0.0, 1.0, true)), 5);
    assert_eq!(sim.core.state(), State::Moving);
    assert_eq!(sim.core.plant_counters().write_failures, 0);
    // 0.8 s: writes start failing. Up to the limit the RCS carries on (a refused write or
    // two is counted, not fatal) ...
    for _ in 0..limit {
        let out = sim.tick(Some(cmd(Mode::Direct, 0.0, 1.0, true)));
        assert!(out.write_refused.is_some());
        assert_eq!(out.decision.state, State::Moving);
    }
    // ... and the next tick faults, naming the cause.
    let out = sim.tick(Some(cmd(Mode::Direct, 0.0, 1.0, true)));
    assert_eq!(out.decision.state, State::Fault);
    assert_eq!(
        out.decision.fault,
        Fault::ValveWrites(rcs::plant::PlantFault::Communication)
    );
    assert!(
        out.decision.fault.to_string().contains("lost contact"),
        "{}",
        out.decision.fault
    );
    // Four seconds of refusals: still in fault; re-arm refused while writes fail.
    let rearm = Command {
        flags: CommandFlags {
            rearm: true,
            ..CommandFlags::default()
        },
        ..cmd(Mode::Direct, 0.0, 0.0, false)
    };
    sim.run(1000, Some(rearm), 5);
    assert_eq!(sim.core.state(), State::Fault);
    let c = sim.core.plant_counters();
    assert!(c.write_failures >= 1000, "{c:?}");
    // 4.8 s: the writes succeed again.
    sim.run(1000, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 5);
    assert_eq!(sim.core.plant_counters().write_failures_in_a_row, 0);
    sim.run(5, Some(rearm), 5);
    // "Plant healthy" for re-arm includes the window: with most of the last
    // `failure_window_ticks` writes refused, a re-arm is still refused ...
    assert!(sim.core.plant_counters().write_failures_in_window > 100);
    assert_eq!(sim.core.state(), State::Fault);
    // ... and accepted once the window has drained.
    sim.run(250, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 5);
    sim.run(5, Some(rearm), 5);
    assert_eq!(sim.core.state(), State::Armed, "{}", sim.core.fault());
}

/// Occasional refused writes (never `valve_write_failure_ticks` in a row) are counted but
/// do not fault.
#[test]
fn occasional_refused_writes_are_counted_not_fatal() {
    let cfg = config();
    let plan = FaultPlan {
        refuse_write_probability: 0.05,
        ..FaultPlan::default()
    };
    let mut sim = Sim::new(&cfg, FaultyPlant::new(emulated(&cfg), plan, 11));
    sim.run(10, Some(cmd(Mode::Direct, 0.0, 0.0, false)), 5);
    sim.run(2000, Some(cmd(Mode::Direct, 0.3, 0.0, true)), 5);
    assert_eq!(sim.core.state(), State::Moving);
    assert!(sim.core.plant_counters().write_failures > 20);
}

/// What arrives in one tick of the random safety sequences.
#[derive(Debug, Clone, Copy)]
enum Arrival {
    Nothing,
    Fresh(Command),
    Late {
        estop: bool,
    },
    /// Nothing for long enough to trip the lost timeout.
    Gap,
}

/// Operator flags as an operator (or a confused client) sends them: mostly enable held
/// or released, re-arm with and without enable, e-stop now and then.
fn any_flags() -> impl Strategy<Value = CommandFlags> {
    let f = |enable, estop, rearm| CommandFlags {
        enable,
        estop,
        rearm,
        sweep_right: false,
    };
    prop_oneof![
        16 => Just(f(true, false, false)),
        8 => Just(f(false, false, false)),
        5 => Just(f(false, false, true)),
        2 => Just(f(true, false, true)),
        1 => Just(f(false, true, false)),
        1 => Just(f(true, true, true)),
    ]
}

fn any_arrival() -> impl Strategy<Value = Arrival> {
    let fresh = (any_command(), any_flags()).prop_map(|(c, flags)| {
        c.map_or(Arrival::Nothing, |c| Arrival::Fresh(Command { flags, ..c }))
    });
    prop_oneof![
        2 => Just(Arrival::Nothing),
        10 => fresh,
        1 => any::<bool>().prop_map(|estop| Arrival::Late { estop }),
        1 => Just(Arrival::Gap),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Long random sequences of authentic commands (fresh and late, any flags), gaps
    /// that trip the watchdog, refused writes, sensor dropouts and an implausible sensor
    /// (full scale, zero, negative, a jump, an impossible pressure, stuck) on a random
    /// actuator from a random time on, with either e-stop action. For every tick:
    /// - an invalid reading is never handed to the controller, and a sensor fault names
    ///   an actuator whose readings were invalid;
    /// - no motion unless the newest fresh command holds enable without e-stop;
    /// - e-stop, fresh or late, is honoured in every state (state, fault and action);
    /// - no exit from e-stop without a fresh re-arm with enable released;
    /// - the setpoint changes only when moving, or by the re-sync on arming;
    /// - no section's setpoint moves faster than its mode's speed cap;
    /// - a new session's first command never moves the arm (the deadman is edge-triggered
    ///   per session).
    #[test]
    fn safety_invariants_hold_for_every_tick(
        vent in any::<bool>(),
        faults in (0.0..0.05f64, 0.0..0.02f64, 0.0..2.0f64, 0.0..0.3f64),
        steps in proptest::collection::vec((any_arrival(), 1u64..40), 1..60),
        sensor in proptest::option::of((0usize..9, 0.0..3.0f64, 0usize..6)),
    ) {
        let mut cfg = config();
        cfg.safety.estop_action = if vent {
            rcs::config::EstopAction::Vent
        } else {
            rcs::config::EstopAction::Hold
        };
        let plan = FaultPlan {
            refuse_write_probability: faults.0,
            dropout_probability: faults.1,
            refuse_writes_window_s: Some((faults.2, faults.2 + faults.3)),
            sensor: sensor.map(|(actuator, from_s, kind)| {
                use rcs::plant::faulty::SensorMisbehaviour as M;
                let kind = [
                    M::Length(6.5535),
                    M::Length(0.0),
                    M::Length(-0.05),
                    M::Length(0.336),
                    M::Pressure(900.0),
                    M::StuckLength,
                ][kind];
                rcs::plant::faulty::SensorInjection { actuator, from_s, kind }
            }),
            ..FaultPlan::default()
        };
        let mut core = Core::new(&cfg, FaultyPlant::new(emulated(&cfg), plan, 5)).expect("core");
        let caps = cfg.synergy.speed_caps;
        let (mut now, mut seq) = (0u64, 0u64);
        let mut newest: Option<Command> = None;
        for (arrival, repeat) in steps {
            let repeat = if matches!(arrival, Arrival::Gap) { 260 } else { repeat };
            for k in 0..repeat {
                now += DT_NS;
                let before_sp = core.setpoint().to_vec();
                let before_fault = core.fault();
                let fresh = match arrival {
                    Arrival::Fresh(mut c) if k % 10 == 0 => {
                        seq += 1;
                        c.sequence = seq;
                        Some(c)
                    }
                    _ => None,
                };
                let (late, late_estop) = match arrival {
                    Arrival::Late { estop } if k % 10 == 0 => (true, estop),
                    _ => (false, false),
                };
                // Now and then the command is the first of a new session.
                let new_session = fresh.is_some() && seq % 7 == 0;
                let arrivals = Arrivals {
                    command: fresh.as_ref(),
                    late,
                    estop: late_estop || fresh.is_some_and(|c| c.flags.estop),
                    new_session,
                };
                if fresh.is_some() {
                    newest = fresh;
                }
                let d = core.tick_arrivals(Timestamp::from_nanos(now), DT_S, DT_S, arrivals).decision;

                if std::env::var_os("SAFETY_COVERAGE").is_some() {
                    eprintln!("COV {:?} {:?} {}", d.state, d.fault, before_fault == Fault::EStop && d.fault != Fault::EStop);
                }
                let sn = core.sensors();
                for i in 0..9 {
                    if !sn.is_valid(i) {
                        prop_assert!(sn.control_readings()[i].length_m.is_nan(), "invalid reading of {} used", i);
                    }
                }
                if d.fault_changed && let Fault::Sensor { actuator, .. } = d.fault {
                    prop_assert!(sn.invalid_total(usize::from(actuator)) > 0);
                }
                if d.motion == Motion::Move {
                    let c = newest.expect("moving needs a command");
                    prop_assert!(c.flags.enable && !c.flags.estop, "moving on {:?}", c.flags);
                }
                if new_session {
                    prop_assert_ne!(d.state, State::Moving, "a new session inherited motion");
                }
                if arrivals.estop {
                    prop_assert_eq!((d.state, d.fault), (State::Fault, Fault::EStop));
                    let want = if vent { Motion::Vent } else { Motion::Hold };
                    prop_assert_eq!(d.motion, want);
                }
                if before_fault == Fault::EStop && d.fault != Fault::EStop {
                    let c = fresh.expect("left e-stop without a fresh command");
                    prop_assert!(c.flags.rearm && !c.flags.enable && !c.flags.estop, "{:?}", c.flags);
                    prop_assert_eq!(d.state, State::Armed);
                }
                if d.motion != Motion::Move && !d.resync {
                    prop_assert_eq!(core.setpoint(), &before_sp[..], "setpoint moved in {:?}", d.state);
                }
                if d.motion == Motion::Move && !d.resync {
                    let mode = core.input().mode;
                    let cap = caps[usize::from(mode.index())];
                    for (i, (a, b)) in before_sp.iter().zip(core.setpoint()).enumerate() {
                        let dk = (b.signed_curvature_per_m - a.signed_curvature_per_m).abs();
                        let ds = (b.length_m - a.length_m).abs();
                        prop_assert!(dk <= cap.curvature_rate_per_m_s * DT_S * (1.0 + 1e-9) + 1e-12,
                            "{:?} section {} curvature moved {} in one tick", mode, i, dk);
                        prop_assert!(ds <= cap.length_rate_m_s * DT_S * (1.0 + 1e-9) + 1e-12,
                            "{:?} section {} length moved {} in one tick", mode, i, ds);
                    }
                }
            }
        }
    }
}

/// Ticks from the start until the estimate has settled (`estimator.settle_ms`) and
/// motion may start, plus a few.
fn settle_ticks(cfg: &rcs::config::RcsConfig) -> u64 {
    (cfg.estimator.settle_ms * 1e6) as u64 / core_rig::DT_NS + 5
}
