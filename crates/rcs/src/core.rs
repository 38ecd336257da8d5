//! The control path of one tick, with time and inputs passed in: no clock, no socket, no
//! file. The loop ([`crate::run`]) feeds it; tests drive it with simulated time.
//!
//! **Time contract.** `now` is monotonic (never earlier than the previous tick's);
//! `plant_dt_s` and `control_dt_s` are finite, non-negative, and no longer than
//! `safety.max_tick_gap_ms`, and so is the step from the previous tick's `now`. A tick
//! that breaks it is not a panic (debug or release): it faults with
//! [`Fault::TimeStep`] (the arm holds), its time is taken as the previous tick's (a
//! backward step) and its dts as 0 (negative or not finite) or the bound (too long).
//!
//! Per tick ([`Core::tick`]):
//! 1. the plant is advanced by the real elapsed time (the emulator integrates; hardware
//!    ignores it) and read; every reading is checked and fed to the state estimate
//!    ([`Sensors`], `docs/sensing.md`): an implausible or model-disagreeing reading is
//!    invalid, never used, counted per actuator; the measured shape follows from the
//!    estimated lengths;
//! 2. plant faults: a refused read or a plant-reported fault at once;
//!    `safety.sensor_dropout_ticks` invalid readings in a row of one actuator, or more than
//!    `safety.sensor_invalid_percent` % of the window; `safety.valve_write_failure_ticks`
//!    valve writes refused in a row, or more than `safety.valve_write_failure_percent` %
//!    of the window (a write is the tick's last step, so its refusal counts toward the
//!    next tick's decision); no valid reading from every actuator within
//!    `safety.sensor_startup_timeout_ms`; a time step outside the contract;
//! 3. the [`Safety`] state machine decides from what the link heard ([`Arrivals`]: the
//!    newest fresh command, and whether late or superseded ones carried e-stop): move,
//!    hold or vent (and resynchronises the
//!    shape setpoint to the estimated shape when arming, taking over the estimated
//!    pressures bumplessly). Only e-stop with `estop_action = vent` vents; idle, armed,
//!    holding and other faults hold the current shape, so a pre-pressurised arm stays put;
//!    **no reading, no shape**: until every actuator has delivered a valid reading there
//!    is no setpoint, the state stays Idle and the valves are left as they are
//!    ([`Plant::keep_valves`]); after arming, until the estimate has settled
//!    (`estimator.settle_ms`), an Armed arm leaves them so too and its setpoint follows
//!    the estimate;
//! 4. when moving, the synergy [`Engine`] steps the shape setpoint with the newest
//!    command, its dt bounded by the scheduler, its speeds clamped to the configured caps;
//!    (step 1 also computes the measured shape's contact with the arm file's discs:
//!    [`Core::contacts`], `docs/grasp.md`; where they are now when the plant moves them,
//!    [`Plant::object_positions_m`], else where the arm file puts them);
//! 5. the setpoint is clamped to feasible, turned into actuator lengths, and the
//!    [`Controller`] computes valve commands from the estimate (NaN for an actuator
//!    whose reading is invalid: feedforward plus its held integral), or all zero when
//!    venting, written to the plant.
//!
//! Nothing here allocates after [`Core::new`].

use link::Command;
use octarm_kin::contact::{Disc, DiscContact, SectionContact, disc_contact};
use octarm_kin::{PlanarShape, SectionGeometry};
use synergy::{AlphaRange, Engine, Input, ModeId, SectionSet, Speeds, StepReport};

use crate::config::{RcsConfig, SpeedCap};
use crate::control::{Controller, measured_shapes, shapes_to_setpoints};
use crate::plant::{Plant, PlantFault, Reading};
use crate::sensors::{RateWindow, SensorVerdict, Sensors};
use crate::state::{
    Decision, Fault, Heard, Motion, OperatorFlags, PlantHealth, Safety, State, TimeFault,
};
use crate::timing::Timestamp;

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutcome {
    /// The state machine's decision (`resync` also set on the settling resyncs of an
    /// Armed arm, see [`crate::config::EstimatorConfig::settle_ms`]).
    pub decision: Decision,
    /// The synergy's report, when it ran.
    pub report: Option<StepReport>,
    /// The plant refused a write or read this tick.
    pub plant_error: Option<PlantFault>,
    /// The plant refused this tick's valve write.
    pub write_refused: Option<PlantFault>,
}

