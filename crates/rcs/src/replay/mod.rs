//! Deterministic replay of a recorded run, and what-if replays on another configuration.
//!
//! A run's log holds everything the control path consumed: the configuration text (the
//! `/rcs/config` record, which includes the emulated plant's seed) and, in every per-tick
//! `/rcs/arm` record, the tick's time, its plant and control steps and what the link
//! delivered to it ([`crate::core::TickInput`]). Nothing else reaches [`crate::core::Core`],
//! so feeding those inputs back through a fresh core on a fresh emulated plant must give
//! the same setpoints, valve commands and measured shapes, bit for bit, for the same build.
//!
//! Layers:
//! - [`recording`]: the log → a [`Recording`] (plain data; the only module that knows the
//!   log's encoding);
//! - [`rerun`]: a [`Recording`] through a core → per-tick outputs, compared with the log
//!   ([`verify`]: the first [`Divergence`], if any), on a fresh plant model, emulated or
//!   rod (the plant model re-run too) or on the logged sensor readings ([`recorded_plant`]: any plant,
//!   real hardware included, the control path only);
//! - [`summary`]: what a run did, as the what-if comparison prints it (tracking error,
//!   time at limits, final shape), for the logged run and the replayed one alike.
//!
//! `rcs replay LOG.mcap` verifies; `rcs replay LOG.mcap --config OTHER.toml` runs the same
//! operator commands on another configuration, writes its log and prints both summaries
//! side by side. A what-if replay is open loop: the operator's commands were made watching
//! the original arm, so it answers "what would this controller have done with that input",
//! not "what would the operator have done".

pub mod recorded_plant;
pub mod recording;
pub mod rerun;
pub mod summary;

pub use recording::{ReadError, RecordedTick, Recording};
pub use rerun::{
    Divergence, Quantity, ReplayError, ReplayPlant, Verified, WhatIf, verify, verify_from_sensors,
    what_if,
};
pub use summary::RunSummary;

use std::path::PathBuf;

use crate::config::RcsConfig;
use crate::logrec::{LogRecord, StateRec};
use crate::records::{
    CH_ARM, CH_COMMAND, CH_CONTACT, CH_OBJECTS, CH_PHYSICS, CH_PHYSICS_SCENE, CH_SCENE, CH_STATE,
    CH_TF, arm_record, command_record, contact_record, scene_record,
};
use crate::run::{RunError, open_log};
use crate::state::{Fault, State};
use crate::timing::{TickTiming, Timestamp};

/// The `from` of a what-if log's `/rcs/command` records (the replay has no sender; the
/// record is marked `replayed` and its `from` written as "replay").
const REPLAY_FROM: std::net::SocketAddr = std::net::SocketAddr::V4(std::net::SocketAddrV4::new(
    std::net::Ipv4Addr::UNSPECIFIED,
    0,
));

/// A what-if replay that also wrote its own run log.
#[derive(Debug)]
pub struct WhatIfRun {
    /// Both summaries.
    pub what_if: WhatIf,
    /// The new log (None when `other.log.enabled` is false).
    pub log_path: Option<PathBuf>,
}

