//! [`Manager`]: the RCS as CANopen manager of one CiA 401 valve node per section, over
//! any [`embedded_can::nb::Can`] bus (Linux SocketCAN through `socket`, the in-memory
//! bus of `sim` in tests). The protocol, its timeouts and the start-up sequence are in
//! `docs/can-protocol.md`; the frame codec is the `canopen` crate.
//!
//! The manager never waits on the bus inside a tick:
//! - [`Manager::advance`] adds the tick's dt to the manager's own clock, drains every
//!   frame received since the last tick (heartbeats, TPDOs, EMCYs, SDO responses, bus
//!   errors; `receive.rs`) and moves the per-node start-up / recovery scripts on by at
//!   most one SDO request (`startup.rs`);
//! - [`Manager::readings`] hands out the newest pressures and lengths (`None` for a node
//!   whose sensor PDOs timed out or that is not operational);
//! - [`Manager::write_valves`] sends, on every `sync_divisor`-th tick, one RPDO per node
//!   and then SYNC (the nodes apply the set-points and answer with their TPDOs on that
//!   SYNC), and the manager's heartbeat every `heartbeat_ms` (`cycle.rs`). A full
//!   transmit queue or a bus error is returned as the error of that write;
//! - [`Manager::fault`] reports, in this order: bus-off / error-passive, then per node
//!   (base first) not operational, heartbeat timeout, sensor PDO timeout, frozen sensor
//!   PDOs, an emergency not reset (`supervision.rs`).
//!
//! Time is the sum of the dts handed to `advance` (start-up adds the real elapsed time
//! the same way), so tests drive every timeout with a mock clock.
//!
//! A node that reboots (boot-up heartbeat) or leaves operational is configured again
//! (the same SDO script as at start-up) and started; until it is operational and its
//! TPDOs are fresh, the manager reports a fault, which the RCS latches.

use core::fmt;

use canopen::NodeId;

use crate::config::BusConfig;
use crate::fault::{BusEvent, BusFault};
use crate::sdo_script::{Step, script};
use crate::slot::{BusCounters, NodeCounters, Phase, Slot};

/// The CANopen manager over a bus `B`.
pub struct Manager<B: embedded_can::nb::Can> {
    pub(crate) bus: B,
    pub(crate) classify: fn(&B::Error) -> BusEvent,
    pub(crate) cfg: BusConfig,
    pub(crate) script: Vec<Step>,
    pub(crate) slots: Vec<Slot>,
    pub(crate) now_us: u64,
    /// The dt of the latest `advance` (µs): the tick length for "the tick nearest".
    pub(crate) last_dt_us: u64,
    pub(crate) ticks: u64,
    /// When the next manager heartbeat is due (manager µs); None: at the next tick.
    pub(crate) next_heartbeat_us: Option<u64>,
    pub(crate) bus_fault: Option<BusFault>,
    /// The error of the newest SYNC tick's valve frames (None: they were all sent).
    pub(crate) last_sync_write_error: Option<BusFault>,
    pub(crate) counters: BusCounters,
    describe: String,
}

