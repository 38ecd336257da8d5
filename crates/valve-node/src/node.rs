//! The valve node: one section's three valves and six sensors as a CANopen CiA 401
//! generic I/O device, over any [`AnalogIo`].
//!
//! What the node does (CiA 301 / CiA 401, the subset of `docs/can-protocol.md`):
//! - **NMT**: after power-on or reset it sends its boot-up message (heartbeat state 0)
//!   and is pre-operational; NMT start / stop / pre-operational / reset node / reset
//!   communication act as the standard says. PDOs flow only in operational; in stopped
//!   only NMT is served.
//! - **Heartbeat producer** every 1017h ms (0 = off, the power-on value).
//! - **Heartbeat consumer** 1016h sub 1 (manager id, time): armed by the first
//!   heartbeat of the manager after it is set. When it times out the node sends EMCY
//!   8130h, applies 6443h/6444h to each output (0 = keep, 1 = take the error value) and
//!   goes pre-operational (1029h sub 1 = 0, the default; 1 = no state change, 2 = stopped).
//! - **RPDO1** (transmission type 1): 6411h sub 1..3, applied on the next SYNC.
//! - **SYNC**: applies the newest RPDO, samples the sensors and sends TPDO1 (6401h
//!   sub 1..3, pressures) and TPDO2 (6401h sub 4..6, lengths), or the configured mapping.
//! - **EMCY** on its faults: stuck valve 2300h (byte 3 = channel), RPDO length 8210h,
//!   heartbeat loss 8130h, bus errors 8120h; 0000h when they clear.
//! - **SDO server** (expedited) for the object dictionary (see [`crate::od`]).
//!
//! Fault switches ([`NodeFaults`], for emulation and tests): silent (sends nothing), a
//! stuck valve, frozen sensors (TPDOs repeat their last values), bus errors (every other
//! TPDO lost, EMCY 8120h).
//!
//! No clock: time (`now_us`) is passed in. Frames leave through the `tx` sink of each call.

use canopen::emcy::{Emergency, codes};
use canopen::pdo;
use canopen::{Frame, Message, NmtCommand, NmtState, NodeId};

use crate::config::NodeConfig;
use crate::io::{AnalogIo, INPUTS, OUTPUTS};

/// Fault switches of a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NodeFaults {
    /// Sends nothing at all (a dead node or a broken cable).
    pub silent: bool,
    /// This channel (0..3) ignores its set-points.
    pub stuck_valve: Option<usize>,
    /// The sensors stop updating: TPDOs repeat their last values.
    pub frozen_sensor: bool,
    /// The node sees bus errors: EMCY 8120h and every other TPDO round lost.
    pub bus_errors: bool,
}

/// One CiA 401 valve node over the I/O `IO`.
#[derive(Debug)]
pub struct ValveNode<IO> {
    pub(crate) id: NodeId,
    pub(crate) cfg: NodeConfig,
    io: IO,
    state: NmtState,
    boot_pending: bool,
    pub(crate) producer_heartbeat_ms: u16,
    pub(crate) last_heartbeat_us: Option<u64>,
    pub(crate) consumer: u32,
    pub(crate) consumer_last_us: Option<u64>,
    pub(crate) error_behaviour: u8,
    pub(crate) error_mode: [u8; OUTPUTS],
    pub(crate) error_value: [i32; OUTPUTS],
    pub(crate) outputs: [i16; OUTPUTS],
    pending: Option<[i16; OUTPUTS]>,
    pub(crate) inputs: [i16; INPUTS],
    pub(crate) error_register: u8,
    faults: NodeFaults,
    active: [Option<u16>; 4],
    sync_count: u64,
}

const EMCY_STUCK: usize = 0;
const EMCY_HEARTBEAT: usize = 1;
const EMCY_BUS: usize = 2;
const EMCY_PDO: usize = 3;

impl<IO: AnalogIo> ValveNode<IO> {
    /// Node `id` with `cfg`, driving `io`, whose outputs stand at `initial_outputs`
    /// (6411h counts) at power-on. Samples the inputs once; sends its boot-up message on
    /// the first [`ValveNode::tick`].
    #[must_use]
    pub fn new(id: NodeId, cfg: NodeConfig, io: IO, initial_outputs: [i16; OUTPUTS]) -> Self {
        let mut n = Self {
            id,
            cfg,
            io,
            state: NmtState::BootUp,
            boot_pending: true,
            producer_heartbeat_ms: 0,
            last_heartbeat_us: None,
            consumer: 0,
            consumer_last_us: None,
            error_behaviour: 0,
            error_mode: [0; OUTPUTS],
            error_value: [0; OUTPUTS],
            outputs: initial_outputs,
            pending: None,
            inputs: [0; INPUTS],
            error_register: 0,
            faults: NodeFaults::default(),
            active: [None; 4],
            sync_count: 0,
        };
        n.sample();
        n
    }

    /// The node id.
    #[must_use]
    pub fn id(&self) -> NodeId {
        self.id
    }