/// What the link delivered in one tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Arrivals<'a> {
    /// The newest fresh authentic command, if one arrived.
    pub command: Option<&'a Command>,
    /// Authentic commands arrived but were dropped as late (never acted on, except e-stop).
    pub late: bool,
    /// Some authentic command of this tick carried e-stop: fresh, superseded or late.
    pub estop: bool,
    /// `command` is the first used command of a new session.
    pub new_session: bool,
}

impl<'a> Arrivals<'a> {
    /// Only `command` (fresh), or nothing.
    #[must_use]
    pub fn fresh(command: Option<&'a Command>) -> Self {
        Self {
            command,
            late: false,
            estop: command.is_some_and(|c| c.flags.estop),
            new_session: false,
        }
    }
}

/// What the link delivered in one tick, owned: the per-tick log record carries it, so a
/// run can be replayed through [`Core::tick_arrivals`] from its log.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickInput {
    /// The newest fresh authentic command, if one arrived.
    pub command: Option<Command>,
    /// See [`Arrivals::late`].
    pub late: bool,
    /// See [`Arrivals::estop`].
    pub estop: bool,
    /// See [`Arrivals::new_session`].
    pub new_session: bool,
}

impl TickInput {
    /// A copy of `a`.
    #[must_use]
    pub fn of(a: &Arrivals<'_>) -> Self {
        Self {
            command: a.command.copied(),
            late: a.late,
            estop: a.estop,
            new_session: a.new_session,
        }
    }

    /// The arrivals this input stands for.
    #[must_use]
    pub fn arrivals(&self) -> Arrivals<'_> {
        Arrivals {
            command: self.command.as_ref(),
            late: self.late,
            estop: self.estop,
            new_session: self.new_session,
        }
    }
}

/// Plant I/O failure counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlantCounters {
    /// Valve writes the plant refused, in total.
    pub write_failures: u64,
    /// Valve writes refused in a row up to now (0 after an accepted write).
    pub write_failures_in_a_row: u32,
    /// Sensor reads the plant refused, in total.
    pub read_failures: u64,
    /// Ticks with at least one missing or invalid sensor reading, in total.
    pub dropout_ticks: u64,
    /// Valve writes refused in the current failure window.
    pub write_failures_in_window: u32,
    /// Ticks refused by the time contract, in total.
    pub time_faults: u64,
}

/// The settings in force after clamping the operator's request to the RCS's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InForce {
    /// The synergy input (stick, masks, alpha, speeds) without dt.
    pub input: Input,
}

/// The control path and its state.
#[derive(Debug)]
pub struct Core<P> {
    geometry: Vec<SectionGeometry>,
    speed_caps: [SpeedCap; 5],
    alpha: AlphaRange,
    write_failure_limit: u32,
    write_window: RateWindow,
    write_trip: u32,
    sensors: Sensors,
    estimates: Vec<Reading>,
    applied_valves: Vec<f64>,
    startup_timeout_ns: u64,
    startup_deadline: Option<Timestamp>,
    max_gap_ns: u64,
    last_now: Option<Timestamp>,
    settle_ns: u64,
    ready_at: Option<Timestamp>,
    plant: P,
    safety: Safety,
    engine: Engine,
    controller: Controller,
    setpoint: Vec<PlanarShape>,
    measured: Vec<PlanarShape>,
    length_setpoints_m: Vec<f64>,
    readings: Vec<Reading>,
    valves: Vec<f64>,
    command: Option<Command>,
    input: Input,
    counters: PlantCounters,
    last_write_error: Option<PlantFault>,
    discs: Vec<Disc>,
    object_positions_m: Vec<[f64; 2]>,
    objects_moved: bool,
    contact_tolerance_m: f64,
    contacts: Vec<DiscContact>,
    section_contacts: Vec<SectionContact>,
}

