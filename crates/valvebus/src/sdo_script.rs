//! The SDO script the manager runs on every node at start-up and after a reboot: check
//! the profile (1000h) and the identity (1018h), write the outputs' behaviour on
//! communication loss (6443h/6444h), the producer heartbeat (1017h) and the heartbeat
//! consumer (1016h), in that order (`docs/can-protocol.md`).

use canopen::od;
use canopen::sdo::SdoRequest;

use crate::config::{BusConfig, CommunicationLossAction};

/// One step of the script.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Step {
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
    /// The request of the step.
    pub(crate) fn request(&self) -> SdoRequest {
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

/// The script for `cfg`.
pub(crate) fn script(cfg: &BusConfig) -> Vec<Step> {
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
