//! Tests of the safety state machine: every transition of the diagram in `mod.rs`, e-stop
//! in every state, late commands, sessions and re-arm, with time passed in by hand.

use super::*;
use crate::plant::PlantFault;

const MS: u64 = 1_000_000;

fn sm(action: EstopAction) -> Safety {
    Safety::new(WatchdogConfig::DEFAULT, action)
}
fn cmd(enable: bool) -> Option<OperatorFlags> {
    Some(OperatorFlags {
        enable,
        ..OperatorFlags::default()
    })
}
fn t(ms: u64) -> Timestamp {
    Timestamp::from_nanos(ms * MS)
}

#[test]
fn idle_armed_moving_holding_fault_rearm() {
    let mut s = sm(EstopAction::Hold);
    assert_eq!(s.step(t(0), Heard::fresh(None), None).state, State::Idle);
    // Idle never times out.
    assert_eq!(
        s.step(t(10_000), Heard::fresh(None), None).state,
        State::Idle
    );
    let d = s.step(t(10_000), Heard::fresh(cmd(false)), None);
    assert_eq!(
        (d.state, d.changed_from, d.resync),
        (State::Armed, Some(State::Idle), true)
    );
    assert_eq!(
        s.step(t(10_002), Heard::fresh(cmd(true)), None).motion,
        Motion::Move
    );
    // Stale: exactly at 100 ms still fresh, one tick (2 ms) later holding.
    assert_eq!(
        s.step(t(10_102), Heard::fresh(None), None).state,
        State::Moving
    );
    let d = s.step(t(10_104), Heard::fresh(None), None);
    assert_eq!((d.state, d.motion), (State::Holding, Motion::Hold));
    // Fresh command again: resumes.
    assert_eq!(
        s.step(t(10_150), Heard::fresh(cmd(true)), None).state,
        State::Moving
    );
    // Lost: 500 ms after the last command.
    assert_eq!(
        s.step(t(10_650), Heard::fresh(None), None).state,
        State::Holding
    );
    let d = s.step(t(10_652), Heard::fresh(None), None);
    assert_eq!((d.state, d.fault), (State::Fault, Fault::LinkLost));
    // Latched: commands without rearm do nothing; rearm with enable held does nothing.
    assert_eq!(
        s.step(t(11_000), Heard::fresh(cmd(false)), None).state,
        State::Fault
    );
    let held = Some(OperatorFlags {
        enable: true,
        rearm: true,
        estop: false,
    });
    assert_eq!(
        s.step(t(11_002), Heard::fresh(held), None).state,
        State::Fault
    );
    let rearm = Some(OperatorFlags {
        enable: false,
        rearm: true,
        estop: false,
    });
    let d = s.step(t(11_004), Heard::fresh(rearm), None);
    assert_eq!(
        (d.state, d.fault, d.resync),
        (State::Armed, Fault::None, true)
    );
    assert_eq!(
        s.step(t(11_006), Heard::fresh(cmd(true)), None).state,
        State::Moving
    );
}

#[test]
fn enable_held_at_connect_must_be_released_first() {
    let mut s = sm(EstopAction::Hold);
    assert_eq!(
        s.step(t(0), Heard::fresh(cmd(true)), None).state,
        State::Armed
    );
    assert_eq!(
        s.step(t(20), Heard::fresh(cmd(true)), None).state,
        State::Armed
    );
    assert_eq!(
        s.step(t(40), Heard::fresh(cmd(false)), None).state,
        State::Armed
    );
    assert_eq!(
        s.step(t(60), Heard::fresh(cmd(true)), None).state,
        State::Moving
    );
}

