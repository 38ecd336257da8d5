//! The CAN plant: the RCS as CANopen manager of one CiA 401 valve node per section, over
//! any [`embedded_can::nb::Can`] bus (Linux SocketCAN through [`linux`], the in-memory
//! bus of [`sim`] in tests). The protocol, its timeouts and the start-up sequence are in
//! `docs/can-protocol.md`; the frame codec is the `canopen` crate.
//!
//! The plant never waits on the bus inside a tick:
//! - [`Plant::advance`] adds the tick's dt to the plant's own clock, drains every frame
//!   received since the last tick (heartbeats, TPDOs, EMCYs, SDO responses, bus errors)
//!   and moves the per-node start-up / recovery scripts on by at most one SDO request;
//! - [`Plant::read`] hands out the newest pressures and lengths (NaN for a node whose
//!   sensor PDOs timed out or that is not operational);
//! - [`Plant::write_valves`] sends, on every `sync_divisor`-th tick, one RPDO per node
//!   and then SYNC (the nodes apply the set-points and answer with their TPDOs on that
//!   SYNC), and the manager's heartbeat every `heartbeat_ms`. A full transmit queue or a
//!   bus error is returned as the error of that write;
//! - [`Plant::fault`] reports, in this order: bus-off / error-passive, then per node
//!   (base first) not operational, heartbeat timeout, sensor PDO timeout, frozen sensor
//!   PDOs, an emergency not reset.
//!
//! Time is the sum of the dts handed to `advance` (start-up adds the real elapsed time
//! the same way), so tests drive every timeout with a mock clock.
//!
//! A node that reboots (boot-up heartbeat) or leaves operational is configured again
//! (the same SDO script as at start-up) and started; until it is operational and its
//! TPDOs are fresh, the plant reports a fault, which the RCS latches.

pub mod dbc;
pub mod node;
pub mod runner;
pub mod sim;

#[cfg(target_os = "linux")]
pub mod linux;

use core::fmt;

use canopen::emcy::Emergency;
use canopen::od;
use canopen::pdo;
use canopen::sdo::{SdoRequest, SdoResponse};
use canopen::{Frame, Message, NmtCommand, NmtState, NodeId};
use embedded_can::{ErrorKind, Frame as _, Id, StandardId};

use super::{Plant, PlantFault, Reading};
use crate::config::can::{CommunicationLossAction, SocketCanConfig};
use crate::timing::Clock;

/// What a bus error means to the plant, as told by the bus's classifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusEvent {
    /// The controller went bus-off (it takes no part in bus traffic).
    BusOff,
    /// The controller is error-passive.
    ErrorPassive,
    /// The controller is back to error-active (restarted after bus-off).
    Active,
    /// Received frames were lost (receive overrun).
    Overrun,
    /// The transmit queue is full.
    TxQueueFull,
    /// Another error (bit, stuff, CRC, form, acknowledge, ...).
    Other,
}

/// The classifier of any embedded-can error: its [`ErrorKind`] only (which has no bus-off
/// or error-passive), so buses that know more pass their own (see
/// [`linux::classify`]).
pub fn classify_kind<E: embedded_can::Error>(e: &E) -> BusEvent {
    match e.kind() {
        ErrorKind::Overrun => BusEvent::Overrun,
        _ => BusEvent::Other,
    }
}

/// Why the start-up of the bus failed, in words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartupError {
    /// A node's device type (1000h) is not CiA 401.
    WrongProfile {
        /// Node id.
        node: u8,
        /// The 1000h value read.
        device_type: u32,
    },
    /// A node's identity (1018h) differs from the configured one.
    WrongIdentity {
        /// Node id.
        node: u8,
        /// Sub-index of 1018h (1 vendor, 2 product).
        sub: u8,
        /// Expected value.
        expected: u32,
        /// Value read.
        found: u32,
    },
    /// A node aborted an SDO transfer.
    SdoAbort {
        /// Node id.
        node: u8,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Abort code.
        code: u32,
    },
    /// A node did not answer an SDO request (3 tries).
    SdoTimeout {
        /// Node id.
        node: u8,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Nodes were not operational with fresh sensor PDOs when the start-up time ran out.
    NotReady {
        /// The first node that was not ready.
        node: u8,
        /// Why, as the plant fault it would be.
        fault: PlantFault,
    },
    /// The bus refused a frame.
    Bus(PlantFault),
}

