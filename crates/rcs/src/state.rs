//! The safety state machine: pure, with time passed in.
//!
//! ```text
//!            first authentic command            enable held (after a release)
//!   Idle ───────────────────────────▶ Armed ─────────────────────────────▶ Moving
//!                                       ▲  ◀───────── enable released ──────  │
//!                                       │                                     │ no command
//!                 fresh command         │                                     ▼ for stale_ms
//!                 (enable → Moving) ────┴──────────────────────────────── Holding
//!   any state ── e-stop flag / plant fault ──▶ Fault (latched)
//!   Armed/Moving/Holding ── no command for lost_ms ──▶ Fault(LinkLost)
//!   Fault ── command with `rearm`, enable released, no e-stop, plant healthy ──▶ Armed
//! ```
//!
//! Entering Armed from Idle or Fault asks the loop to **resynchronise** its shape
//! setpoint to the measured shape (so a vented arm is not yanked back), and sets a
//! *release* latch: Moving needs the enable flag to have been seen released once since
//! arming, so a stuck or held deadman cannot start motion by itself. Holding resumes
//! directly when fresh commands return (stale is a hiccup; lost is a fault).
//!
//! Command age is measured from the time the RCS *drained* the command from its socket,
//! so a stall of the RCS itself never makes waiting fresh commands look stale.

use core::time::Duration;

use crate::config::{EstopAction, WatchdogConfig};
use crate::plant::PlantFault;
use crate::timing::Timestamp;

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

/// Why the RCS is in [`State::Fault`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// No fault.
    None,
    /// No authentic command for `lost_ms`.
    LinkLost,
    /// The plant reported a fault or its sensors dropped out.
    Plant(PlantFault),
    /// The operator pressed e-stop.
    EStop,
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
    /// What to do with the arm.
    pub motion: Motion,
    /// `Some(previous)` if the state changed in this step.
    pub changed_from: Option<State>,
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
    last_command_at: Option<Timestamp>,
    flags: OperatorFlags,
    need_release: bool,
}

impl Safety {
    /// A state machine in [`State::Idle`].
    #[must_use]
    pub fn new(watchdog: WatchdogConfig, estop_action: EstopAction) -> Self {
        Self {
            stale: Duration::from_secs_f64(watchdog.stale_ms / 1e3),
            lost: Duration::from_secs_f64(watchdog.lost_ms / 1e3),
            estop_action,
            state: State::Idle,
            fault: Fault::None,
            last_command_at: None,
            flags: OperatorFlags::default(),
            need_release: true,
        }
    }

    /// Current state.
    #[must_use]
    pub fn state(&self) -> State {
        self.state
    }

    /// Current fault.
    #[must_use]
    pub fn fault(&self) -> Fault {
        self.fault
    }