/// Why a [`Core`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CoreError {
    /// The plant has a different number of actuators than the arm (3 per section).
    #[error("plant has {plant} actuators, the arm needs {arm}")]
    ActuatorCount {
        /// The plant's count.
        plant: usize,
        /// The arm's.
        arm: usize,
    },
    /// The alpha range is not valid for the synergy crate.
    #[error("alpha range refused by the synergy crate")]
    AlphaRange,
}

impl<P: Plant> Core<P> {
    /// A core for `config`'s arm over `plant`, in state Idle with the shape setpoint at
    /// the shape the plant is in (read from its sensors) and the controller started
    /// bumplessly from the sensed pressures: the arm is held where it is.
    pub fn new(config: &RcsConfig, mut plant: P) -> Result<Self, CoreError> {
        let arm = &config.arm;
        let n = arm.section_count();
        if plant.actuator_count() != arm.actuator_count() {
            return Err(CoreError::ActuatorCount {
                plant: plant.actuator_count(),
                arm: arm.actuator_count(),
            });
        }
        let s = &config.synergy;
        let alpha = AlphaRange::new(s.alpha_min, s.alpha_max, s.alpha_step)
            .map_err(|_| CoreError::AlphaRange)?;
        let geometry = arm.geometries();
        let sense = config.safety.sensing;
        let mut sensors = Sensors::new(
            arm,
            sense,
            config.safety.sensor_dropout_ticks,
            config.estimator,
        );
        let mut readings = vec![Reading::MISSING; 3 * n];
        let _ = plant.read(&mut readings);
        sensors.prime(&readings);
        let mut estimates = vec![Reading::MISSING; 3 * n];
        sensors.estimates_into(&mut estimates);
        let mut measured: Vec<PlanarShape> = geometry
            .iter()
            .map(|g| PlanarShape::straight(g.length_limits().min_m))
            .collect();
        measured_shapes(&geometry, &estimates, &mut measured);
        let mut setpoint = measured.clone();
        let mut length_setpoints_m = vec![0.0; 3 * n];
        shapes_to_setpoints(&geometry, &mut setpoint, &mut length_setpoints_m);
        // Hold the arm where it is (a pre-pressurised arm is not vented nor moved).
        // The hold keeps a PI on the estimate from following its slow error; on raw
        // readings (`estimator.enabled = false`) the error is the readings' noise, which
        // the hold's band does not separate from a real error, so it is off.
        let mut gains = config.controller;
        if !config.estimator.enabled {
            gains.hold_engage_m = 0.0;
        }
        let mut controller = Controller::new(arm, gains);
        controller.start_bumpless(&length_setpoints_m, &estimates);
        let supply = arm.supply_pressure_kpa;
        let applied_valves = estimates.iter().map(|r| r.pressure_kpa / supply).collect();
        let ms_ns = |ms: f64| (ms * 1e6).round() as u64;
        Ok(Self {
            speed_caps: s.speed_caps,
            alpha,
            write_failure_limit: config.safety.valve_write_failure_ticks,
            write_window: RateWindow::new(sense.failure_window_ticks),
            write_trip: sense.trip_count(sense.valve_write_failure_percent),
            sensors,
            estimates,
            applied_valves,
            startup_timeout_ns: ms_ns(sense.sensor_startup_timeout_ms),
            startup_deadline: None,
            max_gap_ns: ms_ns(sense.max_tick_gap_ms),
            last_now: None,
            settle_ns: ms_ns(config.estimator.settle_ms),
            ready_at: None,
            plant,
            safety: Safety::new(config.watchdog, config.safety.estop_action),
            engine: Engine::new(),
            controller,
            setpoint,
            measured,
            length_setpoints_m,
            readings,
            valves: vec![0.0; 3 * n],
            command: None,
            input: Input::new(ModeId::Direct, n),
            counters: PlantCounters::default(),
            last_write_error: None,
            discs: arm.discs.clone(),
            object_positions_m: arm
                .discs
                .iter()
                .map(|d| [d.centre_x_m, d.centre_z_m])
                .collect(),
            objects_moved: false,
            contact_tolerance_m: arm.contact_tolerance_m,
            contacts: vec![DiscContact::default(); arm.discs.len()],
            section_contacts: vec![SectionContact::default(); arm.discs.len() * n],
            geometry,
        })
    }

