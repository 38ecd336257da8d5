//! What a simulating plant knows beyond its sensors: where the arm file's objects (discs)
//! are now, and the physical truth the 3D view and the log show beside the RCS's estimate
//! ([`PhysicsSnapshot`]: the rod's centre line, every disc's pose and velocity, the contact
//! forces on it). Hardware and the emulator know none of it ([`super::Plant`]'s defaults).
//!
//! Fixed-size `Copy` values, filled without allocating, so the loop thread can send them to
//! the log by value (`docs/physics.md`, "What the RCS sees").

use crate::config::MAX_DISCS;

/// Most centre-line points a snapshot carries: every node of a 16-section arm at 8
/// elements per section (129); a finer rod is drawn through every `ceil(n / 128)`-th node
/// and its tip.
pub const MAX_LINE_POINTS: usize = 129;

/// One disc as the plant simulates it, and what the arm does to it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DiscPhysics {
    /// Centre `[x, z]` now (m, base frame).
    pub centre_m: [f64; 2],
    /// Radius (m).
    pub radius_m: f64,
    /// Velocity `[x, z]` (m/s; zero for a fixed disc).
    pub velocity_m_per_s: [f64; 2],
    /// The disc can move (`mass_kg` in the arm file).
    pub free: bool,
    /// Normal contact force on the disc `[x, z]` (N), summed over the touching elements.
    pub normal_force_n: [f64; 2],
    /// Friction force on the disc `[x, z]` (N), summed likewise.
    pub friction_force_n: [f64; 2],
    /// Sum of the elements' normal-force magnitudes (N).
    pub normal_magnitude_n: f64,
    /// Contact point `[x, z]` (m): the normal-force-weighted mean of the elements' contact
    /// points on the rod's surface; NaN without contact.
    pub contact_point_m: [f64; 2],
    /// Elements touching the disc.
    pub contact_elements: u32,
}

impl DiscPhysics {
    /// `true` when some element touches the disc with a positive normal force.
    #[must_use]
    pub fn in_contact(&self) -> bool {
        self.normal_magnitude_n > 0.0
    }
}

/// The plant's physical truth at one instant (after the tick's advance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsSnapshot {
    /// Centre-line points in use (the rest of `centre_line_m` is unused).
    pub points: u16,
    /// The rod's true centre line `[x, z]` (m, base frame), base first: its nodes.
    pub centre_line_m: [[f64; 2]; MAX_LINE_POINTS],
    /// Discs in use, in arm-file order.
    pub discs: u8,
    /// Every disc.
    pub disc: [DiscPhysics; MAX_DISCS],
}

impl Default for PhysicsSnapshot {
    fn default() -> Self {
        Self {
            points: 0,
            centre_line_m: [[0.0; 2]; MAX_LINE_POINTS],
            discs: 0,
            disc: [DiscPhysics::default(); MAX_DISCS],
        }
    }
}

impl PhysicsSnapshot {
    /// The centre-line points in use.
    #[must_use]
    pub fn centre_line(&self) -> &[[f64; 2]] {
        &self.centre_line_m[..usize::from(self.points).min(MAX_LINE_POINTS)]
    }

    /// The discs in use.
    #[must_use]
    pub fn discs(&self) -> &[DiscPhysics] {
        &self.disc[..usize::from(self.discs).min(MAX_DISCS)]
    }

    /// Sets the centre line from `nodes` (`count` of them, base first): every node when
    /// they fit, else every `ceil((count − 1) / (MAX_LINE_POINTS − 1))`-th and the last.
    pub fn set_centre_line(&mut self, count: usize, nodes: impl Iterator<Item = (f64, f64)>) {
        let stride = if count <= MAX_LINE_POINTS {
            1
        } else {
            (count - 1).div_ceil(MAX_LINE_POINTS - 1)
        };
        let mut k = 0;
        let mut last = None;
        for (i, (x, z)) in nodes.enumerate() {
            last = Some((i, [x, z]));
            if i % stride == 0 && k < MAX_LINE_POINTS {
                self.centre_line_m[k] = [x, z];
                k += 1;
            }
        }
        if let Some((i, p)) = last
            && i % stride != 0
            && k < MAX_LINE_POINTS
        {
            self.centre_line_m[k] = p;
            k += 1;
        }
        self.points = k as u16;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The line keeps its first and last node, at most MAX_LINE_POINTS, in order.
        #[test]
        fn centre_line_keeps_both_ends_and_fits(count in 1usize..5000) {
            let mut s = PhysicsSnapshot::default();
            s.set_centre_line(count, (0..count).map(|i| (i as f64, 0.0)));
            let line = s.centre_line();
            prop_assert!(!line.is_empty() && line.len() <= MAX_LINE_POINTS);
            prop_assert_eq!(line[0][0], 0.0);
            prop_assert_eq!(line[line.len() - 1][0], (count - 1) as f64);
            prop_assert!(line.windows(2).all(|w| w[0][0] < w[1][0]));
            if count <= MAX_LINE_POINTS {
                prop_assert_eq!(line.len(), count);
            }
        }
    }
}
