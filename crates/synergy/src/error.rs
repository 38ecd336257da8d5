//! The one error type of the synergy core: small, `Copy`, no strings.

use core::fmt;

/// Why the synergy core refused a call. Nothing is changed when an error is returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SynergyError {
    /// The arm has no sections.
    NoSections,
    /// The arm has more than [`crate::MAX_SECTIONS`] sections.
    TooManySections,
    /// The geometry and shape slices have different lengths.
    SectionCountMismatch,
    /// A section's shape holds NaN or an infinity.
    NonFiniteShape {
        /// Index of the offending section (0 = base).
        section: u8,
    },
    /// A section's backbone length is zero or negative.
    NonPositiveLength {
        /// Index of the offending section (0 = base).
        section: u8,
    },
    /// An [`crate::AlphaRange`] is not `0 <= min <= max <= ALPHA_MAX` with a finite
    /// step `> 0`.
    BadAlphaRange,
}

impl fmt::Display for SynergyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoSections => f.write_str("the arm has no sections"),
            Self::TooManySections => f.write_str("the arm has more than 16 sections"),
            Self::SectionCountMismatch => {
                f.write_str("geometry and shape slices have different lengths")
            }
            Self::NonFiniteShape { section } => {
                write!(f, "section {section} has a non-finite shape")
            }
            Self::NonPositiveLength { section } => {
                write!(f, "section {section} has a zero or negative length")
            }
            Self::BadAlphaRange => {
                f.write_str("alpha range is not 0 <= min <= max <= ALPHA_MAX with step > 0")
            }
        }
    }
}

impl core::error::Error for SynergyError {}
