//! Codec properties: round trips, every truncation and bit flip rejected, no panic on any
//! input, field-range rejections with distinct reasons.

mod common;

use common::*;
use link::wire::{self, COMMAND_LEN, HELLO_LEN, WELCOME_LEN};
use link::{
    Authenticator, Command, DiscTelemetry, EmitError, Hello, Key, MAX_DATAGRAM_LEN, RejectReason,
    SessionId, Telemetry, Welcome,
};
use proptest::prelude::*;

fn auth() -> Authenticator {
    Authenticator::new(&vector_key())
}

/// Every parser, for "reject everything" properties.
fn parse_all(d: &[u8], a: &Authenticator) -> [Result<(), RejectReason>; 4] {
    [
        Hello::parse(d, a).map(drop),
        Welcome::parse(d, a).map(drop),
        Command::parse(d, a).map(drop),
        Telemetry::parse(d, a).map(drop),
    ]
}

/// Every truncation and every single-bit flip of `d` is rejected by every parser.
fn assert_all_damage_rejected(d: &[u8]) -> Result<(), TestCaseError> {
    let a = auth();
    for len in 0..d.len() {
        for r in parse_all(&d[..len], &a) {
            prop_assert!(r.is_err(), "truncation to {} accepted", len);
        }
    }
    let mut copy = d.to_vec();
    for bit in 0..d.len() * 8 {
        copy[bit / 8] ^= 1 << (bit % 8);
        for r in parse_all(&copy, &a) {
            prop_assert!(r.is_err(), "flip of bit {} accepted", bit);
        }
        copy[bit / 8] ^= 1 << (bit % 8);
    }
    // And one trailing byte too many: the parser for its own type says BadLength.
    copy.push(0);
    let results = parse_all(&copy, &a);
    for r in results {
        prop_assert!(r.is_err());
    }
    prop_assert!(results.contains(&Err(RejectReason::BadLength)));
    Ok(())
}

