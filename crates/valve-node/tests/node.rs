//! The valve node against a mock I/O and mock time: NMT, SYNC-driven PDOs, the heartbeat
//! consumer's safe output, the SDO server's rules, the `embedded-can` poll, and properties
//! over arbitrary frames.

use canopen::sdo::{SdoRequest, SdoResponse, abort};
use canopen::{Frame, Message, NmtCommand, NmtState, NodeId, od};
use proptest::prelude::*;
use valve_node::{AnalogIo, DEVICE_TYPE, INPUTS, NodeConfig, NodeFaults, OUTPUTS, ValveNode};

/// Outputs as written, inputs as set by the test.
#[derive(Debug, Default)]
struct MockIo {
    written: [Option<i16>; OUTPUTS],
    writes: usize,
    inputs: [i16; INPUTS],
}

impl AnalogIo for MockIo {
    fn write_output(&mut self, channel: usize, raw: i16) {
        self.written[channel] = Some(raw);
        self.writes += 1;
    }
    fn read_inputs(&mut self) -> Option<[i16; INPUTS]> {
        Some(self.inputs)
    }
}

const ME: u8 = 5;
const MANAGER: u8 = 127;

fn id(n: u8) -> NodeId {
    NodeId::new(n).expect("id")
}

fn node() -> ValveNode<MockIo> {
    ValveNode::new(
        id(ME),
        NodeConfig::default(),
        MockIo::default(),
        [100, 200, 300],
    )
}

/// Sends `m` to the node at `now_us`; what it answered.
fn send(n: &mut ValveNode<MockIo>, now_us: u64, m: Message) -> Vec<Message> {
    let mut out = Vec::new();
    n.receive(now_us, &m.emit(), &mut |f: Frame| out.push(f));
    out.iter()
        .map(|f| Message::parse(f).expect("parses"))
        .collect()
}

fn tick(n: &mut ValveNode<MockIo>, now_us: u64) -> Vec<Message> {
    let mut out = Vec::new();
    n.tick(now_us, &mut |f: Frame| out.push(f));
    out.iter()
        .map(|f| Message::parse(f).expect("parses"))
        .collect()
}

fn sdo(n: &mut ValveNode<MockIo>, req: SdoRequest) -> SdoResponse {
    match send(n, 0, Message::SdoRequest { node: id(ME), req }).as_slice() {
        [Message::SdoResponse { resp, .. }] => *resp,
        other => panic!("{other:?}"),
    }
}

fn operational() -> ValveNode<MockIo> {
    let mut n = node();
    tick(&mut n, 0);
    send(
        &mut n,
        0,
        Message::Nmt {
            command: NmtCommand::Start,
            node: Some(id(ME)),
        },
    );
    assert_eq!(n.state(), NmtState::Operational);
    n
}

#[test]
fn boots_pre_operational_and_starts_on_nmt() {
    let mut n = node();
    assert_eq!(n.state(), NmtState::BootUp);
    let out = tick(&mut n, 0);
    assert_eq!(
        out,
        vec![Message::Heartbeat {
            node: id(ME),
            state: NmtState::BootUp
        }]
    );
    assert_eq!(n.state(), NmtState::PreOperational);
    // A start for another node does nothing; one for all nodes starts it.
    send(
        &mut n,
        0,
        Message::Nmt {
            command: NmtCommand::Start,
            node: Some(id(ME + 1)),
        },
    );
    assert_eq!(n.state(), NmtState::PreOperational);
    send(
        &mut n,
        0,
        Message::Nmt {
            command: NmtCommand::Start,
            node: None,
        },
    );
    assert_eq!(n.state(), NmtState::Operational);
}

#[test]
fn rpdo_takes_effect_on_sync_and_sync_answers_with_the_inputs() {
    let mut n = operational();
    n.io_mut().inputs = [1, 2, 3, -4, 5, 6];
    let rpdo = Message::rpdo(1, id(ME), &[0x10, 0x00, 0x20, 0x00, 0x30, 0x00]);
    assert!(send(&mut n, 0, rpdo).is_empty());
    assert_eq!(n.outputs(), [100, 200, 300], "not before SYNC");
    let out = send(&mut n, 0, Message::Sync { counter: None });
    assert_eq!(n.outputs(), [0x10, 0x20, 0x30]);
    assert_eq!(n.io().written, [Some(0x10), Some(0x20), Some(0x30)]);
    assert_eq!(
        out,
        vec![
            Message::tpdo(1, id(ME), &[1, 0, 2, 0, 3, 0]),
            Message::tpdo(2, id(ME), &[0xFC, 0xFF, 5, 0, 6, 0]),
        ]
    );
    // Pre-operational: no PDOs either way.
    send(
        &mut n,
        0,
        Message::Nmt {
            command: NmtCommand::EnterPreOperational,
            node: Some(id(ME)),
        },
    );
    assert!(send(&mut n, 0, Message::Sync { counter: None }).is_empty());
}