#[test]
fn estop_vents_when_configured_and_plant_fault_latches() {
    let mut s = sm(EstopAction::Vent);
    s.step(t(0), Heard::fresh(cmd(false)), None);
    let e = Some(OperatorFlags {
        estop: true,
        ..OperatorFlags::default()
    });
    let d = s.step(t(2), Heard::fresh(e), None);
    assert_eq!(
        (d.state, d.fault, d.motion),
        (State::Fault, Fault::EStop, Motion::Vent)
    );
    let mut h = sm(EstopAction::Hold);
    h.step(t(0), Heard::fresh(cmd(false)), None);
    assert_eq!(h.step(t(2), Heard::fresh(e), None).motion, Motion::Hold);
    let mut p = sm(EstopAction::Hold);
    p.step(t(0), Heard::fresh(cmd(true)), None);
    let d = p.step(
        t(2),
        Heard::fresh(cmd(true)),
        Some(Fault::Plant(PlantFault::SensorDropout)),
    );
    assert_eq!(d.fault, Fault::Plant(PlantFault::SensorDropout));
    // Re-arm is refused while the plant still reports the fault.
    let rearm = Some(OperatorFlags {
        rearm: true,
        ..OperatorFlags::default()
    });
    assert_eq!(
        p.step(
            t(4),
            Heard::fresh(rearm),
            Some(Fault::Plant(PlantFault::SensorDropout))
        )
        .state,
        State::Fault
    );
    assert_eq!(p.step(t(6), Heard::fresh(rearm), None).state, State::Armed);
}

/// Drives a fresh machine into `target` and returns it with the time reached (ms).
fn reach(action: EstopAction, target: &str) -> (Safety, u64) {
    let mut s = sm(action);
    let late = Heard {
        late: true,
        ..Heard::default()
    };
    let mut now = 0;
    let mut at = |s: &mut Safety, ms: u64, h: Heard, p: Option<Fault>| {
        now = ms;
        s.step(t(ms), h, p)
    };
    match target {
        "idle" => {}
        "armed" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
        }
        "moving" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
            at(&mut s, 2, Heard::fresh(cmd(true)), None);
        }
        "holding" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
            at(&mut s, 2, Heard::fresh(cmd(true)), None);
            at(&mut s, 200, Heard::default(), None);
        }
        "link-lost" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
            at(&mut s, 600, Heard::default(), None);
        }
        "commands-late" => {
            at(&mut s, 0, Heard::fresh(cmd(true)), None);
            at(&mut s, 50, late, None);
            at(&mut s, 150, late, None);
        }
        "plant-fault" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
            at(
                &mut s,
                2,
                Heard::fresh(cmd(false)),
                Some(Fault::Plant(PlantFault::Supply)),
            );
        }
        "valve-writes-refused" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
            let f = Fault::ValveWrites(PlantFault::Communication);
            at(&mut s, 2, Heard::fresh(cmd(false)), Some(f));
        }
        "e-stop" => {
            at(&mut s, 0, Heard::fresh(cmd(false)), None);
            let e = Heard {
                estop: true,
                ..Heard::default()
            };
            at(&mut s, 2, e, None);
        }
        other => panic!("no such target {other}"),
    }
    (s, now)
}

const TARGETS: [&str; 9] = [
    "idle",
    "armed",
    "moving",
    "holding",
    "link-lost",
    "commands-late",
    "plant-fault",
    "valve-writes-refused",
    "e-stop",
];

#[test]
fn every_target_state_is_reached() {
    for target in TARGETS {
        let (s, _) = reach(EstopAction::Hold, target);
        let name = if s.state() == State::Fault {
            s.fault().name()
        } else {
            s.state().name()
        };
        assert_eq!(name, target);
    }
}

