//! The pre-shared key and the HMAC-SHA256 tag every datagram carries.
//!
//! The tag is the first [`TAG_LEN`] (16) bytes of
//! `HMAC-SHA256(key, datagram[0 .. len − 16])` (RFC 2104, key = the 32-byte PSK), i.e. it
//! covers the header (so type and version cannot be swapped) and the whole body. 128 bits is
//! the truncation NIST SP 800-107 allows for HMAC and leaves forgery at 2⁻¹²⁸ per attempt.
//!
//! [`Authenticator`] keys the HMAC once (the inner and outer pads are hashed at
//! construction) and clones that state per datagram, so signing or verifying a command costs
//! about three SHA-256 compressions. Verification is constant-time
//! (`Mac::verify_truncated_left`).

use core::fmt;

use hmac::{Hmac, KeyInit, Mac};
use sha2::Sha256;

use crate::error::RejectReason;

/// Length of the truncated HMAC-SHA256 tag at the end of every datagram.
pub const TAG_LEN: usize = 16;

/// Length of the pre-shared key.
pub const KEY_LEN: usize = 32;

/// The 32-byte pre-shared key. `Debug` does not print it.
#[derive(Clone, PartialEq, Eq)]
pub struct Key([u8; KEY_LEN]);

impl Key {
    /// Wrap raw key bytes (from a key file, see `keyfile` with the `std` feature).
    #[must_use]
    pub const fn from_bytes(bytes: [u8; KEY_LEN]) -> Self {
        Self(bytes)
    }

    /// The raw bytes (for writing a key file).
    #[must_use]
    pub const fn as_bytes(&self) -> &[u8; KEY_LEN] {
        &self.0
    }
}

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Key(<redacted>)")
    }
}

type HmacSha256 = Hmac<Sha256>;

/// A keyed HMAC-SHA256 ready to sign and verify datagrams.
#[derive(Clone)]
pub struct Authenticator {
    keyed: HmacSha256,
}

impl fmt::Debug for Authenticator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Authenticator(HMAC-SHA256, <key redacted>)")
    }
}

impl Authenticator {
    /// Key the HMAC with `key`.
    #[must_use]
    pub fn new(key: &Key) -> Self {
        // RFC 2104: a key shorter than the 64-byte block is zero-padded to the block size.
        // Doing it here lets us use the infallible fixed-size constructor.
        let mut block = [0u8; 64];
        block[..KEY_LEN].copy_from_slice(&key.0);
        let keyed = HmacSha256::new(&block.into());
        Self { keyed }
    }

    /// The 16-byte tag of `signed_part` (everything before the tag).
    #[must_use]
    pub fn tag(&self, signed_part: &[u8]) -> [u8; TAG_LEN] {
        let mut mac = self.keyed.clone();
        mac.update(signed_part);
        let full = mac.finalize().into_bytes();
        let mut tag = [0u8; TAG_LEN];
        tag.copy_from_slice(&full[..TAG_LEN]);
        tag
    }

    /// Write the tag of `datagram[..len − 16]` into its last 16 bytes. `datagram` must be at
    /// least `TAG_LEN` long (callers check; shorter input is left untouched).
    pub(crate) fn sign_in_place(&self, datagram: &mut [u8]) {
        let Some(split) = datagram.len().checked_sub(TAG_LEN) else {
            return;
        };
        let (signed, tag) = datagram.split_at_mut(split);
        tag.copy_from_slice(&self.tag(signed));
    }

    /// Verify the trailing 16-byte tag of `datagram` in constant time.
    pub fn verify(&self, datagram: &[u8]) -> Result<(), RejectReason> {
        let split = datagram
            .len()
            .checked_sub(TAG_LEN)
            .ok_or(RejectReason::BadLength)?;
        let (signed, tag) = datagram.split_at(split);
        let mut mac = self.keyed.clone();
        mac.update(signed);
        mac.verify_truncated_left(tag)
            .map_err(|_| RejectReason::BadTag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tag_is_truncated_rfc2104_hmac_sha256() {
        // RFC 4231 test case 2 uses a 4-byte key; check our padding path against the
        // generic slice constructor for a 32-byte key instead.
        let key = Key::from_bytes(core::array::from_fn(|i| i as u8));
        let ours = Authenticator::new(&key).tag(b"what do ya want for nothing?");
        let mut reference = HmacSha256::new_from_slice(key.as_bytes()).expect("any key size");
        reference.update(b"what do ya want for nothing?");
        let full = reference.finalize().into_bytes();
        assert_eq!(ours[..], full[..TAG_LEN]);
    }

    #[test]
    fn rfc4231_case_2_prefix() {
        // RFC 4231 4.3: key "Jefe", data "what do ya want for nothing?".
        let expected_prefix = [
            0x5b, 0xdc, 0xc1, 0x46, 0xbf, 0x60, 0x75, 0x4e, 0x6a, 0x04, 0x24, 0x26, 0x08, 0x95,
            0x75, 0xc7,
        ];
        let mut reference = HmacSha256::new_from_slice(b"Jefe").expect("any key size");
        reference.update(b"what do ya want for nothing?");
        assert_eq!(
            reference.finalize().into_bytes()[..TAG_LEN],
            expected_prefix
        );
    }

    #[test]
    fn verify_rejects_other_key_and_short_input() {
        let a = Authenticator::new(&Key::from_bytes([1; 32]));
        let b = Authenticator::new(&Key::from_bytes([2; 32]));
        let mut d = [7u8; 40];
        a.sign_in_place(&mut d);
        assert_eq!(a.verify(&d), Ok(()));
        assert_eq!(b.verify(&d), Err(RejectReason::BadTag));
        assert_eq!(a.verify(&d[..3]), Err(RejectReason::BadLength));
    }
}