    /// The time contract (module docs): the fault a tick breaking it raises, and the
    /// (monotonic) time and bounded dts it is then run with.
    fn check_time(
        &mut self,
        now: Timestamp,
        plant_dt_s: f64,
        control_dt_s: f64,
    ) -> (Option<TimeFault>, Timestamp, f64, f64) {
        let max_s = self.max_gap_ns as f64 * 1e-9;
        let mut fault = None;
        let mut dt = |x: f64| {
            if !(x >= 0.0) || !x.is_finite() {
                fault = fault.or(Some(TimeFault::BadDt));
                0.0
            } else if x > max_s {
                fault = fault.or(Some(TimeFault::TooLong {
                    step_us: (x * 1e6) as u64,
                }));
                max_s
            } else {
                x
            }
        };
        let (plant_dt, control_dt) = (dt(plant_dt_s), dt(control_dt_s));
        let mut t = now;
        if let Some(last) = self.last_now {
            if now < last {
                fault = Some(TimeFault::Backward {
                    by_us: last.as_nanos().saturating_sub(now.as_nanos()) / 1000,
                });
                t = last;
            } else {
                let gap = now.as_nanos().saturating_sub(last.as_nanos());
                if gap > self.max_gap_ns {
                    fault = fault.or(Some(TimeFault::TooLong {
                        step_us: gap / 1000,
                    }));
                }
            }
        }
        self.last_now = Some(t);
        (fault, t, plant_dt, control_dt)
    }

    /// One tick at `now`. `plant_dt_s`: real time since the previous tick (the emulator
    /// integrates over it); `control_dt_s`: the bounded dt for synergy and integrators;
    /// `command`: the newest fresh authentic command drained this tick, if any (see
    /// [`Self::tick_arrivals`] for late commands).
    pub fn tick(
        &mut self,
        now: Timestamp,
        plant_dt_s: f64,
        control_dt_s: f64,
        command: Option<&Command>,
    ) -> TickOutcome {
        self.tick_arrivals(now, plant_dt_s, control_dt_s, Arrivals::fresh(command))
    }

