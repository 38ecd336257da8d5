//! Sets of sections as bitmasks: bit `i` is section `i`, with section 0 the base (most
//! proximal) and section `n - 1` the tip (most distal).

use core::fmt;

/// The most sections an arm may have.
pub const MAX_SECTIONS: usize = 16;

/// A set of sections, bit `i` = section `i` (0 = base … N-1 = tip).
///
/// Only the low [`MAX_SECTIONS`] bits can name a section; [`SectionSet::within`] drops
/// the bits an arm of `n` sections does not have.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SectionSet(pub u32);

impl SectionSet {
    /// No section.
    pub const EMPTY: Self = Self(0);

    /// Every section of an arm of `n` sections (`n` is capped at [`MAX_SECTIONS`]).
    #[must_use]
    pub const fn all(n: usize) -> Self {
        let n = if n > MAX_SECTIONS { MAX_SECTIONS } else { n };
        Self(((1u64 << n) - 1) as u32)
    }

    /// The single section `i`; empty if `i >= MAX_SECTIONS`.
    #[must_use]
    pub const fn single(i: usize) -> Self {
        if i < MAX_SECTIONS {
            Self(1 << i)
        } else {
            Self::EMPTY
        }
    }

    /// The tip (most distal) section of an arm of `n` sections; empty for `n == 0`.
    #[must_use]
    pub const fn tip(n: usize) -> Self {
        if n == 0 || n > MAX_SECTIONS {
            Self::EMPTY
        } else {
            Self::single(n - 1)
        }
    }

    /// The raw bits.
    #[must_use]
    pub const fn bits(self) -> u32 {
        self.0
    }

    /// This set without the sections an arm of `n` sections does not have.
    #[must_use]
    pub const fn within(self, n: usize) -> Self {
        Self(self.0 & Self::all(n).0)
    }

    /// `true` if section `i` is in the set.
    #[must_use]
    pub const fn contains(self, i: usize) -> bool {
        i < MAX_SECTIONS && self.0 & (1 << i) != 0
    }

    /// Number of sections in the set.
    #[must_use]
    pub const fn count(self) -> u32 {
        self.0.count_ones()
    }

    /// `true` if no section is in the set.
    #[must_use]
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The set with section `i` added.
    #[must_use]
    pub const fn with(self, i: usize) -> Self {
        Self(self.0 | Self::single(i).0)
    }

    /// The set with section `i` removed.
    #[must_use]
    pub const fn without(self, i: usize) -> Self {
        Self(self.0 & !Self::single(i).0)
    }

    /// Sections in either set.
    #[must_use]
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }

    /// Sections in both sets.
    #[must_use]
    pub const fn intersection(self, other: Self) -> Self {
        Self(self.0 & other.0)
    }

    /// Sections in `self` but not in `other`.
    #[must_use]
    pub const fn difference(self, other: Self) -> Self {
        Self(self.0 & !other.0)
    }

    /// The sections of this set proximal to (nearer the base than) section `i`.
    #[must_use]
    pub const fn proximal_of(self, i: usize) -> Self {
        let below = if i >= 32 { u32::MAX } else { (1u32 << i) - 1 };
        Self(self.0 & below)
    }

    /// The sections of this set distal to (nearer the tip than) section `i`.
    #[must_use]
    pub const fn distal_of(self, i: usize) -> Self {
        let above = if i >= 31 { 0 } else { u32::MAX << (i + 1) };
        Self(self.0 & above)
    }

    /// The most proximal (lowest-index) section, if any.
    #[must_use]
    pub const fn most_proximal(self) -> Option<usize> {
        if self.0 == 0 {
            None
        } else {
            Some(self.0.trailing_zeros() as usize)
        }
    }

    /// The most distal (highest-index) section, if any.
    #[must_use]
    pub const fn most_distal(self) -> Option<usize> {
        if self.0 == 0 {
            None
        } else {
            Some(31 - self.0.leading_zeros() as usize)
        }
    }

    /// The sections from base to tip.
    #[must_use]
    pub const fn proximal_to_distal(self) -> ProximalToDistal {
        ProximalToDistal(self.0)
    }

    /// The sections from tip to base.
    #[must_use]
    pub const fn distal_to_proximal(self) -> DistalToProximal {
        DistalToProximal(self.0)
    }
}

impl fmt::Debug for SectionSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set().entries(self.proximal_to_distal()).finish()
    }
}

/// Iterator over a [`SectionSet`] from base to tip.
#[derive(Debug, Clone)]
pub struct ProximalToDistal(u32);

impl Iterator for ProximalToDistal {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        let i = SectionSet(self.0).most_proximal()?;
        self.0 &= self.0 - 1;
        Some(i)
    }
}

/// Iterator over a [`SectionSet`] from tip to base.
#[derive(Debug, Clone)]
pub struct DistalToProximal(u32);

impl Iterator for DistalToProximal {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        let i = SectionSet(self.0).most_distal()?;
        self.0 &= !(1 << i);
        Some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_tip_within() {
        assert_eq!(SectionSet::all(0), SectionSet::EMPTY);
        assert_eq!(SectionSet::all(3).bits(), 0b111);
        assert_eq!(SectionSet::all(16).bits(), 0xFFFF);
        assert_eq!(SectionSet::all(40).bits(), 0xFFFF);
        assert_eq!(SectionSet::tip(3).bits(), 0b100);
        assert_eq!(SectionSet::tip(0), SectionSet::EMPTY);
        assert_eq!(SectionSet(u32::MAX).within(2).bits(), 0b11);
        assert!(!SectionSet(u32::MAX).contains(16));
    }

    #[test]
    fn ordering_helpers() {
        let s = SectionSet(0b1011_0100);
        assert_eq!(s.most_proximal(), Some(2));
        assert_eq!(s.most_distal(), Some(7));
        assert_eq!(s.proximal_of(5).bits(), 0b0001_0100);
        assert_eq!(s.distal_of(4).bits(), 0b1010_0000);
        assert_eq!(s.distal_of(31), SectionSet::EMPTY);
        assert_eq!(s.proximal_of(40), s);
        let up: [usize; 4] = [2, 4, 5, 7];
        assert!(s.proximal_to_distal().eq(up));
        assert!(s.distal_to_proximal().eq(up.into_iter().rev()));
        assert_eq!(s.count(), 4);
        assert_eq!(s.with(0).without(7).bits(), 0b0011_0101);
    }
}
