//! The statements of docs/protocol.md §8.1–8.5 (what the RCS does with a command), each
//! checked on the real control path (`Core` over the emulated plant) in simulated time.

use link::{Command, CommandFlags, Mode};
use rcs::config::{EstopAction, PlantConfig, RcsConfig};
use rcs::core::{Arrivals, Core};
use rcs::plant::emulated::EmulatedPlant;
use rcs::state::{Fault, Motion, State};
use rcs::timing::Timestamp;

const DT_NS: u64 = 2_000_000;
const DT_S: f64 = 0.002;

struct Sim {
    core: Core<EmulatedPlant>,
    k: u64,
    seq: u64,
}

fn flags(enable: bool, estop: bool, rearm: bool) -> CommandFlags {
    CommandFlags {
        enable,
        estop,
        rearm,
        sweep_right: false,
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
        max_curvature_rate_per_m_s: 2.0,
        max_length_rate_m_s: 0.04,
        flags: flags(enable, false, false),
        ..Command::default()
    }
}

impl Sim {
    fn new(action: EstopAction) -> Self {
        let mut cfg = RcsConfig::builtin().expect("shipped config");
        cfg.safety.estop_action = action;
        // These statements are about the state machine: no settling of the estimate
        // (docs/sensing.md §3) in between.
        cfg.estimator.settle_ms = 0.0;
        let PlantConfig::Emulated(e) = cfg.plant else {
            panic!("emulated by default")
        };
        Self {
            core: Core::new(&cfg, EmulatedPlant::new(&cfg.arm, e)).expect("core"),
            k: 0,
            seq: 0,
        }
    }

    /// One tick with `arrivals`' command (sequence stamped here).
    fn tick_with(&mut self, c: Option<Command>, late: bool, estop: bool, new_session: bool) {
        self.k += 1;
        let c = c.map(|mut c| {
            self.seq += 1;
            c.sequence = self.seq;
            c
        });
        let a = Arrivals {
            command: c.as_ref(),
            late,
            estop: estop || c.is_some_and(|c| c.flags.estop),
            new_session,
        };
        self.core
            .tick_arrivals(Timestamp::from_nanos(self.k * DT_NS), DT_S, DT_S, a);
    }

    /// `ticks` ticks with a command every 10 (50 Hz at 500 Hz).
    fn run(&mut self, ticks: u64, c: Command) -> State {
        for i in 0..ticks {
            self.tick_with((i % 10 == 0).then_some(c), false, false, false);
        }
        self.core.state()
    }

    fn idle_ticks(&mut self, ticks: u64) -> State {
        for _ in 0..ticks {
            self.tick_with(None, false, false, false);
        }
        self.core.state()
    }

    fn k(&self, i: usize) -> f64 {
        self.core.setpoint()[i].signed_curvature_per_m
    }

    fn len(&self, i: usize) -> f64 {
        self.core.setpoint()[i].length_m
    }

    fn moving(mode: Mode) -> Self {
        let mut s = Self::new(EstopAction::Hold);
        s.run(20, cmd(mode, 0.0, 0.0, false));
        assert_eq!(s.run(20, cmd(mode, 0.0, 0.0, true)), State::Moving);
        s
    }
}

fn rearm() -> Command {
    Command {
        flags: flags(false, false, true),
        ..cmd(Mode::Direct, 0.0, 0.0, false)
    }
}

/// §8.1 row 1: e-stop from any state, faults included, fresh, superseded or late, with
/// the configured action.
#[test]
fn spec_8_1_estop_acts_in_any_state_with_the_configured_action() {
    let mut s = Sim::new(EstopAction::Vent);
    s.run(20, cmd(Mode::Direct, 0.0, 0.0, false));
    assert_eq!(s.idle_ticks(300), State::Fault);
    assert_eq!(s.core.fault(), Fault::LinkLost);
    // A late command carrying e-stop (its other fields are not used).
    s.tick_with(None, true, true, false);
    assert_eq!(s.core.fault(), Fault::EStop);
    assert!(
        s.core.valves().iter().all(|u| *u == 0.0),
        "vent: every valve 0"
    );
}

/// §8.1 row 2: re-arm (enable clear, plant healthy) re-synchronises the setpoint to the
/// measured shape.
#[test]
fn spec_8_1_rearm_resynchronises_the_setpoint() {
    let mut s = Sim::moving(Mode::Direct);
    s.run(300, cmd(Mode::Direct, 1.0, 0.0, true));
    s.tick_with(Some(cmd(Mode::Direct, 0.0, 0.0, true)), false, true, false);
    assert_eq!(s.core.fault(), Fault::EStop);
    s.run(10, rearm());
    assert_eq!(s.core.state(), State::Armed);
    for (a, b) in s.core.setpoint().iter().zip(s.core.measured()) {
        assert!((a.signed_curvature_per_m - b.signed_curvature_per_m).abs() < 0.2);
    }
}

