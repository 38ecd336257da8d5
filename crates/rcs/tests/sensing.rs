//! What the RCS believes about the arm (issue 19, `docs/sensing.md`), through the core in
//! simulated time over the emulated plant and the fault injector: implausible readings,
//! a stuck or drifting sensor, a missing first reading, failure rates, the time contract.

use link::{Command, CommandFlags, Mode};
use rcs::config::RcsConfig;
use rcs::plant::emulated::EmulatedPlant;
use rcs::plant::faulty::{FaultPlan, FaultyPlant, SensorInjection, SensorMisbehaviour};
use rcs::plant::{Plant, PlantFault};
use rcs::sensors::SensorReason;
use rcs::state::{Fault, State, TimeFault};
use rcs::timing::Timestamp;

#[path = "tools/core_rig.rs"]
mod core_rig;
use core_rig::{DT_NS, DT_S, Sim, config, emulated};

impl<P: Plant> Sim<P> {
    /// `ticks` ticks with `c` every 10th (50 Hz commands).
    fn run(&mut self, ticks: u64, c: Command) {
        for i in 0..ticks {
            self.tick((i % 10 == 0).then_some(c));
        }
    }
}

fn cmd(y: f32, enable: bool) -> Command {
    Command {
        mode: Mode::Direct,
        stick_y: y,
        active_sections: 0b111,
        direct_section: 1,
        alpha: 1.0,
        max_curvature_rate_per_m_s: 50.0,
        max_length_rate_m_s: 1.0,
        flags: CommandFlags {
            enable,
            ..CommandFlags::default()
        },
        ..Command::default()
    }
}

fn rearm() -> Command {
    let mut c = cmd(0.0, false);
    c.flags.rearm = true;
    c
}

fn faulty(cfg: &RcsConfig, plan: FaultPlan) -> FaultyPlant<EmulatedPlant> {
    FaultyPlant::new(emulated(cfg), plan, 5)
}

fn inject(actuator: usize, from_s: f64, kind: SensorMisbehaviour) -> FaultPlan {
    FaultPlan {
        sensor: Some(SensorInjection {
            actuator,
            from_s,
            kind,
        }),
        ..FaultPlan::default()
    }
}

/// Each kind of implausible reading on actuator 4 of a holding (armed, still) arm: no
/// valve moves beyond its hold value, the true arm stays put, and the RCS faults within
/// `sensor_dropout_ticks` naming actuator 4 and the reason.
#[test]
fn implausible_readings_move_no_valve_and_fault_naming_the_actuator() {
    let cfg = config();
    let limit = u64::from(cfg.safety.sensor_dropout_ticks);
    let cases = [
        (
            "CAN full scale",
            SensorMisbehaviour::Length(6.5535),
            SensorReason::LengthOutOfRange,
        ),
        (
            "0.68 m",
            SensorMisbehaviour::Length(0.68),
            SensorReason::LengthOutOfRange,
        ),
        (
            "0.125 m",
            SensorMisbehaviour::Length(0.125),
            SensorReason::LengthOutOfRange,
        ),
        (
            "zero",
            SensorMisbehaviour::Length(0.0),
            SensorReason::LengthOutOfRange,
        ),
        (
            "negative",
            SensorMisbehaviour::Length(-0.05),
            SensorReason::LengthOutOfRange,
        ),
        (
            "too fast (in range)",
            SensorMisbehaviour::Length(0.336),
            SensorReason::LengthTooFast,
        ),
        (
            "missing",
            SensorMisbehaviour::Length(f64::NAN),
            SensorReason::Missing,
        ),
        (
            "pressure 900 kPa",
            SensorMisbehaviour::Pressure(900.0),
            SensorReason::PressureOutOfRange,
        ),
        (
            "pressure -60 kPa",
            SensorMisbehaviour::Pressure(-60.0),
            SensorReason::PressureOutOfRange,
        ),
        (
            "pressure jump",
            SensorMisbehaviour::Pressure(300.0),
            SensorReason::PressureTooFast,
        ),
    ];
    for (name, kind, reason) in cases {
        let from_s = 0.5;
        let mut sim = Sim::new(&cfg, faulty(&cfg, inject(4, from_s, kind)));
        // Armed and holding still until the sensor breaks (0.5 s = 250 ticks).
        sim.run(249, cmd(0.0, false));
        assert_eq!(sim.core.state(), State::Armed, "{name}");
        let hold: Vec<f64> = sim.core.valves().to_vec();
        let truth0: Vec<f64> = sim.core.plant().inner().true_lengths_m().collect();
        let mut faulted_at = None;
        for k in 1..=3 * limit {
            let out = sim.tick((k % 10 == 0).then_some(cmd(0.0, false)));
            for (i, (u, h)) in sim.core.valves().iter().zip(&hold).enumerate() {
                assert!((u - h).abs() < 0.01, "{name}: valve {i} moved {h} -> {u}");
            }
            if out.decision.state == State::Fault && faulted_at.is_none() {
                faulted_at = Some(k);
                assert_eq!(
                    out.decision.fault,
                    Fault::Sensor {
                        actuator: 4,
                        reason
                    },
                    "{name}"
                );
                let text = out.decision.fault.to_string();
                assert!(text.contains("actuator 4"), "{name}: {text}");
            }
        }
        let k = faulted_at.unwrap_or_else(|| panic!("{name}: no fault"));
        assert!(k <= limit, "{name}: faulted after {k} ticks");
        for (i, (l, l0)) in sim
            .core
            .plant()
            .inner()
            .true_lengths_m()
            .zip(&truth0)
            .enumerate()
        {
            assert!(
                (l - l0).abs() < 5e-4,
                "{name}: actuator {i} moved {l0} -> {l}"
            );
        }
        // Counted, per actuator; the others are clean.
        assert!(sim.core.sensors().invalid_total(4) >= limit, "{name}");
        assert_eq!(sim.core.sensors().invalid_total(3), 0, "{name}");
        // A re-arm while the reading is still invalid is refused.
        sim.run(20, rearm());
        assert_eq!(sim.core.state(), State::Fault, "{name}");
    }
}