    /// One step at `now`: `command` is the flags of the newest authentic command drained
    /// in this tick (None if none arrived), `plant_fault` what the plant reports.
    pub fn step(
        &mut self,
        now: Timestamp,
        command: Option<OperatorFlags>,
        plant_fault: Option<PlantFault>,
    ) -> Decision {
        let before = self.state;
        let mut resync = false;
        if let Some(f) = command {
            self.last_command_at = Some(now);
            self.flags = f;
            if !f.enable {
                self.need_release = false;
            }
        }
        let age = self.last_command_at.map(|t| now.saturating_since(t));
        if self.state == State::Fault {
            let rearm = command.is_some_and(|f| f.rearm && !f.enable && !f.estop);
            if rearm && plant_fault.is_none() {
                self.state = State::Armed;
                self.fault = Fault::None;
                self.need_release = false;
                resync = true;
            }
        } else if command.is_some_and(|f| f.estop) {
            self.enter_fault(Fault::EStop);
        } else if let Some(pf) = plant_fault {
            self.enter_fault(Fault::Plant(pf));
        } else {
            match age {
                None => self.state = State::Idle,
                Some(a) if a > self.lost => self.enter_fault(Fault::LinkLost),
                Some(a) if a > self.stale => self.state = State::Holding,
                Some(_) => {
                    if before == State::Idle {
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
            motion,
            changed_from: (self.state != before).then_some(before),
            resync,
        }
    }

    fn enter_fault(&mut self, fault: Fault) {
        self.state = State::Fault;
        self.fault = fault;
        self.need_release = true;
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
        assert_eq!(s.step(t(0), None, None).state, State::Idle);
        // Idle never times out.
        assert_eq!(s.step(t(10_000), None, None).state, State::Idle);
        let d = s.step(t(10_000), cmd(false), None);
        assert_eq!(
            (d.state, d.changed_from, d.resync),
            (State::Armed, Some(State::Idle), true)
        );
        assert_eq!(s.step(t(10_002), cmd(true), None).motion, Motion::Move);
        // Stale: exactly at 100 ms still fresh, one tick (2 ms) later holding.
        assert_eq!(s.step(t(10_102), None, None).state, State::Moving);
        let d = s.step(t(10_104), None, None);
        assert_eq!((d.state, d.motion), (State::Holding, Motion::Hold));
        // Fresh command again: resumes.
        assert_eq!(s.step(t(10_150), cmd(true), None).state, State::Moving);
        // Lost: 500 ms after the last command.
        assert_eq!(s.step(t(10_650), None, None).state, State::Holding);
        let d = s.step(t(10_652), None, None);
        assert_eq!((d.state, d.fault), (State::Fault, Fault::LinkLost));
        // Latched: commands without rearm do nothing; rearm with enable held does nothing.
        assert_eq!(s.step(t(11_000), cmd(false), None).state, State::Fault);
        let held = Some(OperatorFlags {
            enable: true,
            rearm: true,
            estop: false,
        });
        assert_eq!(s.step(t(11_002), held, None).state, State::Fault);
        let rearm = Some(OperatorFlags {
            enable: false,
            rearm: true,
            estop: false,
        });
        let d = s.step(t(11_004), rearm, None);
        assert_eq!(
            (d.state, d.fault, d.resync),
            (State::Armed, Fault::None, true)
        );
        assert_eq!(s.step(t(11_006), cmd(true), None).state, State::Moving);
    }

    #[test]
    fn enable_held_at_connect_must_be_released_first() {
        let mut s = sm(EstopAction::Hold);
        assert_eq!(s.step(t(0), cmd(true), None).state, State::Armed);
        assert_eq!(s.step(t(20), cmd(true), None).state, State::Armed);
        assert_eq!(s.step(t(40), cmd(false), None).state, State::Armed);
        assert_eq!(s.step(t(60), cmd(true), None).state, State::Moving);
    }

    #[test]
    fn estop_vents_when_configured_and_plant_fault_latches() {
        let mut s = sm(EstopAction::Vent);
        s.step(t(0), cmd(false), None);
        let e = Some(OperatorFlags {
            estop: true,
            ..OperatorFlags::default()
        });
        let d = s.step(t(2), e, None);
        assert_eq!(
            (d.state, d.fault, d.motion),
            (State::Fault, Fault::EStop, Motion::Vent)
        );
        let mut h = sm(EstopAction::Hold);
        h.step(t(0), cmd(false), None);
        assert_eq!(h.step(t(2), e, None).motion, Motion::Hold);
        let mut p = sm(EstopAction::Hold);
        p.step(t(0), cmd(true), None);
        let d = p.step(t(2), cmd(true), Some(PlantFault::SensorDropout));
        assert_eq!(d.fault, Fault::Plant(PlantFault::SensorDropout));
        // Re-arm is refused while the plant still reports the fault.
        let rearm = Some(OperatorFlags {
            rearm: true,
            ..OperatorFlags::default()
        });
        assert_eq!(
            p.step(t(4), rearm, Some(PlantFault::SensorDropout)).state,
            State::Fault
        );
        assert_eq!(p.step(t(6), rearm, None).state, State::Armed);
    }
}
