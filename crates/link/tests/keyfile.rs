//! Key file loading, creation and permission checks.
#![cfg(all(feature = "std", unix))]

use std::ffi::OsString;
use std::fs;
use std::os::unix::fs::PermissionsExt;

use link::keyfile::{self, KeyFileError};

fn key_bytes() -> [u8; 32] {
    core::array::from_fn(|i| (i as u8).wrapping_mul(7).wrapping_add(3))
}

#[test]
fn create_then_load_round_trips_with_mode_0600() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("sub/octarm/link.key");
    let created = keyfile::create_new(&path, key_bytes()).expect("create");
    let mode = fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    let parent_mode = fs::metadata(path.parent().expect("parent"))
        .expect("meta")
        .permissions()
        .mode()
        & 0o777;
    assert_eq!(parent_mode, 0o700);
    assert_eq!(keyfile::load(&path).expect("load"), created);
    assert_eq!(created.as_bytes(), &key_bytes());
    // Never overwrites.
    assert!(matches!(
        keyfile::create_new(&path, [0; 32]),
        Err(KeyFileError::Io { .. })
    ));
}

#[test]
fn load_or_create_creates_once_then_loads() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("link.key");
    let (k1, created1) = keyfile::load_or_create(&path, key_bytes()).expect("first");
    let (k2, created2) = keyfile::load_or_create(&path, [9; 32]).expect("second");
    assert!(created1);
    assert!(!created2);
    assert_eq!(k1, k2);
}

#[test]
fn group_or_other_access_is_refused_and_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("link.key");
    keyfile::create_new(&path, key_bytes()).expect("create");
    for mode in [0o640, 0o604, 0o620, 0o602, 0o644, 0o666] {
        fs::set_permissions(&path, fs::Permissions::from_mode(mode)).expect("chmod");
        match keyfile::load(&path) {
            Err(e @ KeyFileError::Permissions { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains("link.key"), "{msg}");
                assert!(msg.contains("chmod 600"), "{msg}");
            }
            other => panic!("mode {mode:o} accepted: {other:?}"),
        }
    }
    fs::set_permissions(&path, fs::Permissions::from_mode(0o400)).expect("chmod");
    assert!(keyfile::load(&path).is_ok());
}

#[test]
fn raw_and_hex_forms_decode_to_the_same_key() {
    let raw = key_bytes();
    let hex: String = raw.iter().map(|b| format!("{b:02X}")).collect();
    let from_raw = keyfile::decode(&raw).expect("raw");
    let from_hex = keyfile::decode(format!("  {hex}\r\n").as_bytes()).expect("hex");
    assert_eq!(from_raw, from_hex);
    assert_eq!(
        keyfile::decode(keyfile::encode_hex(&from_raw).as_bytes()).expect("encoded"),
        from_raw
    );
}

#[test]
fn malformed_contents_are_refused() {
    for bad in [
        &b""[..],
        b"abcd",
        &[b'a'; 32], // a 16-byte key in hex
        &[b'g'; 64], // not hex
        &[0u8; 33],  // neither form
        &[b'0'; 66], // too many digits
    ] {
        assert!(keyfile::decode(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn directory_and_missing_file_are_errors_naming_the_path() {
    let dir = tempfile::tempdir().expect("tempdir");
    let err = keyfile::load(dir.path()).expect_err("dir");
    assert!(matches!(
        err,
        KeyFileError::NotAFile { .. } | KeyFileError::Io { .. }
    ));
    let missing = dir.path().join("nope.key");
    let msg = keyfile::load(&missing).expect_err("missing").to_string();
    assert!(msg.contains("nope.key"), "{msg}");
}

#[test]
fn path_resolution_follows_env_precedence() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |name: &str| {
            pairs
                .iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| OsString::from(v))
        }
    };
    assert_eq!(
        keyfile::path_from(env(&[("OCTARM_KEY_FILE", "/k"), ("HOME", "/h")])).expect("p"),
        std::path::PathBuf::from("/k")
    );
    assert_eq!(
        keyfile::path_from(env(&[("XDG_CONFIG_HOME", "/x"), ("HOME", "/h")])).expect("p"),
        std::path::PathBuf::from("/x/octarm/link.key")
    );
    assert_eq!(
        keyfile::path_from(env(&[("HOME", "/h"), ("XDG_CONFIG_HOME", "")])).expect("p"),
        std::path::PathBuf::from("/h/.config/octarm/link.key")
    );
    assert!(matches!(
        keyfile::path_from(env(&[])),
        Err(KeyFileError::NoPath)
    ));
}
