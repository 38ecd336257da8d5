//! The link's set-up errors and its pre-shared key: [`load_key`] (load, or create on
//! first run) and [`random_bytes`] from the OS.

use std::io;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use link::{Key, RejectReason, keyfile};

/// Errors setting up the link.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The socket could not be bound or configured.
    #[error("cannot bind UDP {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The key file could not be found, read or created.
    #[error(transparent)]
    Key(#[from] keyfile::KeyFileError),
    /// No key file and creating one is disabled.
    #[error("no key file at {}: create one (e.g. `(umask 077; head -c 32 /dev/urandom > {})`) or set link.create_key_if_missing = true", path.display(), path.display())]
    NoKey {
        /// Where the key was looked for.
        path: PathBuf,
    },
    /// The OS random source failed.
    #[error("no randomness from the OS: {0}")]
    Random(String),
    /// The arm's section count is not valid on the wire.
    #[error("link refused the arm's section count: {0:?}")]
    SectionCount(RejectReason),
}

/// The key in use, where it lives, and whether it was made now.
#[derive(Debug, Clone)]
pub struct KeyInfo {
    /// The key file.
    pub path: PathBuf,
    /// It did not exist and was created by this run.
    pub created: bool,
}

/// Fills `buf` from the OS CSPRNG.
pub fn random_bytes<const N: usize>() -> Result<[u8; N], NetError> {
    let mut b = [0u8; N];
    getrandom::fill(&mut b).map_err(|e| NetError::Random(e.to_string()))?;
    Ok(b)
}

/// Loads the key at `path` (or the link crate's default path), creating it (0600) if
/// missing and `create` is set.
pub fn load_key(path: Option<&Path>, create: bool) -> Result<(Key, KeyInfo), NetError> {
    let path = match path {
        Some(p) => p.to_path_buf(),
        None => keyfile::default_path()?,
    };
    if create {
        let (key, created) = keyfile::load_or_create(&path, random_bytes()?)?;
        Ok((key, KeyInfo { path, created }))
    } else if path.exists() {
        Ok((
            keyfile::load(&path)?,
            KeyInfo {
                path,
                created: false,
            },
        ))
    } else {
        Err(NetError::NoKey { path })
    }
}
