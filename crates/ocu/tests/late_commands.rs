//! Late commands end to end, under mock clocks: the OCU's `LinkClient` and the RCS's
//! `Net` and `Core` talk over real loopback UDP, while both clocks are simulated, so a
//! network delay step, a host suspend and an attacker who holds datagrams back are exact
//! and repeatable (docs/protocol.md §7, §9).
//!
//! Time: the OCU runs at 50 Hz on its own clock (`ocu_us`); the RCS runs 10 ticks of 2 ms
//! per OCU period on its clock, which reads `ocu_us + offset + delay`: raising `delay`
//! is the network (or an attacker) holding every datagram back by that much more.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use link::{FaultReason, Key, RcsState, Telemetry};
use ocu::link_client::{LinkClient, LinkEvent, NewSessionReason};
use ocu::operator::CommandIntent;
use ocu::time::{Clock, ManualClock, MonoTime, SuspendWatch};
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::{Arrivals, Core};
use rcs::net::{DelayGate, Drained, Net};
use rcs::plant::emulated::EmulatedPlant;
use rcs::state::{Fault, State};
use rcs::timing::{StatsSnapshot, Timestamp};

const PERIOD_US: u64 = 20_000;
const TICK_US: u64 = 2_000;
/// The most the last fresh command can move the tip once nothing fresh follows: the
/// stale timeout (100 ms) plus two ticks at 0.05 m/s.
const STALE_MOTION_M: f64 = 0.05 * 0.104 + 1e-9;

struct Rig {
    net: Net,
    core: Core<EmulatedPlant>,
    ocu: LinkClient,
    clock: ManualClock,
    watch: SuspendWatch,
    /// RCS clock minus OCU clock, µs (clock offset + network delay).
    rcs_minus_ocu_us: u64,
    telemetry: Telemetry,
    /// The newest telemetry the OCU accepted.
    seen: Option<Telemetry>,
    new_sessions: Vec<NewSessionReason>,
    late_since_fault: u32,
}

fn intent(enable: bool, rearm: bool, estop: bool, stick_y: f32) -> CommandIntent {
    CommandIntent {
        mode: link::Mode::Direct,
        stick_x: 0.0,
        stick_y,
        active_sections: 0b111,
        tuned_sections: 0,
        wrapping_sections: 0,
        direct_section: 2,
        alpha: 1.0,
        max_curvature_rate_per_m_s: 1.0,
        max_length_rate_m_s: 0.05,
        enable,
        estop,
        rearm,
        sweep_right: false,
    }
}

impl Rig {
    fn new() -> Self {
        let mut cfg = RcsConfig::builtin().expect("shipped config");
        // The rig jumps the RCS's time by whole seconds in one tick (a suspended host); the
        // core's time contract would fault such a step (docs/sensing.md §6).
        cfg.safety.sensing.max_tick_gap_ms = 60_000.0;
        let PlantConfig::Emulated(e) = cfg.plant else {
            panic!("emulated by default")
        };
        let core = Core::new(&cfg, EmulatedPlant::new(&cfg.arm, e)).expect("core");
        let key = Key::from_bytes([9; 32]);
        let gate = DelayGate::from_config(&cfg.watchdog);
        let net = Net::bind("127.0.0.1:0".parse().expect("addr"), &key, 3, gate).expect("bind");
        let rcs_addr: SocketAddr = net.local_addr().expect("addr");
        let ocu = LinkClient::new(
            "127.0.0.1:0".parse().expect("addr"),
            rcs_addr,
            &key,
            Duration::from_millis(500),
            Duration::from_secs(1),
        )
        .expect("ocu socket");
        let clock = ManualClock::new();
        clock.set(MonoTime::from_micros(1_000_000));
        let mut watch = SuspendWatch::new();
        watch.observe(clock.suspended());
        Self {
            net,
            core,
            ocu,
            clock,
            watch,
            rcs_minus_ocu_us: 7_000_000,
            telemetry: Telemetry::default(),
            seen: None,
            new_sessions: Vec::new(),
            late_since_fault: 0,
        }
    }

    fn rcs_now_us(&self) -> u64 {
        self.clock.now().as_micros() + self.rcs_minus_ocu_us
    }