/// §8.1 rows 5–7: stale → Holding (setpoint kept, no re-arm needed to resume); lost →
/// LinkLost; stale with late commands arriving → CommandsLate.
#[test]
fn spec_8_1_stale_holds_lost_faults_late_says_so() {
    let mut s = Sim::moving(Mode::Direct);
    s.run(100, cmd(Mode::Direct, 1.0, 0.0, true));
    assert_eq!(s.idle_ticks(60), State::Holding);
    let held = s.core.setpoint().to_vec();
    s.idle_ticks(100);
    assert_eq!(s.core.setpoint(), &held[..], "Holding keeps the setpoint");
    assert_eq!(s.run(20, cmd(Mode::Direct, 1.0, 0.0, true)), State::Moving);
    assert_eq!(s.idle_ticks(260), State::Fault);
    assert_eq!(s.core.fault(), Fault::LinkLost);

    let mut s = Sim::moving(Mode::Direct);
    for _ in 0..60 {
        s.tick_with(None, true, false, false);
    }
    assert_eq!(
        (s.core.state(), s.core.fault()),
        (State::Fault, Fault::CommandsLate)
    );
}

/// §8.2: the deadman is edge-triggered — enable held from the first command does not
/// move the arm until it is released and pressed again.
#[test]
fn spec_8_2_enable_held_from_the_first_command_does_not_move() {
    let mut s = Sim::new(EstopAction::Hold);
    // (Arming re-synchronises the setpoint to the measured shape: compare after it.)
    s.tick_with(Some(cmd(Mode::Direct, 1.0, 0.0, true)), false, false, false);
    let k0 = s.k(2);
    assert_eq!(s.run(500, cmd(Mode::Direct, 1.0, 0.0, true)), State::Armed);
    assert_eq!(s.k(2), k0, "no motion with enable held from the start");
    assert_eq!(s.run(20, cmd(Mode::Direct, 1.0, 0.0, false)), State::Armed);
    assert_eq!(s.run(50, cmd(Mode::Direct, 1.0, 0.0, true)), State::Moving);
    assert!(s.k(2) > k0);
}

/// §8.2: re-arm only with enable released, and motion after it needs a new press.
#[test]
fn spec_8_2_rearm_needs_enable_released() {
    let mut s = Sim::moving(Mode::Direct);
    s.tick_with(Some(cmd(Mode::Direct, 0.0, 0.0, true)), false, true, false);
    let held_rearm = Command {
        flags: flags(true, false, true),
        ..cmd(Mode::Direct, 0.0, 0.0, true)
    };
    assert_eq!(
        s.run(100, held_rearm),
        State::Fault,
        "re-arm with enable held ignored"
    );
    assert_eq!(s.run(10, rearm()), State::Armed);
    assert_eq!(s.run(10, cmd(Mode::Direct, 0.0, 0.0, true)), State::Moving);
}

/// §8.3: a new session never inherits motion, and a latched fault carries over.
#[test]
fn spec_8_3_a_new_session_takes_over_without_motion_and_keeps_a_fault() {
    let mut s = Sim::moving(Mode::Direct);
    let c = cmd(Mode::Direct, 1.0, 0.0, true);
    s.tick_with(Some(c), false, false, true);
    assert_eq!(s.core.state(), State::Armed, "enable held at the takeover");
    let k = s.k(2);
    s.run(100, c);
    assert_eq!((s.core.state(), s.k(2)), (State::Armed, k));
    s.run(20, cmd(Mode::Direct, 1.0, 0.0, false));
    assert_eq!(s.run(20, c), State::Moving);

    let mut s = Sim::moving(Mode::Direct);
    assert_eq!(s.idle_ticks(300), State::Fault);
    s.tick_with(Some(cmd(Mode::Direct, 0.0, 0.0, false)), false, false, true);
    assert_eq!(
        (s.core.state(), s.core.fault()),
        (State::Fault, Fault::LinkLost)
    );
}

/// §8.4: masks beyond the arm are cleared, tuned/wrapping limited to active, alpha
/// clamped and rounded to its grid, speeds capped.
#[test]
fn spec_8_4_fields_beyond_the_arm_or_limits_are_clamped_as_stated() {
    let mut s = Sim::new(EstopAction::Hold);
    let c = Command {
        active_sections: 0xFFFF,
        tuned_sections: 0b1110,
        wrapping_sections: 0x8004,
        alpha: 9.0,
        max_curvature_rate_per_m_s: 100.0,
        max_length_rate_m_s: 5.0,
        ..cmd(Mode::TunedSweep, 0.0, 0.0, false)
    };
    s.run(10, c);
    let i = *s.core.input();
    assert_eq!(i.active.bits(), 0b111);
    assert_eq!(i.tuned.bits() & 0b111, 0b110);
    assert_eq!(i.wrapping.bits() & 0b111, 0b100);
    assert_eq!(i.alpha, 5.0, "clamped to alpha.max");
    assert_eq!(i.speeds.curvature_rate_per_m_s, 3.0, "speed cap");
    assert_eq!(i.speeds.length_rate_m_s, 0.06, "speed cap");
    for (sent, in_force) in [(1.3f32, 1.5), (1.2, 1.0), (-3.0, 0.0)] {
        s.run(10, Command { alpha: sent, ..c });
        assert_eq!(s.core.input().alpha, in_force, "alpha {sent}");
    }
    let c = Command {
        active_sections: 0b011,
        tuned_sections: 0b110,
        ..c
    };
    s.run(10, c);
    assert_eq!(s.core.input().active.bits(), 0b011);
    assert_eq!(
        synergy::Command::new(s.core.input(), 3).tuned().bits(),
        0b010,
        "tuned limited to active"
    );
}