#[test]
fn estop_is_honoured_in_every_state_with_both_actions() {
    for action in [EstopAction::Hold, EstopAction::Vent] {
        for target in TARGETS {
            for how in ["fresh", "late"] {
                let (mut s, now) = reach(action, target);
                let before = (s.state(), s.fault());
                let heard = if how == "fresh" {
                    Heard::fresh(Some(OperatorFlags {
                        estop: true,
                        ..OperatorFlags::default()
                    }))
                } else {
                    Heard {
                        estop: true,
                        late: true,
                        ..Heard::default()
                    }
                };
                let ctx = format!("{target} {how} {action:?}");
                let d = s.step(t(now + 2), heard, None);
                assert_eq!((d.state, d.fault), (State::Fault, Fault::EStop), "{ctx}");
                let want = match action {
                    EstopAction::Hold => Motion::Hold,
                    EstopAction::Vent => Motion::Vent,
                };
                assert_eq!(d.motion, want, "{ctx}");
                // The fault that e-stop superseded stays visible.
                let earlier = match before {
                    (State::Fault, Fault::EStop) => Fault::None,
                    (State::Fault, f) => f,
                    _ => Fault::None,
                };
                assert_eq!(d.earlier_fault, earlier, "{ctx}");
                // Commands without re-arm, or re-arm with enable held, do not leave it.
                let d = s.step(t(now + 4), Heard::fresh(cmd(false)), None);
                assert_eq!(d.fault, Fault::EStop, "{ctx}");
                assert_eq!(d.motion, want, "{ctx}");
                let held = OperatorFlags {
                    enable: true,
                    rearm: true,
                    estop: false,
                };
                assert_eq!(
                    s.step(t(now + 6), Heard::fresh(Some(held)), None).fault,
                    Fault::EStop,
                    "{ctx}"
                );
                // A late re-arm is not acted on either.
                let late_rearm = Heard {
                    late: true,
                    ..Heard::default()
                };
                assert_eq!(
                    s.step(t(now + 8), late_rearm, None).fault,
                    Fault::EStop,
                    "{ctx}"
                );
                let rearm = OperatorFlags {
                    rearm: true,
                    ..OperatorFlags::default()
                };
                let d = s.step(t(now + 10), Heard::fresh(Some(rearm)), None);
                assert_eq!(
                    (d.state, d.fault, d.earlier_fault, d.resync),
                    (State::Armed, Fault::None, Fault::None, true),
                    "{ctx}"
                );
            }
        }
    }
}

#[test]
fn sustained_lateness_latches_commands_late_and_needs_rearm() {
    let mut s = sm(EstopAction::Hold);
    let late = Heard {
        late: true,
        ..Heard::default()
    };
    s.step(t(0), Heard::fresh(cmd(false)), None);
    assert_eq!(
        s.step(t(20), Heard::fresh(cmd(true)), None).state,
        State::Moving
    );
    // One late command among fresh ones is a hiccup: nothing happens.
    assert_eq!(s.step(t(40), late, None).state, State::Moving);
    assert_eq!(
        s.step(t(60), Heard::fresh(cmd(true)), None).state,
        State::Moving
    );
    // From here every command is late: the last fresh command stays in force for the
    // stale timeout as usual, then the state says why motion stopped.
    for ms in (80..=160).step_by(20) {
        assert_eq!(s.step(t(ms), late, None).state, State::Moving);
    }
    let d = s.step(t(180), late, None);
    assert_eq!((d.state, d.fault), (State::Fault, Fault::CommandsLate));
    // A new session's fresh commands do not resume motion by themselves.
    assert_eq!(
        s.step(t(300), Heard::fresh(cmd(true)), None).state,
        State::Fault
    );
    let rearm = OperatorFlags {
        rearm: true,
        ..OperatorFlags::default()
    };
    assert_eq!(
        s.step(t(320), Heard::fresh(Some(rearm)), None).state,
        State::Armed
    );
    assert_eq!(
        s.step(t(340), Heard::fresh(cmd(true)), None).state,
        State::Moving
    );
}

#[test]
fn link_lost_becomes_commands_late_when_late_commands_arrive() {
    let (mut s, now) = reach(EstopAction::Hold, "link-lost");
    let late = Heard {
        late: true,
        ..Heard::default()
    };
    let d = s.step(t(now + 2), late, None);
    assert_eq!((d.fault, d.fault_changed), (Fault::CommandsLate, true));
}