/// A sensor stuck at a plausible value while its valve moves the actuator, and one
/// drifting away from the truth, are caught by the model gate and fault naming the
/// actuator; meanwhile the healthy sensors of a moving arm never trip it.
#[test]
fn stuck_or_drifting_sensor_faults_by_the_model_gate() {
    let cfg = config();
    let gate = u64::from(cfg.estimator.gate_ticks);
    for (name, kind) in [
        ("stuck", SensorMisbehaviour::StuckLength),
        ("drifting", SensorMisbehaviour::LengthDrift(0.05)),
    ] {
        // Section 1 (actuators 3..6) bends from 0.3 s on; actuator 4's sensor goes bad then.
        let mut sim = Sim::new(&cfg, faulty(&cfg, inject(4, 0.3, kind)));
        sim.run(10, cmd(0.0, false));
        sim.run(10, cmd(0.0, true));
        assert_eq!(sim.core.state(), State::Moving, "{name}");
        let mut fault = None;
        let mut ticks = 0;
        for k in 0..1500 {
            let out = sim.tick((k % 10 == 0).then_some(cmd(1.0, true)));
            ticks = k;
            if out.decision.state == State::Fault {
                fault = Some(out.decision.fault);
                break;
            }
        }
        let fault = fault.unwrap_or_else(|| panic!("{name}: no fault"));
        assert!(
            matches!(
                fault,
                Fault::Sensor {
                    actuator: 4,
                    reason: SensorReason::LengthDisagreesWithModel
                }
            ),
            "{name}: {fault}"
        );
        // The gate needs `gate_ticks` ticks of disagreement beyond the motion it takes
        // to disagree by `gate_length_m`: well under a second here.
        assert!(ticks > gate && ticks < 500, "{name}: after {ticks} ticks");
    }
    // The same motion with healthy sensors, 3 s: no fault, no invalid reading.
    let mut sim = Sim::new(&cfg, faulty(&cfg, FaultPlan::default()));
    sim.run(10, cmd(0.0, false));
    sim.run(10, cmd(0.0, true));
    sim.run(1500, cmd(1.0, true));
    assert_eq!(sim.core.state(), State::Moving, "{}", sim.core.fault());
    assert!((0..9).all(|i| sim.core.sensors().invalid_total(i) == 0));
}

