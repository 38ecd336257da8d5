//! The run-log records one tick sends, built from the core without allocating: the arm,
//! contact, scene, timing and command records of [`crate::logrec`], the log's channel
//! table (`CH_*`, in the order `run::open_log` registers the topics) and `Log`, the
//! never-blocking sender the loop holds. Here rather than in `run.rs` so that the tick
//! takes them from the record side, not from the set-up code that drives it.

use std::net::SocketAddr;

use runlog::{ChannelId, LogSender};

use crate::core::Core;
use crate::logrec::{self, ArmRec, CommandRec, LogRecord, SceneRec, TimingRec};
use crate::net::Net;
use crate::plant::Plant;
use crate::state::{Fault, State};
use crate::timing::{StatsSnapshot, Timestamp};

/// The plant's cause, for plant and valve-write faults.
pub(crate) fn fault_cause(f: Fault) -> Option<crate::plant::PlantFault> {
    match f {
        Fault::Plant(p) | Fault::ValveWrites(p) | Fault::ValveWriteRate { cause: p, .. } => Some(p),
        _ => None,
    }
}

/// The timing record (`/rcs/timing`) of a statistics window or of the baseline.
pub(crate) fn timing_record<P: Plant>(
    kind: &'static str,
    stats: StatsSnapshot,
    log: &Log,
    net: &Net,
    core: &Core<P>,
) -> TimingRec {
    let p = core.plant_counters();
    let mut nodes = [crate::plant::NodeIo::default(); crate::plant::MAX_NODES];
    core.plant().node_io(&mut nodes);
    TimingRec {
        kind,
        stats,
        log_dropped: log.dropped(),
        rejected: net.rejected_total(),
        delayed: net.delayed(),
        valve_write_failures: p.write_failures,
        sensor_read_failures: p.read_failures,
        bus: core.plant().io_totals(),
        nodes,
        live: log.live.as_ref().map(crate::live_view::LiveStats::snapshot),
    }
}

/// `v` saturated to `u32`.
pub(crate) fn sat_u32(v: u64) -> u32 {
    u32::try_from(v).unwrap_or(u32::MAX)
}

/// The contact record of this tick (`/rcs/contact`, no allocation).
#[must_use]
pub fn contact_record<P: Plant>(core: &Core<P>, tick: u64) -> logrec::ContactRec {
    let mut rec = logrec::ContactRec {
        tick,
        discs: 0,
        touching: [0; logrec::MAX_CONTACT_DISCS],
        penetrating: [0; logrec::MAX_CONTACT_DISCS],
        min_clearance_m: [0.0; logrec::MAX_CONTACT_DISCS],
        wrap_rad: [0.0; logrec::MAX_CONTACT_DISCS],
    };
    for (i, c) in core
        .contacts()
        .iter()
        .take(logrec::MAX_CONTACT_DISCS)
        .enumerate()
    {
        rec.discs = (i + 1) as u8;
        rec.touching[i] = c.touching;
        rec.penetrating[i] = c.penetrating;
        rec.min_clearance_m[i] = c.min_clearance_m;
        rec.wrap_rad[i] = c.wrap_rad;
    }
    rec
}

