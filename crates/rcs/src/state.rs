//! The safety state machine: pure, with time passed in.
//!
//! ```text
//!            first authentic command            enable held (after a release)
//!   Idle ───────────────────────────▶ Armed ─────────────────────────────▶ Moving
//!                                       ▲  ◀───────── enable released ──────  │
//!                                       │                                     │ no fresh command
//!                 fresh command         │                                     ▼ for stale_ms
//!                 (enable → Moving) ────┴──────────────────────────────── Holding
//!   any state, Fault included ── authentic e-stop (fresh or late) ──▶ Fault(EStop)
//!   Idle/Armed/Moving/Holding ── plant fault / valve writes refused ──▶ Fault(Plant…)
//!   Armed/Moving/Holding ── no fresh command for stale_ms, late ones arriving ──▶ Fault(CommandsLate)
//!   Armed/Moving/Holding ── no command for lost_ms ──▶ Fault(LinkLost)
//!   Fault ── fresh command with `rearm`, enable released, no e-stop, plant healthy ──▶ Armed
//! ```
//!
//! **E-stop wins everywhere.** An authentic e-stop is honoured in every state, faults
//! included, and however late it arrives (acting late on a stop is safe): the state
//! becomes `Fault(EStop)` and the configured action (hold or vent) applies. A fault it
//! supersedes stays visible as [`Safety::earlier_fault`] (log and status line). Leaving
//! e-stop needs a re-arm like any fault.
//!
//! **Late commands.** Authentic commands that arrive later than the delay bound are never
//! acted on (only their e-stop is). If the newest fresh command is older than `stale_ms`
//! and late ones keep arriving, the link is not lost but delayed: the state latches
//! `Fault(CommandsLate)` rather than holding on, so the operator sees why, the OCU starts
//! a new session, and motion resumes only after a deliberate re-arm. A link-lost fault
//! becomes `CommandsLate` when late commands arrive during it.
//!
//! Entering Armed from Idle or Fault asks the loop to **resynchronise** its shape
//! setpoint to the measured shape (so a vented arm is not yanked back), and sets a
//! *release* latch: Moving needs the enable flag to have been seen released once since
//! arming, so a stuck or held deadman cannot start motion by itself. Holding resumes
//! directly when fresh commands return (stale is a hiccup; lost is a fault). The first
//! command of a **new session** sets the release latch too if it holds enable: a new
//! session never inherits motion (Moving becomes Armed until enable is released and
//! pressed again); a latched fault carries over.
//!
//! Command age is measured from the time the RCS *drained* the command from its socket,
//! so a stall of the RCS itself never makes waiting fresh commands look stale.

use core::fmt;
use core::time::Duration;

use crate::config::{EstopAction, WatchdogConfig};
use crate::plant::PlantFault;
use crate::sensors::SensorReason;
use crate::timing::Timestamp;

/// A time step outside the core's contract (`now` monotonic, steps bounded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimeFault {
    /// `now` went back by `by_us` microseconds.
    Backward {
        /// How far back (us).
        by_us: u64,
    },
    /// The step (since the previous tick, or a dt handed in) was `step_us` long, more than
    /// `safety.max_tick_gap_ms`.
    TooLong {
        /// The step (us).
        step_us: u64,
    },
    /// A dt handed in was negative or not finite.
    BadDt,
}

impl fmt::Display for TimeFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Backward { by_us } => write!(f, "the clock went back by {by_us} us"),
            Self::TooLong { step_us } => {
                write!(f, "a step of {step_us} us exceeds safety.max_tick_gap_ms")
            }
            Self::BadDt => f.write_str("a dt that is negative or not finite"),
        }
    }
}

/// What the plant side says to the state machine in one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlantHealth {
    /// A fault to enter now (plant, valve writes, sensors, time), if any.
    pub fault: Option<Fault>,
    /// Healthy enough for a re-arm: no fault reported, every reading valid, the newest
    /// valve write accepted, every failure window under its threshold.
    pub healthy: bool,
    /// Every actuator has delivered a valid reading: a shape setpoint exists. Until then
    /// the machine stays Idle (only e-stop and faults leave it).
    pub ready: bool,
}

