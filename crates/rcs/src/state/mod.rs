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

mod fault;
#[cfg(test)]
mod tests;

use core::time::Duration;

pub use fault::{Fault, TimeFault};

use crate::config::{EstopAction, WatchdogConfig};
use crate::timing::Timestamp;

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