impl fmt::Display for StartupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WrongProfile { node, device_type } => write!(
                f,
                "CAN node {node}: device type 0x{device_type:08X} is profile {}, not CiA 401",
                device_type & 0xFFFF
            ),
            Self::WrongIdentity {
                node,
                sub,
                expected,
                found,
            } => write!(
                f,
                "CAN node {node}: identity 1018h sub {sub} ({}) is 0x{found:08X}, expected 0x{expected:08X}",
                if sub == 1 {
                    "vendor id"
                } else {
                    "product code"
                }
            ),
            Self::SdoAbort {
                node,
                index,
                sub,
                code,
            } => write!(
                f,
                "CAN node {node}: SDO {index:04X}h sub {sub} aborted with 0x{code:08X} ({})",
                canopen::abort_code_text(code)
            ),
            Self::SdoTimeout { node, index, sub } => write!(
                f,
                "CAN node {node}: no answer to SDO {index:04X}h sub {sub} (3 tries)"
            ),
            Self::NotReady { node, fault } => {
                write!(
                    f,
                    "CAN node {node} not ready at the end of start-up: {fault}"
                )
            }
            Self::Bus(fault) => write!(f, "bus refused a frame: {fault}"),
        }
    }
}

impl core::error::Error for StartupError {}

/// One step of the SDO script run on every node at start-up and after a reboot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    /// Read 1000h and check the profile (401).
    CheckProfile,
    /// Read 1018h `sub` and compare with `expected`.
    CheckIdentity { sub: u8, expected: u32 },
    /// Write `value` (`len` bytes) to `index:sub`.
    Write {
        index: u16,
        sub: u8,
        value: u32,
        len: u8,
    },
}

impl Step {
    fn request(&self) -> SdoRequest {
        match *self {
            Self::CheckProfile => SdoRequest::Upload {
                index: od::DEVICE_TYPE,
                sub: 0,
            },
            Self::CheckIdentity { sub, .. } => SdoRequest::Upload {
                index: od::IDENTITY,
                sub,
            },
            Self::Write {
                index,
                sub,
                value,
                len,
            } => SdoRequest::download_u32(index, sub, value, len),
        }
    }
}

fn script(cfg: &SocketCanConfig) -> Vec<Step> {
    let mut s = vec![Step::CheckProfile];
    if let Some(v) = cfg.vendor_id {
        s.push(Step::CheckIdentity {
            sub: 1,
            expected: v,
        });
    }
    if let Some(p) = cfg.product_code {
        s.push(Step::CheckIdentity {
            sub: 2,
            expected: p,
        });
    }
    // Outputs' behaviour on communication loss before the heartbeat consumer is armed.
    let (mode, value) = match cfg.on_communication_loss {
        CommunicationLossAction::Hold => (0, 0),
        CommunicationLossAction::Vent => (1, 0),
    };
    for ch in 1..=3u8 {
        s.push(Step::Write {
            index: od::ANALOG_OUTPUT_ERROR_MODE,
            sub: ch,
            value: mode,
            len: 1,
        });
        s.push(Step::Write {
            index: od::ANALOG_OUTPUT_ERROR_VALUE,
            sub: ch,
            value,
            len: 4,
        });
    }
    s.push(Step::Write {
        index: od::PRODUCER_HEARTBEAT,
        sub: 0,
        value: u32::from(cfg.heartbeat_ms),
        len: 2,
    });
    s.push(Step::Write {
        index: od::CONSUMER_HEARTBEAT,
        sub: 1,
        value: u32::from(cfg.manager_id) << 16 | u32::from(cfg.node_command_timeout_ms),
        len: 4,
    });
    s
}

/// Where a node is in its life as seen by the manager.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Running the SDO script: step `step`, request sent at `sent_us` (try `tries`).
    Configuring {
        step: usize,
        sent_us: Option<u64>,
        tries: u8,
    },
    /// NMT start sent at `sent_us`; waiting for an operational heartbeat.
    Starting { sent_us: u64 },
    /// Operational since `since_us`.
    Operational { since_us: u64 },
    /// The script failed; retried from the start at `retry_us`.
    Failed { error: StartupError, retry_us: u64 },
}

/// Per-node counters (also in the status line and the run log).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeCounters {
    /// Frames received from the node.
    pub rx_frames: u64,
    /// Frames sent to the node (RPDOs, SDO requests, NMT).
    pub tx_frames: u64,
    /// Heartbeat timeouts (edges).
    pub heartbeat_timeouts: u64,
    /// Sensor PDO timeouts (edges).
    pub tpdo_timeouts: u64,
    /// Emergencies received (resets not counted).
    pub emergencies: u64,
    /// Boot-ups or exits from operational after start-up.
    pub restarts: u64,
    /// SDO requests repeated after a timeout.
    pub sdo_retries: u64,
    /// PDOs of the wrong length.
    pub bad_pdos: u64,
}

