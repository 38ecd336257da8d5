//! Byte-for-byte test vectors (the same as in `docs/can-protocol.md`): every message
//! parses from its bytes and emits exactly those bytes; plus round trips and a no-panic
//! property over arbitrary frames.

use canopen::pdo::{self, MapEntry};
use canopen::sdo::abort;
use canopen::{
    Emergency, Frame, Message, NmtCommand, NmtState, NodeId, ParseError, SdoRequest, SdoResponse,
};
use proptest::prelude::*;

fn n(raw: u8) -> NodeId {
    NodeId::new(raw).expect("valid node id")
}

/// (COB-ID, data, message): the document's vector table.
fn vectors() -> Vec<(u16, Vec<u8>, Message)> {
    vec![
        (
            0x000,
            vec![0x01, 0x00],
            Message::Nmt {
                command: NmtCommand::Start,
                node: None,
            },
        ),
        (
            0x000,
            vec![0x02, 0x02],
            Message::Nmt {
                command: NmtCommand::Stop,
                node: Some(n(2)),
            },
        ),
        (
            0x000,
            vec![0x80, 0x01],
            Message::Nmt {
                command: NmtCommand::EnterPreOperational,
                node: Some(n(1)),
            },
        ),
        (
            0x000,
            vec![0x81, 0x03],
            Message::Nmt {
                command: NmtCommand::ResetNode,
                node: Some(n(3)),
            },
        ),
        (
            0x000,
            vec![0x82, 0x00],
            Message::Nmt {
                command: NmtCommand::ResetCommunication,
                node: None,
            },
        ),
        (0x080, vec![], Message::Sync { counter: None }),
        (0x080, vec![0x07], Message::Sync { counter: Some(7) }),
        (
            0x701,
            vec![0x00],
            Message::Heartbeat {
                node: n(1),
                state: NmtState::BootUp,
            },
        ),
        (
            0x702,
            vec![0x05],
            Message::Heartbeat {
                node: n(2),
                state: NmtState::Operational,
            },
        ),
        (
            0x77F,
            vec![0x7F],
            Message::Heartbeat {
                node: n(127),
                state: NmtState::PreOperational,
            },
        ),
        (
            0x703,
            vec![0x04],
            Message::Heartbeat {
                node: n(3),
                state: NmtState::Stopped,
            },
        ),
        (
            0x082,
            vec![0x30, 0x81, 0x11, 0x00, 0x00, 0x00, 0x00, 0x00],
            Message::Emcy {
                node: n(2),
                emcy: Emergency {
                    code: 0x8130,
                    register: 0x11,
                    vendor: [0; 5],
                },
            },
        ),
        (
            0x081,
            vec![0x00, 0x23, 0x03, 0x02, 0x00, 0x00, 0x00, 0x00],
            Message::Emcy {
                node: n(1),
                emcy: Emergency {
                    code: 0x2300,
                    register: 0x03,
                    vendor: [2, 0, 0, 0, 0],
                },
            },
        ),
        // RPDO1 of node 1: 6411h sub 1..3 = 0.5, 0.25, 1.0 of full scale (16384, 8192, 32767).
        (
            0x201,
            vec![0x00, 0x40, 0x00, 0x20, 0xFF, 0x7F],
            Message::rpdo(1, n(1), &[0x00, 0x40, 0x00, 0x20, 0xFF, 0x7F]),
        ),
        // TPDO1 of node 2: 6401h sub 1..3 = 225.0, 100.5, 0.0 kPa in 0.1 kPa (2250, 1005, 0).
        (
            0x182,
            vec![0xCA, 0x08, 0xED, 0x03, 0x00, 0x00],
            Message::tpdo(1, n(2), &[0xCA, 0x08, 0xED, 0x03, 0x00, 0x00]),
        ),
        // TPDO2 of node 2: 6401h sub 4..6 = 0.35, 0.3, 0.4 m in 0.1 mm (3500, 3000, 4000).
        (
            0x282,
            vec![0xAC, 0x0D, 0xB8, 0x0B, 0xA0, 0x0F],
            Message::tpdo(2, n(2), &[0xAC, 0x0D, 0xB8, 0x0B, 0xA0, 0x0F]),
        ),
        (
            0x601,
            vec![0x40, 0x18, 0x10, 0x01, 0x00, 0x00, 0x00, 0x00],
            Message::SdoRequest {
                node: n(1),
                req: SdoRequest::Upload {
                    index: 0x1018,
                    sub: 1,
                },
            },
        ),
        (
            0x581,
            vec![0x43, 0x18, 0x10, 0x01, 0x4F, 0x43, 0x54, 0x00],
            Message::SdoResponse {
                node: n(1),
                resp: SdoResponse::upload_u32(0x1018, 1, 0x0054_434F, 4),
            },
        ),
        (
            0x581,
            vec![0x43, 0x00, 0x10, 0x00, 0x91, 0x01, 0x0C, 0x00],
            Message::SdoResponse {
                node: n(1),
                resp: SdoResponse::upload_u32(0x1000, 0, 0x000C_0191, 4),
            },
        ),
        (
            0x601,
            vec![0x2B, 0x17, 0x10, 0x00, 0x32, 0x00, 0x00, 0x00],
            Message::SdoRequest {
                node: n(1),
                req: SdoRequest::download_u32(0x1017, 0, 50, 2),
            },
        ),
        (
            0x601,
            vec![0x23, 0x16, 0x10, 0x01, 0x96, 0x00, 0x7F, 0x00],
            Message::SdoRequest {
                node: n(1),
                req: SdoRequest::download_u32(0x1016, 1, 0x007F_0096, 4),
            },
        ),
        (
            0x601,
            vec![0x2F, 0x43, 0x64, 0x01, 0x01, 0x00, 0x00, 0x00],
            Message::SdoRequest {
                node: n(1),
                req: SdoRequest::download_u32(0x6443, 1, 1, 1),
            },
        ),
        (
            0x581,
            vec![0x60, 0x17, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00],
            Message::SdoResponse {
                node: n(1),
                resp: SdoResponse::DownloadOk {
                    index: 0x1017,
                    sub: 0,
                },
            },
        ),
        (
            0x581,
            vec![0x80, 0x00, 0x20, 0x00, 0x00, 0x00, 0x02, 0x06],
            Message::SdoResponse {
                node: n(1),
                resp: SdoResponse::Abort {
                    index: 0x2000,
                    sub: 0,
                    code: abort::NO_OBJECT,
                },
            },
        ),
        (
            0x581,
            vec![0x4B, 0x17, 0x10, 0x00, 0x32, 0x00, 0x00, 0x00],
            Message::SdoResponse {
                node: n(1),
                resp: SdoResponse::upload_u32(0x1017, 0, 50, 2),
            },
        ),
    ]
}

