//! What comes in: every frame drained from the bus at the start of a tick (at most
//! [`MAX_DRAIN`]), each parsed and handed to its node's slot (heartbeat, TPDO, EMCY, SDO
//! response); bus errors as the bus's classifier tells them; and `send`, the one way
//! out, which counts what the bus refuses.

use canopen::pdo;
use canopen::{Frame, Message, NmtState, NodeId};
use embedded_can::{Frame as _, Id, StandardId};

use crate::fault::{BusEvent, BusFault};
use crate::manager::Manager;
use crate::slot::Phase;

/// Largest number of frames drained in one tick (a babbling bus cannot stall the loop).
pub(crate) const MAX_DRAIN: usize = 4096;

impl<B: embedded_can::nb::Can> Manager<B> {
    pub(crate) fn send(&mut self, m: Message) -> Result<(), BusFault> {
        let f = m.emit();
        let Some(id) = StandardId::new(f.id()) else {
            return Err(BusFault::BusError);
        };
        let Some(frame) = B::Frame::new(id, f.data()) else {
            return Err(BusFault::BusError);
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
                Err(BusFault::TxQueueFull)
            }
            Err(nb::Error::WouldBlock) => {
                self.counters.tx_full += 1;
                Err(BusFault::TxQueueFull)
            }
            Err(nb::Error::Other(e)) => Err(self.on_bus_error(&e).unwrap_or(BusFault::BusError)),
        }
    }

    fn on_bus_error(&mut self, e: &B::Error) -> Option<BusFault> {
        self.counters.errors += 1;
        match (self.classify)(e) {
            BusEvent::BusOff => {
                self.counters.bus_off += 1;
                self.bus_fault = Some(BusFault::BusOff);
                Some(BusFault::BusOff)
            }
            BusEvent::ErrorPassive => {
                self.counters.error_passive += 1;
                if self.bus_fault.is_none() {
                    self.bus_fault = Some(BusFault::BusErrorPassive);
                }
                Some(BusFault::BusErrorPassive)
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
                Some(BusFault::TxQueueFull)
            }
            BusEvent::Other => None,
        }
    }

    pub(crate) fn drain(&mut self) {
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
}
