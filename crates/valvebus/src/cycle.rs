//! What goes out each tick: the manager's heartbeat on the tick nearest its due time,
//! and on SYNC ticks one RPDO per operational node (the valve set-points in 6411h counts)
//! followed by SYNC.

use canopen::pdo;
use canopen::{Message, NmtState, NodeId};

use crate::fault::BusFault;
use crate::manager::Manager;
use crate::slot::Phase;

impl<B: embedded_can::nb::Can> Manager<B> {
    /// Sends this tick's frames: on SYNC ticks one RPDO per operational node (when
    /// `rpdos`) then SYNC; the manager heartbeat when due.
    pub(crate) fn produce(&mut self, valve_commands: &[f64], rpdos: bool) -> Result<(), BusFault> {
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
                return Err(BusFault::BusError);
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