    /// Drains the RCS socket; when `expect` is set, retries (same simulated time) until a
    /// datagram was handled, since loopback delivery is not instantaneous.
    fn drain(&mut self, now_us: u64, expect: bool) -> Drained {
        let deadline = Instant::now() + Duration::from_secs(2);
        loop {
            let handled = std::cell::Cell::new(0);
            let bump = || handled.set(handled.get() + 1);
            let d = self
                .net
                .drain(now_us, |_| bump(), |_, _| bump(), |_| bump());
            if handled.get() > 0 || d != Drained::default() || !expect || Instant::now() > deadline
            {
                return d;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// One OCU period: the OCU checks its clock for a suspend, sends a Hello if due and
    /// the command, the RCS runs 10 ticks (draining on the first), sends telemetry, and
    /// the OCU reads it. Returns the RCS state after the period.
    fn period(&mut self, i: &CommandIntent) -> State {
        let now = self.clock.now();
        if self.watch.observe(self.clock.suspended()).is_some()
            && self
                .ocu
                .monitor
                .request_new_session(NewSessionReason::HostSuspended)
        {
            self.new_sessions.push(NewSessionReason::HostSuspended);
        }
        let hello = self.ocu.monitor.hello_due(now);
        self.ocu.service(now).expect("hello");
        let sent = self.ocu.send_command(i, now).expect("send").is_some();
        let base = self.rcs_now_us();
        for k in 0..10 {
            let t = base + k * TICK_US;
            let d = self.drain(t, k == 0 && (sent || hello));
            let arrivals = Arrivals {
                command: d.command.as_ref(),
                late: d.late_by_us.is_some(),
                estop: d.estop,
                new_session: d.new_session,
            };
            let out =
                self.core
                    .tick_arrivals(Timestamp::from_nanos(t * 1000), 0.002, 0.002, arrivals);
            if out.decision.state == State::Fault && arrivals.late {
                self.late_since_fault += 1;
            }
        }
        let t_us = base + 10 * TICK_US;
        rcs::run::fill_telemetry(
            &mut self.telemetry,
            &self.core,
            t_us,
            &StatsSnapshot::default(),
            &self.net.counters(),
        );
        let telemetry_sent = self.net.send_telemetry(&mut self.telemetry);
        // The OCU reads what came back (a Welcome and/or telemetry).
        let deadline = Instant::now() + Duration::from_secs(2);
        loop {
            let events = self.ocu.poll(now).expect("poll");
            let got = !events.is_empty();
            for e in events {
                match e {
                    LinkEvent::Telemetry(t) => self.seen = Some(*t),
                    LinkEvent::NewSession(r) => self.new_sessions.push(r),
                    LinkEvent::Welcomed { .. } | LinkEvent::Rejected(_) => {}
                }
            }
            if got || !(telemetry_sent || hello) || Instant::now() > deadline {
                break;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        if std::env::var_os("RIG_TRACE").is_some() {
            eprintln!(
                "t={} hello={hello} sent={sent} state={:?} fault={:?} late={} delayed={} sessions={:?} welcomed={} seen={:?}",
                now.as_micros(),
                self.core.state(),
                self.core.fault(),
                self.net.commands_late(),
                self.net.delayed(),
                self.new_sessions,
                self.ocu.has_session(),
                self.seen
                    .map(|t| (t.state, t.fault, t.link_status.commands_late, t.sequence))
            );
        }
        self.clock.advance(Duration::from_micros(PERIOD_US));
        self.core.state()
    }

    fn run(&mut self, periods: usize, i: &CommandIntent) -> State {
        let mut s = self.core.state();
        for _ in 0..periods {
            s = self.period(i);
        }
        s
    }

    /// Connect, arm, and move (enable released, then held).
    fn moving(&mut self) {
        self.run(5, &intent(false, false, false, 0.0));
        assert!(self.ocu.has_session());
        assert_eq!(self.core.state(), State::Armed);
        assert_eq!(self.run(5, &intent(true, false, false, 1.0)), State::Moving);
    }

    fn tip_length(&self) -> f64 {
        self.core.setpoint()[2].length_m
    }

    /// Re-arm (enable released), then enable again: the operator's deliberate way back.
    fn rearm_and_move(&mut self) {
        self.run(5, &intent(false, true, false, 0.0));
        assert_eq!(self.core.state(), State::Armed, "re-arm works");
        self.run(3, &intent(false, false, false, 0.0));
        assert_eq!(self.run(5, &intent(true, false, false, 1.0)), State::Moving);
    }
}

/// A +150 ms step in network delay (a route change, a Wi-Fi roam): the commands are not
/// used, the RCS says why (CommandsLate, in state and telemetry), the OCU starts a new
/// session by itself, and re-arm works in it. Before the fix the operator was locked out
/// for minutes (the delay gate's floor relaxes at 200 ppm only).
#[test]
fn a_delay_step_ends_in_commands_late_then_a_new_session_and_rearm_work() {
    let mut rig = Rig::new();
    rig.moving();
    let before = rig.tip_length();
    rig.rcs_minus_ocu_us += 150_000;
    assert!(rig.late_since_fault == 0);
    // Commands arrive late from here: within a few periods the RCS faults (latched) and
    // the telemetry tells the OCU, which starts a new session.
    // (the OCU's Hellos are at most one per 500 ms retry period, so allow 600 ms).
    rig.run(30, &intent(true, false, false, 1.0));
    // Motion stopped once nothing fresh arrived: at most the stale timeout of the last
    // fresh command (100 ms and a tick at 0.05 m/s, about 5 mm).
    let moved = rig.tip_length() - before;
    assert!(moved <= STALE_MOTION_M, "moved {moved} m on late commands");
    assert_eq!(rig.core.fault(), Fault::CommandsLate);
    assert!(
        rig.new_sessions.contains(&NewSessionReason::CommandsLate),
        "{:?}",
        rig.new_sessions
    );
    assert_eq!(
        rig.ocu.monitor.stats.new_sessions, 1,
        "one new session, not a storm"
    );
    let t = rig.seen.expect("telemetry");
    assert_eq!(
        (t.state, t.fault),
        (RcsState::Fault, FaultReason::CommandsLate)
    );
    assert!(
        !t.link_status.commands_late,
        "the new session's commands are used again"
    );
    assert!(t.link_status.delayed >= 1);
    // The fault is latched: enable alone does not move the arm in the new session.
    let held = rig.tip_length();
    assert_eq!(rig.run(10, &intent(true, false, false, 1.0)), State::Fault);
    assert_eq!(rig.tip_length(), held);
    rig.rearm_and_move();
    assert!(rig.tip_length() > held, "moving again at the new delay");
}

/// The OCU's host sleeps for 10 s (its monotonic clock stands still, the RCS's runs on):
/// the OCU notices on resume and starts a new session at once; re-arm works.
#[test]
fn a_host_suspend_is_noticed_by_the_ocu_and_rearm_works_after() {
    let mut rig = Rig::new();
    rig.moving();
    rig.clock.suspend(Duration::from_secs(10));
    rig.rcs_minus_ocu_us += 10_000_000;
    // The RCS saw nothing for 10 s: its watchdog faulted long ago.
    for k in 0..5000u64 {
        let t = rig.rcs_now_us() - 10_000_000 + k * TICK_US;
        rig.core
            .tick(Timestamp::from_nanos(t * 1000), 0.002, 0.002, None);
    }
    assert_eq!(rig.core.fault(), Fault::LinkLost);
    rig.run(30, &intent(false, false, false, 0.0));
    assert_eq!(
        rig.new_sessions.first(),
        Some(&NewSessionReason::HostSuspended)
    );
    assert!(matches!(rig.core.state(), State::Fault));
    rig.rearm_and_move();
}

/// Without suspend detection (a client that lacks it), the RCS's `commands_late` still
/// brings the operator back: LinkLost becomes CommandsLate, the OCU renews the session.
#[test]
fn a_clock_jump_without_detection_is_recovered_through_commands_late() {
    let mut rig = Rig::new();
    rig.moving();
    rig.rcs_minus_ocu_us += 10_000_000;
    rig.run(30, &intent(false, false, false, 0.0));
    assert_eq!(
        rig.new_sessions.first(),
        Some(&NewSessionReason::CommandsLate)
    );
    assert_eq!(rig.core.fault(), Fault::CommandsLate);
    rig.rearm_and_move();
}

/// The attack of docs/protocol.md §9: an on-path attacker holds every datagram back by
/// 300 ms, including the new session's handshake. Held-back motion commands never move
/// the arm by themselves; the held-back e-stop is acted on; after the new session the arm
/// stays in its latched fault until the operator re-arms (deadman released, then held).
#[test]
fn an_attacker_holding_commands_back_cannot_make_the_arm_act_on_stale_motion() {
    let mut rig = Rig::new();
    rig.moving();
    rig.rcs_minus_ocu_us += 300_000;
    let at_attack = rig.tip_length();
    let mut at_fault = None;
    for _ in 0..40 {
        rig.period(&intent(true, false, false, 1.0));
        if rig.core.state() == State::Fault && at_fault.is_none() {
            at_fault = Some(rig.tip_length());
        }
    }
    let at_fault = at_fault.expect("the RCS faulted");
    assert!(
        at_fault - at_attack <= STALE_MOTION_M,
        "moved {} m on held-back commands",
        at_fault - at_attack
    );
    // The OCU started a new session, whose baseline includes the attacker's delay: its
    // commands are used again (not late), yet with enable held throughout nothing moved.
    assert_eq!(rig.new_sessions, vec![NewSessionReason::CommandsLate]);
    let t = rig.seen.expect("telemetry");
    assert!(!t.link_status.commands_late);
    assert_eq!(
        (rig.core.state(), rig.core.fault()),
        (State::Fault, Fault::CommandsLate)
    );
    assert_eq!(rig.tip_length(), at_fault, "moved without a re-arm");
    // An e-stop, held back too, is acted on however late (here: in a tick where the
    // commands are judged late against a fresh session floor).
    rig.rcs_minus_ocu_us += 300_000;
    rig.run(3, &intent(false, false, true, 0.0));
    assert_eq!(rig.core.fault(), Fault::EStop);
}