/// No reading, no shape: with every reading missing from the start, the valves are never
/// touched, commands do not arm, and the RCS faults after the start-up timeout naming
/// the actuators; a pre-pressurised arm is not vented.
#[test]
fn a_missing_first_reading_leaves_the_valves_untouched_and_faults_after_the_timeout() {
    let cfg = config();
    let timeout_ticks = (cfg.safety.sensing.sensor_startup_timeout_ms * 1e6) as u64 / DT_NS;
    let plan = FaultPlan {
        dropout_window_s: Some((0.0, 100.0)),
        ..FaultPlan::default()
    };
    let mut sim = Sim::new(&cfg, faulty(&cfg, plan));
    assert!(!sim.core.sensors_ready());
    let before: Vec<f64> = sim.core.plant().inner().commands().collect();
    let p0: Vec<f64> = sim.core.plant().inner().true_pressures_kpa().collect();
    for k in 1..=timeout_ticks {
        let out = sim.tick((k % 10 == 0).then_some(cmd(0.0, false)));
        assert_eq!(out.decision.state, State::Idle, "tick {k}");
    }
    let waiting: Vec<usize> = sim.core.sensors().never_read().collect();
    assert_eq!(waiting, (0..9).collect::<Vec<_>>());
    let out = sim.tick(None);
    assert_eq!(out.decision.state, State::Fault);
    assert_eq!(
        out.decision.fault,
        Fault::SensorsAbsent {
            missing: 9,
            first: 0
        }
    );
    sim.run(500, rearm());
    assert_eq!(sim.core.state(), State::Fault);
    let after: Vec<f64> = sim.core.plant().inner().commands().collect();
    assert_eq!(before, after, "valves touched");
    for (p, q) in p0.iter().zip(sim.core.plant().inner().true_pressures_kpa()) {
        assert!((p - q).abs() < 1e-9, "pressure {p} -> {q}: vented");
    }
}

/// One actuator (3) that never delivers a valid reading: the status names it, the
/// others are not acted on either, and the fault names it; a sensor that boots late
/// (the whole plant silent for 0.4 s) is waited for and then held bumplessly.
#[test]
fn waiting_for_one_actuator_and_a_late_boot() {
    let cfg = config();
    let mut sim = Sim::new(
        &cfg,
        faulty(&cfg, inject(3, 0.0, SensorMisbehaviour::Length(f64::NAN))),
    );
    sim.run(100, cmd(0.0, false));
    assert_eq!(sim.core.state(), State::Idle);
    assert_eq!(sim.core.sensors().never_read().collect::<Vec<_>>(), vec![3]);
    sim.run(500, cmd(0.0, false));
    assert_eq!(
        sim.core.fault(),
        Fault::SensorsAbsent {
            missing: 1,
            first: 3
        }
    );
    let plan = FaultPlan {
        dropout_window_s: Some((0.0, 0.4)),
        ..FaultPlan::default()
    };
    let mut sim = Sim::new(&cfg, faulty(&cfg, plan));
    let truth0: Vec<f64> = sim.core.plant().inner().true_lengths_m().collect();
    sim.run(150, cmd(0.0, false));
    assert_eq!(sim.core.state(), State::Idle);
    sim.run(500, cmd(0.0, false));
    assert_eq!(sim.core.state(), State::Armed, "{}", sim.core.fault());
    for (l, l0) in sim.core.plant().inner().true_lengths_m().zip(&truth0) {
        assert!((l - l0).abs() < 5e-4, "moved {l0} -> {l}");
    }
}

/// 24 refused writes in every 25 never make 25 in a row, but fault under the windowed
/// rule, naming both numbers; re-arm waits for the window to drain.
#[test]
fn twenty_four_of_twenty_five_refusals_fault_under_the_window_rule() {
    let cfg = config();
    let s = cfg.safety.sensing;
    let plan = FaultPlan {
        refuse_writes_of_every: Some((24, 25)),
        ..FaultPlan::default()
    };
    let mut sim = Sim::new(&cfg, faulty(&cfg, plan));
    let mut fault = None;
    for k in 0..2000 {
        let out = sim.tick((k % 10 == 0).then_some(cmd(0.0, false)));
        assert!(out.decision.fault != Fault::ValveWrites(PlantFault::Communication));
        if out.decision.state == State::Fault {
            fault = Some((k, out.decision.fault));
            break;
        }
    }
    let (k, fault) = fault.expect("the window rule trips");
    let Fault::ValveWriteRate {
        refused, window, ..
    } = fault
    else {
        panic!("{fault}")
    };
    assert_eq!(window, s.failure_window_ticks);
    assert!(f64::from(refused) > f64::from(window) * s.valve_write_failure_percent / 100.0);
    // Writes start after the estimate has settled (no valve write before): then the
    // window fills within its length.
    let settle = (cfg.estimator.settle_ms * 1e6) as u64 / DT_NS;
    assert!(
        k < settle + u64::from(s.failure_window_ticks),
        "after {k} ticks"
    );
    assert!(
        fault
            .to_string()
            .contains(&format!("of the last {window} ticks"))
    );
}

