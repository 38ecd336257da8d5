//! A recording's inputs through a fresh core and a fresh plant model (emulated or
//! Cosserat rod), tick by tick.

use octarm_kin::PlanarShape;

use crate::config::{ConfigError, PlantConfig, RcsConfig};
use crate::core::{Core, CoreError};
use crate::plant::Plant;
use crate::plant::emulated::EmulatedPlant;
use crate::replay::recorded_plant::RecordedPlant;
use crate::replay::recording::{RecordedTick, Recording};
use crate::replay::summary::{RunSummary, Sample};
use crate::timing::Timestamp;

/// What differed first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// The state after the tick.
    State,
    /// A section's setpoint length.
    SetpointLength,
    /// A section's setpoint curvature.
    SetpointCurvature,
    /// A section's measured length.
    MeasuredLength,
    /// A section's measured curvature.
    MeasuredCurvature,
    /// An actuator's valve command.
    ValveCommand,
    /// A disc's centre x, where the plant moves discs (`/rcs/objects`).
    ObjectX,
    /// A disc's centre z.
    ObjectZ,
    /// The number of sections or actuators.
    Count,
}

/// The first tick where the replay and the log differ.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Tick number: the first compared tick that differs (outputs are compared on
    /// checkpoints only, the state on every tick).
    pub tick: u64,
    /// The first tick the difference may have begun at: the tick after the last checkpoint
    /// found identical (`tick` itself when every tick is a checkpoint).
    pub since_tick: u64,
    /// What differed.
    pub quantity: Quantity,
    /// Section (shapes) or actuator (valves) index.
    pub index: usize,
    /// The logged value (for [`Quantity::State`], NaN).
    pub logged: f64,
    /// The replayed value.
    pub replayed: f64,
    /// For [`Quantity::State`]: logged and replayed state names.
    pub states: Option<(String, &'static str)>,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.quantity, &self.states) {
            (Quantity::State, Some((l, r))) => {
                write!(f, "tick {}: state logged {l}, replayed {r}", self.tick)?;
            }
            (q, _) => write!(
                f,
                "tick {}: {q:?} [{}] logged {:e}, replayed {:e} (difference {:e})",
                self.tick,
                self.index,
                self.logged,
                self.replayed,
                self.replayed - self.logged
            )?,
        }
        if self.since_tick < self.tick {
            write!(
                f,
                "; outputs are logged on checkpoints only, so it began within ticks {}..={}",
                self.since_tick, self.tick
            )?;
        }
        Ok(())
    }
}

/// Why a replay could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The logged or the what-if configuration does not load.
    #[error("configuration: {0}")]
    Config(#[from] ConfigError),
    /// The core refused the configuration.
    #[error("core: {0}")]
    Core(#[from] CoreError),
    /// Replay re-runs a plant model (emulated or rod); the configuration names another.
    #[error(
        "this run used the plant {plant:?}; replay re-runs a plant model only (emulated or \
         rod; a what-if replay with --config naming one works on any log)"
    )]
    NotEmulated {
        /// The logged plant.
        plant: String,
    },
    /// A what-if configuration must drive an arm of the same section count.
    #[error("the log's arm has {logged} sections, the what-if arm {other}")]
    SectionCount {
        /// Sections in the log.
        logged: usize,
        /// Sections in the what-if configuration.
        other: usize,
    },
    /// A what-if configuration edited in code after loading: its log could not be
    /// replayed from the texts it stores.
    #[error(
        "the what-if configuration's control settings differ from its file texts (edited \
         after loading); load it from files so its log can be replayed"
    )]
    NotFromText,
    /// The log holds no tick that can be replayed.
    #[error("the log holds no replayable tick (tick 1 is missing)")]
    NoTicks,
    /// A replay on the logged readings needs them on every tick.
    #[error(
        "tick {tick} has no sensor readings in the log (written with log.readings_every_tick \
         = false: readings on checkpoints only); replay without --from-sensors re-runs the plant"
    )]
    NoReadings {
        /// The first tick without readings.
        tick: u64,
    },
}

/// What stood in for the plant in a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayPlant {
    /// A fresh emulated plant of the logged configuration (same seed): the plant model is
    /// re-run too.
    Emulated,
    /// A fresh Cosserat-rod plant of the logged configuration (same seed).
    Rod,
    /// The logged sensor readings, in order ([`RecordedPlant`]): the control path only.
    RecordedSensors,
}

