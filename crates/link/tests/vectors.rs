//! The test vectors of docs/protocol.md, checked byte for byte.
//!
//! Key: bytes 0x00, 0x01, …, 0x1f. Each vector is the complete datagram, tag included.
//! `docs/protocol.md` lists the same hex; `tests/vectors/check_vectors.py` rebuilds them
//! from the spec with Python's `hmac` module, independently of this crate.

mod common;
#[path = "vectors/defs.rs"]
mod defs;

use common::vector_key;
use link::{Authenticator, Command, Hello, MAX_DATAGRAM_LEN, Telemetry, Welcome};

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    let s: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

macro_rules! vector {
    ($name:ident, $file:literal) => {
        const $name: &str = include_str!(concat!("vectors/", $file));
    };
}
vector!(V1, "v1_hello.hex");
vector!(V2, "v2_welcome.hex");
vector!(V3, "v3_command.hex");
vector!(V4, "v4_command.hex");
vector!(V5, "v5_telemetry.hex");
vector!(V6, "v6_telemetry.hex");

fn emitted(f: impl FnOnce(&Authenticator, &mut [u8]) -> usize) -> Vec<u8> {
    let a = Authenticator::new(&vector_key());
    let mut buf = [0u8; MAX_DATAGRAM_LEN];
    let n = f(&a, &mut buf);
    buf[..n].to_vec()
}

fn check(name: &str, expected_hex: &str, got: &[u8]) {
    let expected = unhex(expected_hex);
    if std::env::var_os("LINK_PRINT_VECTORS").is_some() {
        println!("{name}: {}", hex(got));
    }
    assert_eq!(hex(got), hex(&expected), "vector {name} differs");
}

#[test]
fn v1_hello() {
    let got = emitted(|a, b| defs::v1_hello().emit(a, b).expect("emit"));
    check("v1", V1, &got);
    let a = Authenticator::new(&vector_key());
    assert_eq!(Hello::parse(&unhex(V1), &a), Ok(defs::v1_hello()));
}

#[test]
fn v2_welcome() {
    let got = emitted(|a, b| defs::v2_welcome().emit(a, b).expect("emit"));
    check("v2", V2, &got);
    let a = Authenticator::new(&vector_key());
    assert_eq!(Welcome::parse(&unhex(V2), &a), Ok(defs::v2_welcome()));
}

#[test]
fn v3_v4_commands() {
    let a = Authenticator::new(&vector_key());
    let got = emitted(|a, b| defs::v3_command().emit(a, b).expect("emit"));
    check("v3", V3, &got);
    assert_eq!(Command::parse(&unhex(V3), &a), Ok(defs::v3_command()));
    let got = emitted(|a, b| defs::v4_command().emit(a, b).expect("emit"));
    check("v4", V4, &got);
    assert_eq!(Command::parse(&unhex(V4), &a), Ok(defs::v4_command()));
}

#[test]
fn v5_v6_telemetry() {
    let a = Authenticator::new(&vector_key());
    let got = emitted(|a, b| defs::v5_telemetry().emit(a, b).expect("emit"));
    check("v5", V5, &got);
    assert_eq!(Telemetry::parse(&unhex(V5), &a), Ok(defs::v5_telemetry()));
    let got = emitted(|a, b| defs::v6_telemetry().emit(a, b).expect("emit"));
    check("v6", V6, &got);
    // v6 carries NaN (not available) readings: compare by re-emission.
    let parsed = Telemetry::parse(&unhex(V6), &a).expect("parse v6");
    assert!(parsed.sections[0].signed_curvature_per_m.is_nan());
    let again = emitted(|a, b| parsed.emit(a, b).expect("emit"));
    assert_eq!(again, unhex(V6));
}

/// The session flow of the vectors: v1 → v2 → v3, v4 accepted by a fresh RCS offering the
/// vector session; v5 and v6 accepted by the OCU that sent v1.
#[test]
fn vectors_form_a_valid_session() {
    let key = vector_key();
    let mut rcs = link::CommandAcceptor::new(&key, 3).expect("rcs");
    let mut ocu = link::TelemetryReceiver::new(&key);
    let mut buf = [0u8; 64];
    let n = ocu.hello(defs::NONCE, 1_000_000, &mut buf).expect("hello");
    assert_eq!(&buf[..n], &unhex(V1)[..]);
    let w = rcs.on_hello(&unhex(V1), defs::SESSION.0).expect("hello");
    assert_eq!(&w.as_bytes()[..], &unhex(V2)[..]);
    ocu.on_welcome(&unhex(V2)).expect("welcome");
    rcs.accept_command(&unhex(V3)).expect("v3");
    rcs.accept_command(&unhex(V4)).expect("v4");
    assert_eq!(
        rcs.accept_command(&unhex(V3)),
        Err(link::RejectReason::Replayed)
    );
    ocu.accept_telemetry(&unhex(V5)).expect("v5");
    ocu.accept_telemetry(&unhex(V6)).expect("v6");
}

/// docs/protocol.md lists exactly these vectors (so the spec and the tests cannot drift).
#[test]
fn protocol_md_contains_every_vector() {
    let doc = include_str!("../../../docs/protocol.md");
    let squashed: String = doc.chars().filter(|c| !c.is_whitespace()).collect();
    for (name, v) in [
        ("v1", V1),
        ("v2", V2),
        ("v3", V3),
        ("v4", V4),
        ("v5", V5),
        ("v6", V6),
    ] {
        let v: String = v.chars().filter(|c| !c.is_whitespace()).collect();
        assert!(
            squashed.contains(&format!("```{v}```")),
            "docs/protocol.md does not list vector {name} as a block"
        );
    }
}

/// The independent Python check (doc tables → bytes, doc hex blocks = vector files), run
/// when a `python3` is on the PATH; it is stdlib-only.
#[test]
fn python_rebuilds_the_vectors_from_the_spec() {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/vectors/check_vectors.py"
    );
    match std::process::Command::new("python3").arg(script).output() {
        Ok(out) => assert!(
            out.status.success(),
            "check_vectors.py failed:\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) => eprintln!("python3 not available ({e}); check_vectors.py not run"),
    }
}