impl PlantHealth {
    /// Healthy and ready unless `fault`.
    #[must_use]
    pub fn from_fault(fault: Option<Fault>) -> Self {
        Self {
            fault,
            healthy: fault.is_none(),
            ready: true,
        }
    }
}

/// The RCS state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum State {
    /// No operator yet.
    Idle,
    /// Operator link up, enable not held: the arm holds its shape.
    Armed,
    /// Enable held: the synergy moves the shape setpoint.
    Moving,
    /// Commands stale: hold the current shape.
    Holding,
    /// Latched fault: hold or vent until the operator re-arms.
    Fault,
}

impl State {
    /// A stable lower-case name for logs and status lines.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::Armed => "armed",
            Self::Moving => "moving",
            Self::Holding => "holding",
            Self::Fault => "fault",
        }
    }
}

/// Why the RCS is in [`State::Fault`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// No fault.
    None,
    /// No authentic command for `lost_ms`.
    LinkLost,
    /// Authentic commands keep arriving, but later than `watchdog.max_command_delay_ms`.
    CommandsLate,
    /// The plant reported a fault or its sensors dropped out.
    Plant(PlantFault),
    /// The plant refused `safety.valve_write_failure_ticks` valve writes in a row (the
    /// newest refusal's cause).
    ValveWrites(PlantFault),
    /// The plant refused more than `safety.valve_write_failure_percent` % of the valve
    /// writes of the last `safety.failure_window_ticks` ticks.
    ValveWriteRate {
        /// Refused writes in the window.
        refused: u32,
        /// Window length (ticks).
        window: u32,
        /// The newest refusal's cause.
        cause: PlantFault,
    },
    /// Actuator `actuator`'s reading was invalid `safety.sensor_dropout_ticks` ticks in a
    /// row (`docs/sensing.md`).
    Sensor {
        /// Actuator index, base first (3 per section).
        actuator: u16,
        /// Why the first reading of the invalid run was invalid.
        reason: SensorReason,
    },
    /// Actuator `actuator`'s reading was invalid in more than
    /// `safety.sensor_invalid_percent` % of the last `safety.failure_window_ticks` ticks.
    SensorRate {
        /// Actuator index.
        actuator: u16,
        /// Invalid ticks in the window.
        invalid: u32,
        /// Window length (ticks).
        window: u32,
    },
    /// Some actuators delivered no valid reading within `safety.sensor_startup_timeout_ms`
    /// of the first tick.
    SensorsAbsent {
        /// How many had not.
        missing: u16,
        /// The first of them (base first).
        first: u16,
    },
    /// The core was handed a time step outside its contract (`crate::core`).
    TimeStep(TimeFault),
    /// The operator pressed e-stop.
    EStop,
}

impl Fault {
    /// A stable kebab-case name for logs and status lines.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::LinkLost => "link-lost",
            Self::CommandsLate => "commands-late",
            Self::Plant(_) => "plant-fault",
            Self::ValveWrites(_) => "valve-writes-refused",
            Self::ValveWriteRate { .. } => "valve-write-rate",
            Self::Sensor { .. } => "sensor-invalid",
            Self::SensorRate { .. } => "sensor-invalid-rate",
            Self::SensorsAbsent { .. } => "sensors-absent",
            Self::TimeStep(_) => "time-step",
            Self::EStop => "e-stop",
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::None => f.write_str("no fault"),
            Self::LinkLost => f.write_str("operator link lost (no command for the lost timeout)"),
            Self::CommandsLate => f.write_str(
                "operator commands arrive later than the delay bound (network delay grew, or the OCU's clock jumped)",
            ),
            Self::Plant(p) => write!(f, "plant fault: {p}"),
            Self::ValveWrites(p) => write!(f, "valve commands refused repeatedly: {p}"),
            Self::ValveWriteRate {
                refused,
                window,
                cause,
            } => write!(
                f,
                "valve commands refused in {refused} of the last {window} ticks: {cause}"
            ),
            Self::Sensor { actuator, reason } => {
                write!(f, "sensor of actuator {actuator}: {reason}")
            }
            Self::SensorRate {
                actuator,
                invalid,
                window,
            } => write!(
                f,
                "sensor of actuator {actuator}: invalid in {invalid} of the last {window} ticks"
            ),
            Self::SensorsAbsent { missing, first } => write!(
                f,
                "no valid reading from {missing} actuator(s) within the start-up timeout (first: actuator {first})"
            ),
            Self::TimeStep(t) => write!(f, "time step refused: {t}"),
            Self::EStop => f.write_str("e-stop pressed"),
        }
    }
}