    /// [`Self::tick`] with everything the link heard this tick, late commands included
    /// (what the loop calls).
    pub fn tick_arrivals(
        &mut self,
        now: Timestamp,
        plant_dt_s: f64,
        control_dt_s: f64,
        arrivals: Arrivals<'_>,
    ) -> TickOutcome {
        let (time_fault, now, plant_dt_s, control_dt_s) =
            self.check_time(now, plant_dt_s, control_dt_s);
        if time_fault.is_some() {
            self.counters.time_faults = self.counters.time_faults.saturating_add(1);
        }
        let mut plant_error = None;
        self.plant.advance(plant_dt_s);
        if let Err(e) = self.plant.read(&mut self.readings) {
            plant_error = Some(e);
            self.counters.read_failures = self.counters.read_failures.saturating_add(1);
            self.readings.fill(Reading::MISSING);
        }
        self.track_objects();
        let was_ready = self.sensors.ready();
        let verdict = self
            .sensors
            .assess(now, plant_dt_s, &self.readings, &self.applied_valves);
        if !self.sensors.all_valid() {
            self.counters.dropout_ticks = self.counters.dropout_ticks.saturating_add(1);
        }
        self.sensors.estimates_into(&mut self.estimates);
        let ready = self.sensors.ready();
        if ready && !was_ready {
            self.start_shape();
        }
        // Until the estimate has seen `estimator.settle_ms` of readings, an Armed (still)
        // arm leaves its valves as they are and keeps resynchronising its setpoint to the
        // estimate: control and motion then start from a settled estimate, not a few
        // noisy samples.
        let ready_at = *self.ready_at.get_or_insert(now);
        let settled =
            ready && now.saturating_since(ready_at).as_nanos() >= u128::from(self.settle_ns);
        if !ready {
            self.ready_at = None;
        }
        measured_shapes(&self.geometry, &self.estimates, &mut self.measured);
        self.update_contacts();
        let startup = self.startup_fault(now, ready);

        let write_fault = (self.counters.write_failures_in_a_row >= self.write_failure_limit)
            .then_some(self.last_write_error)
            .flatten()
            .map(Fault::ValveWrites)
            .or_else(|| {
                let refused = self.write_window.count();
                (refused >= self.write_trip)
                    .then_some(self.last_write_error)
                    .flatten()
                    .map(|cause| Fault::ValveWriteRate {
                        refused,
                        window: self.write_window.len(),
                        cause,
                    })
            });
        let reported = self.plant.fault().or(plant_error);
        let plant_fault = time_fault
            .map(Fault::TimeStep)
            .or(reported.map(Fault::Plant))
            .or(verdict.map(|v| match v {
                SensorVerdict::Run { actuator, reason } => Fault::Sensor { actuator, reason },
                SensorVerdict::Rate {
                    actuator,
                    invalid,
                    window,
                } => Fault::SensorRate {
                    actuator,
                    invalid,
                    window,
                },
            }))
            .or(startup)
            .or(write_fault);
        let healthy = plant_fault.is_none()
            && ready
            && self.sensors.all_valid()
            && self.sensors.windows_healthy()
            && self.counters.write_failures_in_a_row == 0
            && self.write_window.count() < self.write_trip;
        let command = arrivals.command;
        if let Some(c) = command {
            self.command = Some(*c);
            self.input = self.input_from(c);
        }
        let heard = Heard {
            fresh: command.map(|c| OperatorFlags {
                enable: c.flags.enable,
                estop: c.flags.estop,
                rearm: c.flags.rearm,
            }),
            estop: arrivals.estop,
            late: arrivals.late,
            new_session: arrivals.new_session,
        };
        let health = PlantHealth {
            fault: plant_fault,
            healthy,
            ready,
        };
        let mut decision = self.safety.step_health(now, heard, health);
        // An operator who enables before the estimate has settled waits too: motion
        // from one noisy snapshot of the estimate would move the arm by that snapshot's
        // error (centimetres at the tip of a 16-section arm).
        let settling = ready && !settled && matches!(decision.state, State::Armed | State::Moving);
        if settling {
            decision.resync = true;
            decision.motion = Motion::Hold;
        }
        if decision.resync && ready {
            self.setpoint.copy_from_slice(&self.measured);
            self.engine.reset();
        }

        let mut report = None;
        if decision.motion == Motion::Move && ready {
            let mut input = self.input;
            input.dt_s = control_dt_s;
            // Cannot fail: geometry and shapes have the same, valid length.
            report = self
                .engine
                .step(&self.geometry, &mut self.setpoint, &input)
                .ok();
        }
        shapes_to_setpoints(
            &self.geometry,
            &mut self.setpoint,
            &mut self.length_setpoints_m,
        );
        if decision.resync && ready {
            // Take over from the estimated pressures: arming does not bump the arm.
            self.controller
                .start_bumpless(&self.length_setpoints_m, &self.estimates);
        }
        let written = if decision.motion == Motion::Vent {
            self.valves.fill(0.0);
            self.controller.reset();
            self.plant.write_valves(&self.valves)
        } else if ready && !settling {
            self.controller.update(
                &self.length_setpoints_m,
                self.sensors.control_readings(),
                control_dt_s,
                &mut self.valves,
            );
            self.plant.write_valves(&self.valves)
        } else {
            // No reading, no shape (or the estimate still settling after arming): the
            // valves keep what they have.
            if ready {
                self.valves.copy_from_slice(&self.applied_valves);
            }
            self.plant.keep_valves()
        };
        let write_refused = written.err();
        let c = &mut self.counters;
        c.write_failures_in_window = self.write_window.push(write_refused.is_some());
        if let Some(e) = write_refused {
            plant_error = plant_error.or(Some(e));
            self.last_write_error = Some(e);
            c.write_failures = c.write_failures.saturating_add(1);
            c.write_failures_in_a_row = c.write_failures_in_a_row.saturating_add(1);
        } else {
            c.write_failures_in_a_row = 0;
            if ready || decision.motion == Motion::Vent {
                self.applied_valves.copy_from_slice(&self.valves);
            }
        }
        TickOutcome {
            decision,
            report,
            plant_error,
            write_refused,
        }
    }