#[test]
fn every_vector_parses_and_emits_byte_for_byte() {
    for (id, data, msg) in vectors() {
        let f = Frame::new(id, &data).expect("frame");
        assert_eq!(Message::parse(&f), Ok(msg), "parse {id:03X} {data:02X?}");
        let e = msg.emit();
        assert_eq!((e.id(), e.data()), (id, &data[..]), "emit {msg:?}");
    }
}

#[test]
fn default_mapping_vectors() {
    let out = [
        MapEntry::from_u32(0x6411_0110),
        MapEntry::from_u32(0x6411_0210),
        MapEntry::from_u32(0x6411_0310),
    ];
    let (b, len) = pdo::pack(&out, &[16384, 8192, 32767]).expect("pack");
    assert_eq!(&b[..len], &[0x00, 0x40, 0x00, 0x20, 0xFF, 0x7F]);
    let inp = [
        MapEntry::from_u32(0x6401_0410),
        MapEntry::from_u32(0x6401_0510),
        MapEntry::from_u32(0x6401_0610),
    ];
    let mut v = [0u32; 3];
    pdo::unpack(&inp, &[0xAC, 0x0D, 0xB8, 0x0B, 0xA0, 0x0F], &mut v).expect("unpack");
    assert_eq!(v, [3500, 3000, 4000]);
}

#[test]
fn malformed_frames_are_refused() {
    let f = |id, d: &[u8]| Message::parse(&Frame::new(id, d).expect("frame"));
    assert_eq!(f(0x000, &[0x01]), Err(ParseError::Length));
    assert_eq!(f(0x000, &[0x03, 0x01]), Err(ParseError::UnknownCode));
    assert_eq!(f(0x000, &[0x01, 0x80]), Err(ParseError::UnknownCode));
    assert_eq!(f(0x080, &[1, 2]), Err(ParseError::Length));
    assert_eq!(f(0x700, &[0x05]), Err(ParseError::UnknownId));
    assert_eq!(f(0x701, &[0x05, 0x00]), Err(ParseError::Length));
    assert_eq!(f(0x701, &[0x06]), Err(ParseError::UnknownCode));
    assert_eq!(f(0x081, &[0; 7]), Err(ParseError::Length));
    assert_eq!(f(0x601, &[0x40, 0, 0x10]), Err(ParseError::Length));
    assert_eq!(
        f(0x581, &[0x20, 0, 0x10, 0, 0, 0, 0, 0]),
        Err(ParseError::UnknownCode)
    );
    // Function code 0x780 (and 0x000 with a node id) is not in the connection set.
    assert_eq!(f(0x781, &[0x05]), Err(ParseError::UnknownId));
    assert_eq!(f(0x005, &[0x01, 0x00]), Err(ParseError::UnknownId));
}

#[test]
fn emergency_words() {
    let e = Emergency {
        code: 0x8130,
        register: 0x11,
        vendor: [0; 5],
    };
    assert_eq!(e.text(), "life guard error or heartbeat error");
    assert_eq!(
        canopen::abort_code_text(abort::NO_OBJECT),
        "object does not exist in the object dictionary"
    );
}

proptest! {
    #[test]
    fn parse_never_panics_and_reemits_what_it_parsed(id in 0u16..=0x7FF, data in proptest::collection::vec(any::<u8>(), 0..=8)) {
        let f = Frame::new(id, &data).expect("frame");
        if let Ok(m) = Message::parse(&f) {
            let e = m.emit();
            prop_assert_eq!(e.id(), id);
            // Re-parsing what was emitted gives the same message (emit normalises the
            // heartbeat toggle bit and an unsized expedited SDO to its canonical form).
            prop_assert_eq!(Message::parse(&e), Ok(m));
        }
    }

    #[test]
    fn pdo_round_trip(vals in proptest::collection::vec(any::<u16>(), 0..=4)) {
        let map: Vec<MapEntry> = (0..vals.len()).map(|i| MapEntry::new(0x6401, i as u8 + 1, 16)).collect();
        let raw: Vec<u32> = vals.iter().map(|&v| u32::from(v)).collect();
        let (b, len) = pdo::pack(&map, &raw).expect("pack");
        prop_assert_eq!(len, 2 * vals.len());
        let mut back = vec![0u32; vals.len()];
        pdo::unpack(&map, &b[..len], &mut back).expect("unpack");
        prop_assert_eq!(back, raw);
    }
}