/// What the operator's newest command says to the state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OperatorFlags {
    /// Deadman held.
    pub enable: bool,
    /// E-stop pressed.
    pub estop: bool,
    /// Re-arm requested.
    pub rearm: bool,
}

/// What the link heard this tick, as the state machine needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Heard {
    /// Flags of the newest fresh authentic command (None: none usable arrived).
    pub fresh: Option<OperatorFlags>,
    /// Some authentic command of this tick carried e-stop: fresh, superseded or late.
    pub estop: bool,
    /// Authentic commands arrived this tick but too late to be used.
    pub late: bool,
    /// `fresh` is the first used command of a new session.
    pub new_session: bool,
}

impl Heard {
    /// Only a fresh command (or nothing).
    #[must_use]
    pub fn fresh(flags: Option<OperatorFlags>) -> Self {
        Self {
            fresh: flags,
            estop: flags.is_some_and(|f| f.estop),
            late: false,
            new_session: false,
        }
    }
}

/// What the loop does this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Run the synergy on the shape setpoint.
    Move,
    /// Keep the shape setpoint; control to it.
    Hold,
    /// All valves to 0.
    Vent,
}

/// The outcome of one [`Safety::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decision {
    /// State after the step.
    pub state: State,
    /// Fault after the step.
    pub fault: Fault,
    /// The fault that an e-stop superseded (None otherwise).
    pub earlier_fault: Fault,
    /// What to do with the arm.
    pub motion: Motion,
    /// `Some(previous)` if the state changed in this step.
    pub changed_from: Option<State>,
    /// `true` if the fault changed in this step (also within Fault, e.g. to e-stop).
    pub fault_changed: bool,
    /// Reset the shape setpoint to the measured shape.
    pub resync: bool,
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct Safety {
    stale: Duration,
    lost: Duration,
    estop_action: EstopAction,
    state: State,
    fault: Fault,
    earlier_fault: Fault,
    last_command_at: Option<Timestamp>,
    last_late_at: Option<Timestamp>,
    flags: OperatorFlags,
    need_release: bool,
}

impl Safety {
    /// A state machine in [`State::Idle`].
    #[must_use]
    pub fn new(watchdog: WatchdogConfig, estop_action: EstopAction) -> Self {
        Self {
            stale: Duration::from_micros(ms_to_us(watchdog.stale_ms)),
            lost: Duration::from_micros(ms_to_us(watchdog.lost_ms)),
            estop_action,
            state: State::Idle,
            fault: Fault::None,
            earlier_fault: Fault::None,
            last_command_at: None,
            last_late_at: None,
            flags: OperatorFlags::default(),
            need_release: true,
        }
    }

    /// Current state.
    #[must_use]
    pub fn state(&self) -> State {
        self.state
    }

    /// What an e-stop does (`safety.estop_action`; telemetry's `estop_vents`).
    #[must_use]
    pub fn estop_action(&self) -> EstopAction {
        self.estop_action
    }

    /// Current fault.
    #[must_use]
    pub fn fault(&self) -> Fault {
        self.fault
    }

    /// The fault an e-stop superseded (kept for the log and status; None otherwise).
    #[must_use]
    pub fn earlier_fault(&self) -> Fault {
        self.earlier_fault
    }