/// The result of [`verify`].
#[derive(Debug, Clone)]
pub struct Verified {
    /// What stood in for the plant.
    pub plant: ReplayPlant,
    /// Ticks replayed and compared.
    pub ticks: usize,
    /// The first difference (None: identical bit for bit).
    pub divergence: Option<Divergence>,
}

/// The result of [`what_if`]: both runs summarised over the same ticks.
#[derive(Debug, Clone)]
pub struct WhatIf {
    /// The logged run.
    pub logged: RunSummary,
    /// The same inputs on the other configuration.
    pub replayed: RunSummary,
}

/// The configuration the recording ran with, rebuilt from the texts in its log.
pub fn logged_config(rec: &Recording) -> Result<RcsConfig, ReplayError> {
    let mut cfg = RcsConfig::from_strs(&rec.rcs_toml, &rec.arm_toml)?;
    cfg.source = rec.rcs_source.clone().into();
    cfg.arm_source = rec.arm_source.clone().into();
    Ok(cfg)
}

/// A fresh plant model of `cfg` (same seed): the emulator or the Cosserat rod.
pub fn fresh_plant(cfg: &RcsConfig, logged_plant: &str) -> Result<Box<dyn Plant>, ReplayError> {
    let refused = || ReplayError::NotEmulated {
        plant: logged_plant.to_owned(),
    };
    match cfg.plant {
        PlantConfig::Emulated(e) => Ok(Box::new(EmulatedPlant::new(&cfg.arm, e))),
        PlantConfig::Rod(r) => Ok(Box::new(
            crate::plant::rod::RodPlant::new(&cfg.arm, &r).map_err(|_| refused())?,
        )),
        PlantConfig::SocketCan(_) => Err(refused()),
    }
}

/// One replayed tick's outputs, borrowed from the core.
#[derive(Debug)]
pub struct Replayed<'a, P = Box<dyn Plant>> {
    /// The logged tick it replays.
    pub logged: &'a RecordedTick,
    /// The core after the tick.
    pub core: &'a Core<P>,
}