/// Why a what-if replay with its log failed.
#[derive(Debug, thiserror::Error)]
pub enum WhatIfError {
    /// The replay itself.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// The new log.
    #[error(transparent)]
    Log(#[from] RunError),
}

/// [`what_if`], writing the replayed run to a log `<other.log.dir>/replay-<UTC>.mcap` with
/// the records of a live run — configuration, per-tick arm state, the commands applied,
/// state changes, contact, the discs' positions and the plant's physics (a rod plant), and
/// the 3D view's transforms and scenes at the live cadence — its
/// times those of the original ticks. Records a live loop alone can fill are marked
/// `replayed` (docs/log-format.md); there is no `/rcs/timing` (no loop was timed).
pub fn what_if_logged(rec: &Recording, other: &RcsConfig) -> Result<WhatIfRun, WhatIfError> {
    let log = if other.log.enabled {
        let plant = format!("what-if replay of {}", rec.path.display());
        // The first reading, as the replay's core will take it (a fresh plant, same seed).
        let mut initial = vec![crate::plant::Reading::MISSING; other.arm.actuator_count()];
        if let Ok(mut p) = rerun::fresh_plant(other, &rec.plant) {
            let _ = p.read(&mut initial);
        }
        open_log(other, &plant, "replay", &initial, None)?.0
    } else {
        None
    };
    let unix0 = runlog::unix_time_ns();
    let mono0 = rec.ticks.first().map_or(0, |t| t.now_ns);
    let at = |now_ns: u64| unix0.saturating_add(now_ns.saturating_sub(mono0));
    let mut state = State::Idle;
    let scene_every = ((other.loop_.rate_hz / other.log.scene_rate_hz).round() as u64).max(1);
    let arm_log = crate::logrec::ArmLogPolicy::of(other);
    let sender = log.as_ref().map(|(l, ids)| (l.sender(), *ids));
    let what_if = what_if(rec, other, |r| {
        let Some((tx, ids)) = &sender else { return };
        let t = r.logged;
        let now = Timestamp::from_nanos(t.now_ns);
        let core = r.core;
        if core.state() != state {
            tx.send_waiting(
                ids[CH_STATE],
                at(t.now_ns),
                LogRecord::State(StateRec {
                    from: state.name(),
                    to: core.state().name(),
                    fault: Fault::name(core.fault()),
                    cause: None,
                    earlier_fault: Fault::name(core.earlier_fault()),
                    tick: t.tick,
                }),
            );
            state = core.state();
        }
        let timing = TickTiming {
            deadline: now,
            wake_latency_ns: 0,
            period_ns: t.period_ns,
            missed: 0,
            dt_ns: t.dt_ns,
        };
        if let Some(c) = &t.input.command {
            // The original arrival is not in the per-tick record: the tick's time.
            let mut cmd = command_record(c, REPLAY_FROM, now, now);
            cmd.replayed = true;
            tx.send_waiting(ids[CH_COMMAND], at(t.now_ns), LogRecord::Command(cmd));
        }
        let mut arm = arm_record(core, arm_log.of_tick(t.tick), t.tick, now, &timing, t.input);
        arm.replayed = true;
        tx.send_waiting(ids[CH_ARM], at(t.now_ns), LogRecord::Arm(arm));
        if !core.discs().is_empty() {
            let contact = contact_record(core, t.tick);
            tx.send_waiting(ids[CH_CONTACT], at(t.now_ns), LogRecord::Contact(contact));
        }
        // The 3D view's records, at the live loop's cadence (every `scene_every` ticks).
        if core.objects_moved() {
            let objects = crate::physics_rec::objects_record(t.tick, core.discs());
            tx.send_waiting(ids[CH_OBJECTS], at(t.now_ns), LogRecord::Objects(objects));
        }
        if t.tick.is_multiple_of(scene_every) {
            let scene = scene_record(core, at(t.now_ns));
            tx.send_waiting(ids[CH_TF], at(t.now_ns), LogRecord::Frames(scene));
            tx.send_waiting(ids[CH_SCENE], at(t.now_ns), LogRecord::Scene(scene));
            if let Some(p) = crate::physics_rec::physics_record(core, t.tick, at(t.now_ns)) {
                tx.send_waiting(ids[CH_PHYSICS], at(t.now_ns), LogRecord::Physics(p));
                tx.send_waiting(
                    ids[CH_PHYSICS_SCENE],
                    at(t.now_ns),
                    LogRecord::PhysicsScene(p),
                );
            }
        }
    })?;
    drop(sender);
    let log_path = match log {
        Some((l, _)) => {
            let path = l.path().to_path_buf();
            l.finish().map_err(RunError::from)?;
            Some(path)
        }
        None => None,
    };
    Ok(WhatIfRun { what_if, log_path })
}