/// Bus-wide counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BusCounters {
    /// Frames sent.
    pub tx_frames: u64,
    /// Frames received.
    pub rx_frames: u64,
    /// Frames refused because the transmit queue was full.
    pub tx_full: u64,
    /// Bus errors reported by the interface.
    pub errors: u64,
    /// Bus-off events.
    pub bus_off: u64,
    /// Error-passive events.
    pub error_passive: u64,
    /// Receive overruns.
    pub overruns: u64,
    /// Frames that are not of the subset or not addressed to a configured node.
    pub ignored: u64,
}

/// The manager's view of one node (section).
#[derive(Debug, Clone)]
struct Slot {
    id: NodeId,
    phase: Phase,
    state: Option<NmtState>,
    last_heartbeat_us: Option<u64>,
    tpdo_last_us: [Option<u64>; 3],
    tpdo_bytes: [[u8; 8]; 3],
    tpdo_changed_us: [u64; 3],
    pressure_kpa: [f64; 3],
    length_m: [f64; 3],
    emergency: Option<Emergency>,
    heartbeat_lost: bool,
    tpdo_lost: bool,
    counters: NodeCounters,
}

impl Slot {
    fn new(id: NodeId) -> Self {
        Self {
            id,
            phase: Phase::Configuring {
                step: 0,
                sent_us: None,
                tries: 0,
            },
            state: None,
            last_heartbeat_us: None,
            tpdo_last_us: [None; 3],
            tpdo_bytes: [[0; 8]; 3],
            tpdo_changed_us: [0; 3],
            pressure_kpa: [f64::NAN; 3],
            length_m: [f64::NAN; 3],
            emergency: None,
            heartbeat_lost: false,
            tpdo_lost: false,
            counters: NodeCounters::default(),
        }
    }

    fn restart_script(&mut self) {
        self.phase = Phase::Configuring {
            step: 0,
            sent_us: None,
            tries: 0,
        };
        self.tpdo_last_us = [None; 3];
        self.pressure_kpa = [f64::NAN; 3];
        self.length_m = [f64::NAN; 3];
    }
}

/// The CANopen manager over a bus `B`, as a [`Plant`].
pub struct CanOpenPlant<B: embedded_can::nb::Can> {
    bus: B,
    classify: fn(&B::Error) -> BusEvent,
    cfg: SocketCanConfig,
    script: Vec<Step>,
    slots: Vec<Slot>,
    now_us: u64,
    /// The dt of the latest `advance` (µs): the tick length for "the tick nearest".
    last_dt_us: u64,
    ticks: u64,
    /// When the next manager heartbeat is due (plant µs); None: at the next tick.
    next_heartbeat_us: Option<u64>,
    bus_fault: Option<PlantFault>,
    /// The error of the newest SYNC tick's valve frames (None: they were all sent).
    last_sync_write_error: Option<PlantFault>,
    counters: BusCounters,
    describe: String,
}

impl<B: embedded_can::nb::Can> fmt::Debug for CanOpenPlant<B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CanOpenPlant")
            .field("cfg", &self.cfg)
            .field("now_us", &self.now_us)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

/// Largest number of frames drained in one tick (a babbling bus cannot stall the loop).
const MAX_DRAIN: usize = 4096;
/// Tries of one SDO request.
const SDO_TRIES: u8 = 3;
/// Time (ms) an NMT start waits for an operational heartbeat before it is sent again.
const START_RETRY_MS: u64 = 200;

