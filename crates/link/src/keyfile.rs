//! Loading and creating the 32-byte pre-shared key file (feature `std`, Unix).
//!
//! **Location**: [`default_path`] — `$OCTARM_KEY_FILE` if set, else
//! `${XDG_CONFIG_HOME:-$HOME/.config}/octarm/link.key`.
//!
//! **Format**: either exactly 32 raw bytes (`head -c 32 /dev/urandom > link.key`) or 64
//! hexadecimal digits, optionally surrounded by ASCII whitespace such as a trailing newline
//! (`openssl rand -hex 32 > link.key`). [`create_new`] writes the hex form.
//!
//! **Permissions**: the file must be a regular file with no group or other permission bits
//! (mode `0600` or stricter). Anything else is refused with
//! [`KeyFileError::Permissions`] naming the file and the `chmod` that fixes it. The mode is
//! read from the opened file handle, so the checked file is the file that is read.
//! [`create_new`] creates the file with mode `0600` (and missing parent directories with
//! `0700`) and never overwrites an existing file.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use crate::auth::{KEY_LEN, Key};

/// Environment variable that overrides the key file path.
pub const KEY_FILE_ENV: &str = "OCTARM_KEY_FILE";

/// Largest key file accepted (hex plus generous whitespace); longer files are refused
/// without reading them whole.
const MAX_FILE_LEN: u64 = 4096;

/// Why a key file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum KeyFileError {
    /// None of `OCTARM_KEY_FILE`, `XDG_CONFIG_HOME`, `HOME` is set.
    #[error("no key file path: set {KEY_FILE_ENV}, XDG_CONFIG_HOME or HOME")]
    NoPath,
    /// Reading, creating or inspecting the file failed.
    #[error("key file {}: {source}", path.display())]
    Io {
        /// The key file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// Group or other have permissions on the file.
    #[error(
        "key file {} has mode {mode:04o}: group/other must have no access; run `chmod 600 {}`",
        path.display(),
        path.display()
    )]
    Permissions {
        /// The key file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// Not a regular file (a directory, a device, …).
    #[error("key file {} is not a regular file", path.display())]
    NotAFile {
        /// The key file.
        path: PathBuf,
    },
    /// The contents are neither 32 raw bytes nor 64 hex digits.
    #[error("key file {}: {problem}", path.display())]
    Format {
        /// The key file.
        path: PathBuf,
        /// What is wrong.
        problem: &'static str,
    },
}

/// The key file path from the environment (see the module docs).
pub fn default_path() -> Result<PathBuf, KeyFileError> {
    path_from(|name| std::env::var_os(name))
}

/// [`default_path`] over an arbitrary environment lookup (for tests and for callers that
/// already captured the environment). Empty values count as unset.
pub fn path_from(
    env: impl Fn(&str) -> Option<std::ffi::OsString>,
) -> Result<PathBuf, KeyFileError> {
    let get = |name: &str| env(name).filter(|v| !v.is_empty());
    if let Some(p) = get(KEY_FILE_ENV) {
        return Ok(PathBuf::from(p));
    }
    let config = match get("XDG_CONFIG_HOME") {
        Some(x) => PathBuf::from(x),
        None => PathBuf::from(get("HOME").ok_or(KeyFileError::NoPath)?).join(".config"),
    };
    Ok(config.join("octarm").join("link.key"))
}

/// Load the key at `path`, refusing files that group or other can access.
pub fn load(path: &Path) -> Result<Key, KeyFileError> {
    let io_err = |source| KeyFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(io_err)?;
    let meta = file.metadata().map_err(io_err)?;
    if !meta.is_file() {
        return Err(KeyFileError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    let mode = meta.permissions().mode() & 0o7777;
    if mode & 0o077 != 0 {
        return Err(KeyFileError::Permissions {
            path: path.to_path_buf(),
            mode,
        });
    }
    let mut contents = Vec::new();
    file.take(MAX_FILE_LEN + 1)
        .read_to_end(&mut contents)
        .map_err(io_err)?;
    if contents.len() as u64 > MAX_FILE_LEN {
        return Err(KeyFileError::Format {
            path: path.to_path_buf(),
            problem: "file too long for a key",
        });
    }
    decode(&contents).map_err(|problem| KeyFileError::Format {
        path: path.to_path_buf(),
        problem,
    })
}

/// Decode key file contents: 32 raw bytes, or 64 hex digits with optional surrounding
/// ASCII whitespace.
pub fn decode(contents: &[u8]) -> Result<Key, &'static str> {
    if let Ok(raw) = <[u8; KEY_LEN]>::try_from(contents) {
        if raw.iter().all(u8::is_ascii_hexdigit) {
            return Err("32 hex digits is a 16-byte key; a key needs 32 bytes (64 hex digits)");
        }
        return Ok(Key::from_bytes(raw));
    }
    let text = contents.trim_ascii();
    if text.len() != 2 * KEY_LEN {
        return Err("expected 32 raw bytes or 64 hex digits");
    }
    let mut key = [0u8; KEY_LEN];
    for (byte, pair) in key.iter_mut().zip(text.chunks_exact(2)) {
        let hi = hex_value(pair[0]).ok_or("non-hex character in hex key")?;
        let lo = hex_value(pair[1]).ok_or("non-hex character in hex key")?;
        *byte = (hi << 4) | lo;
    }
    Ok(Key::from_bytes(key))
}

/// 64 lowercase hex digits and a newline: what [`create_new`] writes.
#[must_use]
pub fn encode_hex(key: &Key) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(2 * KEY_LEN + 1);
    for b in key.as_bytes() {
        let _ = write!(s, "{b:02x}");
    }
    s.push('\n');
    s
}

fn hex_value(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Create a new key file at `path` holding `key_bytes` (32 bytes from a CSPRNG) in hex,
/// mode `0600`; missing parent directories are created with mode `0700`. Fails if the file
/// exists.
pub fn create_new(path: &Path, key_bytes: [u8; KEY_LEN]) -> Result<Key, KeyFileError> {
    let io_err = |source| KeyFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(parent)
            .map_err(io_err)?;
    }
    let key = Key::from_bytes(key_bytes);
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .map_err(io_err)?;
    file.write_all(encode_hex(&key).as_bytes())
        .and_then(|()| file.sync_all())
        .map_err(io_err)?;
    Ok(key)
}

/// Load the key at `path`, or create it from `fresh_key_bytes` if no file exists.
/// Returns the key and whether it was created (the caller should say so loudly: the other
/// end needs a copy).
pub fn load_or_create(
    path: &Path,
    fresh_key_bytes: [u8; KEY_LEN],
) -> Result<(Key, bool), KeyFileError> {
    match create_new(path, fresh_key_bytes) {
        Ok(key) => Ok((key, true)),
        Err(KeyFileError::Io { source, .. }) if source.kind() == io::ErrorKind::AlreadyExists => {
            load(path).map(|k| (k, false))
        }
        Err(e) => Err(e),
    }
}