    /// One step at `now`: `heard` is what the link delivered this tick, `plant_fault`
    /// what the plant reports (a [`Fault::Plant`] or [`Fault::ValveWrites`]).
    pub fn step(&mut self, now: Timestamp, heard: Heard, plant_fault: Option<Fault>) -> Decision {
        self.step_health(now, heard, PlantHealth::from_fault(plant_fault))
    }

    /// [`Self::step`] with the plant's full health: re-arm needs `healthy`, and while not
    /// `ready` the machine stays Idle (e-stop and faults still act).
    pub fn step_health(&mut self, now: Timestamp, heard: Heard, health: PlantHealth) -> Decision {
        let plant_fault = health.fault;
        let before = (self.state, self.fault);
        let mut resync = false;
        if let Some(f) = heard.fresh {
            self.last_command_at = Some(now);
            self.flags = f;
            if !f.enable {
                self.need_release = false;
            } else if heard.new_session {
                // A new session taking over with enable held must see it released first,
                // as on arming: the deadman is edge-triggered per session.
                self.need_release = true;
            }
        }
        if heard.late {
            self.last_late_at = Some(now);
        }
        let estop = heard.estop || heard.fresh.is_some_and(|f| f.estop);
        let age = self.last_command_at.map(|t| now.saturating_since(t));
        // Late commands arrived after the newest fresh one: the link is delayed, not lost.
        let delayed = self
            .last_late_at
            .is_some_and(|l| self.last_command_at.is_none_or(|c| l > c));
        if estop {
            if self.fault != Fault::EStop {
                self.earlier_fault = if self.state == State::Fault {
                    self.fault
                } else {
                    Fault::None
                };
                self.enter_fault(Fault::EStop);
            }
        } else if self.state == State::Fault {
            let rearm = heard
                .fresh
                .is_some_and(|f| f.rearm && !f.enable && !f.estop);
            if rearm && plant_fault.is_none() && health.healthy && health.ready {
                self.state = State::Armed;
                self.fault = Fault::None;
                self.earlier_fault = Fault::None;
                self.need_release = false;
                resync = true;
            } else if self.fault == Fault::LinkLost && heard.late {
                self.fault = Fault::CommandsLate;
            }
        } else if let Some(pf) = plant_fault {
            self.enter_fault(pf);
        } else if !health.ready && self.state == State::Idle {
            // No reading, no shape: nothing to arm to.
        } else {
            match age {
                None => self.state = State::Idle,
                Some(a) if a > self.stale && delayed => self.enter_fault(Fault::CommandsLate),
                Some(a) if a > self.lost => self.enter_fault(Fault::LinkLost),
                Some(a) if a > self.stale => self.state = State::Holding,
                Some(_) => {
                    if before.0 == State::Idle {
                        // Arming with the deadman already held must see it released first.
                        self.need_release = self.flags.enable;
                        resync = true;
                    }
                    let moving = self.flags.enable && !self.need_release;
                    self.state = if moving { State::Moving } else { State::Armed };
                }
            }
        }
        let motion = match self.state {
            State::Moving => Motion::Move,
            State::Fault
                if self.fault == Fault::EStop && self.estop_action == EstopAction::Vent =>
            {
                Motion::Vent
            }
            _ => Motion::Hold,
        };
        Decision {
            state: self.state,
            fault: self.fault,
            earlier_fault: self.earlier_fault,
            motion,
            changed_from: (self.state != before.0).then_some(before.0),
            fault_changed: self.fault != before.1,
            resync,
        }
    }

    fn enter_fault(&mut self, fault: Fault) {
        self.state = State::Fault;
        self.fault = fault;
        self.need_release = true;
    }
}

/// Milliseconds (validated config) to whole microseconds, saturating; never panics.
fn ms_to_us(ms: f64) -> u64 {
    if ms.is_finite() && ms > 0.0 {
        // `as` saturates for out-of-range floats.
        (ms * 1e3).round() as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