impl<B: embedded_can::nb::Can> CanOpenPlant<B> {
    /// A manager of `cfg`'s nodes on `bus`; `classify` tells bus errors apart. Sends
    /// nothing yet: call [`CanOpenPlant::start_up`] (or drive `advance`/`write_valves`).
    pub fn new(bus: B, classify: fn(&B::Error) -> BusEvent, cfg: SocketCanConfig) -> Self {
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

    /// The plant's clock (µs since creation: the sum of the dts handed to `advance`).
    #[must_use]
    pub fn now_us(&self) -> u64 {
        self.now_us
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

    /// Start-up, blocking (before the loop runs): puts every node in pre-operational,
    /// runs the SDO script (identity, 6443h/6444h, 1017h, 1016h) on each, starts them
    /// and waits until every node is operational with fresh sensor PDOs, producing the
    /// manager heartbeat and SYNC every `period_ns` meanwhile. A node that does not
    /// answer is asked again (it may still be booting) until `startup_timeout_ms`; an
    /// identity mismatch or an SDO abort fails at once. Errors say which node and why.
    pub fn start_up<C: Clock>(&mut self, clock: &C, period_ns: u64) -> Result<(), StartupError> {
        let period_ns = period_ns.max(100_000);
        for i in 0..self.slots.len() {
            let node = Some(self.slots[i].id);
            self.send(Message::Nmt {
                command: NmtCommand::EnterPreOperational,
                node,
            })
            .map_err(StartupError::Bus)?;
            self.slots[i].counters.tx_frames += 1;
        }
        let deadline_us = self.now_us + u64::from(self.cfg.startup_timeout_ms) * 1000;
        let mut last = clock.now();
        let mut next = last;
        let mut last_sdo_timeout = None;
        loop {
            next = next.plus_nanos(period_ns);
            clock.sleep_until(next);
            let now = clock.now();
            let dt = now.saturating_since(last).as_secs_f64();
            last = now;
            self.advance(dt);
            if let Some(e) = self.slots.iter().find_map(|s| match s.phase {
                Phase::Failed {
                    error: e @ StartupError::SdoTimeout { .. },
                    ..
                } => Some(e),
                _ => None,
            }) {
                last_sdo_timeout = Some(e);
            }
            for s in &mut self.slots {
                match s.phase {
                    // A node that does not answer yet may still be booting: try again
                    // until the start-up time runs out.
                    Phase::Failed {
                        error: StartupError::SdoTimeout { .. },
                        ..
                    } => s.restart_script(),
                    Phase::Failed { error, .. } => return Err(error),
                    _ => {}
                }
            }
            if self.fault().is_none() && self.all_sensors_seen() {
                return Ok(());
            }
            if self.now_us >= deadline_us {
                if let Some(e) = last_sdo_timeout {
                    return Err(e);
                }
                let fault = self.fault().unwrap_or(PlantFault::Communication);
                let node = self
                    .slots
                    .iter()
                    .find(|s| self.slot_fault(s).is_some())
                    .map_or(0, |s| s.id.raw());
                return Err(StartupError::NotReady { node, fault });
            }
            // SYNC (and the manager heartbeat) so that TPDOs flow once nodes start; RPDOs
            // are not sent during start-up (NaN set-points: the node keeps its outputs).
            self.produce(&[], false).map_err(StartupError::Bus)?;
        }
    }

    /// One step of keeping the nodes alive between [`CanOpenPlant::start_up`] and the
    /// loop's first tick (while the RCS sets up its key, socket, log and measures its
    /// baseline): lets `dt_s` pass as [`Plant::advance`] does (drain, scripts, timeouts)
    /// and sends what start-up sends every tick: the manager heartbeat when due and SYNC,
    /// no RPDOs (the nodes keep their outputs). Run every loop period by
    /// `rcs::plant::kept::Kept`; see `docs/can-protocol.md` §6.
    ///
    /// # Errors
    /// The bus refused a frame (as [`Plant::write_valves`]).
    pub fn keep_alive(&mut self, dt_s: f64) -> Result<(), PlantFault> {
        self.advance(dt_s);
        self.produce(&[], false)
    }

    fn send(&mut self, m: Message) -> Result<(), PlantFault> {
        let f = m.emit();
        let Some(id) = StandardId::new(f.id()) else {
            return Err(PlantFault::BusError);
        };
        let Some(frame) = B::Frame::new(id, f.data()) else {
            return Err(PlantFault::BusError);
        };
        match self.bus.transmit(&frame) {
            Ok(None) => {
                self.counters.tx_frames += 1;
                Ok(())
            }
            Ok(Some(_displaced)) => {
                // A lower-priority frame was pushed out of the mailbox: it is lost.
                self.counters.tx_frames += 1;
                self.counters.tx_full += 1;
                Err(PlantFault::TxQueueFull)
            }
            Err(nb::Error::WouldBlock) => {
                self.counters.tx_full += 1;
                Err(PlantFault::TxQueueFull)
            }
            Err(nb::Error::Other(e)) => Err(self.on_bus_error(&e).unwrap_or(PlantFault::BusError)),
        }
    }

    fn on_bus_error(&mut self, e: &B::Error) -> Option<PlantFault> {
        self.counters.errors += 1;
        match (self.classify)(e) {
            BusEvent::BusOff => {
                self.counters.bus_off += 1;
                self.bus_fault = Some(PlantFault::BusOff);
                Some(PlantFault::BusOff)
            }
            BusEvent::ErrorPassive => {
                self.counters.error_passive += 1;
                if self.bus_fault.is_none() {
                    self.bus_fault = Some(PlantFault::BusErrorPassive);
                }
                Some(PlantFault::BusErrorPassive)
            }
            BusEvent::Active => {
                self.bus_fault = None;
                None
            }
            BusEvent::Overrun => {
                self.counters.overruns += 1;
                None
            }
            BusEvent::TxQueueFull => {
                self.counters.tx_full += 1;
                Some(PlantFault::TxQueueFull)
            }
            BusEvent::Other => None,
        }
    }

    fn drain(&mut self) {
        for _ in 0..MAX_DRAIN {
            match self.bus.receive() {
                Ok(f) => {
                    self.counters.rx_frames += 1;
                    let id = match f.id() {
                        Id::Standard(s) => s.as_raw(),
                        Id::Extended(_) => {
                            self.counters.ignored += 1;
                            continue;
                        }
                    };
                    if f.is_remote_frame() {
                        self.counters.ignored += 1;
                        continue;
                    }
                    match Frame::new(id, f.data()).map(|fr| Message::parse(&fr)) {
                        Some(Ok(m)) => self.on_message(m),
                        _ => self.counters.ignored += 1,
                    }
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) => {
                    let _ = self.on_bus_error(&e);
                }
            }
        }
    }

    fn slot_index(&self, node: NodeId) -> Option<usize> {
        self.slots.iter().position(|s| s.id == node)
    }

    fn on_message(&mut self, m: Message) {
        let now = self.now_us;
        let node = match m {
            Message::Heartbeat { node, .. }
            | Message::Tpdo { node, .. }
            | Message::Emcy { node, .. }
            | Message::SdoResponse { node, .. } => node,
            _ => {
                self.counters.ignored += 1;
                return;
            }
        };
        let Some(i) = self.slot_index(node) else {
            self.counters.ignored += 1;
            return;
        };
        self.slots[i].counters.rx_frames += 1;
        match m {
            Message::Heartbeat { state, .. } => {
                let s = &mut self.slots[i];
                s.last_heartbeat_us = Some(now);
                s.state = Some(state);
                match s.phase {
                    Phase::Operational { .. } if state != NmtState::Operational => {
                        s.counters.restarts += 1;
                        s.restart_script();
                    }
                    Phase::Starting { .. } if state == NmtState::Operational => {
                        s.phase = Phase::Operational { since_us: now };
                        s.tpdo_changed_us = [now; 3];
                    }
                    Phase::Starting { .. } if state == NmtState::BootUp => {
                        // Rebooted while being started: begin again.
                        s.restart_script();
                    }
                    Phase::Configuring { sent_us, .. } if state == NmtState::BootUp => {
                        // Rebooted while being configured: begin again, but one SDO at a
                        // time: a request still outstanding keeps its timeout (its answer
                        // is taken if it is step 0's) before step 0 is sent.
                        s.restart_script();
                        s.phase = Phase::Configuring {
                            step: 0,
                            sent_us,
                            tries: 0,
                        };
                    }
                    _ => {}
                }
            }
            Message::Tpdo { n, data, len, .. } => self.on_tpdo(i, n, &data[..usize::from(len)]),
            Message::Emcy { emcy, .. } => {
                let s = &mut self.slots[i];
                if emcy.is_reset() {
                    s.emergency = None;
                } else {
                    s.counters.emergencies += 1;
                    s.emergency = Some(emcy);
                }
            }
            Message::SdoResponse { resp, .. } => self.on_sdo(i, resp),
            _ => {}
        }
    }

    fn on_tpdo(&mut self, i: usize, n: u8, data: &[u8]) {
        let now = self.now_us;
        let k = usize::from(n.saturating_sub(1));
        let Some(map) = self.cfg.tpdo.get(k).copied() else {
            self.counters.ignored += 1;
            return;
        };
        if map.entries().is_empty() {
            self.counters.ignored += 1;
            return;
        }
        let (pk, lm) = (self.cfg.pressure_kpa_per_count, self.cfg.length_m_per_count);
        let s = &mut self.slots[i];
        if !matches!(s.phase, Phase::Operational { .. }) {
            return;
        }
        let mut raw = [0u32; 8];
        let e = map.entries();
        if pdo::unpack(e, data, &mut raw[..e.len()]).is_err() {
            s.counters.bad_pdos += 1;
            return;
        }
        for (entry, &r) in e.iter().zip(&raw) {
            let v = f64::from(pdo::sign_extend(r, entry.bits));
            match entry.sub {
                1..=3 => s.pressure_kpa[usize::from(entry.sub - 1)] = v * pk,
                4..=6 => s.length_m[usize::from(entry.sub - 4)] = v * lm,
                _ => {}
            }
        }
        let mut b = [0u8; 8];
        b[..data.len()].copy_from_slice(data);
        if b != s.tpdo_bytes[k] || s.tpdo_last_us[k].is_none() {
            s.tpdo_changed_us[k] = now;
            s.tpdo_bytes[k] = b;
        }
        s.tpdo_last_us[k] = Some(now);
    }

    fn on_sdo(&mut self, i: usize, resp: SdoResponse) {
        let now = self.now_us;
        let Phase::Configuring {
            step,
            sent_us: Some(_),
            ..
        } = self.slots[i].phase
        else {
            return;
        };
        let Some(st) = self.script.get(step).copied() else {
            return;
        };
        if resp.address() != st.request().address() {
            return;
        }
        let node = self.slots[i].id.raw();
        let retry_us = now + u64::from(self.cfg.startup_timeout_ms) * 1000;
        let fail = |error| Phase::Failed { error, retry_us };
        let next = match (st, resp) {
            (_, SdoResponse::Abort { index, sub, code }) => fail(StartupError::SdoAbort {
                node,
                index,
                sub,
                code,
            }),
            (Step::CheckProfile, r @ SdoResponse::Upload { .. }) => {
                let v = r.value_u32().unwrap_or(0);
                if v & 0xFFFF == od::PROFILE_401 {
                    Phase::Configuring {
                        step: step + 1,
                        sent_us: None,
                        tries: 0,
                    }
                } else {
                    fail(StartupError::WrongProfile {
                        node,
                        device_type: v,
                    })
                }
            }
            (Step::CheckIdentity { sub, expected }, r @ SdoResponse::Upload { .. }) => {
                let found = r.value_u32().unwrap_or(0);
                if found == expected {
                    Phase::Configuring {
                        step: step + 1,
                        sent_us: None,
                        tries: 0,
                    }
                } else {
                    fail(StartupError::WrongIdentity {
                        node,
                        sub,
                        expected,
                        found,
                    })
                }
            }
            (Step::Write { .. }, SdoResponse::DownloadOk { .. }) => Phase::Configuring {
                step: step + 1,
                sent_us: None,
                tries: 0,
            },
            _ => return,
        };
        self.slots[i].phase = next;
    }

    /// Moves every node's script on: at most one SDO request (or NMT start) per node.
    /// Called after the drain, so an answer that arrived this tick is taken before a
    /// retry is considered; a retry goes out only when `sdo_timeout_ms` have passed since
    /// the try was handed to the bus (a try the bus refused is not a try: it is sent
    /// again on the next tick).
    fn service(&mut self) {
        let now = self.now_us;
        let sdo_us = u64::from(self.cfg.sdo_timeout_ms) * 1000;
        for i in 0..self.slots.len() {
            let id = self.slots[i].id;
            let (msg, on_sent) = match self.slots[i].phase {
                Phase::Configuring {
                    step,
                    sent_us,
                    tries,
                } => {
                    if step >= self.script.len() {
                        self.slots[i].phase = Phase::Starting { sent_us: now };
                        (
                            Some(Message::Nmt {
                                command: NmtCommand::Start,
                                node: Some(id),
                            }),
                            None,
                        )
                    } else {
                        let due = sent_us.is_none_or(|t| now >= t + sdo_us);
                        if !due {
                            (None, None)
                        } else if tries >= SDO_TRIES {
                            let (index, sub) = self.script[step].request().address();
                            self.slots[i].phase = Phase::Failed {
                                error: StartupError::SdoTimeout {
                                    node: id.raw(),
                                    index,
                                    sub,
                                },
                                retry_us: now + u64::from(self.cfg.startup_timeout_ms) * 1000,
                            };
                            (None, None)
                        } else {
                            (
                                Some(Message::SdoRequest {
                                    node: id,
                                    req: self.script[step].request(),
                                }),
                                Some(Phase::Configuring {
                                    step,
                                    sent_us: Some(now),
                                    tries: tries + 1,
                                }),
                            )
                        }
                    }
                }
                Phase::Starting { sent_us } if now >= sent_us + START_RETRY_MS * 1000 => {
                    self.slots[i].phase = Phase::Starting { sent_us: now };
                    (
                        Some(Message::Nmt {
                            command: NmtCommand::Start,
                            node: Some(id),
                        }),
                        None,
                    )
                }
                Phase::Failed { retry_us, .. } if now >= retry_us => {
                    self.slots[i].restart_script();
                    (None, None)
                }
                _ => (None, None),
            };
            if let Some(m) = msg
                && self.send(m).is_ok()
            {
                self.slots[i].counters.tx_frames += 1;
                if let Some(p) = on_sent {
                    if matches!(self.slots[i].phase, Phase::Configuring { tries: 1.., .. }) {
                        self.slots[i].counters.sdo_retries += 1;
                    }
                    self.slots[i].phase = p;
                }
            }
        }
    }

    /// Counts timeout edges (for the counters; faults are computed in `fault`).
    fn count_timeouts(&mut self) {
        let now = self.now_us;
        let hb = u64::from(self.cfg.heartbeat_timeout_ms) * 1000;
        let tp = u64::from(self.cfg.tpdo_timeout_ms) * 1000;
        let maps = self.mapped_tpdos();
        for s in &mut self.slots {
            let Phase::Operational { since_us } = s.phase else {
                continue;
            };
            let hb_lost = now > s.last_heartbeat_us.unwrap_or(since_us) + hb;
            if hb_lost && !s.heartbeat_lost {
                s.counters.heartbeat_timeouts += 1;
            }
            s.heartbeat_lost = hb_lost;
            let tp_lost = (0..3)
                .filter(|&k| maps[k])
                .any(|k| now > s.tpdo_last_us[k].unwrap_or(since_us) + tp);
            if tp_lost && !s.tpdo_lost {
                s.counters.tpdo_timeouts += 1;
            }
            s.tpdo_lost = tp_lost;
        }
    }

    /// Every node has delivered every mapped TPDO at least once since it started.
    fn all_sensors_seen(&self) -> bool {
        let maps = self.mapped_tpdos();
        self.slots.iter().all(|s| {
            (0..3)
                .filter(|&k| maps[k])
                .all(|k| s.tpdo_last_us[k].is_some())
        })
    }

    fn mapped_tpdos(&self) -> [bool; 3] {
        [0, 1, 2].map(|k| !self.cfg.tpdo[k].entries().is_empty())
    }

    fn slot_fault(&self, s: &Slot) -> Option<PlantFault> {
        let now = self.now_us;
        let node = s.id.raw();
        let Phase::Operational { since_us } = s.phase else {
            return Some(PlantFault::NodeNotOperational {
                node,
                state: s.state.map_or(0xFF, NmtState::code),
            });
        };
        if now
            > s.last_heartbeat_us.unwrap_or(since_us)
                + u64::from(self.cfg.heartbeat_timeout_ms) * 1000
        {
            return Some(PlantFault::NodeSilent { node });
        }
        let maps = self.mapped_tpdos();
        let tp = u64::from(self.cfg.tpdo_timeout_ms) * 1000;
        if (0..3)
            .filter(|&k| maps[k])
            .any(|k| now > s.tpdo_last_us[k].unwrap_or(since_us) + tp)
        {
            return Some(PlantFault::NodeSensorTimeout { node });
        }
        if self.cfg.frozen_tpdo_ms > 0 {
            let fz = u64::from(self.cfg.frozen_tpdo_ms) * 1000;
            if (0..3)
                .filter(|&k| maps[k])
                .any(|k| now > s.tpdo_changed_us[k] + fz)
            {
                return Some(PlantFault::NodeSensorFrozen { node });
            }
        }
        if let Some(e) = s.emergency {
            return Some(PlantFault::NodeEmergency { node, code: e.code });
        }
        None
    }

    /// Sends this tick's frames: on SYNC ticks one RPDO per operational node (when
    /// `rpdos`) then SYNC; the manager heartbeat when due.
    fn produce(&mut self, valve_commands: &[f64], rpdos: bool) -> Result<(), PlantFault> {
        let now = self.now_us;
        let sync_tick = self.ticks.is_multiple_of(u64::from(self.cfg.sync_divisor));
        self.ticks += 1;
        let mut first_err = None;
        // The heartbeat goes out on the tick nearest its due time (the first tick less
        // than half a tick before it), and the next is due one `heartbeat_ms` after the
        // due time, not after the tick: the intervals average `heartbeat_ms` exactly and
        // never drift. After a gap longer than one interval it starts again from now.
        let hb_us = u64::from(self.cfg.heartbeat_ms) * 1000;
        let half_tick_us = self.last_dt_us / 2;
        let hb_due = self
            .next_heartbeat_us
            .is_none_or(|due| now + half_tick_us >= due);
        if hb_due {
            let Some(me) = NodeId::new(self.cfg.manager_id) else {
                return Err(PlantFault::BusError);
            };
            match self.send(Message::Heartbeat {
                node: me,
                state: NmtState::Operational,
            }) {
                Ok(()) => {
                    let next = self.next_heartbeat_us.unwrap_or(now) + hb_us;
                    self.next_heartbeat_us = Some(if now + half_tick_us >= next {
                        now + hb_us
                    } else {
                        next
                    });
                }
                Err(e) => first_err = first_err.or(Some(e)),
            }
        }
        if !sync_tick {
            // No frames of this tick's valve commands go out now: they ride on the next
            // SYNC. The write is only as good as the newest SYNC tick's, so a bus that
            // refuses every SYNC round is refused on every tick (the write-failure rules
            // count the ticks that should have sent frames, docs/can-protocol.md).
            return first_err.or(self.last_sync_write_error).map_or(Ok(()), Err);
        }
        if rpdos {
            let full = f64::from(self.cfg.valve_full_scale);
            for i in 0..self.slots.len() {
                if !matches!(self.slots[i].phase, Phase::Operational { .. }) {
                    continue;
                }
                let id = self.slots[i].id;
                let rpdo = self.cfg.rpdo;
                for (k, map) in rpdo.iter().enumerate() {
                    let e = map.entries();
                    if e.is_empty() {
                        continue;
                    }
                    let mut raw = [0u32; 8];
                    for (entry, r) in e.iter().zip(raw.iter_mut()) {
                        let u = valve_commands
                            .get(3 * i + usize::from(entry.sub.saturating_sub(1)))
                            .copied()
                            .unwrap_or(0.0);
                        let u = if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) };
                        *r = ((u * full).round() as i32) as u32;
                    }
                    let Ok((bytes, len)) = pdo::pack(e, &raw[..e.len()]) else {
                        continue;
                    };
                    match self.send(Message::rpdo(k as u8 + 1, id, &bytes[..len])) {
                        Ok(()) => self.slots[i].counters.tx_frames += 1,
                        Err(err) => {
                            first_err = first_err.or(Some(err));
                        }
                    }
                }
            }
        }
        if let Err(e) = self.send(Message::Sync { counter: None }) {
            first_err = first_err.or(Some(e));
        }
        self.last_sync_write_error = first_err;
        first_err.map_or(Ok(()), Err)
    }
}

