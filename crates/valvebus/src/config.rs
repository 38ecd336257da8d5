//! The bus's validated configuration, [`BusConfig`]: interface, bit rate, node ids,
//! timeouts, the nodes' behaviour on communication loss, the PDO mappings and the
//! scaling of counts. The RCS fills it from `[plant.socketcan]` (parsing and its
//! `file:line:col` errors stay with the RCS's configuration); [`BusConfig::budget`]
//! gives the worst-case bus load it is checked against.

use canopen::busload::BusBudget;
pub use valve_node::PdoMap;
pub use valve_node::config::{DEFAULT_RPDO1, DEFAULT_TPDO1, DEFAULT_TPDO2};

/// Most nodes on one bus (one per section of the largest arm).
pub const MAX_NODES: usize = 16;

/// A network interface name (Linux: at most 15 bytes), stored inline so that the bus
/// configuration stays `Copy`.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct InterfaceName {
    bytes: [u8; 15],
    len: u8,
}

impl InterfaceName {
    /// A name of 1..=15 bytes without `/`, whitespace or NUL; `None` otherwise.
    #[must_use]
    pub fn new(s: &str) -> Option<Self> {
        let b = s.as_bytes();
        if b.is_empty()
            || b.len() > 15
            || b.iter()
                .any(|&c| c == b'/' || c == 0 || c.is_ascii_whitespace())
        {
            return None;
        }
        let mut bytes = [0u8; 15];
        bytes[..b.len()].copy_from_slice(b);
        Some(Self {
            bytes,
            len: b.len() as u8,
        })
    }

    /// The name.
    #[must_use]
    pub fn as_str(&self) -> &str {
        // Built from a &str, cut at a char boundary by construction.
        core::str::from_utf8(&self.bytes[..self.len as usize]).unwrap_or("")
    }
}

impl core::fmt::Debug for InterfaceName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl core::fmt::Display for InterfaceName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a node does with its valve outputs when it loses the manager (its heartbeat
/// consumer 1016h times out): 6443h error mode and 6444h error value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommunicationLossAction {
    /// 6443h = 0: keep the last set-point (the arm holds its shape while there is supply).
    Hold,
    /// 6443h = 1, 6444h = 0: vent every valve (the arm relaxes to its rest shape).
    Vent,
}

/// The validated bus configuration (`[plant.socketcan]` of the RCS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusConfig {
    /// CAN interface (`can0`, `vcan0`).
    pub interface: InterfaceName,
    /// Bit rate of the bus (bit/s), for the bus-load check (the interface itself is set
    /// up with `ip link set can0 type can bitrate ...`).
    pub bitrate: u32,
    node_ids: [u8; MAX_NODES],
    node_count: u8,
    /// Node id of the manager (the RCS) in its heartbeat and in the nodes' 1016h.
    pub manager_id: u8,
    /// SYNC (and the RPDOs) on every n-th loop tick.
    pub sync_divisor: u32,
    /// Producer heartbeat time (ms) of the nodes (written to their 1017h) and of the
    /// manager.
    pub heartbeat_ms: u16,
    /// A node without heartbeat for this long is lost (plant fault).
    pub heartbeat_timeout_ms: u32,
    /// A node without a TPDO for this long: its sensors are lost (plant fault).
    pub tpdo_timeout_ms: u32,
    /// A node whose TPDO bytes do not change for this long: frozen sensors (plant fault);
    /// 0 = not checked.
    pub frozen_tpdo_ms: u32,
    /// The nodes' own command timeout: their heartbeat consumer time for the manager
    /// (1016h), after which they apply `on_communication_loss`.
    pub node_command_timeout_ms: u16,
    /// The nodes' action on losing the manager (6443h / 6444h).
    pub on_communication_loss: CommunicationLossAction,
    /// Largest worst-case bus load accepted at start-up (fraction).
    pub max_bus_load: f64,
    /// Start-up (identity check, configuration, start) must finish within this (ms).
    pub startup_timeout_ms: u32,
    /// One SDO request is answered within this (ms), else retried (3 tries).
    pub sdo_timeout_ms: u32,
    /// Expected 1018h sub 1 (vendor id); `None` = any.
    pub vendor_id: Option<u32>,
    /// Expected 1018h sub 2 (product code); `None` = any.
    pub product_code: Option<u32>,
    /// 6411h counts of valve command 1.0 (0.0 = 0 counts).
    pub valve_full_scale: i16,
    /// kPa per count of the pressure inputs.
    pub pressure_kpa_per_count: f64,
    /// Metres per count of the length inputs.
    pub length_m_per_count: f64,
    /// RPDO1..2 mappings (manager → node).
    pub rpdo: [PdoMap; 2],
    /// TPDO1..3 mappings (node → manager).
    pub tpdo: [PdoMap; 3],
}