/// The per-tick arm record of the run log (no allocation); `logged` says which groups the
/// writer puts in the file ([`logrec::ArmLogPolicy::of_tick`]).
pub fn arm_record<P: Plant>(
    core: &Core<P>,
    logged: logrec::ArmLogged,
    tick: u64,
    now: Timestamp,
    t: &crate::timing::TickTiming,
    input: crate::core::TickInput,
) -> ArmRec {
    let mut rec = ArmRec {
        tick,
        state: State::name(core.state()),
        sections: core.measured().len() as u8,
        setpoint: [[0.0; 2]; 16],
        measured: [[0.0; 2]; 16],
        length_setpoints_m: [0.0; logrec::MAX_ACTUATORS],
        lengths_m: [0.0; logrec::MAX_ACTUATORS],
        pressures_kpa: [0.0; logrec::MAX_ACTUATORS],
        estimated_lengths_m: [0.0; logrec::MAX_ACTUATORS],
        estimated_pressures_kpa: [0.0; logrec::MAX_ACTUATORS],
        sensor_valid_mask: core.sensors().valid_mask(),
        valve_commands: [0.0; logrec::MAX_ACTUATORS],
        wake_latency_us: sat_u32(t.wake_latency_ns / 1000),
        period_us: sat_u32(t.period_ns / 1000),
        dt_us: sat_u32(t.dt_ns / 1000),
        missed: sat_u32(t.missed),
        now_ns: now.as_nanos(),
        period_ns: t.period_ns,
        dt_ns: t.dt_ns,
        valves_written_mono_ns: 0,
        input,
        replayed: false,
        logged,
    };
    for (d, s) in rec.setpoint.iter_mut().zip(core.setpoint()) {
        *d = [s.length_m, s.signed_curvature_per_m];
    }
    for (d, s) in rec.measured.iter_mut().zip(core.measured()) {
        *d = [s.length_m, s.signed_curvature_per_m];
    }
    for (i, r) in core
        .readings()
        .iter()
        .enumerate()
        .take(logrec::MAX_ACTUATORS)
    {
        rec.lengths_m[i] = r.length_m;
        rec.pressures_kpa[i] = r.pressure_kpa;
        let e = core.estimates()[i];
        rec.estimated_lengths_m[i] = e.length_m;
        rec.estimated_pressures_kpa[i] = e.pressure_kpa;
        rec.length_setpoints_m[i] = core.length_setpoints_m()[i];
        rec.valve_commands[i] = core.valves()[i];
    }
    rec
}

pub(crate) fn scene_record<P: Plant>(core: &Core<P>, time_ns: u64) -> SceneRec {
    let mut rec = SceneRec {
        time_ns,
        sections: core.measured().len() as u8,
        shapes: [[0.0; 2]; 16],
    };
    for (d, s) in rec.shapes.iter_mut().zip(core.measured()) {
        *d = [s.length_m, s.signed_curvature_per_m];
    }
    rec
}

/// Sends to the log if there is one (never blocks).
#[derive(Debug)]
pub(crate) struct Log {
    pub(crate) tx: Option<(LogSender<LogRecord>, [ChannelId; CHANNEL_COUNT])>,
    pub(crate) unix0_ns: u64,
    pub(crate) mono0: Timestamp,
    /// The live view's counters (`rcs --foxglove`), read without blocking for `/rcs/timing`.
    pub(crate) live: Option<crate::live_view::LiveStats>,
}

impl Log {
    pub(crate) fn send(&self, ch: usize, now: Timestamp, rec: LogRecord) {
        if let Some((tx, ids)) = &self.tx {
            tx.send(ids[ch], self.unix_ns(now), rec);
        }
    }
    pub(crate) fn unix_ns(&self, now: Timestamp) -> u64 {
        self.unix0_ns
            .saturating_add(now.as_nanos().saturating_sub(self.mono0.as_nanos()))
    }
    pub(crate) fn dropped(&self) -> u64 {
        self.tx.as_ref().map_or(0, |(tx, _)| tx.dropped())
    }
}

pub(crate) const CH_COMMAND: usize = 0;
pub(crate) const CH_REJECT: usize = 1;
pub(crate) const CH_STATE: usize = 2;
pub(crate) const CH_ARM: usize = 3;
pub(crate) const CH_TIMING: usize = 4;
pub(crate) const CH_TF: usize = 5;
pub(crate) const CH_SCENE: usize = 6;
pub(crate) const CH_CONFIG: usize = 7;
pub(crate) const CH_CONTACT: usize = 8;
pub(crate) const CH_OBJECTS: usize = 9;
pub(crate) const CH_PHYSICS: usize = 10;
pub(crate) const CH_PHYSICS_SCENE: usize = 11;
pub(crate) const CHANNEL_COUNT: usize = logrec::CHANNEL_COUNT;

/// The record of an accepted command (`/rcs/command`).
/// `now` is the tick's wake time, `arrived` the datagram's arrival time
/// ([`crate::arrival`]).
pub(crate) fn command_record(
    c: &link::Command,
    from: SocketAddr,
    now: Timestamp,
    arrived: Timestamp,
) -> CommandRec {
    CommandRec {
        received_mono_ns: now.as_nanos(),
        arrived_mono_ns: arrived.as_nanos(),
        from,
        command: *c,
        replayed: false,
    }
}
