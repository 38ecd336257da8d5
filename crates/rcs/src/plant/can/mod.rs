//! The CAN plant: the valve bus's CANopen manager ([`valvebus::Manager`]) behind the
//! [`Plant`] trait, so the loop cannot tell it from the emulator. What the manager does
//! each tick, its timeouts and the start-up are the `valvebus` crate's (and
//! `docs/can-protocol.md`'s); this file only maps its API and its faults onto the
//! plant's, one to one, and runs its blocking start-up on the RCS's [`Clock`].
//!
//! [`emulated_node`](mod@emulated_node) is the other half of the wiring: the emulated valve model as the
//! I/O of a `valve_node::ValveNode` (the `valve-node` program and the tests).

pub mod emulated_node;

pub use emulated_node::{EmulatedValves, SimCan, SimNet, emulated_net, emulated_node};

use valvebus::{BusConfig, BusCounters, BusEvent, BusFault, Manager, NodeCounters, StartupError};

use super::{IoTotals, MAX_NODES, NodeIo, Plant, PlantFault, Reading};
use crate::timing::Clock;

impl From<BusFault> for PlantFault {
    fn from(f: BusFault) -> Self {
        match f {
            BusFault::Communication => Self::Communication,
            BusFault::SliceLength => Self::SliceLength,
            BusFault::NodeSilent { node } => Self::NodeSilent { node },
            BusFault::NodeSensorTimeout { node } => Self::NodeSensorTimeout { node },
            BusFault::NodeSensorFrozen { node } => Self::NodeSensorFrozen { node },
            BusFault::NodeNotOperational { node, state } => {
                Self::NodeNotOperational { node, state }
            }
            BusFault::NodeEmergency { node, code } => Self::NodeEmergency { node, code },
            BusFault::BusOff => Self::BusOff,
            BusFault::BusErrorPassive => Self::BusErrorPassive,
            BusFault::TxQueueFull => Self::TxQueueFull,
            BusFault::BusError => Self::BusError,
        }
    }
}

/// The CANopen manager over a bus `B`, as a [`Plant`].
pub struct CanOpenPlant<B: embedded_can::nb::Can> {
    manager: Manager<B>,
}

impl<B: embedded_can::nb::Can> core::fmt::Debug for CanOpenPlant<B> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        self.manager.fmt(f)
    }
}

impl<B: embedded_can::nb::Can> CanOpenPlant<B> {
    /// A manager of `cfg`'s nodes on `bus`; `classify` tells bus errors apart. Sends
    /// nothing yet: call [`CanOpenPlant::start_up`] (or drive the plant).
    pub fn new(bus: B, classify: fn(&B::Error) -> BusEvent, cfg: BusConfig) -> Self {
        Self {
            manager: Manager::new(bus, classify, cfg),
        }
    }

    /// The manager.
    #[must_use]
    pub fn manager(&self) -> &Manager<B> {
        &self.manager
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        self.manager.bus()
    }

    /// The bus, mutably (tests inject faults through it).
    pub fn bus_mut(&mut self) -> &mut B {
        self.manager.bus_mut()
    }

    /// The plant's clock (µs: the sum of the dts handed to `advance`).
    #[must_use]
    pub fn now_us(&self) -> u64 {
        self.manager.now_us()
    }

    /// Bus-wide counters.
    #[must_use]
    pub fn bus_counters(&self) -> BusCounters {
        self.manager.bus_counters()
    }

    /// Per-node counters, base first, with the node id.
    pub fn node_counters(&self) -> impl Iterator<Item = (u8, NodeCounters)> + '_ {
        self.manager.node_counters()
    }

    /// Every node operational with its sensor PDOs seen, and no fault.
    #[must_use]
    pub fn ready(&self) -> bool {
        self.manager.ready()
    }

    /// The counters in one line.
    #[must_use]
    pub fn counters_line(&self) -> String {
        self.manager.counters_line()
    }

    /// Start-up, blocking (before the loop runs): [`Manager::start_up`] with one period
    /// of `period_ns` (at least 100 µs) on `clock` between its steps.
    ///
    /// # Errors
    /// Which node failed and why.
    pub fn start_up<C: Clock>(&mut self, clock: &C, period_ns: u64) -> Result<(), StartupError> {
        let period_ns = period_ns.max(100_000);
        let mut last = clock.now();
        let mut next = last;
        self.manager.start_up(|| {
            next = next.plus_nanos(period_ns);
            clock.sleep_until(next);
            let now = clock.now();
            let dt = now.saturating_since(last).as_secs_f64();
            last = now;
            dt
        })
    }

    /// One keep-alive step between start-up and the loop's first tick (run every loop
    /// period by `rcs::plant::kept::Kept`; see [`Manager::keep_alive`]).
    ///
    /// # Errors
    /// The bus refused a frame.
    pub fn keep_alive(&mut self, dt_s: f64) -> Result<(), PlantFault> {
        self.manager.keep_alive(dt_s).map_err(PlantFault::from)
    }
}

impl<B: embedded_can::nb::Can> Plant for CanOpenPlant<B> {
    fn actuator_count(&self) -> usize {
        3 * self.manager.node_count()
    }

    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        self.manager
            .write_valves(valve_commands)
            .map_err(PlantFault::from)
    }

    fn keep_valves(&mut self) -> Result<(), PlantFault> {
        self.manager.keep_valves().map_err(PlantFault::from)
    }

    fn advance(&mut self, dt_s: f64) {
        self.manager.advance(dt_s);
    }

    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        if out.len() != 3 * self.manager.node_count() {
            return Err(PlantFault::SliceLength);
        }
        for (i, o) in out.chunks_exact_mut(3).enumerate() {
            let r = self.manager.readings(i);
            for (j, x) in o.iter_mut().enumerate() {
                *x = match r {
                    Some((p, l)) => Reading {
                        pressure_kpa: p[j],
                        length_m: l[j],
                    },
                    None => Reading::MISSING,
                };
            }
        }
        Ok(())
    }

    fn fault(&self) -> Option<PlantFault> {
        self.manager.fault().map(PlantFault::from)
    }

    fn describe(&self) -> String {
        self.manager.describe().to_string()
    }

    fn counters(&self) -> Option<String> {
        Some(self.manager.counters_line())
    }

    fn io_totals(&self) -> IoTotals {
        let b = self.manager.bus_counters();
        let mut t = IoTotals {
            rx_frames: b.rx_frames,
            tx_frames: b.tx_frames,
            timeouts: 0,
            errors: b
                .errors
                .saturating_add(b.bus_off)
                .saturating_add(b.error_passive)
                .saturating_add(b.tx_full)
                .saturating_add(b.overruns),
        };
        for (_, c) in self.manager.node_counters() {
            t.timeouts = t
                .timeouts
                .saturating_add(c.heartbeat_timeouts)
                .saturating_add(c.tpdo_timeouts);
            t.errors = t
                .errors
                .saturating_add(c.emergencies)
                .saturating_add(c.bad_pdos)
                .saturating_add(c.restarts);
        }
        t
    }

    fn node_io(&self, out: &mut [NodeIo; MAX_NODES]) -> usize {
        let mut n = 0;
        for ((id, c), slot) in self.manager.node_counters().zip(out.iter_mut()) {
            *slot = NodeIo {
                node: id,
                rx_frames: c.rx_frames,
                tx_frames: c.tx_frames,
                timeouts: c.heartbeat_timeouts.saturating_add(c.tpdo_timeouts),
                errors: c
                    .emergencies
                    .saturating_add(c.bad_pdos)
                    .saturating_add(c.restarts),
            };
            n += 1;
        }
        n
    }
}