/// Runs the recording's replayable ticks through a fresh core on `cfg` and a fresh
/// plant model of `cfg` ([`fresh_plant`]: it must name the emulator or the rod), calling
/// `each` after every tick; stops early when `each` says false.
pub fn run_ticks(
    rec: &Recording,
    cfg: &RcsConfig,
    each: impl FnMut(Replayed<'_>) -> bool,
) -> Result<usize, ReplayError> {
    run_on(rec, cfg, fresh_plant(cfg, &rec.plant)?, each)
}

/// [`run_ticks`] on any plant.
pub fn run_on<P: Plant>(
    rec: &Recording,
    cfg: &RcsConfig,
    plant: P,
    mut each: impl FnMut(Replayed<'_, P>) -> bool,
) -> Result<usize, ReplayError> {
    let ticks = rec.replayable();
    if ticks.is_empty() {
        return Err(ReplayError::NoTicks);
    }
    let mut core = Core::new(cfg, plant)?;
    let mut n = 0;
    for t in ticks {
        // The same expressions as the loop's (crate::tick), so the same f64 bits.
        core.tick_arrivals(
            Timestamp::from_nanos(t.now_ns),
            t.period_ns as f64 * 1e-9,
            t.dt_ns as f64 * 1e-9,
            t.input.arrivals(),
        );
        n += 1;
        if !each(Replayed {
            logged: t,
            core: &core,
        }) {
            break;
        }
    }
    Ok(n)
}

fn shape_divergence(
    tick: u64,
    logged: &[PlanarShape],
    replayed: &[PlanarShape],
    quantities: (Quantity, Quantity),
) -> Option<Divergence> {
    if logged.len() != replayed.len() {
        return Some(count_divergence(tick, logged.len(), replayed.len()));
    }
    logged
        .iter()
        .zip(replayed)
        .enumerate()
        .find_map(|(i, (l, r))| {
            let d = |quantity, logged: f64, replayed: f64| {
                (logged.to_bits() != replayed.to_bits()).then_some(Divergence {
                    tick,
                    since_tick: tick,
                    quantity,
                    index: i,
                    logged,
                    replayed,
                    states: None,
                })
            };
            d(quantities.0, l.length_m, r.length_m).or_else(|| {
                d(
                    quantities.1,
                    l.signed_curvature_per_m,
                    r.signed_curvature_per_m,
                )
            })
        })
}

fn count_divergence(tick: u64, logged: usize, replayed: usize) -> Divergence {
    Divergence {
        tick,
        since_tick: tick,
        quantity: Quantity::Count,
        index: 0,
        logged: logged as f64,
        replayed: replayed as f64,
        states: None,
    }
}

/// The first difference between a replayed tick and its log record: the state on every
/// tick, the outputs where the record has them (a checkpoint). `since_tick` is left at the
/// tick (`Comparer` widens it).
#[must_use]
pub fn compare<P: Plant>(r: &Replayed<'_, P>) -> Option<Divergence> {
    let (l, core) = (r.logged, r.core);
    let state = crate::state::State::name(core.state());
    if l.state != state {
        return Some(Divergence {
            tick: l.tick,
            since_tick: l.tick,
            quantity: Quantity::State,
            index: 0,
            logged: f64::NAN,
            replayed: f64::NAN,
            states: Some((l.state.clone(), state)),
        });
    }
    // The discs' positions are logged on every tick; the outputs on checkpoints only.
    if let Some(d) = object_divergence(l, core) {
        return Some(d);
    }
    if !l.outputs_logged {
        return None;
    }
    shape_divergence(
        l.tick,
        &l.setpoint,
        core.setpoint(),
        (Quantity::SetpointLength, Quantity::SetpointCurvature),
    )
    .or_else(|| {
        shape_divergence(
            l.tick,
            &l.measured,
            core.measured(),
            (Quantity::MeasuredLength, Quantity::MeasuredCurvature),
        )
    })
    .or_else(|| {
        if l.valve_commands.len() != core.valves().len() {
            return Some(count_divergence(
                l.tick,
                l.valve_commands.len(),
                core.valves().len(),
            ));
        }
        l.valve_commands
            .iter()
            .zip(core.valves())
            .enumerate()
            .find(|(_, (a, b))| a.to_bits() != b.to_bits())
            .map(|(i, (a, b))| Divergence {
                tick: l.tick,
                since_tick: l.tick,
                quantity: Quantity::ValveCommand,
                index: i,
                logged: *a,
                replayed: *b,
                states: None,
            })
    })
}

/// Where the log has the discs' positions (`/rcs/objects`), the replay's must match.
fn object_divergence<P: Plant>(l: &RecordedTick, core: &Core<P>) -> Option<Divergence> {
    let logged = l.objects.as_ref()?;
    if logged.len() != core.discs().len() {
        return Some(count_divergence(l.tick, logged.len(), core.discs().len()));
    }
    logged
        .iter()
        .zip(core.discs())
        .enumerate()
        .find_map(|(i, (p, disc))| {
            let diff = |quantity, logged: f64, replayed: f64| {
                (logged.to_bits() != replayed.to_bits()).then_some(Divergence {
                    tick: l.tick,
                    since_tick: l.tick,
                    quantity,
                    index: i,
                    logged,
                    replayed,
                    states: None,
                })
            };
            diff(Quantity::ObjectX, p[0], disc.centre_x_m)
                .or_else(|| diff(Quantity::ObjectZ, p[1], disc.centre_z_m))
        })
}

/// [`compare`] over a run: remembers the last checkpoint found identical, so a divergence
/// says from which tick on it may have begun.
#[derive(Debug, Default)]
struct Comparer {
    last_identical_checkpoint: u64,
    divergence: Option<Divergence>,
}

impl Comparer {
    /// Compares one tick; false once a difference is found.
    fn tick<P: Plant>(&mut self, r: &Replayed<'_, P>) -> bool {
        match compare(r) {
            Some(mut d) => {
                d.since_tick = self.last_identical_checkpoint + 1;
                self.divergence = Some(d);
                false
            }
            None => {
                if r.logged.outputs_logged {
                    self.last_identical_checkpoint = r.logged.tick;
                }
                true
            }
        }
    }
}

/// Replays the recording on its own configuration and reports the first difference: on a
/// fresh plant model (emulated or rod, [`fresh_plant`]) if the run used one, else on its
/// logged sensor readings.
pub fn verify(rec: &Recording) -> Result<Verified, ReplayError> {
    let cfg = logged_config(rec)?;
    let mut c = Comparer::default();
    let (plant, ticks) = replay_own(rec, &cfg, |r| c.tick(&r))?;
    Ok(Verified {
        plant,
        ticks,
        divergence: c.divergence,
    })
}

/// Runs the recording on its own configuration `cfg` the way [`verify`] does — a fresh
/// plant model (emulated or rod) or, for a CAN run, the logged readings — calling `each`
/// after every tick, and says which.
fn replay_own(
    rec: &Recording,
    cfg: &RcsConfig,
    each: impl FnMut(Replayed<'_>) -> bool,
) -> Result<(ReplayPlant, usize), ReplayError> {
    match cfg.plant {
        PlantConfig::Emulated(_) => Ok((ReplayPlant::Emulated, run_ticks(rec, cfg, each)?)),
        PlantConfig::Rod(_) => Ok((ReplayPlant::Rod, run_ticks(rec, cfg, each)?)),
        PlantConfig::SocketCan(_) => {
            let plant = recorded_sensors(rec)?;
            let ticks = run_on(rec, cfg, Box::new(plant) as Box<dyn Plant>, each)?;
            Ok((ReplayPlant::RecordedSensors, ticks))
        }
    }
}

/// The recording's readings as a plant, if every replayable tick has them.
fn recorded_sensors(rec: &Recording) -> Result<RecordedPlant, ReplayError> {
    if let Some(t) = rec.replayable().iter().find(|t| !t.readings_logged) {
        return Err(ReplayError::NoReadings { tick: t.tick });
    }
    Ok(RecordedPlant::new(rec))
}

/// Replays the recording on its own configuration fed with its logged sensor readings
/// ([`RecordedPlant`]): checks the control path for any plant. Plant faults and refused
/// valve writes are not replayed (the log has them only as state changes), so such a run
/// differs from the tick of its first plant fault on. Needs the readings on every tick
/// ([`ReplayError::NoReadings`] otherwise).
pub fn verify_from_sensors(rec: &Recording) -> Result<Verified, ReplayError> {
    let cfg = logged_config(rec)?;
    let mut c = Comparer::default();
    let ticks = run_on(rec, &cfg, recorded_sensors(rec)?, |r| c.tick(&r))?;
    Ok(Verified {
        plant: ReplayPlant::RecordedSensors,
        ticks,
        divergence: c.divergence,
    })
}

/// Replays the recording's inputs on `other` and summarises both runs; `on_tick` sees every
/// replayed tick (to log it).
pub fn what_if(
    rec: &Recording,
    other: &RcsConfig,
    mut on_tick: impl FnMut(&Replayed<'_>),
) -> Result<WhatIf, ReplayError> {
    if !other.control_path_matches_text() {
        return Err(ReplayError::NotFromText);
    }
    let logged_cfg = logged_config(rec)?;
    let (a, b) = (logged_cfg.arm.section_count(), other.arm.section_count());
    if a != b {
        return Err(ReplayError::SectionCount {
            logged: a,
            other: b,
        });
    }
    // The logged run's outputs on every tick: from the log where every tick has them (a
    // format-1 log, or checkpoints every tick), else recomputed by replaying the run on its
    // own configuration (bit for bit the logged run where `rcs replay LOG` says identical).
    let mut logged = RunSummary::new(&logged_cfg);
    if rec.replayable().iter().all(|t| t.outputs_logged) {
        for l in rec.replayable() {
            logged.add(&Sample {
                dt_ns: l.dt_ns,
                moving: l.state == "moving",
                setpoint: &l.setpoint,
                measured: &l.measured,
                valves: &l.valve_commands,
            });
        }
    } else {
        let cell = std::cell::RefCell::new(&mut logged);
        let add = |l: &RecordedTick,
                   setpoint: &[PlanarShape],
                   measured: &[PlanarShape],
                   valves: &[f64]| {
            cell.borrow_mut().add(&Sample {
                dt_ns: l.dt_ns,
                moving: l.state == "moving",
                setpoint,
                measured,
                valves,
            });
            true
        };
        replay_own(rec, &logged_cfg, |r| {
            add(
                r.logged,
                r.core.setpoint(),
                r.core.measured(),
                r.core.valves(),
            )
        })?;
    }
    let mut replayed = RunSummary::new(other);
    run_ticks(rec, other, |r| {
        on_tick(&r);
        let l = r.logged;
        replayed.add(&Sample {
            dt_ns: l.dt_ns,
            moving: r.core.state() == crate::state::State::Moving,
            setpoint: r.core.setpoint(),
            measured: r.core.measured(),
            valves: r.core.valves(),
        });
        true
    })?;
    Ok(WhatIf { logged, replayed })
}