impl BusConfig {
    /// Node ids, one per section, base first.
    #[must_use]
    pub fn node_ids(&self) -> &[u8] {
        &self.node_ids[..self.node_count as usize]
    }

    /// Sets the id of node `i` (0-based, below the node count); ignored beyond it.
    pub fn set_node_id(&mut self, i: usize, id: u8) {
        if i < usize::from(self.node_count) {
            self.node_ids[i] = id;
        }
    }

    /// The defaults for `sections` sections (at most [`MAX_NODES`]): nodes 1..=sections
    /// on `vcan0`, 1 Mbit/s.
    #[must_use]
    pub fn default_for(sections: usize) -> Self {
        let mut node_ids = [0u8; MAX_NODES];
        let n = sections.min(MAX_NODES);
        for (i, id) in node_ids.iter_mut().enumerate().take(n) {
            *id = i as u8 + 1;
        }
        Self {
            interface: InterfaceName::new("vcan0").unwrap_or(InterfaceName {
                bytes: [0; 15],
                len: 0,
            }),
            bitrate: 1_000_000,
            node_ids,
            node_count: n as u8,
            manager_id: 127,
            sync_divisor: 1,
            heartbeat_ms: 50,
            heartbeat_timeout_ms: 150,
            tpdo_timeout_ms: 20,
            frozen_tpdo_ms: 500,
            node_command_timeout_ms: 150,
            on_communication_loss: CommunicationLossAction::Hold,
            max_bus_load: 0.7,
            startup_timeout_ms: 2000,
            sdo_timeout_ms: 50,
            vendor_id: None,
            product_code: None,
            valve_full_scale: 32767,
            pressure_kpa_per_count: 0.1,
            length_m_per_count: 0.0001,
            rpdo: [PdoMap::from_raw(&DEFAULT_RPDO1), PdoMap::EMPTY],
            tpdo: [
                PdoMap::from_raw(&DEFAULT_TPDO1),
                PdoMap::from_raw(&DEFAULT_TPDO2),
                PdoMap::EMPTY,
            ],
        }
    }

    /// What every node of this bus is built with: the emulator's identity and the
    /// configured mappings.
    #[must_use]
    pub fn node_config(&self) -> valve_node::NodeConfig {
        valve_node::NodeConfig {
            identity: valve_node::Identity::EMULATOR,
            rpdo: self.rpdo,
            tpdo: self.tpdo,
        }
    }

    /// The worst-case budget of this bus at a loop rate of `loop_hz`.
    #[must_use]
    pub fn budget(&self, loop_hz: f64) -> BusBudget {
        let hb_hz = if self.heartbeat_ms == 0 {
            0.0
        } else {
            1000.0 / f64::from(self.heartbeat_ms)
        };
        BusBudget {
            nodes: u32::from(self.node_count),
            sync_hz: loop_hz / f64::from(self.sync_divisor),
            sync_bytes: 0,
            rpdo_bytes: [self.rpdo[0].byte_len(), self.rpdo[1].byte_len(), 0, 0],
            tpdo_bytes: [
                self.tpdo[0].byte_len(),
                self.tpdo[1].byte_len(),
                self.tpdo[2].byte_len(),
                0,
            ],
            node_heartbeat_hz: hb_hz,
            manager_heartbeat_hz: hb_hz,
        }
    }
}