#[test]
fn losing_the_manager_applies_the_error_values_and_leaves_operational() {
    let mut n = operational();
    // Channel 2 vents (6443h = 1, 6444h = 0), channels 1 and 3 hold.
    let w = |index, sub, value, len| SdoRequest::download_u32(index, sub, value, len);
    assert!(matches!(
        sdo(&mut n, w(od::ANALOG_OUTPUT_ERROR_MODE, 2, 1, 1)),
        SdoResponse::DownloadOk { .. }
    ));
    assert!(matches!(
        sdo(&mut n, w(od::ANALOG_OUTPUT_ERROR_VALUE, 2, 0, 4)),
        SdoResponse::DownloadOk { .. }
    ));
    let consumer = u32::from(MANAGER) << 16 | 100;
    assert!(matches!(
        sdo(&mut n, w(od::CONSUMER_HEARTBEAT, 1, consumer, 4)),
        SdoResponse::DownloadOk { .. }
    ));
    // Not armed until the manager's first heartbeat.
    assert!(tick(&mut n, 1_000_000).is_empty());
    let hb = Message::Heartbeat {
        node: id(MANAGER),
        state: NmtState::Operational,
    };
    send(&mut n, 1_000_000, hb);
    assert!(
        tick(&mut n, 1_100_000).is_empty(),
        "exactly the timeout: not yet"
    );
    let out = tick(&mut n, 1_100_001);
    assert!(
        matches!(out.as_slice(), [Message::Emcy { emcy, .. }] if emcy.code == 0x8130),
        "{out:?}"
    );
    assert_eq!(n.outputs(), [100, 0, 300]);
    assert_eq!(n.state(), NmtState::PreOperational);
    // The manager is back: the emergency is reset.
    let out = send(&mut n, 1_200_000, hb);
    assert!(matches!(out.as_slice(), [Message::Emcy { emcy, .. }] if emcy.is_reset()));
}

#[test]
fn sdo_server_rules() {
    let mut n = node();
    tick(&mut n, 0);
    assert_eq!(
        sdo(
            &mut n,
            SdoRequest::Upload {
                index: od::DEVICE_TYPE,
                sub: 0
            }
        )
        .value_u32(),
        Some(DEVICE_TYPE)
    );
    let abort_code = |r| match r {
        SdoResponse::Abort { code, .. } => code,
        other => panic!("{other:?}"),
    };
    let up = |index, sub| SdoRequest::Upload { index, sub };
    assert_eq!(abort_code(sdo(&mut n, up(0x2000, 0))), abort::NO_OBJECT);
    assert_eq!(abort_code(sdo(&mut n, up(od::IDENTITY, 5))), abort::NO_SUB);
    assert_eq!(
        abort_code(sdo(
            &mut n,
            SdoRequest::download_u32(od::DEVICE_TYPE, 0, 1, 4)
        )),
        abort::READ_ONLY
    );
    assert_eq!(
        abort_code(sdo(
            &mut n,
            SdoRequest::download_u32(od::PRODUCER_HEARTBEAT, 0, 1, 4)
        )),
        abort::LENGTH
    );
    assert_eq!(
        abort_code(sdo(
            &mut n,
            SdoRequest::download_u32(od::ERROR_BEHAVIOUR, 1, 3, 1)
        )),
        abort::BAD_VALUE
    );
    // Stopped: SDO is not served.
    send(
        &mut n,
        0,
        Message::Nmt {
            command: NmtCommand::Stop,
            node: Some(id(ME)),
        },
    );
    assert!(
        send(
            &mut n,
            0,
            Message::SdoRequest {
                node: id(ME),
                req: up(od::DEVICE_TYPE, 0)
            }
        )
        .is_empty()
    );
}

#[test]
fn a_stuck_valve_keeps_its_output_and_reports_it() {
    let mut n = operational();
    let mut out = Vec::new();
    let stuck = NodeFaults {
        stuck_valve: Some(1),
        ..NodeFaults::default()
    };
    n.set_faults(stuck, &mut |f| {
        out.push(Message::parse(&f).expect("parses"))
    });
    assert!(
        matches!(out.as_slice(), [Message::Emcy { emcy, .. }] if emcy.code == 0x2300 && emcy.vendor[0] == 2)
    );
    n.io_mut().written = [None; OUTPUTS];
    send(&mut n, 0, Message::rpdo(1, id(ME), &[1, 0, 2, 0, 3, 0]));
    send(&mut n, 0, Message::Sync { counter: None });
    assert_eq!(n.io().written, [Some(1), None, Some(3)]);
}

