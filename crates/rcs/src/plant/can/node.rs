//! The valve node: one section's three valves and six sensors as a CANopen CiA 401
//! generic I/O device, built on the same valve/actuator model as the emulated plant
//! ([`EmulatedPlant`] of a one-section arm). The `valve-node` binary puts one per section
//! on a SocketCAN interface; the host tests put them on the in-memory bus of
//! [`super::sim`].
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
//! - **SDO server** (expedited) for the object dictionary of `config/octarm-valve-node.eds`.
//!
//! Fault switches ([`NodeFaults`]): silent (sends nothing), a stuck valve, frozen sensors
//! (TPDOs repeat their last values), bus errors (every other TPDO lost, EMCY 8120h).
//!
//! No clock: time (`now_us`) and dt are passed in.

use canopen::emcy::{Emergency, codes};
use canopen::pdo;
use canopen::sdo::{SdoRequest, SdoResponse, abort};
use canopen::{Frame, Message, NmtCommand, NmtState, NodeId, od};

use crate::config::can::SocketCanConfig;
use crate::config::{ArmConfig, EmulatedConfig};
use crate::plant::emulated::EmulatedPlant;
use crate::plant::{Plant, Reading};

/// 1018h of the emulated node. The vendor id is not a CiA-assigned one ("OCT" in ASCII).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// 1018h sub 1.
    pub vendor_id: u32,
    /// 1018h sub 2.
    pub product_code: u32,
    /// 1018h sub 3.
    pub revision: u32,
    /// 1018h sub 4.
    pub serial: u32,
}

impl Identity {
    /// The identity of the octarm emulated valve node.
    pub const EMULATOR: Self = Self {
        vendor_id: 0x0054_434F,
        product_code: 0x0000_0401,
        revision: 0x0001_0000,
        serial: 0,
    };
}

/// 1000h of the node: profile 401, analog inputs (bit 18) and outputs (bit 19).
pub const DEVICE_TYPE: u32 = 0x000C_0000 | od::PROFILE_401;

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

/// One emulated CiA 401 valve node.
#[derive(Debug)]
pub struct ValveNode {
    id: NodeId,
    identity: Identity,
    bus: SocketCanConfig,
    plant: EmulatedPlant,
    state: NmtState,
    boot_pending: bool,
    producer_heartbeat_ms: u16,
    last_heartbeat_us: Option<u64>,
    consumer: u32,
    consumer_last_us: Option<u64>,
    error_behaviour: u8,
    error_mode: [u8; 3],
    error_value: [i32; 3],
    outputs: [i16; 3],
    pending: Option<[i16; 3]>,
    inputs: [i16; 6],
    error_register: u8,
    faults: NodeFaults,
    active: [Option<u16>; 4],
    sync_count: u64,
    outbox: Vec<Frame>,
}

const EMCY_STUCK: usize = 0;
const EMCY_HEARTBEAT: usize = 1;
const EMCY_BUS: usize = 2;
const EMCY_PDO: usize = 3;

