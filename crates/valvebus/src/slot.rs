//! The manager's view of each node (`Slot`: where it is in its life, its newest
//! readings, its timeouts) and the counters the manager keeps per node and for the bus.

use canopen::emcy::Emergency;
use canopen::{NmtState, NodeId};

use crate::fault::StartupError;

/// Where a node is in its life as seen by the manager.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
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
pub(crate) struct Slot {
    pub(crate) id: NodeId,
    pub(crate) phase: Phase,
    pub(crate) state: Option<NmtState>,
    pub(crate) last_heartbeat_us: Option<u64>,
    pub(crate) tpdo_last_us: [Option<u64>; 3],
    pub(crate) tpdo_bytes: [[u8; 8]; 3],
    pub(crate) tpdo_changed_us: [u64; 3],
    pub(crate) pressure_kpa: [f64; 3],
    pub(crate) length_m: [f64; 3],
    pub(crate) emergency: Option<Emergency>,
    pub(crate) heartbeat_lost: bool,
    pub(crate) tpdo_lost: bool,
    pub(crate) counters: NodeCounters,
}

impl Slot {
    pub(crate) fn new(id: NodeId) -> Self {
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

    /// Back to the first step of the SDO script, its readings forgotten.
    pub(crate) fn restart_script(&mut self) {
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