    /// Every actuator has just delivered a valid reading: build the shape setpoint at the
    /// estimated shape and take over the estimated pressures bumplessly.
    fn start_shape(&mut self) {
        measured_shapes(&self.geometry, &self.estimates, &mut self.measured);
        self.setpoint.copy_from_slice(&self.measured);
        shapes_to_setpoints(
            &self.geometry,
            &mut self.setpoint,
            &mut self.length_setpoints_m,
        );
        self.controller
            .start_bumpless(&self.length_setpoints_m, &self.estimates);
        let supply = self
            .controller
            .models()
            .first()
            .map_or(1.0, |m| m.supply_pressure_kpa);
        for (u, r) in self.applied_valves.iter_mut().zip(&self.estimates) {
            *u = r.pressure_kpa / supply;
        }
        self.engine.reset();
    }

    /// The start-up rule: no valid reading from every actuator within the timeout of the
    /// first tick is a fault naming how many and the first.
    fn startup_fault(&mut self, now: Timestamp, ready: bool) -> Option<Fault> {
        if ready {
            return None;
        }
        let deadline = *self
            .startup_deadline
            .get_or_insert(now.plus_nanos(self.startup_timeout_ns));
        if now < deadline {
            return None;
        }
        let mut missing = self.sensors.never_read();
        let first = missing.next()? as u16;
        Some(Fault::SensorsAbsent {
            missing: 1 + missing.count() as u16,
            first,
        })
    }

    /// Where the discs are now, when the plant moves them ([`Plant::object_positions_m`]).
    /// A non-finite position is not taken: that disc stays where it was.
    fn track_objects(&mut self) {
        self.objects_moved = self.plant.object_positions_m(&mut self.object_positions_m);
        if self.objects_moved {
            for (d, p) in self.discs.iter_mut().zip(&self.object_positions_m) {
                if p[0].is_finite() && p[1].is_finite() {
                    d.centre_x_m = p[0];
                    d.centre_z_m = p[1];
                }
            }
        }
    }

    /// The plant reported where the discs are this tick (it moves them): [`Self::discs`]
    /// are its positions, which the log records every tick (`/rcs/objects`).
    #[must_use]
    pub fn objects_moved(&self) -> bool {
        self.objects_moved
    }

    /// Contact of the measured shape with every configured disc (`docs/grasp.md`). A
    /// disc whose computation is refused (it cannot be: shapes and discs are validated)
    /// reads as no contact.
    fn update_contacts(&mut self) {
        let n = self.measured.len();
        for (i, (disc, out)) in self.discs.iter().zip(&mut self.contacts).enumerate() {
            let per = &mut self.section_contacts[i * n..(i + 1) * n];
            *out = disc_contact(&self.measured, disc, self.contact_tolerance_m, per)
                .unwrap_or_default();
        }
    }

    /// Contact of the measured shape with each configured disc, in arm-file order
    /// (updated every tick, from the shape measured that tick).
    #[must_use]
    pub fn contacts(&self) -> &[DiscContact] {
        &self.contacts
    }

    /// Per-section contact with disc `disc` (base first), if there is such a disc.
    #[must_use]
    pub fn section_contacts(&self, disc: usize) -> Option<&[SectionContact]> {
        let n = self.measured.len();
        self.section_contacts.get(disc * n..(disc + 1) * n)
    }

    /// The discs the contact check used this tick: the arm file's, at the positions the
    /// plant reported if it moves them ([`Self::objects_moved`]).
    #[must_use]
    pub fn discs(&self) -> &[Disc] {
        &self.discs
    }

