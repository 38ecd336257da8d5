//! Start-up and recovery of the nodes: [`Manager::start_up`] (blocking, before the loop
//! runs) and the per-tick service that moves each node's SDO script on by at most one
//! request, checks each answer, sends NMT start and retries what timed out.

use canopen::od;
use canopen::sdo::SdoResponse;
use canopen::{Message, NmtCommand};

use crate::fault::{BusFault, StartupError};
use crate::manager::Manager;
use crate::sdo_script::Step;
use crate::slot::Phase;

/// Tries of one SDO request.
const SDO_TRIES: u8 = 3;
/// Time (ms) an NMT start waits for an operational heartbeat before it is sent again.
const START_RETRY_MS: u64 = 200;

impl<B: embedded_can::nb::Can> Manager<B> {
    /// Start-up, blocking (before the loop runs): puts every node in pre-operational,
    /// runs the SDO script (identity, 6443h/6444h, 1017h, 1016h) on each, starts them
    /// and waits until every node is operational with fresh sensor PDOs, producing the
    /// manager heartbeat and SYNC every period meanwhile. `next_period` waits for the
    /// next period (the RCS sleeps on its clock) and returns the seconds since the last
    /// return (or since the call). A node that does not
    /// answer is asked again (it may still be booting) until `startup_timeout_ms`; an
    /// identity mismatch or an SDO abort fails at once. Errors say which node and why.
    pub fn start_up(&mut self, mut next_period: impl FnMut() -> f64) -> Result<(), StartupError> {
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
        let mut last_sdo_timeout = None;
        loop {
            let dt = next_period();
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
                let fault = self.fault().unwrap_or(BusFault::Communication);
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

    pub(crate) fn on_sdo(&mut self, i: usize, resp: SdoResponse) {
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
    pub(crate) fn service(&mut self) {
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
}