impl ValveNode {
    /// Node `id` for section `section` of `arm`, its valves and actuators starting as the
    /// emulated plant's do (`params`), with the mapping and scaling of `bus`.
    #[must_use]
    pub fn new(
        id: NodeId,
        arm: &ArmConfig,
        section: usize,
        params: EmulatedConfig,
        bus: SocketCanConfig,
    ) -> Self {
        let one = ArmConfig {
            name: format!("{} section {section}", arm.name),
            supply_pressure_kpa: arm.supply_pressure_kpa,
            sections: vec![arm.sections[section.min(arm.sections.len() - 1)].clone()],
            source_text: String::new(),
            discs: Vec::new(),
            disc_bodies: Vec::new(),
            contact_tolerance_m: arm.contact_tolerance_m,
        };
        let mut p = params;
        p.seed = params.seed.wrapping_add(section as u64);
        let plant = EmulatedPlant::new(&one, p);
        let full = f64::from(bus.valve_full_scale);
        let mut outputs = [0i16; 3];
        for (o, u) in outputs.iter_mut().zip(plant.commands()) {
            *o = (u * full).round() as i16;
        }
        let mut n = Self {
            id,
            identity: Identity::EMULATOR,
            bus,
            plant,
            state: NmtState::BootUp,
            boot_pending: true,
            producer_heartbeat_ms: 0,
            last_heartbeat_us: None,
            consumer: 0,
            consumer_last_us: None,
            error_behaviour: 0,
            error_mode: [0; 3],
            error_value: [0; 3],
            outputs,
            pending: None,
            inputs: [0; 6],
            error_register: 0,
            faults: NodeFaults::default(),
            active: [None; 4],
            sync_count: 0,
            outbox: Vec::new(),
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
    pub fn outputs(&self) -> [i16; 3] {
        self.outputs
    }

    /// The sensor values of the last sample (6401h counts: sub 1..3 pressures, 4..6
    /// lengths).
    #[must_use]
    pub fn inputs(&self) -> [i16; 6] {
        self.inputs
    }

    /// The emulated valves and actuators.
    #[must_use]
    pub fn plant(&self) -> &EmulatedPlant {
        &self.plant
    }

    /// Sets the fault switches.
    pub fn set_faults(&mut self, f: NodeFaults) {
        if f.stuck_valve.is_some() && self.faults.stuck_valve.is_none() {
            let ch = f.stuck_valve.unwrap_or(0) as u8 + 1;
            self.error_register |= 0x02;
            self.emcy(EMCY_STUCK, codes::OUTPUT_STAGE, [ch, 0, 0, 0, 0]);
        }
        if f.bus_errors && !self.faults.bus_errors {
            self.error_register |= 0x10;
            self.emcy(EMCY_BUS, codes::CAN_ERROR_PASSIVE, [0; 5]);
        }
        self.faults = f;
        if f.stuck_valve.is_none() && self.active[EMCY_STUCK].is_some() {
            self.clear_emcy(EMCY_STUCK);
        }
        if !f.bus_errors && self.active[EMCY_BUS].is_some() {
            self.clear_emcy(EMCY_BUS);
        }
    }

    /// The fault switches.
    #[must_use]
    pub fn faults(&self) -> NodeFaults {
        self.faults
    }

    /// Power cycle: outputs vented, communication parameters at their power-on values,
    /// boot-up message on the next tick.
    pub fn reboot(&mut self) {
        self.reset_communication();
        self.outputs = [0; 3];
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

    /// Frames the node sent since the last call.
    pub fn drain_outbox(&mut self) -> std::vec::Drain<'_, Frame> {
        self.outbox.drain(..)
    }

    fn send(&mut self, m: Message) {
        if !self.faults.silent {
            self.outbox.push(m.emit());
        }
    }

    fn emcy(&mut self, slot: usize, code: u16, vendor: [u8; 5]) {
        self.active[slot] = Some(code);
        if self.state == NmtState::Stopped {
            return;
        }
        self.send(Message::Emcy {
            node: self.id,
            emcy: Emergency {
                code,
                register: self.error_register | 0x01,
                vendor,
            },
        });
    }

    fn clear_emcy(&mut self, slot: usize) {
        self.active[slot] = None;
        if self.active.iter().all(Option::is_none) {
            self.error_register = 0;
            self.send(Message::Emcy {
                node: self.id,
                emcy: Emergency {
                    code: codes::NO_ERROR,
                    register: 0,
                    vendor: [0; 5],
                },
            });
        }
    }

    fn apply_outputs(&mut self) {
        let full = f64::from(self.bus.valve_full_scale);
        let mut u = [0.0; 3];
        let held: Vec<f64> = self.plant.commands().collect();
        for (j, x) in u.iter_mut().enumerate() {
            *x = if self.faults.stuck_valve == Some(j) {
                held[j]
            } else {
                (f64::from(self.outputs[j]) / full).clamp(0.0, 1.0)
            };
        }
        let _ = self.plant.write_valves(&u);
    }

    fn sample(&mut self) {
        let mut r = [Reading::MISSING; 3];
        if self.plant.read(&mut r).is_err() {
            return;
        }
        let (pk, lm) = (self.bus.pressure_kpa_per_count, self.bus.length_m_per_count);
        let c = |v: f64| (v.round().clamp(-32768.0, 32767.0)) as i16;
        for (j, x) in r.iter().enumerate() {
            self.inputs[j] = c(x.pressure_kpa / pk);
            self.inputs[3 + j] = c(x.length_m / lm);
        }
    }

    /// Lets `dt_s` pass at `now_us`: integrates the valves and actuators, sends the
    /// boot-up message or the heartbeat when due, and checks the heartbeat consumer.
    pub fn tick(&mut self, now_us: u64, dt_s: f64) {
        self.plant.advance(dt_s);
        if self.boot_pending {
            self.boot_pending = false;
            self.send(Message::Heartbeat {
                node: self.id,
                state: NmtState::BootUp,
            });
            self.state = NmtState::PreOperational;
        }
        if self.producer_heartbeat_ms > 0
            && self
                .last_heartbeat_us
                .is_none_or(|t| now_us >= t + u64::from(self.producer_heartbeat_ms) * 1000)
        {
            self.last_heartbeat_us = Some(now_us);
            self.send(Message::Heartbeat {
                node: self.id,
                state: self.state,
            });
        }
        let timeout_ms = u64::from(self.consumer & 0xFFFF);
        if timeout_ms > 0
            && let Some(last) = self.consumer_last_us
            && now_us > last + timeout_ms * 1000
        {
            self.consumer_last_us = None;
            self.on_manager_lost();
        }
    }

    fn on_manager_lost(&mut self) {
        for ch in 0..3 {
            if self.error_mode[ch] == 1 {
                self.outputs[ch] = self.error_value[ch].clamp(-32768, 32767) as i16;
            }
        }
        self.pending = None;
        self.apply_outputs();
        self.error_register |= 0x10;
        self.emcy(EMCY_HEARTBEAT, codes::HEARTBEAT, [0; 5]);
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

    /// Handles one received frame at `now_us`.
    pub fn receive(&mut self, now_us: u64, f: &Frame) {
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
                    self.clear_emcy(EMCY_HEARTBEAT);
                }
            }
            Message::Sync { .. } if self.state == NmtState::Operational => self.on_sync(),
            Message::Rpdo {
                n: 1,
                node,
                data,
                len,
            } if node == self.id && self.state == NmtState::Operational => {
                self.on_rpdo(&data[..usize::from(len)]);
            }
            Message::SdoRequest { node, req }
                if node == self.id && self.state != NmtState::Stopped =>
            {
                let resp = self.sdo(req);
                self.send(Message::SdoResponse {
                    node: self.id,
                    resp,
                });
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

    fn on_rpdo(&mut self, data: &[u8]) {
        let map = self.bus.rpdo[0];
        let e = map.entries();
        let mut raw = [0u32; 8];
        if pdo::unpack(e, data, &mut raw[..e.len()]).is_err() {
            self.emcy(EMCY_PDO, codes::PDO_LENGTH, [0; 5]);
            return;
        }
        if self.active[EMCY_PDO].is_some() {
            self.clear_emcy(EMCY_PDO);
        }
        let mut next = self.pending.unwrap_or(self.outputs);
        for (entry, &r) in e.iter().zip(&raw) {
            if let 1..=3 = entry.sub {
                next[usize::from(entry.sub - 1)] = pdo::sign_extend(r, entry.bits) as i16;
            }
        }
        self.pending = Some(next);
    }

    fn on_sync(&mut self) {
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
        let maps = self.bus.tpdo;
        for (k, map) in maps.iter().enumerate() {
            let e = map.entries();
            if e.is_empty() {
                continue;
            }
            let mut raw = [0u32; 8];
            for (entry, r) in e.iter().zip(raw.iter_mut()) {
                let sub = usize::from(entry.sub.clamp(1, 6));
                *r = self.inputs[sub - 1] as u16 as u32;
            }
            if let Ok((b, len)) = pdo::pack(e, &raw[..e.len()]) {
                self.send(Message::tpdo(k as u8 + 1, self.id, &b[..len]));
            }
        }
    }

    /// The SDO server: expedited upload and download of the object dictionary.
    fn sdo(&mut self, req: SdoRequest) -> SdoResponse {
        let (index, sub) = req.address();
        let abort_with = |code| SdoResponse::Abort { index, sub, code };
        match req {
            SdoRequest::Upload { .. } => match self.read_object(index, sub) {
                Ok((v, len)) => SdoResponse::upload_u32(index, sub, v, len),
                Err(code) => abort_with(code),
            },
            SdoRequest::Download { data, len, .. } => {
                let mut b = [0u8; 4];
                b[..usize::from(len)].copy_from_slice(&data[..usize::from(len)]);
                match self.write_object(index, sub, u32::from_le_bytes(b), len) {
                    Ok(()) => SdoResponse::DownloadOk { index, sub },
                    Err(code) => abort_with(code),
                }
            }
        }
    }

    /// (value, byte length) of an object, or an abort code.
    fn read_object(&self, index: u16, sub: u8) -> Result<(u32, u8), u32> {
        let id = u32::from(self.id.raw());
        let array = |n: u8, f: &dyn Fn(usize) -> (u32, u8)| -> Result<(u32, u8), u32> {
            match sub {
                0 => Ok((u32::from(n), 1)),
                s if s <= n => Ok(f(usize::from(s - 1))),
                _ => Err(abort::NO_SUB),
            }
        };
        let only0 = |v: (u32, u8)| if sub == 0 { Ok(v) } else { Err(abort::NO_SUB) };
        let map_obj = |m: &crate::config::can::PdoMap| -> Result<(u32, u8), u32> {
            let e = m.entries();
            match sub {
                0 => Ok((e.len() as u32, 1)),
                s if usize::from(s) <= e.len() => Ok((e[usize::from(s - 1)].to_u32(), 4)),
                s if s <= 8 => Ok((0, 4)),
                _ => Err(abort::NO_SUB),
            }
        };
        let comm = |cob: u32| -> Result<(u32, u8), u32> {
            match sub {
                0 => Ok((2, 1)),
                1 => Ok((cob, 4)),
                2 => Ok((1, 1)),
                _ => Err(abort::NO_SUB),
            }
        };
        match index {
            od::DEVICE_TYPE => only0((DEVICE_TYPE, 4)),
            od::ERROR_REGISTER => only0((u32::from(self.error_register), 1)),
            od::SYNC_COB_ID => only0((0x80, 4)),
            od::CONSUMER_HEARTBEAT => array(1, &|_| (self.consumer, 4)),
            od::PRODUCER_HEARTBEAT => only0((u32::from(self.producer_heartbeat_ms), 2)),
            od::IDENTITY => array(4, &|i| {
                let v = [
                    self.identity.vendor_id,
                    self.identity.product_code,
                    self.identity.revision,
                    self.identity.serial,
                ];
                (v[i], 4)
            }),
            od::ERROR_BEHAVIOUR => array(1, &|_| (u32::from(self.error_behaviour), 1)),
            0x1400 => comm(0x200 + id),
            0x1401 => comm((0x300 + id) | 0x8000_0000),
            0x1600 => map_obj(&self.bus.rpdo[0]),
            0x1601 => map_obj(&self.bus.rpdo[1]),
            0x1800 => comm(0x180 + id),
            0x1801 => comm(0x280 + id),
            0x1802 => comm((0x380 + id) | 0x8000_0000),
            0x1A00 => map_obj(&self.bus.tpdo[0]),
            0x1A01 => map_obj(&self.bus.tpdo[1]),
            0x1A02 => map_obj(&self.bus.tpdo[2]),
            od::ANALOG_INPUT_16 => array(6, &|i| (self.inputs[i] as u16 as u32, 2)),
            od::ANALOG_OUTPUT_16 => array(3, &|i| (self.outputs[i] as u16 as u32, 2)),
            od::ANALOG_OUTPUT_ERROR_MODE => array(3, &|i| (u32::from(self.error_mode[i]), 1)),
            od::ANALOG_OUTPUT_ERROR_VALUE => array(3, &|i| (self.error_value[i] as u32, 4)),
            _ => Err(abort::NO_OBJECT),
        }
    }

    fn write_object(&mut self, index: u16, sub: u8, v: u32, len: u8) -> Result<(), u32> {
        let need = |n: u8| if len == n { Ok(()) } else { Err(abort::LENGTH) };
        let channel = |sub: u8| {
            if (1..=3).contains(&sub) {
                Ok(usize::from(sub - 1))
            } else if sub == 0 {
                Err(abort::READ_ONLY)
            } else {
                Err(abort::NO_SUB)
            }
        };
        match index {
            od::PRODUCER_HEARTBEAT if sub == 0 => {
                need(2)?;
                self.producer_heartbeat_ms = v as u16;
                self.last_heartbeat_us = None;
                Ok(())
            }
            od::CONSUMER_HEARTBEAT if sub == 1 => {
                need(4)?;
                if v >> 23 != 0 {
                    return Err(abort::BAD_VALUE);
                }
                self.consumer = v;
                self.consumer_last_us = None;
                Ok(())
            }
            od::ERROR_BEHAVIOUR if sub == 1 => {
                need(1)?;
                if v > 2 {
                    return Err(abort::BAD_VALUE);
                }
                self.error_behaviour = v as u8;
                Ok(())
            }
            od::ANALOG_OUTPUT_ERROR_MODE => {
                let ch = channel(sub)?;
                need(1)?;
                if v > 1 {
                    return Err(abort::BAD_VALUE);
                }
                self.error_mode[ch] = v as u8;
                Ok(())
            }
            od::ANALOG_OUTPUT_ERROR_VALUE => {
                let ch = channel(sub)?;
                need(4)?;
                self.error_value[ch] = v as i32;
                Ok(())
            }
            od::ANALOG_OUTPUT_16 => {
                let ch = channel(sub)?;
                need(2)?;
                self.outputs[ch] = v as u16 as i16;
                self.apply_outputs();
                Ok(())
            }
            _ => match self.read_object(index, sub) {
                Ok(_) => Err(abort::READ_ONLY),
                Err(code) => Err(code),
            },
        }
    }
}