    /// The NMT state.
    #[must_use]
    pub fn state(&self) -> NmtState {
        self.state
    }

    /// The applied outputs (6411h counts).
    #[must_use]
    pub fn outputs(&self) -> [i16; OUTPUTS] {
        self.outputs
    }

    /// The sensor values of the last sample (6401h counts: sub 1..3 pressures, 4..6
    /// lengths).
    #[must_use]
    pub fn inputs(&self) -> [i16; INPUTS] {
        self.inputs
    }

    /// The node's fixed configuration.
    #[must_use]
    pub fn config(&self) -> &NodeConfig {
        &self.cfg
    }

    /// The valves and sensors.
    #[must_use]
    pub fn io(&self) -> &IO {
        &self.io
    }

    /// The valves and sensors, mutably (an emulator integrates its model through this).
    pub fn io_mut(&mut self) -> &mut IO {
        &mut self.io
    }

    /// The fault switches.
    #[must_use]
    pub fn faults(&self) -> NodeFaults {
        self.faults
    }

    /// Sets the fault switches (an EMCY goes out through `tx` when a fault starts or all
    /// clear).
    pub fn set_faults(&mut self, f: NodeFaults, tx: &mut impl FnMut(Frame)) {
        let tx: &mut dyn FnMut(Frame) = tx;
        if f.stuck_valve.is_some() && self.faults.stuck_valve.is_none() {
            let ch = f.stuck_valve.unwrap_or(0) as u8 + 1;
            self.error_register |= 0x02;
            self.emcy(EMCY_STUCK, codes::OUTPUT_STAGE, [ch, 0, 0, 0, 0], tx);
        }
        if f.bus_errors && !self.faults.bus_errors {
            self.error_register |= 0x10;
            self.emcy(EMCY_BUS, codes::CAN_ERROR_PASSIVE, [0; 5], tx);
        }
        self.faults = f;
        if f.stuck_valve.is_none() && self.active[EMCY_STUCK].is_some() {
            self.clear_emcy(EMCY_STUCK, tx);
        }
        if !f.bus_errors && self.active[EMCY_BUS].is_some() {
            self.clear_emcy(EMCY_BUS, tx);
        }
    }

    /// Power cycle: outputs vented, communication parameters at their power-on values,
    /// boot-up message on the next tick.
    pub fn reboot(&mut self) {
        self.reset_communication();
        self.outputs = [0; OUTPUTS];
        self.pending = None;
        self.apply_outputs();
    }

    fn reset_communication(&mut self) {
        self.state = NmtState::BootUp;
        self.boot_pending = true;
        self.producer_heartbeat_ms = 0;
        self.last_heartbeat_us = None;
        self.consumer = 0;
        self.consumer_last_us = None;
        self.error_behaviour = 0;
        self.active = [None; 4];
        self.error_register = 0;
    }

    fn send(&self, m: Message, tx: &mut dyn FnMut(Frame)) {
        if !self.faults.silent {
            tx(m.emit());
        }
    }

    fn emcy(&mut self, slot: usize, code: u16, vendor: [u8; 5], tx: &mut dyn FnMut(Frame)) {
        self.active[slot] = Some(code);
        if self.state == NmtState::Stopped {
            return;
        }
        self.send(
            Message::Emcy {
                node: self.id,
                emcy: Emergency {
                    code,
                    register: self.error_register | 0x01,
                    vendor,
                },
            },
            tx,
        );
    }

    fn clear_emcy(&mut self, slot: usize, tx: &mut dyn FnMut(Frame)) {
        self.active[slot] = None;
        if self.active.iter().all(Option::is_none) {
            self.error_register = 0;
            self.send(
                Message::Emcy {
                    node: self.id,
                    emcy: Emergency {
                        code: codes::NO_ERROR,
                        register: 0,
                        vendor: [0; 5],
                    },
                },
                tx,
            );
        }
    }

    /// Drives every output but a stuck one with its applied value.
    pub(crate) fn apply_outputs(&mut self) {
        for (ch, &raw) in self.outputs.iter().enumerate() {
            if self.faults.stuck_valve != Some(ch) {
                self.io.write_output(ch, raw);
            }
        }
    }

    fn sample(&mut self) {
        if let Some(v) = self.io.read_inputs() {
            self.inputs = v;
        }
    }

    /// Lets time pass to `now_us`: sends the boot-up message or the heartbeat when due,
    /// and checks the heartbeat consumer (acting on a lost manager).
    pub fn tick(&mut self, now_us: u64, tx: &mut impl FnMut(Frame)) {
        let tx: &mut dyn FnMut(Frame) = tx;
        if self.boot_pending {
            self.boot_pending = false;
            self.send(
                Message::Heartbeat {
                    node: self.id,
                    state: NmtState::BootUp,
                },
                tx,
            );
            self.state = NmtState::PreOperational;
        }
        if self.producer_heartbeat_ms > 0
            && self
                .last_heartbeat_us
                .is_none_or(|t| now_us >= t + u64::from(self.producer_heartbeat_ms) * 1000)
        {
            self.last_heartbeat_us = Some(now_us);
            self.send(
                Message::Heartbeat {
                    node: self.id,
                    state: self.state,
                },
                tx,
            );
        }
        let timeout_ms = u64::from(self.consumer & 0xFFFF);
        if timeout_ms > 0
            && let Some(last) = self.consumer_last_us
            && now_us > last + timeout_ms * 1000
        {
            self.consumer_last_us = None;
            self.on_manager_lost(tx);
        }
    }