proptest! {
    #[test]
    fn command_round_trips(cmd in command()) {
        let a = auth();
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = cmd.emit(&a, &mut buf).expect("valid command emits");
        prop_assert_eq!(n, COMMAND_LEN);
        prop_assert_eq!(Command::parse(&buf[..n], &a), Ok(cmd));
    }

    #[test]
    fn hello_and_welcome_round_trip(nonce in any::<[u8; 16]>(), t in any::<u64>(),
                                    session in any::<[u8; 16]>(), n in 1u8..=16) {
        let a = auth();
        let mut buf = [0u8; 64];
        let hello = Hello { client_nonce: nonce, client_time_us: t };
        let len = hello.emit(&a, &mut buf).expect("emit");
        prop_assert_eq!(len, HELLO_LEN);
        prop_assert_eq!(Hello::parse(&buf[..len], &a), Ok(hello));
        let welcome = Welcome { client_nonce: nonce, session: SessionId(session), section_count: n };
        let len = welcome.emit(&a, &mut buf).expect("emit");
        prop_assert_eq!(len, WELCOME_LEN);
        prop_assert_eq!(Welcome::parse(&buf[..len], &a), Ok(welcome));
    }

    #[test]
    fn telemetry_round_trips(t in telemetry_with(finite_f32())) {
        let a = auth();
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = t.emit(&a, &mut buf).expect("emit");
        prop_assert_eq!(n, wire::telemetry_len(usize::from(t.section_count), usize::from(t.disc_count)));
        prop_assert_eq!(Telemetry::parse(&buf[..n], &a), Ok(t));
    }

    /// Any float bit pattern (NaN payloads included) survives byte-exactly.
    #[test]
    fn telemetry_floats_are_carried_bit_exactly(t in telemetry_with(any::<u32>().prop_map(f32::from_bits))) {
        let a = auth();
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = t.emit(&a, &mut buf).expect("emit");
        let back = Telemetry::parse(&buf[..n], &a).expect("parse");
        let mut again = [0u8; MAX_DATAGRAM_LEN];
        let m = back.emit(&a, &mut again).expect("re-emit");
        prop_assert_eq!(&buf[..n], &again[..m]);
    }

    #[test]
    fn emit_into_short_buffer_fails_cleanly(t in telemetry_with(finite_f32()), cut in 0usize..MAX_DATAGRAM_LEN) {
        let a = auth();
        let need = t.wire_len();
        let mut buf = vec![0u8; cut.min(need - 1)];
        prop_assert_eq!(t.emit(&a, &mut buf), Err(EmitError::BufferTooSmall { needed: need }));
    }

    #[test]
    fn arbitrary_bytes_never_panic_and_never_parse(bytes in prop::collection::vec(any::<u8>(), 0..1200)) {
        let a = auth();
        for r in parse_all(&bytes, &a) {
            prop_assert!(r.is_err());
        }
        let _ = wire::check_header(&bytes);
    }

    /// Arbitrary bytes behind a valid header reach the length and tag checks.
    #[test]
    fn arbitrary_bodies_behind_valid_headers_are_rejected(ty in 0u8..=6, body in prop::collection::vec(any::<u8>(), 0..1200)) {
        let a = auth();
        let mut d = b"OCTL".to_vec();
        d.push(wire::VERSION);
        d.push(ty);
        d.extend_from_slice(&body);
        for r in parse_all(&d, &a) {
            prop_assert!(r.is_err());
        }
    }

    #[test]
    fn every_truncation_and_bit_flip_of_a_command_is_rejected(cmd in command()) {
        let mut buf = [0u8; COMMAND_LEN];
        cmd.emit(&auth(), &mut buf).expect("emit");
        assert_all_damage_rejected(&buf)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn every_truncation_and_bit_flip_of_telemetry_is_rejected(t in telemetry_with(finite_f32())) {
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let n = t.emit(&auth(), &mut buf).expect("emit");
        assert_all_damage_rejected(&buf[..n])?;
    }

    #[test]
    fn every_truncation_and_bit_flip_of_handshakes_is_rejected(nonce in any::<[u8; 16]>(), session in any::<[u8; 16]>()) {
        let a = auth();
        let mut buf = [0u8; 64];
        let n = Hello { client_nonce: nonce, client_time_us: 5 }.emit(&a, &mut buf).expect("emit");
        assert_all_damage_rejected(&buf[..n])?;
        let n = Welcome { client_nonce: nonce, session: SessionId(session), section_count: 4 }
            .emit(&a, &mut buf).expect("emit");
        assert_all_damage_rejected(&buf[..n])?;
    }

    #[test]
    fn another_key_is_rejected_with_bad_tag(cmd in command(), other in any::<[u8; 32]>()) {
        prop_assume!(other != *vector_key().as_bytes());
        let mut buf = [0u8; COMMAND_LEN];
        cmd.emit(&auth(), &mut buf).expect("emit");
        let wrong = Authenticator::new(&Key::from_bytes(other));
        prop_assert_eq!(Command::parse(&buf, &wrong), Err(RejectReason::BadTag));
    }
}

/// Sign a datagram whose fields were patched after emission (an authentic sender with a
/// bug), so the field checks behind the tag are exercised.
fn resign(mut d: Vec<u8>) -> Vec<u8> {
    let a = auth();
    let split = d.len() - wire::TAG_LEN;
    let tag = a.tag(&d[..split]);
    d[split..].copy_from_slice(&tag);
    d
}

fn signed_command(patch: impl FnOnce(&mut [u8])) -> Vec<u8> {
    let mut buf = vec![0u8; COMMAND_LEN];
    idle_command().emit(&auth(), &mut buf).expect("emit");
    patch(&mut buf);
    resign(buf)
}

#[test]
fn authentic_but_invalid_fields_get_their_own_reasons() {
    let a = auth();
    let f32_at =
        |off: usize, v: f32| move |d: &mut [u8]| d[off..off + 4].copy_from_slice(&v.to_le_bytes());
    let u32_at =
        |off: usize, v: u32| move |d: &mut [u8]| d[off..off + 4].copy_from_slice(&v.to_le_bytes());
    let cases: Vec<(Vec<u8>, RejectReason)> = vec![
        (signed_command(|d| d[38] = 5), RejectReason::UnknownMode),
        (
            signed_command(|d| d[39] = 0b1_0000),
            RejectReason::ReservedBits,
        ),
        (signed_command(|d| d[40] = 16), RejectReason::OutOfRange),
        (signed_command(f32_at(41, 1.0001)), RejectReason::OutOfRange),
        (signed_command(f32_at(45, -1.5)), RejectReason::OutOfRange),
        (
            signed_command(f32_at(41, f32::NAN)),
            RejectReason::NonFinite,
        ),
        (
            signed_command(f32_at(45, f32::INFINITY)),
            RejectReason::NonFinite,
        ),
        (
            signed_command(u32_at(49, 1 << 16)),
            RejectReason::OutOfRange,
        ),
        (
            signed_command(u32_at(53, 1 << 31)),
            RejectReason::OutOfRange,
        ),
        (
            signed_command(u32_at(57, 1 << 20)),
            RejectReason::OutOfRange,
        ),
        (signed_command(f32_at(61, -0.5)), RejectReason::OutOfRange),
        (
            signed_command(f32_at(65, f32::NEG_INFINITY)),
            RejectReason::NonFinite,
        ),
        (signed_command(f32_at(69, -1e-9)), RejectReason::OutOfRange),
        (
            signed_command(|d| d[4] = wire::VERSION - 1),
            RejectReason::UnsupportedVersion,
        ),
        (
            signed_command(|d| d[4] = wire::VERSION + 1),
            RejectReason::UnsupportedVersion,
        ),
        (
            signed_command(|d| d[5] = 9),
            RejectReason::UnknownMessageType,
        ),
        (signed_command(|d| d[0] = b'X'), RejectReason::BadMagic),
        // Sequence 0 is never valid (telemetry's `last_applied_command` = 0 means "none").
        (
            signed_command(|d| d[22..30].fill(0)),
            RejectReason::OutOfRange,
        ),
    ];
    for (i, (d, want)) in cases.iter().enumerate() {
        assert_eq!(Command::parse(d, &a), Err(*want), "case {i}");
    }
    // Sanity: the unpatched, re-signed command parses.
    assert!(Command::parse(&signed_command(|_| {}), &a).is_ok());
}

#[test]
fn telemetry_enum_codes_and_section_count_are_checked() {
    let a = auth();
    let t = Telemetry {
        section_count: 2,
        ..Telemetry::default()
    };
    let mut buf = vec![0u8; t.wire_len()];
    t.emit(&a, &mut buf).expect("emit");
    let patched = |off: usize, v: u8| {
        let mut d = buf.clone();
        d[off] = v;
        resign(d)
    };
    assert_eq!(
        Telemetry::parse(&patched(54, 5), &a),
        Err(RejectReason::UnknownState)
    );
    assert_eq!(
        Telemetry::parse(&patched(55, 10), &a),
        Err(RejectReason::UnknownFault)
    );
    assert_eq!(
        Telemetry::parse(&patched(55, 9), &a).map(|t| t.fault),
        Ok(link::FaultReason::TimeStep)
    );
    assert_eq!(
        Telemetry::parse(&patched(55, 6), &a).map(|t| t.fault),
        Ok(link::FaultReason::CommandsLate)
    );
    // link_flags: bit 0 is commands_late, bit 1 sweep_right, bit 2 estop_vents, the others
    // are reserved.
    assert!(Telemetry::parse(&patched(106, 1), &a).is_ok_and(|t| t.link_status.commands_late));
    assert!(Telemetry::parse(&patched(106, 2), &a).is_ok_and(|t| t.sweep_right));
    assert!(Telemetry::parse(&patched(106, 4), &a).is_ok_and(|t| t.estop_vents));
    for bit in 3..8 {
        assert_eq!(
            Telemetry::parse(&patched(106, 1 << bit), &a),
            Err(RejectReason::ReservedBits)
        );
    }
    assert_eq!(
        Telemetry::parse(&patched(56, 200), &a),
        Err(RejectReason::UnknownMode)
    );
    // A section count that does not match the length is a length error.
    assert_eq!(
        Telemetry::parse(&patched(239, 3), &a),
        Err(RejectReason::BadLength)
    );
    assert_eq!(
        Telemetry::parse(&patched(239, 0), &a),
        Err(RejectReason::BadLength)
    );
    // Shorter than the section and disc count bytes: a length error too.
    for len in [22, 100, 220, 239, 240] {
        assert_eq!(
            Telemetry::parse(&resign(buf[..len].to_vec()), &a),
            Err(RejectReason::BadLength),
            "{len} bytes"
        );
    }
    // sensor_invalid: bit 3·i + j for the n = 2 sections' 6 actuators, none beyond.
    let mask_at = |m: u64| {
        let mut d = buf.clone();
        d[219..227].copy_from_slice(&m.to_le_bytes());
        resign(d)
    };
    assert!(Telemetry::parse(&mask_at(0b10_0001), &a).is_ok_and(|t| t.sensor_invalid == 0b10_0001));
    for bit in [6, 47, 63] {
        assert_eq!(
            Telemetry::parse(&mask_at(1 << bit), &a),
            Err(RejectReason::ReservedBits),
            "bit {bit}"
        );
    }
    // Emitting an invalid count is refused.
    for n in [0u8, 17, 255] {
        let bad = Telemetry {
            section_count: n,
            ..t
        };
        assert_eq!(
            bad.emit(&a, &mut [0u8; MAX_DATAGRAM_LEN]),
            Err(EmitError::InvalidField(RejectReason::OutOfRange))
        );
    }
}

/// One valid disc record.
fn a_disc() -> DiscTelemetry {
    DiscTelemetry {
        centre_x_m: 0.1,
        centre_z_m: 0.3,
        radius_m: 0.05,
        touching: 0b110,
        penetrating: 0b100,
        min_clearance_m: -0.002,
        wrap_rad: 1.25,
    }
}

#[test]
fn telemetry_disc_count_and_records_are_checked() {
    let a = auth();
    let mut t = Telemetry {
        section_count: 3,
        disc_count: 2,
        ..Telemetry::default()
    };
    t.discs[0] = a_disc();
    t.discs[1] = DiscTelemetry {
        touching: 0,
        penetrating: 0,
        wrap_rad: 0.0,
        min_clearance_m: 0.4,
        ..a_disc()
    };
    let mut buf = vec![0u8; t.wire_len()];
    assert_eq!(t.emit(&a, &mut buf), Ok(wire::telemetry_len(3, 2)));
    assert_eq!(Telemetry::parse(&buf, &a), Ok(t));
    // Disc count that does not match the length: a length error; beyond 8: no valid length.
    for k in [0u8, 1, 3, 9, 255] {
        let mut d = buf.clone();
        d[wire::TELEMETRY_DISC_COUNT_OFFSET] = k;
        assert_eq!(
            Telemetry::parse(&resign(d), &a),
            Err(RejectReason::BadLength),
            "k {k}"
        );
    }
    // Each rule of the record, patched into the second record on the wire.
    let rec = 241 + 44 * 3 + 28;
    let f = |v: f32| v.to_le_bytes();
    let cases: [(usize, [u8; 4], RejectReason); 12] = [
        // Masks name sections of this arm only (n = 3: bits 0..2).
        (12, 0b1000u32.to_le_bytes(), RejectReason::OutOfRange),
        (16, 0b1000u32.to_le_bytes(), RejectReason::OutOfRange),
        (0, f(f32::NAN), RejectReason::NonFinite),
        (4, f(f32::INFINITY), RejectReason::NonFinite),
        (8, f(0.0), RejectReason::OutOfRange),
        (8, f(-0.05), RejectReason::OutOfRange),
        (8, f(f32::NAN), RejectReason::NonFinite),
        (12, 0x1_0000u32.to_le_bytes(), RejectReason::OutOfRange),
        (16, 0x1u32.to_le_bytes(), RejectReason::OutOfRange),
        (16, 0x1_0000u32.to_le_bytes(), RejectReason::OutOfRange),
        (20, f(f32::NEG_INFINITY), RejectReason::NonFinite),
        (24, f(f32::NAN), RejectReason::NonFinite),
    ];
    for (i, (off, bytes, want)) in cases.iter().enumerate() {
        let mut d = buf.clone();
        d[rec + off..rec + off + 4].copy_from_slice(bytes);
        assert_eq!(Telemetry::parse(&resign(d), &a), Err(*want), "case {i}");
    }
    // Emit refuses the same records and counts.
    let mut bad = t;
    bad.discs[1].radius_m = 0.0;
    assert_eq!(
        bad.emit(&a, &mut [0u8; MAX_DATAGRAM_LEN]),
        Err(EmitError::InvalidField(RejectReason::OutOfRange))
    );
    bad.discs[1] = DiscTelemetry {
        wrap_rad: f32::NAN,
        ..a_disc()
    };
    assert_eq!(
        bad.emit(&a, &mut [0u8; MAX_DATAGRAM_LEN]),
        Err(EmitError::InvalidField(RejectReason::NonFinite))
    );
    let bad = Telemetry { disc_count: 9, ..t };
    assert_eq!(
        bad.emit(&a, &mut [0u8; MAX_DATAGRAM_LEN]),
        Err(EmitError::InvalidField(RejectReason::OutOfRange))
    );
    // Entries beyond the count are not sent: garbage there does not matter.
    let mut extra = t;
    extra.discs[5].radius_m = f32::NAN;
    let mut buf2 = vec![0u8; t.wire_len()];
    extra.emit(&a, &mut buf2).expect("emit");
    assert_eq!(buf2, buf);
}

#[test]
fn emit_refuses_what_the_receiver_would_reject() {
    let a = auth();
    let mut buf = [0u8; COMMAND_LEN];
    let bad = Command {
        stick_x: 2.0,
        ..idle_command()
    };
    assert_eq!(
        bad.emit(&a, &mut buf),
        Err(EmitError::InvalidField(RejectReason::OutOfRange))
    );
    let bad = Command {
        alpha: f32::NAN,
        ..idle_command()
    };
    assert_eq!(
        bad.emit(&a, &mut buf),
        Err(EmitError::InvalidField(RejectReason::NonFinite))
    );
}

#[test]
fn wrong_direction_types_are_unexpected_not_misread() {
    let a = auth();
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let n = idle_command().emit(&a, &mut buf).expect("emit");
    assert_eq!(
        Telemetry::parse(&buf[..n], &a),
        Err(RejectReason::UnexpectedMessageType)
    );
    assert_eq!(
        Hello::parse(&buf[..n], &a),
        Err(RejectReason::UnexpectedMessageType)
    );
    assert_eq!(
        Welcome::parse(&buf[..n], &a),
        Err(RejectReason::UnexpectedMessageType)
    );
}

/// The exact length of a datagram of type code `ty` (telemetry: with `n` sections and `k`
/// discs).
fn exact_len(ty: u8, n: u8, k: u8) -> usize {
    match ty {
        1 => HELLO_LEN,
        2 => WELCOME_LEN,
        3 => COMMAND_LEN,
        _ => wire::telemetry_len(usize::from(n), usize::from(k)),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// What a buggy but authentic sender can reach: arbitrary bytes of exactly the right
    /// length behind a valid header, correctly signed. Every parser either rejects with a
    /// field/type reason (never a length or tag reason, never a panic) or accepts, and what
    /// it accepts re-emits to exactly the same bytes.
    #[test]
    fn signed_arbitrary_bodies_never_panic_and_round_trip_when_accepted(
        ty in 1u8..=4,
        n in 1u8..=16,
        k in 0u8..=8,
        body in prop::collection::vec(any::<u8>(), MAX_DATAGRAM_LEN),
        // Bias the enum/flag bytes towards valid codes so the accept path is reached too.
        small in prop::collection::vec(0u8..8, 4),
    ) {
        let a = auth();
        let len = exact_len(ty, n, k);
        let mut d = b"OCTL".to_vec();
        d.push(wire::VERSION);
        d.push(ty);
        d.extend_from_slice(&body[..len - 6]);
        match ty {
            2 => d[38] = n,
            3 => {
                d[38] = small[0] % 5;
                d[39] = small[1];
                d[40] = small[2] * 2;
                if small[3] < 6 {
                    for hi in [51, 55, 59] {
                        d[hi] = 0;
                        d[hi + 1] = 0;
                    }
                }
            }
            4 => {
                d[54] = small[0];
                d[55] = small[1];
                d[56] = small[2] % 5;
                d[106] = small[3] % 8;
                d[239] = n;
                d[240] = k;
                // Make some disc records and the actuator mask valid so that the accept
                // path is reached: radius 1 m, masks 0, clearance and wrap 0.
                if small[3] < 4 {
                    d[219..227].fill(0);
                    let first = 241 + 44 * usize::from(n);
                    for rec in d[first..len - 16].chunks_exact_mut(28) {
                        rec[..4].fill(0);
                        rec[4..8].fill(0);
                        rec[8..12].copy_from_slice(&1.0f32.to_le_bytes());
                        rec[12..28].fill(0);
                    }
                }
            }
            _ => {}
        }
        let d = resign(d);
        let results = parse_all(&d, &a);
        for (i, r) in results.iter().enumerate() {
            if i + 1 == usize::from(ty) {
                if let Err(e) = r {
                    prop_assert!(e.is_authentic(), "own parser said {:?}", e);
                }
            } else {
                prop_assert_eq!(*r, Err(RejectReason::UnexpectedMessageType));
            }
        }
        let mut again = [0u8; MAX_DATAGRAM_LEN];
        let reemitted = match ty {
            1 => Hello::parse(&d, &a).ok().map(|m| m.emit(&a, &mut again)),
            2 => Welcome::parse(&d, &a).ok().map(|m| m.emit(&a, &mut again)),
            3 => Command::parse(&d, &a).ok().map(|m| m.emit(&a, &mut again)),
            _ => Telemetry::parse(&d, &a).ok().map(|m| m.emit(&a, &mut again)),
        };
        if let Some(r) = reemitted {
            let m = r.expect("an accepted message re-emits");
            prop_assert_eq!(&again[..m], &d[..]);
        }
    }
}
