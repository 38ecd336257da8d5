//! Feed arbitrary bytes to every parser and both session state machines.
//!
//! The first input byte picks how the rest is used:
//! * even: as-is (exercises length, header and tag checks, i.e. what an attacker without the
//!   key can reach);
//! * odd: with a valid tag computed over it by the harness (exercises every field decoder
//!   and range check behind the tag, i.e. what a buggy but authentic peer can reach).
//!
//! Invariants checked: nothing panics; whatever parses re-emits to exactly the same bytes;
//! rejected datagrams leave the session state machines unchanged.
#![no_main]

use libfuzzer_sys::fuzz_target;
use link::wire::TAG_LEN;
use link::{
    Authenticator, Command, CommandAcceptor, Hello, Key, MAX_DATAGRAM_LEN, Telemetry,
    TelemetryReceiver, Welcome,
};

fn key() -> Key {
    Key::from_bytes(core::array::from_fn(|i| i as u8))
}

fn reemit_matches(d: &[u8], emit: impl FnOnce(&mut [u8]) -> Option<usize>) {
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let n = emit(&mut buf).expect("a parsed message must re-emit");
    assert_eq!(&buf[..n], d, "parse/emit round trip changed bytes");
}

fuzz_target!(|input: &[u8]| {
    let Some((&selector, rest)) = input.split_first() else {
        return;
    };
    let auth = Authenticator::new(&key());
    let mut d = rest.to_vec();
    if selector & 1 == 1 && d.len() >= TAG_LEN {
        let split = d.len() - TAG_LEN;
        let tag = auth.tag(&d[..split]);
        d[split..].copy_from_slice(&tag);
    }

    if let Ok(m) = Hello::parse(&d, &auth) {
        reemit_matches(&d, |b| m.emit(&auth, b).ok());
    }
    if let Ok(m) = Welcome::parse(&d, &auth) {
        reemit_matches(&d, |b| m.emit(&auth, b).ok());
    }
    if let Ok(m) = Command::parse(&d, &auth) {
        reemit_matches(&d, |b| m.emit(&auth, b).ok());
    }
    if let Ok(m) = Telemetry::parse(&d, &auth) {
        reemit_matches(&d, |b| m.emit(&auth, b).ok());
    }
    let _ = link::wire::check_header(&d);

    let mut rcs = CommandAcceptor::new(&key(), 3).expect("valid section count");
    let before = (
        rcs.current_session(),
        rcs.pending_session(),
        rcs.last_sequence(),
    );
    if rcs.handle(&d, || [0x42; 16]).is_err() {
        assert_eq!(
            before,
            (
                rcs.current_session(),
                rcs.pending_session(),
                rcs.last_sequence()
            )
        );
    }
    let mut ocu = TelemetryReceiver::new(&key());
    let before = (ocu.session(), ocu.last_telemetry_sequence());
    if ocu.handle(&d).is_err() {
        assert_eq!(before, (ocu.session(), ocu.last_telemetry_sequence()));
    }
});
