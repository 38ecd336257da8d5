//! Supervision of the nodes: timeout edges for the counters, and the fault of each
//! node in the order `Manager::fault` reports them (not operational, heartbeat lost,
//! sensor PDO lost, sensor PDOs frozen, an emergency not reset).

use canopen::NmtState;

use crate::fault::BusFault;
use crate::manager::Manager;
use crate::slot::{Phase, Slot};

impl<B: embedded_can::nb::Can> Manager<B> {
    /// Counts timeout edges (for the counters; faults are computed in `fault`).
    pub(crate) fn count_timeouts(&mut self) {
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
    pub(crate) fn all_sensors_seen(&self) -> bool {
        let maps = self.mapped_tpdos();
        self.slots.iter().all(|s| {
            (0..3)
                .filter(|&k| maps[k])
                .all(|k| s.tpdo_last_us[k].is_some())
        })
    }

    pub(crate) fn mapped_tpdos(&self) -> [bool; 3] {
        [0, 1, 2].map(|k| !self.cfg.tpdo[k].entries().is_empty())
    }

    pub(crate) fn slot_fault(&self, s: &Slot) -> Option<BusFault> {
        let now = self.now_us;
        let node = s.id.raw();
        let Phase::Operational { since_us } = s.phase else {
            return Some(BusFault::NodeNotOperational {
                node,
                state: s.state.map_or(0xFF, NmtState::code),
            });
        };
        if now
            > s.last_heartbeat_us.unwrap_or(since_us)
                + u64::from(self.cfg.heartbeat_timeout_ms) * 1000
        {
            return Some(BusFault::NodeSilent { node });
        }
        let maps = self.mapped_tpdos();
        let tp = u64::from(self.cfg.tpdo_timeout_ms) * 1000;
        if (0..3)
            .filter(|&k| maps[k])
            .any(|k| now > s.tpdo_last_us[k].unwrap_or(since_us) + tp)
        {
            return Some(BusFault::NodeSensorTimeout { node });
        }
        if self.cfg.frozen_tpdo_ms > 0 {
            let fz = u64::from(self.cfg.frozen_tpdo_ms) * 1000;
            if (0..3)
                .filter(|&k| maps[k])
                .any(|k| now > s.tpdo_changed_us[k] + fz)
            {
                return Some(BusFault::NodeSensorFrozen { node });
            }
        }
        if let Some(e) = s.emergency {
            return Some(BusFault::NodeEmergency { node, code: e.code });
        }
        None
    }
}
