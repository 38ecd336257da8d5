//! Loading and creating the 32-byte pre-shared key file (feature `std`, Unix).
//!
//! **Location**: [`default_path`] — `$OCTARM_KEY_FILE` if set, else
//! `${XDG_CONFIG_HOME:-$HOME/.config}/octarm/link.key`.
//!
//! **Format**: either exactly 32 raw bytes (`(umask 077; head -c 32 /dev/urandom > link.key)`) or 64
//! hexadecimal digits, optionally surrounded by ASCII whitespace such as a trailing newline
//! (`openssl rand -hex 32 > link.key`). [`create_new`] writes the hex form.
//!
//! **Checks on load** ([`load`]), each refused with an error that names the file and the
//! fix:
//! * the path itself must not be a symbolic link (it is opened with `O_NOFOLLOW`; point
//!   `OCTARM_KEY_FILE` or `--key-file` at the real file instead), and must be a regular file
//!   (a FIFO or device is refused without blocking: the open is non-blocking);
//! * the file must be owned by the effective user of this process;
//! * no group or other permission bits (mode `0600` or `0400`);
//! * the directory holding it must not be writable by group or other unless it has the
//!   sticky bit (like `/tmp`), and must be owned by this user or root: otherwise someone else
//!   could replace the key with their own;
//! * the contents must be 32 raw bytes or 64 hex digits.
//!
//! Owner, type and mode are read from the opened file handle, so the checked file is the
//! file that is read.
//!
//! **Creation** ([`create_new`]): missing parent directories are made with mode `0700`; the
//! key is written to a temporary file created with `O_EXCL` and mode `0600` (never chmod'ed
//! afterwards), synced, then hard-linked to its name, which fails if the name exists. So the
//! key file appears complete or not at all, even if the process dies half way or two
//! processes race, and an existing file is never overwritten.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use rustix::fs::OFlags;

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
    /// Not a regular file (a directory, a FIFO, a device, …).
    #[error("key file {} is not a regular file; it must be a file holding the 32-byte key", path.display())]
    NotAFile {
        /// The key file.
        path: PathBuf,
    },
    /// The path is a symbolic link (refused: whoever can change the link can change the key).
    #[error(
        "key file {} is a symbolic link; point {KEY_FILE_ENV} (or --key-file) at the file itself",
        path.display()
    )]
    Symlink {
        /// The key file.
        path: PathBuf,
    },
    /// The file belongs to another user, who could change it.
    #[error(
        "key file {} is owned by uid {owner} but this process runs as uid {euid}; run `chown {euid} {}` or run as uid {owner}",
        path.display(),
        path.display()
    )]
    WrongOwner {
        /// The key file.
        path: PathBuf,
        /// The file's owner.
        owner: u32,
        /// This process's effective uid.
        euid: u32,
    },
    /// The directory holding the key lets other users replace it.
    #[error(
        "key file {}: its directory {} (mode {mode:04o}, owner uid {owner}) lets other users replace the key; run `chmod go-w {}` (and make it owned by you) or keep the key elsewhere",
        path.display(),
        dir.display(),
        dir.display()
    )]
    UnsafeDirectory {
        /// The key file.
        path: PathBuf,
        /// Its directory.
        dir: PathBuf,
        /// The directory's permission bits.
        mode: u32,
        /// The directory's owner.
        owner: u32,
    },
    /// The contents are neither 32 raw bytes nor 64 hex digits.
    #[error(
        "key file {} ({len} bytes): {problem}; make a new key with `(umask 077; openssl rand -hex 32 > {})` and copy it to the other machine",
        path.display(),
        path.display()
    )]
    Format {
        /// The key file.
        path: PathBuf,
        /// What is wrong.
        problem: &'static str,
        /// The file's length in bytes (at most one past the 4096-byte limit).
        len: usize,
    },
}

/// This process's effective uid.
#[must_use]
fn effective_uid() -> u32 {
    rustix::process::geteuid().as_raw()
}