impl<B: embedded_can::nb::Can> fmt::Debug for Manager<B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Manager")
            .field("cfg", &self.cfg)
            .field("now_us", &self.now_us)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl<B: embedded_can::nb::Can> Manager<B> {
    /// A manager of `cfg`'s nodes on `bus`; `classify` tells bus errors apart. Sends
    /// nothing yet: call [`Manager::start_up`] (or drive `advance`/`write_valves`).
    pub fn new(bus: B, classify: fn(&B::Error) -> BusEvent, cfg: BusConfig) -> Self {
        let slots = cfg
            .node_ids()
            .iter()
            .filter_map(|&n| NodeId::new(n))
            .map(Slot::new)
            .collect();
        let describe = format!(
            "CANopen on {} ({} bit/s): nodes {:?}, manager {}, SYNC every {} tick(s), heartbeat {} ms (timeout {} ms), TPDO timeout {} ms, node command timeout {} ms -> {:?}",
            cfg.interface,
            cfg.bitrate,
            cfg.node_ids(),
            cfg.manager_id,
            cfg.sync_divisor,
            cfg.heartbeat_ms,
            cfg.heartbeat_timeout_ms,
            cfg.tpdo_timeout_ms,
            cfg.node_command_timeout_ms,
            cfg.on_communication_loss
        );
        Self {
            bus,
            classify,
            script: script(&cfg),
            cfg,
            slots,
            now_us: 0,
            last_dt_us: 0,
            ticks: 0,
            next_heartbeat_us: None,
            last_sync_write_error: None,
            bus_fault: None,
            counters: BusCounters::default(),
            describe,
        }
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus, mutably (tests inject faults through it).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &BusConfig {
        &self.cfg
    }

    /// The manager's clock (µs since creation: the sum of the dts handed to `advance`).
    #[must_use]
    pub fn now_us(&self) -> u64 {
        self.now_us
    }

    /// Number of nodes (sections).
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.slots.len()
    }

    /// Bus-wide counters.
    #[must_use]
    pub fn bus_counters(&self) -> BusCounters {
        self.counters
    }

    /// Per-node counters, base first, with the node id.
    pub fn node_counters(&self) -> impl Iterator<Item = (u8, NodeCounters)> + '_ {
        self.slots.iter().map(|s| (s.id.raw(), s.counters))
    }

    /// `true` when every node is operational, has sent its sensor PDOs, and no fault
    /// shows.
    #[must_use]
    pub fn ready(&self) -> bool {
        self.fault().is_none() && self.all_sensors_seen()
    }

    /// One line of what the manager is: interface, nodes, timing.
    #[must_use]
    pub fn describe(&self) -> &str {
        &self.describe
    }

    /// The counters in one line: `node 1: rx 120 tx 60 hb-timeouts 0 ...; bus: ...`.
    #[must_use]
    pub fn counters_line(&self) -> String {
        let mut s = String::new();
        for (id, c) in self.node_counters() {
            s.push_str(&format!(
                "node {id}: rx {} tx {} hb-timeouts {} pdo-timeouts {} emcy {} restarts {}; ",
                c.rx_frames,
                c.tx_frames,
                c.heartbeat_timeouts,
                c.tpdo_timeouts,
                c.emergencies,
                c.restarts
            ));
        }
        let b = self.counters;
        s.push_str(&format!(
            "bus: tx {} rx {} tx-full {} errors {} bus-off {} error-passive {} overruns {} ignored {}",
            b.tx_frames, b.rx_frames, b.tx_full, b.errors, b.bus_off, b.error_passive, b.overruns, b.ignored
        ));
        s
    }

    /// Sends this tick's valve commands (0..1, three per node, base first): on SYNC
    /// ticks one RPDO per operational node, then SYNC; the manager heartbeat when due.
    ///
    /// # Errors
    /// A slice of the wrong length, or the bus refused a frame (the first such error).
    pub fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), BusFault> {
        if valve_commands.len() != 3 * self.slots.len() {
            return Err(BusFault::SliceLength);
        }
        self.produce(valve_commands, true)
    }

    /// Sends what keeps the nodes alive without new set-points: the heartbeat when due
    /// and SYNC on SYNC ticks, no RPDOs (the nodes keep their outputs).
    ///
    /// # Errors
    /// The bus refused a frame.
    pub fn keep_valves(&mut self) -> Result<(), BusFault> {
        self.produce(&[], false)
    }

    /// Lets `dt_s` pass: drains the bus, moves the nodes' scripts on, counts timeouts.
    pub fn advance(&mut self, dt_s: f64) {
        if dt_s.is_finite() && dt_s > 0.0 {
            let dt_us = (dt_s * 1e6).round() as u64;
            self.now_us = self.now_us.saturating_add(dt_us);
            self.last_dt_us = dt_us;
        }
        self.drain();
        self.service();
        self.count_timeouts();
    }

    /// The newest readings of node `i` (0-based, base first): pressures (kPa) and
    /// lengths (m) of its three actuators; `None` when the node is not operational or a
    /// mapped sensor PDO is older than `tpdo_timeout_ms`.
    #[must_use]
    pub fn readings(&self, i: usize) -> Option<([f64; 3], [f64; 3])> {
        let s = self.slots.get(i)?;
        let tp = u64::from(self.cfg.tpdo_timeout_ms) * 1000;
        let maps = self.mapped_tpdos();
        let fresh = match s.phase {
            Phase::Operational { since_us } => (0..3)
                .filter(|&k| maps[k])
                .all(|k| self.now_us <= s.tpdo_last_us[k].unwrap_or(since_us) + tp),
            _ => false,
        };
        fresh.then_some((s.pressure_kpa, s.length_m))
    }

    /// The fault in force: the bus's, else the first node's (base first).
    #[must_use]
    pub fn fault(&self) -> Option<BusFault> {
        self.bus_fault
            .or_else(|| self.slots.iter().find_map(|s| self.slot_fault(s)))
    }

    /// One step of keeping the nodes alive between [`Manager::start_up`] and the
    /// loop's first tick (while the RCS sets up its key, socket, log and measures its
    /// baseline): lets `dt_s` pass as [`Manager::advance`] does (drain, scripts,
    /// timeouts) and sends what start-up sends every tick: the manager heartbeat when due
    /// and SYNC, no RPDOs (the nodes keep their outputs). See `docs/can-protocol.md` §6.
    ///
    /// # Errors
    /// The bus refused a frame (as [`Manager::write_valves`]).
    pub fn keep_alive(&mut self, dt_s: f64) -> Result<(), BusFault> {
        self.advance(dt_s);
        self.produce(&[], false)
    }
}