/// A bus for `poll`: frames in from a list, out into a list with `room` mailboxes.
#[derive(Debug, Default)]
struct Mailboxes {
    rx: Vec<Frame>,
    tx: Vec<Frame>,
    room: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Bits(Frame);

impl embedded_can::Frame for Bits {
    fn new(id: impl Into<embedded_can::Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            embedded_can::Id::Standard(s) => Frame::new(s.as_raw(), data).map(Self),
            embedded_can::Id::Extended(_) => None,
        }
    }
    fn new_remote(_: impl Into<embedded_can::Id>, _: usize) -> Option<Self> {
        None
    }
    fn is_extended(&self) -> bool {
        false
    }
    fn is_remote_frame(&self) -> bool {
        false
    }
    fn id(&self) -> embedded_can::Id {
        embedded_can::Id::Standard(embedded_can::StandardId::new(self.0.id()).expect("11-bit"))
    }
    fn dlc(&self) -> usize {
        self.0.len()
    }
    fn data(&self) -> &[u8] {
        self.0.data()
    }
}

#[derive(Debug)]
struct Never;
impl embedded_can::Error for Never {
    fn kind(&self) -> embedded_can::ErrorKind {
        embedded_can::ErrorKind::Other
    }
}

impl embedded_can::nb::Can for Mailboxes {
    type Frame = Bits;
    type Error = Never;
    fn transmit(&mut self, f: &Bits) -> nb::Result<Option<Bits>, Never> {
        if self.tx.len() >= self.room {
            return Err(nb::Error::WouldBlock);
        }
        self.tx.push(f.0);
        Ok(None)
    }
    fn receive(&mut self) -> nb::Result<Bits, Never> {
        if self.rx.is_empty() {
            Err(nb::Error::WouldBlock)
        } else {
            Ok(Bits(self.rx.remove(0)))
        }
    }
}

#[test]
fn poll_answers_over_embedded_can_and_counts_what_does_not_fit() {
    let mut n = node();
    let up = |sub| {
        Message::SdoRequest {
            node: id(ME),
            req: SdoRequest::Upload {
                index: od::IDENTITY,
                sub,
            },
        }
        .emit()
    };
    let mut can = Mailboxes {
        rx: vec![up(1), up(2), up(3)],
        room: 3,
        ..Mailboxes::default()
    };
    let c = n.poll(&mut can, 0, 16);
    // The boot-up message goes out on the first poll (after the frames read): three SDO
    // answers fill the mailboxes, the boot-up is dropped and counted.
    assert_eq!((c.rx_frames, c.tx_frames, c.tx_dropped), (3, 3, 1), "{c:?}");
    assert!(can.tx.iter().all(|f| f.id() == 0x580 + u16::from(ME)));
}

proptest! {
    /// No frame, in any order, makes the node panic, and everything it sends parses.
    #[test]
    fn arbitrary_frames_never_panic(frames in prop::collection::vec(
        (0u16..=0x7FF, prop::collection::vec(any::<u8>(), 0..=8), 0u64..1_000_000), 0..64)) {
        let mut n = node();
        let mut now = 0;
        for (cob, data, dt) in frames {
            now += dt;
            let f = Frame::new(cob, &data).expect("frame");
            let mut sent = Vec::new();
            n.receive(now, &f, &mut |f| sent.push(f));
            n.tick(now, &mut |f| sent.push(f));
            for s in sent {
                prop_assert!(Message::parse(&s).is_ok());
            }
        }
    }

    /// An output written by SDO reads back as written, and drives the I/O.
    #[test]
    fn sdo_output_round_trip(sub in 1u8..=3, v in any::<i16>()) {
        let mut n = node();
        tick(&mut n, 0);
        let w = SdoRequest::download_u32(od::ANALOG_OUTPUT_16, sub, u32::from(v as u16), 2);
        prop_assert!(matches!(sdo(&mut n, w), SdoResponse::DownloadOk { .. }), "download");
        let r = sdo(&mut n, SdoRequest::Upload { index: od::ANALOG_OUTPUT_16, sub });
        prop_assert_eq!(r.value_u32(), Some(u32::from(v as u16)));
        prop_assert_eq!(n.io().written[usize::from(sub - 1)], Some(v));
    }
}
