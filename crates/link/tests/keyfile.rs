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

fn euid_is_root() -> bool {
    // The owner of a file we just created is our effective uid.
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("probe");
    fs::write(&p, b"x").expect("write");
    std::os::unix::fs::MetadataExt::uid(&fs::metadata(&p).expect("meta")) == 0
}

#[test]
fn a_symlink_is_refused_even_to_a_good_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    let real = dir.path().join("real.key");
    keyfile::create_new(&real, key_bytes()).expect("create");
    let link = dir.path().join("link.key");
    std::os::unix::fs::symlink(&real, &link).expect("symlink");
    let err = keyfile::load(&link).expect_err("symlink accepted");
    assert!(matches!(err, KeyFileError::Symlink { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("link.key") && msg.contains("OCTARM_KEY_FILE"),
        "{msg}"
    );
    // load_or_create must not "create" over it either.
    assert!(matches!(
        keyfile::load_or_create(&link, [1; 32]),
        Err(KeyFileError::Symlink { .. })
    ));
    // A dangling symlink is refused too (not created through).
    let dangling = dir.path().join("dangling.key");
    std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).expect("symlink");
    assert!(matches!(
        keyfile::load_or_create(&dangling, [1; 32]),
        Err(KeyFileError::Symlink { .. })
    ));
    assert!(!dir.path().join("nowhere").exists());
    // The real file itself is fine.
    assert!(keyfile::load(&real).is_ok());
}

#[test]
fn a_fifo_is_refused_without_blocking() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fifo = dir.path().join("link.key");
    let status = std::process::Command::new("mkfifo")
        .arg("-m")
        .arg("600")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(status.success());
    // Without O_NONBLOCK this open would wait forever for a writer.
    let err = keyfile::load(&fifo).expect_err("fifo accepted");
    assert!(matches!(err, KeyFileError::NotAFile { .. }), "{err:?}");
}

#[test]
fn a_key_owned_by_another_user_is_refused() {
    if euid_is_root() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("link.key");
        keyfile::create_new(&path, key_bytes()).expect("create");
        std::os::unix::fs::chown(&path, Some(65534), None).expect("chown as root");
        let err = keyfile::load(&path).expect_err("foreign key accepted");
        assert!(
            matches!(
                err,
                KeyFileError::WrongOwner {
                    owner: 65534,
                    euid: 0,
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("chown 0"), "{err}");
    } else {
        // Not root: any root-owned readable file is someone else's.
        let err = keyfile::load(std::path::Path::new("/etc/hostname")).expect_err("accepted");
        assert!(
            matches!(err, KeyFileError::WrongOwner { owner: 0, .. }),
            "{err:?}"
        );
    }
}

#[test]
fn a_directory_others_can_write_is_refused_unless_sticky() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sub = dir.path().join("wide");
    fs::create_dir(&sub).expect("mkdir");
    let path = sub.join("link.key");
    keyfile::create_new(&path, key_bytes()).expect("create");
    for mode in [0o777, 0o775, 0o757] {
        fs::set_permissions(&sub, fs::Permissions::from_mode(mode)).expect("chmod");
        let err = keyfile::load(&path).expect_err("wide dir accepted");
        assert!(
            matches!(err, KeyFileError::UnsafeDirectory { .. }),
            "{err:?}"
        );
        assert!(err.to_string().contains("chmod go-w"), "{err}");
        // Nor is a key created there.
        assert!(matches!(
            keyfile::create_new(&sub.join("new.key"), key_bytes()),
            Err(KeyFileError::UnsafeDirectory { .. })
        ));
    }
    // Sticky (like /tmp): others cannot rename or delete our file there.
    fs::set_permissions(&sub, fs::Permissions::from_mode(0o1777)).expect("chmod");
    assert!(keyfile::load(&path).is_ok());
    // Readable-but-not-writable directories are fine.
    fs::set_permissions(&sub, fs::Permissions::from_mode(0o755)).expect("chmod");
    assert!(keyfile::load(&path).is_ok());
    if euid_is_root() {
        std::os::unix::fs::chown(&sub, Some(65534), None).expect("chown as root");
        assert!(matches!(
            keyfile::load(&path),
            Err(KeyFileError::UnsafeDirectory { owner: 65534, .. })
        ));
    }
}

#[test]
fn bad_contents_name_the_file_the_size_and_the_fix() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, contents) in [
        ("short.key", &b"abcd\n"[..]),
        ("hex16.key", &[b'a'; 32][..]),
        ("nothex.key", &[b'z'; 64][..]),
        ("empty.key", &b""[..]),
        ("huge.key", &[b'0'; 5000][..]),
    ] {
        let path = dir.path().join(name);
        fs::write(&path, contents).expect("write");
        fs::set_permissions(&path, fs::Permissions::from_mode(0o600)).expect("chmod");
        let err = keyfile::load(&path).expect_err("bad key accepted");
        assert!(matches!(err, KeyFileError::Format { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains(name), "{msg}");
        assert!(msg.contains("openssl rand -hex 32"), "{msg}");
        assert!(
            msg.contains(&format!("({} bytes)", contents.len().min(4097))),
            "{msg}"
        );
    }
}

#[test]
fn creation_leaves_no_temporary_files_and_races_agree_on_one_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("link.key");
    let keys: Vec<(link::Key, bool)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..8u8)
            .map(|i| {
                let path = &path;
                s.spawn(move || keyfile::load_or_create(path, [i; 32]).expect("load_or_create"))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("join"))
            .collect()
    });
    assert_eq!(keys.iter().filter(|(_, created)| *created).count(), 1);
    assert!(keys.iter().all(|(k, _)| *k == keys[0].0));
    let names: Vec<_> = fs::read_dir(dir.path())
        .expect("read_dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(
        names,
        vec![OsString::from("link.key")],
        "leftovers: {names:?}"
    );
    let mode = fs::metadata(&path).expect("meta").permissions().mode() & 0o7777;
    assert_eq!(mode, 0o600);
}