    /// The operator's request clamped to the RCS's limits.
    fn input_from(&self, c: &Command) -> Input {
        let n = self.geometry.len();
        let mode = ModeId::from_index(c.mode.code()).unwrap_or(ModeId::Direct);
        let cap = self.speed_caps[usize::from(mode.index())];
        let req = |v: f32| {
            if v.is_finite() && v > 0.0 {
                f64::from(v)
            } else {
                0.0
            }
        };
        Input {
            stick_x: f64::from(c.stick_x),
            stick_y: f64::from(c.stick_y),
            dt_s: 0.0,
            mode,
            active: SectionSet(c.active_sections).within(n),
            tuned: SectionSet(c.tuned_sections).within(n),
            alpha: self.alpha.clamp(f64::from(c.alpha)),
            wrapping: SectionSet(c.wrapping_sections).within(n),
            direct_section: c.direct_section,
            speeds: Speeds {
                curvature_rate_per_m_s: req(c.max_curvature_rate_per_m_s)
                    .min(cap.curvature_rate_per_m_s),
                length_rate_m_s: req(c.max_length_rate_m_s).min(cap.length_rate_m_s),
            },
            sweep_side: if c.flags.sweep_right {
                octarm_kin::Side::Right
            } else {
                octarm_kin::Side::Left
            },
        }
    }

    /// State.
    #[must_use]
    pub fn state(&self) -> State {
        self.safety.state()
    }

    /// Fault.
    #[must_use]
    pub fn fault(&self) -> Fault {
        self.safety.fault()
    }

    /// The fault an e-stop superseded (None otherwise).
    #[must_use]
    pub fn earlier_fault(&self) -> Fault {
        self.safety.earlier_fault()
    }

    /// What an e-stop does (`safety.estop_action`).
    #[must_use]
    pub fn estop_action(&self) -> crate::config::EstopAction {
        self.safety.estop_action()
    }

    /// Plant I/O failure counters.
    #[must_use]
    pub fn plant_counters(&self) -> PlantCounters {
        self.counters
    }

    /// The shape setpoint (feasible), base first.
    #[must_use]
    pub fn setpoint(&self) -> &[PlanarShape] {
        &self.setpoint
    }

    /// The measured shape, base first.
    #[must_use]
    pub fn measured(&self) -> &[PlanarShape] {
        &self.measured
    }

    /// Actuator length setpoints (m).
    #[must_use]
    pub fn length_setpoints_m(&self) -> &[f64] {
        &self.length_setpoints_m
    }

    /// The latest sensor readings, raw (as read; the log keeps them).
    #[must_use]
    pub fn readings(&self) -> &[Reading] {
        &self.readings
    }

    /// The state estimate of every actuator (what control, arming and telemetry use;
    /// NaN until every actuator has delivered a valid reading).
    #[must_use]
    pub fn estimates(&self) -> &[Reading] {
        &self.estimates
    }

    /// Every actuator's sensor state (validity, reasons, counts, the estimator).
    #[must_use]
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// Every actuator has delivered a valid reading: a shape setpoint exists.
    #[must_use]
    pub fn sensors_ready(&self) -> bool {
        self.sensors.ready()
    }

    /// The latest valve commands.
    #[must_use]
    pub fn valves(&self) -> &[f64] {
        &self.valves
    }

    /// The newest applied command.
    #[must_use]
    pub fn command(&self) -> Option<&Command> {
        self.command.as_ref()
    }

    /// The synergy input in force (clamped).
    #[must_use]
    pub fn input(&self) -> &Input {
        &self.input
    }

    /// Section geometries.
    #[must_use]
    pub fn geometry(&self) -> &[SectionGeometry] {
        &self.geometry
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The plant, mutably (for shutdown).
    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }

    /// Forces the shape setpoint (tests and scripted set-points); it is clamped to
    /// feasible on the next tick.
    pub fn set_setpoint(&mut self, shapes: &[PlanarShape]) {
        for (d, s) in self.setpoint.iter_mut().zip(shapes) {
            *d = *s;
        }
    }
}