/// The time contract: a backward `now`, a step longer than `safety.max_tick_gap_ms` and a
/// non-finite or negative dt each fault (no panic, in debug as in release), and the arm
/// holds; a clean tick after them allows a re-arm.
#[test]
fn backward_or_over_long_time_steps_fault_and_never_panic() {
    let cfg = config();
    type Bad = fn(u64) -> (u64, f64, f64);
    type Want = fn(TimeFault) -> bool;
    let cases: [(&str, Bad, Want); 5] = [
        (
            "backward",
            |now| (now - 3 * DT_NS, DT_S, DT_S),
            |f| matches!(f, TimeFault::Backward { by_us: 6000 }),
        ),
        (
            "to zero",
            |_| (0, DT_S, DT_S),
            |f| matches!(f, TimeFault::Backward { .. }),
        ),
        (
            "long gap",
            |now| (now + 2 * 1_000_000_000, DT_S, DT_S),
            |f| matches!(f, TimeFault::TooLong { .. }),
        ),
        (
            "long dt",
            |now| (now + DT_NS, 5.0, DT_S),
            |f| matches!(f, TimeFault::TooLong { .. }),
        ),
        (
            "nan dt",
            |now| (now + DT_NS, f64::NAN, -1.0),
            |f| f == TimeFault::BadDt,
        ),
    ];
    for (name, bad, want) in cases {
        let mut sim = Sim::new(&cfg, emulated(&cfg));
        sim.run(20, cmd(0.0, false));
        sim.run(50, cmd(0.5, true));
        assert_eq!(sim.core.state(), State::Moving, "{name}");
        let (t, pdt, cdt) = bad(sim.k * DT_NS);
        let out = sim
            .core
            .tick(Timestamp::from_nanos(t), pdt, cdt, Some(&cmd(0.5, true)));
        assert_eq!(out.decision.state, State::Fault, "{name}");
        let Fault::TimeStep(f) = out.decision.fault else {
            panic!("{name}: {}", out.decision.fault)
        };
        assert!(want(f), "{name}: {f:?}");
        assert!(sim.core.valves().iter().all(|u| u.is_finite()), "{name}");
        // Carry on with a clean clock from where the core's time is.
        if t > sim.k * DT_NS {
            sim.k = t / DT_NS;
        }
        sim.run(20, rearm());
        assert_eq!(
            sim.core.state(),
            State::Armed,
            "{name}: {}",
            sim.core.fault()
        );
    }
    // Extreme values: no panic anywhere.
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    for (t, d) in [
        (u64::MAX, f64::INFINITY),
        (0, f64::MAX),
        (u64::MAX / 2, -f64::MAX),
        (1, f64::MIN_POSITIVE),
    ] {
        sim.core.tick(Timestamp::from_nanos(t), d, d, None);
    }
}

/// Settling holds an operator who enables early (`docs/sensing.md` §6a): armed, then
/// enable held with the stick deflected from the first command, the valves keep what they
/// had and the setpoint follows the estimate until `estimator.settle_ms` after the first
/// reading; then the arm moves, from the settled estimate.
#[test]
fn an_operator_who_enables_before_the_estimate_settled_waits_for_it() {
    let cfg = config();
    let settle_ticks = (cfg.estimator.settle_ms * 1e6 / DT_NS as f64).round() as u64;
    let mut sim = Sim::new(&cfg, emulated(&cfg));
    let held: Vec<f64> = sim.core.plant().commands().collect();
    sim.run(10, cmd(0.0, false));
    assert_eq!(sim.core.state(), State::Armed);
    let l0 = sim.core.setpoint()[1].length_m;
    let mut k = 10;
    while k + 1 < settle_ticks {
        k += 1;
        let out = sim.tick((k % 10 == 0).then_some(cmd(1.0, true)));
        assert!(out.decision.resync, "tick {k}: settling resyncs");
        let now: Vec<f64> = sim.core.plant().commands().collect();
        assert_eq!(now, held, "tick {k}: a valve moved while settling");
        for (s, m) in sim.core.setpoint().iter().zip(sim.core.measured()) {
            assert!(
                (s.length_m - m.length_m).abs() < 1e-9
                    && (s.signed_curvature_per_m - m.signed_curvature_per_m).abs() < 1e-9,
                "tick {k}: setpoint {s:?} is not the estimate {m:?}"
            );
        }
    }
    assert_eq!(
        sim.core.state(),
        State::Moving,
        "enable held: Moving, but waiting"
    );
    // Settled: the held stick lengthens section 1 within a few commands.
    sim.run(100, cmd(1.0, true));
    let l1 = sim.core.setpoint()[1].length_m;
    assert!(l1 > l0 + 0.005, "section 1 setpoint {l0} -> {l1} m");
    let now: Vec<f64> = sim.core.plant().commands().collect();
    assert_ne!(now, held, "control took over after settling");
}