/// The ownership/mode rules for the key file itself, as a pure function of its metadata.
fn check_file_meta(path: &Path, meta: &fs::Metadata, euid: u32) -> Result<(), KeyFileError> {
    if !meta.is_file() {
        return Err(KeyFileError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    if meta.uid() != euid {
        return Err(KeyFileError::WrongOwner {
            path: path.to_path_buf(),
            owner: meta.uid(),
            euid,
        });
    }
    let mode = meta.permissions().mode() & 0o7777;
    if mode & 0o077 != 0 {
        return Err(KeyFileError::Permissions {
            path: path.to_path_buf(),
            mode,
        });
    }
    Ok(())
}

/// The directory holding `path`.
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Refuse a directory in which another user could replace the key: writable by group or
/// other without the sticky bit, or owned by someone other than this user or root.
fn check_dir(path: &Path, euid: u32) -> Result<(), KeyFileError> {
    let dir = parent_dir(path);
    let meta = fs::metadata(dir).map_err(|source| KeyFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mode = meta.permissions().mode() & 0o7777;
    let sticky = mode & 0o1000 != 0;
    let wide = mode & 0o022 != 0 && !sticky;
    let foreign = meta.uid() != euid && meta.uid() != 0;
    if wide || foreign {
        return Err(KeyFileError::UnsafeDirectory {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
            mode,
            owner: meta.uid(),
        });
    }
    Ok(())
}

/// Open flags for key files: never follow a symlink in the last component, never block on a
/// FIFO.
fn no_follow_flags() -> i32 {
    (OFlags::NOFOLLOW | OFlags::NONBLOCK).bits() as i32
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

/// Load the key at `path` after the checks in the module docs (symlink, file type, owner,
/// mode, directory, contents).
pub fn load(path: &Path) -> Result<Key, KeyFileError> {
    let io_err = |source| KeyFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let euid = effective_uid();
    // lstat first for a clear message; O_NOFOLLOW below closes the race with a swap.
    if fs::symlink_metadata(path)
        .map_err(io_err)?
        .file_type()
        .is_symlink()
    {
        return Err(KeyFileError::Symlink {
            path: path.to_path_buf(),
        });
    }
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(no_follow_flags())
        .open(path)
        .map_err(|e| {
            if e.raw_os_error() == Some(rustix::io::Errno::LOOP.raw_os_error()) {
                KeyFileError::Symlink {
                    path: path.to_path_buf(),
                }
            } else {
                io_err(e)
            }
        })?;
    let meta = file.metadata().map_err(io_err)?;
    check_file_meta(path, &meta, euid)?;
    check_dir(path, euid)?;
    let mut contents = Vec::new();
    file.take(MAX_FILE_LEN + 1)
        .read_to_end(&mut contents)
        .map_err(io_err)?;
    let len = contents.len();
    if len as u64 > MAX_FILE_LEN {
        return Err(KeyFileError::Format {
            path: path.to_path_buf(),
            problem: "file too long for a key",
            len,
        });
    }
    decode(&contents).map_err(|problem| KeyFileError::Format {
        path: path.to_path_buf(),
        problem,
        len,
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
/// mode `0600` from the moment it exists; missing parent directories are created with mode
/// `0700`. Atomic and exclusive (see the module docs): fails with an `AlreadyExists` I/O
/// error if the file exists, and refuses a directory others could write to.
pub fn create_new(path: &Path, key_bytes: [u8; KEY_LEN]) -> Result<Key, KeyFileError> {
    let io_err = |source| KeyFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = parent_dir(path);
    fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
        .map_err(io_err)?;
    check_dir(path, effective_uid())?;
    let key = Key::from_bytes(key_bytes);
    let name = path
        .file_name()
        .ok_or_else(|| io_err(io::Error::new(io::ErrorKind::InvalidInput, "no file name")))?;
    // A temporary name nobody else uses; O_EXCL makes a clash an error rather than a reuse.
    let (tmp, mut file) = {
        let mut attempt = 0u32;
        loop {
            let mut tmp_name = std::ffi::OsString::from(".");
            tmp_name.push(name);
            tmp_name.push(format!(".tmp-{}-{attempt}", std::process::id()));
            let tmp = dir.join(tmp_name);
            match OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o600)
                .custom_flags(no_follow_flags())
                .open(&tmp)
            {
                Ok(f) => break (tmp, f),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 16 => {
                    attempt += 1;
                }
                Err(e) => return Err(io_err(e)),
            }
        }
    };
    let written = file
        .write_all(encode_hex(&key).as_bytes())
        .and_then(|()| file.sync_all())
        // link(2) fails if `path` exists: the only way the name appears, complete.
        .and_then(|()| fs::hard_link(&tmp, path));
    let _ = fs::remove_file(&tmp);
    written.map_err(io_err)?;
    // Make the new name durable; a failure here does not undo a created key.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(key)
}

/// Load the key at `path`, or create it from `fresh_key_bytes` if no file exists.
/// Returns the key and whether it was created (the caller should say so loudly: the other
/// end needs a copy).
pub fn load_or_create(
    path: &Path,
    fresh_key_bytes: [u8; KEY_LEN],
) -> Result<(Key, bool), KeyFileError> {
    let is_kind = |e: &KeyFileError, kind| matches!(e, KeyFileError::Io { source, .. } if source.kind() == kind);
    match load(path) {
        Err(e) if is_kind(&e, io::ErrorKind::NotFound) => {}
        other => return other.map(|k| (k, false)),
    }
    match create_new(path, fresh_key_bytes) {
        Ok(key) => Ok((key, true)),
        // Another process created it in between: use theirs (complete, thanks to the link).
        Err(e) if is_kind(&e, io::ErrorKind::AlreadyExists) => load(path).map(|k| (k, false)),
        Err(e) => Err(e),
    }
}