    fn on_manager_lost(&mut self, tx: &mut dyn FnMut(Frame)) {
        for ch in 0..OUTPUTS {
            if self.error_mode[ch] == 1 {
                self.outputs[ch] = self.error_value[ch].clamp(-32768, 32767) as i16;
            }
        }
        self.pending = None;
        self.apply_outputs();
        self.error_register |= 0x10;
        self.emcy(EMCY_HEARTBEAT, codes::HEARTBEAT, [0; 5], tx);
        match self.error_behaviour {
            1 => {}
            2 => self.state = NmtState::Stopped,
            _ => {
                if self.state == NmtState::Operational {
                    self.state = NmtState::PreOperational;
                }
            }
        }
    }

    /// Handles one received frame at `now_us`; answers (SDO responses, EMCY, TPDOs) go
    /// out through `tx`.
    pub fn receive(&mut self, now_us: u64, f: &Frame, tx: &mut impl FnMut(Frame)) {
        let tx: &mut dyn FnMut(Frame) = tx;
        let Ok(m) = Message::parse(f) else { return };
        match m {
            Message::Nmt { command, node } if node.is_none_or(|n| n == self.id) => {
                self.on_nmt(command);
            }
            Message::Heartbeat { node, .. }
                if u32::from(node.raw()) == (self.consumer >> 16) & 0x7F
                    && self.consumer & 0xFFFF != 0 =>
            {
                self.consumer_last_us = Some(now_us);
                if self.active[EMCY_HEARTBEAT].is_some() {
                    self.clear_emcy(EMCY_HEARTBEAT, tx);
                }
            }
            Message::Sync { .. } if self.state == NmtState::Operational => self.on_sync(tx),
            Message::Rpdo {
                n: 1,
                node,
                data,
                len,
            } if node == self.id && self.state == NmtState::Operational => {
                self.on_rpdo(&data[..usize::from(len)], tx);
            }
            Message::SdoRequest { node, req }
                if node == self.id && self.state != NmtState::Stopped =>
            {
                let resp = self.sdo(req);
                self.send(
                    Message::SdoResponse {
                        node: self.id,
                        resp,
                    },
                    tx,
                );
            }
            _ => {}
        }
    }

    fn on_nmt(&mut self, c: NmtCommand) {
        match c {
            NmtCommand::Start => {
                if self.state != NmtState::BootUp {
                    self.state = NmtState::Operational;
                }
            }
            NmtCommand::Stop => self.state = NmtState::Stopped,
            NmtCommand::EnterPreOperational => self.state = NmtState::PreOperational,
            NmtCommand::ResetNode => self.reboot(),
            NmtCommand::ResetCommunication => self.reset_communication(),
        }
    }

    fn on_rpdo(&mut self, data: &[u8], tx: &mut dyn FnMut(Frame)) {
        let map = self.cfg.rpdo[0];
        let e = map.entries();
        let mut raw = [0u32; 8];
        if pdo::unpack(e, data, &mut raw[..e.len()]).is_err() {
            self.emcy(EMCY_PDO, codes::PDO_LENGTH, [0; 5], tx);
            return;
        }
        if self.active[EMCY_PDO].is_some() {
            self.clear_emcy(EMCY_PDO, tx);
        }
        let mut next = self.pending.unwrap_or(self.outputs);
        for (entry, &r) in e.iter().zip(&raw) {
            if let 1..=3 = entry.sub {
                next[usize::from(entry.sub - 1)] = pdo::sign_extend(r, entry.bits) as i16;
            }
        }
        self.pending = Some(next);
    }

    fn on_sync(&mut self, tx: &mut dyn FnMut(Frame)) {
        if let Some(p) = self.pending.take() {
            self.outputs = p;
        }
        self.apply_outputs();
        if !self.faults.frozen_sensor {
            self.sample();
        }
        self.sync_count += 1;
        if self.faults.bus_errors && self.sync_count.is_multiple_of(2) {
            return;
        }
        let maps = self.cfg.tpdo;
        for (k, map) in maps.iter().enumerate() {
            let e = map.entries();
            if e.is_empty() {
                continue;
            }
            let mut raw = [0u32; 8];
            for (entry, r) in e.iter().zip(raw.iter_mut()) {
                let sub = usize::from(entry.sub.clamp(1, INPUTS as u8));
                *r = self.inputs[sub - 1] as u16 as u32;
            }
            if let Ok((b, len)) = pdo::pack(e, &raw[..e.len()]) {
                self.send(Message::tpdo(k as u8 + 1, self.id, &b[..len]), tx);
            }
        }
    }
}