/// §8.4: a `direct_section` beyond the arm moves nothing in direct mode.
#[test]
fn spec_8_4_direct_section_beyond_the_arm_moves_nothing() {
    let mut s = Sim::new(EstopAction::Hold);
    let c = Command {
        direct_section: 5,
        ..cmd(Mode::Direct, 1.0, 1.0, false)
    };
    s.run(20, c);
    let before = s.core.setpoint().to_vec();
    let held = Command {
        flags: flags(true, false, false),
        ..c
    };
    assert_eq!(s.run(300, held), State::Moving);
    assert_eq!(s.core.setpoint(), &before[..]);
}

/// §8.5: each axis of each mode moves what the table says.
#[test]
fn spec_8_5_stick_axes_per_mode() {
    // Direct: x → curvature of direct_section (right increases), y → its length.
    let mut s = Sim::moving(Mode::Direct);
    let (k, l, k1) = (s.k(2), s.len(2), s.k(1));
    s.run(200, cmd(Mode::Direct, 1.0, 0.0, true));
    assert!(s.k(2) > k + 0.5 && (s.len(2) - l).abs() < 1e-9 && s.k(1) == k1);
    let l = s.len(2);
    s.run(200, cmd(Mode::Direct, 0.0, 1.0, true));
    assert!(s.len(2) > l + 0.005);

    // WrapAndPull: x → the wrapping sections' curvature, y → the pulling ones' length.
    let mut s = Sim::moving(Mode::WrapAndPull);
    let (k2, k0, l0, l2) = (s.k(2), s.k(0), s.len(0), s.len(2));
    s.run(200, cmd(Mode::WrapAndPull, -1.0, 0.0, true));
    assert!(s.k(2) < k2 - 0.5 && s.k(0) == k0, "left decreases the wrap");
    s.run(200, cmd(Mode::WrapAndPull, 0.0, 1.0, true));
    assert!(
        s.len(0) > l0 + 0.005 && (s.len(2) - l2).abs() < 1e-9,
        "up lengthens the pullers"
    );

    // CurlingReach: x curls the tip first; y does nothing.
    let mut s = Sim::moving(Mode::CurlingReach);
    let before = s.core.setpoint().to_vec();
    s.run(200, cmd(Mode::CurlingReach, 0.0, 1.0, true));
    assert_eq!(s.core.setpoint(), &before[..], "y does nothing");
    // From the (nearly) straight start the push uncurls any residue first, then curls.
    s.run(150, cmd(Mode::CurlingReach, -1.0, 0.0, true));
    assert!(
        s.k(2) < -0.5 && s.k(0).abs() < 0.05,
        "left curls left, tip first: {:?}",
        s.core.setpoint()
    );

    // CorrallingSweep: base and tip together.
    let mut s = Sim::moving(Mode::CorrallingSweep);
    s.run(150, cmd(Mode::CorrallingSweep, 1.0, 0.0, true));
    assert!(
        s.k(0) > 0.3 && s.k(2) > 0.3 && s.k(1).abs() < 0.05,
        "both ends first: {:?}",
        s.core.setpoint()
    );

    // TunedSweep: right curves toward the sweep side (left by default, right with the
    // flag); y does nothing.
    for (right, sign) in [(false, -1.0), (true, 1.0)] {
        let mut s = Sim::moving(Mode::TunedSweep);
        let mut c = cmd(Mode::TunedSweep, 1.0, 1.0, true);
        c.flags.sweep_right = right;
        let l = s.len(0);
        s.run(100, c);
        assert!((0..3).all(|i| s.k(i) * sign > 0.0), "sweep_right = {right}");
        assert!((s.len(0) - l).abs() < 1e-9, "y does nothing");
    }
}

/// §8.1: holding and every fault but e-stop with vent keep controlling the arm (valves
/// are not all zero for a pre-pressurised arm).
#[test]
fn spec_8_1_only_estop_with_vent_vents() {
    let mut s = Sim::new(EstopAction::Hold);
    s.run(20, cmd(Mode::Direct, 0.0, 0.0, false));
    s.idle_ticks(300);
    assert_eq!(s.core.fault(), Fault::LinkLost);
    assert!(s.core.valves().iter().any(|u| *u > 0.0));
    s.tick_with(None, false, true, false);
    assert_eq!(s.core.fault(), Fault::EStop);
    assert!(
        s.core.valves().iter().any(|u| *u > 0.0),
        "hold keeps control"
    );
    let _ = Motion::Hold;
}