impl<B: embedded_can::nb::Can> Plant for CanOpenPlant<B> {
    fn actuator_count(&self) -> usize {
        3 * self.slots.len()
    }

    fn write_valves(&mut self, valve_commands: &[f64]) -> Result<(), PlantFault> {
        if valve_commands.len() != 3 * self.slots.len() {
            return Err(PlantFault::SliceLength);
        }
        self.produce(valve_commands, true)
    }

    fn keep_valves(&mut self) -> Result<(), PlantFault> {
        self.produce(&[], false)
    }

    fn advance(&mut self, dt_s: f64) {
        if dt_s.is_finite() && dt_s > 0.0 {
            let dt_us = (dt_s * 1e6).round() as u64;
            self.now_us = self.now_us.saturating_add(dt_us);
            self.last_dt_us = dt_us;
        }
        self.drain();
        self.service();
        self.count_timeouts();
    }

    fn read(&mut self, out: &mut [Reading]) -> Result<(), PlantFault> {
        if out.len() != 3 * self.slots.len() {
            return Err(PlantFault::SliceLength);
        }
        let now = self.now_us;
        let tp = u64::from(self.cfg.tpdo_timeout_ms) * 1000;
        let maps = self.mapped_tpdos();
        for (s, o) in self.slots.iter().zip(out.chunks_exact_mut(3)) {
            let fresh = match s.phase {
                Phase::Operational { since_us } => (0..3)
                    .filter(|&k| maps[k])
                    .all(|k| now <= s.tpdo_last_us[k].unwrap_or(since_us) + tp),
                _ => false,
            };
            for (j, r) in o.iter_mut().enumerate() {
                *r = if fresh {
                    Reading {
                        pressure_kpa: s.pressure_kpa[j],
                        length_m: s.length_m[j],
                    }
                } else {
                    Reading::MISSING
                };
            }
        }
        Ok(())
    }

    fn fault(&self) -> Option<PlantFault> {
        self.bus_fault
            .or_else(|| self.slots.iter().find_map(|s| self.slot_fault(s)))
    }

    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn counters(&self) -> Option<String> {
        Some(self.counters_line())
    }

    fn io_totals(&self) -> crate::plant::IoTotals {
        let b = self.counters;
        let mut t = crate::plant::IoTotals {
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
        for (_, c) in self.node_counters() {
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

    fn node_io(&self, out: &mut [crate::plant::NodeIo; crate::plant::MAX_NODES]) -> usize {
        let mut n = 0;
        for ((id, c), slot) in self.node_counters().zip(out.iter_mut()) {
            *slot = crate::plant::NodeIo {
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
