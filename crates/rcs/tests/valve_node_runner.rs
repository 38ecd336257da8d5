//! The `valve-node` program's I/O loop body ([`NodeRunner`]) on a fake bus with a fake
//! clock (issue 18 item 4): every frame is stamped when it is read, so the node's
//! heartbeat-consumer timeout runs from the heartbeat's read time even after a long drain;
//! a flood of SDO requests is answered in full, in order, and what a full transmit queue
//! drops is counted, never lost silently.

use std::cell::Cell;
use std::collections::VecDeque;

use canopen::sdo::SdoRequest;
use canopen::{Frame, Message, NmtState, NodeId, SdoResponse};
use rcs::config::can::SocketCanConfig;
use rcs::config::{PlantConfig, RcsConfig};
use rcs::plant::can::{EmulatedValves, emulated_node};
use valvebus::HostedNode;
use valvebus::runner::NodeRunner;
use valvebus::sim::{SimError, SimFrame};

/// A bus whose receive side is a queue the test fills and whose transmit side takes
/// `room` frames before it says `WouldBlock`.
#[derive(Debug, Default)]
struct FakeBus {
    rx: VecDeque<Frame>,
    tx: Vec<Frame>,
    room: usize,
}

impl embedded_can::nb::Can for FakeBus {
    type Frame = SimFrame;
    type Error = SimError;
    fn transmit(&mut self, f: &SimFrame) -> nb::Result<Option<SimFrame>, SimError> {
        if self.room == 0 {
            return Err(nb::Error::WouldBlock);
        }
        self.room -= 1;
        self.tx.push(f.0);
        Ok(None)
    }
    fn receive(&mut self) -> nb::Result<SimFrame, SimError> {
        self.rx
            .pop_front()
            .map(SimFrame)
            .ok_or(nb::Error::WouldBlock)
    }
}

fn node(id: u8) -> HostedNode<EmulatedValves> {
    let cfg = RcsConfig::builtin().expect("valid");
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated")
    };
    let bus = SocketCanConfig::default_for(cfg.arm.section_count(), e);
    emulated_node(
        NodeId::new(id).expect("id"),
        &cfg.arm,
        0,
        bus.node_model,
        &bus.bus,
    )
}

fn id(n: u8) -> NodeId {
    NodeId::new(n).expect("id")
}

#[test]
fn frames_are_stamped_when_read_so_the_command_timeout_runs_from_the_heartbeat() {
    let mut r = NodeRunner::new(vec![node(1)], 0, 1000, 8192);
    let mut bus = FakeBus {
        room: usize::MAX,
        ..FakeBus::default()
    };
    // The clock moves 10 µs on every read of it (each frame read costs time).
    let t = Cell::new(0u64);
    let mut clock = || {
        t.set(t.get() + 10);
        t.get()
    };
    r.step_if_due(1000); // boot-up → pre-operational
    bus.rx.push_back(
        Message::SdoRequest {
            node: id(1),
            req: SdoRequest::download_u32(0x1016, 1, 0x007F_0096, 4),
        }
        .emit(),
    );
    r.receive(&mut bus, &mut clock, usize::MAX);
    // A burst of 2000 frames for others (20 ms of reading), then the manager heartbeat.
    for _ in 0..2000 {
        bus.rx.push_back(
            Message::Heartbeat {
                node: id(9),
                state: NmtState::Operational,
            }
            .emit(),
        );
    }
    bus.rx.push_back(
        Message::Heartbeat {
            node: id(127),
            state: NmtState::Operational,
        }
        .emit(),
    );
    let wake_us = t.get();
    r.receive(&mut bus, &mut clock, usize::MAX);
    let heartbeat_read_us = t.get();
    assert!(heartbeat_read_us >= wake_us + 20_000);
    // Step on (1 ms) until the node's EMCY 8130h (heartbeat consumer timeout).
    let mut emcy_at = None;
    let mut now = heartbeat_read_us;
    while emcy_at.is_none() && now < heartbeat_read_us + 1_000_000 {
        now += 1000;
        t.set(now);
        r.step_if_due(now);
        r.collect(|_, f| {
            if let Ok(Message::Emcy { emcy, .. }) = Message::parse(f)
                && emcy.code == 0x8130
            {
                emcy_at = Some(now);
            }
        });
    }
    let at = emcy_at.expect("EMCY 8130h");
    let after_ms = (at - heartbeat_read_us) as f64 * 1e-3;
    // 150 ms after the heartbeat was read (plus at most one 1 ms step); stamped at the
    // wake instead it would fire 130 ms after it.
    assert!((150.0..=151.0).contains(&after_ms), "{after_ms} ms");
}

/// Floods node 1 with `n` SDO uploads of 6401h:1 at once; runs the loop (1 ms per wake,
/// `room` frames of transmit room per wake) until everything is read and sent.
fn flood(n: usize, room: usize, max_pending: usize) -> (usize, valvebus::runner::RunnerCounters) {
    let mut r = NodeRunner::new(vec![node(1), node(2), node(3)], 0, 1000, max_pending);
    let mut bus = FakeBus::default();
    let t = Cell::new(0u64);
    let mut clock = || t.get();
    t.set(1000);
    r.step_if_due(1000);
    r.collect(|_, _| {});
    bus.room = usize::MAX;
    r.flush(&mut bus, |_| false);
    bus.tx.clear();
    for _ in 0..n {
        bus.rx.push_back(
            Message::SdoRequest {
                node: id(1),
                req: SdoRequest::Upload {
                    index: 0x6401,
                    sub: 1,
                },
            }
            .emit(),
        );
    }
    let mut wakes = 0;
    while !bus.rx.is_empty() || r.pending() > 0 {
        wakes += 1;
        assert!(wakes < 100_000, "the runner does not keep up");
        t.set(t.get() + 1000);
        r.receive(&mut bus, &mut clock, 512);
        r.step_if_due(t.get());
        r.collect(|_, _| {});
        bus.room = room;
        r.flush(&mut bus, |_| false);
    }
    let answers: Vec<SdoResponse> = bus
        .tx
        .iter()
        .filter_map(|f| match Message::parse(f) {
            Ok(Message::SdoResponse { node, resp }) if node == id(1) => Some(resp),
            _ => None,
        })
        .collect();
    assert!(
        answers.iter().all(|a| matches!(
            a,
            SdoResponse::Upload {
                index: 0x6401,
                sub: 1,
                ..
            }
        )),
        "every answer is the upload asked for"
    );
    (answers.len(), r.counters())
}

#[test]
fn a_flood_of_sdo_requests_is_answered_in_full() {
    // 5000 requests at once, the bus taking 200 frames a millisecond: every one answered.
    let (answered, c) = flood(5000, 200, 8192);
    assert_eq!(answered, 5000, "{c:?}");
    assert_eq!(c.tx_dropped, 0);
    assert_eq!(c.rx_frames, 5000);
    assert!(
        c.steps > 10,
        "the physics kept stepping during the flood: {c:?}"
    );
}

#[test]
fn what_a_full_transmit_queue_drops_is_counted() {
    // A queue of 1000 frames and a slow bus: answers beyond it are dropped, and counted.
    let (answered, c) = flood(5000, 20, 1000);
    assert!(c.tx_dropped > 0, "{c:?}");
    // Every request is either answered or its answer counted as dropped (the dropped
    // may also include the nodes' own heartbeats and TPDOs, none here: pre-operational,
    // no producer heartbeat).
    assert_eq!(answered as u64 + c.tx_dropped, 5000, "{c:?}");
    assert!(c.max_pending <= 1000);
}
