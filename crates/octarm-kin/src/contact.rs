//! Contact between a planar arm and discs in its bend plane: per-section clearance,
//! touching / penetrating masks, and the wrap angle (the grasp measure).
//!
//! Everything happens in the x–z plane of the base frame ([`crate::planar`]): the arm
//! starts at the origin along +z, positive curvature bends toward +x. A [`Disc`] is a
//! circle in that plane (an object seen edge-on). The exact definitions (also in
//! `docs/grasp.md`):
//!
//! - **clearance** of section `i`: the smallest distance from the disc centre to the
//!   section's backbone arc, minus the disc radius (m). Negative = the backbone is inside
//!   the disc; `-clearance` is the penetration depth.
//! - section `i` **touches** when its clearance ≤ `tolerance_m`, and **penetrates** when
//!   its clearance < `-tolerance_m`.
//! - the **contact set** is every backbone point within `radius + tolerance_m` of the
//!   centre (one or two intervals of arc per section).
//! - the **wrap angle** is the angle swept about the disc centre by the contact set: the
//!   sum, over its intervals, of the continuous change of the polar angle of the backbone
//!   point seen from the centre. Signed: positive in the sense of positive (rightward)
//!   curvature, i.e. clockwise in the x–z plane drawn with x right and z up. A backbone
//!   lying along the disc's rim for a full turn gives 2π; a straight backbone tangent to
//!   the disc gives about `2·acos(r/(r+tol))` (the chord inside the tolerance band).
//!
//! Per arc everything is closed form. In the section's own frame (`t` along the base
//! tangent, `w` toward the side it bends to, `κ = |k|`), with the centre at `(t, w)`:
//!
//! ```text
//! arc position of the nearest circle point   u_c = atan2(κ t, 1 − κ w) / κ   (→ t as κ → 0)
//! signed distance circle → centre            q   = (2w − κ(t² + w²)) / (1 + κ D)
//!                                             κ D = hypot(κ t, 1 − κ w)
//! half-width of the contact set (arc length) h_u = 2 asin(κ h / 2) / κ,
//!                                             h   = sqrt((ρ² − q²) / (κ D)),  ρ = r + tol
//! ```
//!
//! which stay exact through `κ = 0` (no `1/κ` is ever formed from a large radius).
//! Along the circle the distance to the centre only grows with the angle from `u_c`, so
//! the nearest point of an arc is `u_c` (or a shift by one turn) if inside it, else an
//! end, and the contact set is `[u_c − h_u, u_c + h_u]` (and its shifts) cut to the arc.
//!
//! The swept angle of a contact interval is summed as `atan2(cross, dot)` over at most
//! [`MAX_PIECES`] equal pieces, each turning at most π/4 and no longer than a quarter of
//! the disc radius: exact unless the backbone passes within about 0.03·r of the centre
//! (a penetration of 97 % of the radius, far past any accepted grasp).

use crate::error::{KinError, finite};
use crate::math::{asin, atan2, norm2, sincos, sqrt};
use crate::shape::PlanarShape;

/// Below this curvature (1/m) a section is treated as straight: the arc differs from its
/// chord by less than `κ s² / 8` (under 1e-13 m for sections under a metre).
const STRAIGHT_BELOW_PER_M: f64 = 1e-12;

/// Most pieces one contact interval is split into for the swept angle.
pub const MAX_PIECES: usize = 64;

/// Most sections the masks of [`DiscContact`] hold.
pub const MAX_MASK_SECTIONS: usize = 32;

/// A disc in the arm's bend plane (the x–z plane of the base frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre x (m); +x is the arm's right.
    pub centre_x_m: f64,
    /// Centre z (m); +z is along the straight arm.
    pub centre_z_m: f64,
    /// Radius (m), > 0.
    pub radius_m: f64,
}

impl Disc {
    /// A checked disc: finite, radius > 0.
    pub fn new(centre_x_m: f64, centre_z_m: f64, radius_m: f64) -> Result<Self, KinError> {
        let d = Self {
            centre_x_m,
            centre_z_m,
            radius_m,
        };
        d.check()?;
        Ok(d)
    }

    /// Checks the invariants of [`Disc::new`].
    pub fn check(&self) -> Result<(), KinError> {
        finite(self.centre_x_m)?;
        finite(self.centre_z_m)?;
        finite(self.radius_m)?;
        if self.radius_m <= 0.0 {
            return Err(KinError::NonPositiveLength);
        }
        Ok(())
    }
}

/// One section against one disc.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionContact {
    /// Smallest distance from the disc centre to the backbone, minus the radius (m).
    pub clearance_m: f64,
    /// Signed angle the section's part of the contact set sweeps about the centre (rad).
    pub sweep_rad: f64,
}

/// The whole arm against one disc.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiscContact {
    /// Bit `i` set: section `i` touches (clearance ≤ tolerance).
    pub touching: u32,
    /// Bit `i` set: section `i` penetrates (clearance < −tolerance).
    pub penetrating: u32,
    /// The smallest clearance over all sections (m).
    pub min_clearance_m: f64,
    /// The signed wrap angle (rad): the sum of the sections' sweeps.
    pub wrap_rad: f64,
}

impl DiscContact {
    /// Penetration depth beyond nothing (m): `max(0, −min_clearance_m)`.
    #[must_use]
    pub fn penetration_m(&self) -> f64 {
        (-self.min_clearance_m).max(0.0)
    }
}

/// A section placed in the plane: base point, unit tangent and bend-side normal at the
/// base (toward the centre of curvature, or the +curvature side when straight), heading
/// (angle of the tangent from +z toward +x), signed curvature, length.
#[derive(Debug, Clone, Copy)]
struct PlacedArc {
    x_m: f64,
    z_m: f64,
    tangent: (f64, f64),
    normal: (f64, f64),
    heading_rad: f64,
    k_per_m: f64,
    len_m: f64,
}

impl PlacedArc {
    fn new(x_m: f64, z_m: f64, heading_rad: f64, shape: &PlanarShape) -> Self {
        let (s, c) = sincos(heading_rad);
        let k = shape.signed_curvature_per_m;
        let side = if k < 0.0 { -1.0 } else { 1.0 };
        Self {
            x_m,
            z_m,
            tangent: (s, c),
            normal: (side * c, -side * s),
            heading_rad,
            k_per_m: k,
            len_m: shape.length_m,
        }
    }

    /// The point at arc `u` (m) from the base.
    fn point(&self, u: f64) -> (f64, f64) {
        let ((tx, tz), (nx, nz)) = (self.tangent, self.normal);
        let th = self.k_per_m.abs() * u;
        let along = u * crate::math::sinc(th);
        let across = u * th * crate::math::versinc(th);
        (
            self.x_m + tx * along + nx * across,
            self.z_m + tz * along + nz * across,
        )
    }

    /// The next section's placement.
    fn next(&self, shape: &PlanarShape) -> Self {
        let (x_m, z_m) = self.point(self.len_m);
        Self::new(
            x_m,
            z_m,
            self.heading_rad + self.k_per_m * self.len_m,
            shape,
        )
    }
}

/// Signed angle from `a` to `b` about `c`, positive clockwise in (x right, z up).
fn turn_about(c: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (ax, az) = (a.0 - c.0, a.1 - c.1);
    let (bx, bz) = (b.0 - c.0, b.1 - c.1);
    -atan2(ax * bz - az * bx, ax * bx + az * bz)
}

/// The angle swept about `c` by the arc between `ua` and `ub`.
fn sweep(arc: &PlacedArc, c: (f64, f64), radius_m: f64, ua: f64, ub: f64) -> f64 {
    let len = ub - ua;
    if !(len > 0.0) {
        return 0.0;
    }
    let turn = arc.k_per_m.abs() * len;
    let by_turn = turn / (core::f64::consts::PI / 4.0);
    let by_len = len / (0.25 * radius_m);
    let n = crate::math::ceil(by_turn.max(by_len)).clamp(1.0, MAX_PIECES as f64) as usize;
    let step = len / n as f64;
    let mut prev = arc.point(ua);
    let mut total = 0.0;
    for j in 1..=n {
        let u = if j == n { ub } else { ua + step * j as f64 };
        let p = arc.point(u);
        total += turn_about(c, prev, p);
        prev = p;
    }
    total
}

/// One section against one disc.
fn section_contact(arc: &PlacedArc, disc: &Disc, tolerance_m: f64) -> SectionContact {
    let c = (disc.centre_x_m, disc.centre_z_m);
    let ((tx, tz), (nx, nz)) = (arc.tangent, arc.normal);
    let (dx, dz) = (c.0 - arc.x_m, c.1 - arc.z_m);
    let t = dx * tx + dz * tz;
    let w = dx * nx + dz * nz;
    let kappa = arc.k_per_m.abs();
    let s = arc.len_m;
    let rho = disc.radius_m + tolerance_m;
    let dist_at = |u: f64| {
        let p = arc.point(u);
        norm2(p.0 - c.0, p.1 - c.1)
    };
    let ends = dist_at(0.0).min(dist_at(s));

    if kappa < STRAIGHT_BELOW_PER_M {
        let dist = if (0.0..=s).contains(&t) {
            w.abs()
        } else {
            ends
        };
        let half = sqrt((rho * rho - w * w).max(0.0));
        let sweep_rad = if w.abs() <= rho {
            sweep(
                arc,
                c,
                disc.radius_m,
                (t - half).max(0.0),
                (t + half).min(s),
            )
        } else {
            0.0
        };
        return SectionContact {
            clearance_m: dist - disc.radius_m,
            sweep_rad,
        };
    }

    let kd = norm2(kappa * t, 1.0 - kappa * w);
    let u_c = atan2(kappa * t, 1.0 - kappa * w) / kappa;
    let q = (2.0 * w - kappa * (t * t + w * w)) / (1.0 + kd);
    let period = 2.0 * core::f64::consts::PI / kappa;
    // The shifts of u_c by whole turns that can meet [0, s] (a few at most).
    let first = libm::floor(-u_c / period);
    let mut dist = ends;
    let mut m = first;
    while u_c + m * period <= s {
        let u = u_c + m * period;
        if u >= 0.0 {
            dist = dist.min(q.abs());
        }
        m += 1.0;
        if m - first > 8.0 {
            break;
        }
    }

    let mut sweep_rad = 0.0;
    if q.abs() <= rho {
        let h = sqrt((rho * rho - q * q) / kd);
        let half_turn = kappa * h / 2.0;
        if !(half_turn < 1.0) {
            // The whole circle lies within reach: the whole arc is in contact.
            sweep_rad = sweep(arc, c, disc.radius_m, 0.0, s);
        } else {
            let half = 2.0 * asin(half_turn) / kappa;
            let mut m = libm::floor((-half - u_c) / period);
            let last = s + half - u_c;
            let mut count = 0;
            while m * period <= last && count < 8 {
                let mid = u_c + m * period;
                let (a, b) = ((mid - half).max(0.0), (mid + half).min(s));
                if b > a {
                    sweep_rad += sweep(arc, c, disc.radius_m, a, b);
                }
                m += 1.0;
                count += 1;
            }
        }
    }
    SectionContact {
        clearance_m: dist - disc.radius_m,
        sweep_rad,
    }
}

/// The arm `shapes` (base first) against `disc`, with contact tolerance `tolerance_m`
/// (≥ 0). Writes each section's result into `per_section` (same length as `shapes`) and
/// returns the whole-arm summary. Fails on a malformed shape or disc, a negative or
/// non-finite tolerance, mismatched slices, or more than [`MAX_MASK_SECTIONS`] sections,
/// and with [`KinError::NonFinite`] when a disc so far away or so large that its distances
/// overflow `f64` gives a non-finite clearance or wrap (a result is always finite).
pub fn disc_contact(
    shapes: &[PlanarShape],
    disc: &Disc,
    tolerance_m: f64,
    per_section: &mut [SectionContact],
) -> Result<DiscContact, KinError> {
    if shapes.len() != per_section.len() || shapes.is_empty() || shapes.len() > MAX_MASK_SECTIONS {
        return Err(KinError::SliceLength);
    }
    disc.check()?;
    finite(tolerance_m)?;
    if tolerance_m < 0.0 {
        return Err(KinError::OutOfLimits);
    }
    for s in shapes {
        s.to_spatial().check()?;
    }
    let mut arc = PlacedArc::new(0.0, 0.0, 0.0, &shapes[0]);
    let mut out = DiscContact {
        min_clearance_m: f64::INFINITY,
        ..DiscContact::default()
    };
    for (i, (shape, o)) in shapes.iter().zip(per_section.iter_mut()).enumerate() {
        if i > 0 {
            arc = arc.next(shape);
        }
        *o = section_contact(&arc, disc, tolerance_m);
        if o.clearance_m <= tolerance_m {
            out.touching |= 1 << i;
        }
        if o.clearance_m < -tolerance_m {
            out.penetrating |= 1 << i;
        }
        out.min_clearance_m = out.min_clearance_m.min(o.clearance_m);
        out.wrap_rad += o.sweep_rad;
    }
    finite(out.min_clearance_m)?;
    finite(out.wrap_rad)?;
    for o in per_section.iter() {
        finite(o.clearance_m)?;
        finite(o.sweep_rad)?;
    }
    Ok(out)
}

/// A point of the planar backbone at arc `arc_m` from the base, as (x, z) in metres (for
/// tests and drawing; `arc_m` is clamped to the arm).
pub fn planar_point(shapes: &[PlanarShape], arc_m: f64) -> Result<(f64, f64), KinError> {
    let Some(first) = shapes.first() else {
        return Err(KinError::SliceLength);
    };
    finite(arc_m)?;
    let mut arc = PlacedArc::new(0.0, 0.0, 0.0, first);
    let mut left = arc_m.max(0.0);
    for (i, shape) in shapes.iter().enumerate() {
        shape.to_spatial().check()?;
        if i > 0 {
            arc = arc.next(shape);
        }
        if left <= arc.len_m || i + 1 == shapes.len() {
            return Ok(arc.point(left.min(arc.len_m)));
        }
        left -= arc.len_m;
    }
    Ok(arc.point(arc.len_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn arm(k: f64) -> [PlanarShape; 1] {
        [PlanarShape {
            length_m: 2.0 * PI / k.abs(),
            signed_curvature_per_m: k,
        }]
    }

    #[test]
    fn a_full_circle_on_the_rim_wraps_two_pi() {
        // One full turn of radius 0.1 m, centre at (0.1, 0): a disc of 0.1 m there.
        let shapes = arm(10.0);
        let disc = Disc::new(0.1, 0.0, 0.1).expect("disc");
        let mut per = [SectionContact::default(); 1];
        let c = disc_contact(&shapes, &disc, 1e-3, &mut per).expect("contact");
        assert!(per[0].clearance_m.abs() < 1e-12, "{per:?}");
        assert!((c.wrap_rad - 2.0 * PI).abs() < 1e-9, "{c:?}");
        assert_eq!((c.touching, c.penetrating), (1, 0));
    }

    #[test]
    fn a_straight_arm_beside_a_disc_has_its_distance_as_clearance() {
        let shapes = [PlanarShape::straight(0.5)];
        let disc = Disc::new(0.2, 0.25, 0.05).expect("disc");
        let mut per = [SectionContact::default(); 1];
        let c = disc_contact(&shapes, &disc, 0.0, &mut per).expect("contact");
        assert!((c.min_clearance_m - 0.15).abs() < 1e-12);
        assert_eq!((c.touching, c.wrap_rad), (0, 0.0));
    }

    #[test]
    fn a_left_curl_wraps_negative() {
        let shapes = arm(-10.0);
        let disc = Disc::new(-0.1, 0.0, 0.1).expect("disc");
        let mut per = [SectionContact::default(); 1];
        let c = disc_contact(&shapes, &disc, 1e-3, &mut per).expect("contact");
        assert!((c.wrap_rad + 2.0 * PI).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn bad_input_is_refused() {
        let shapes = [PlanarShape::straight(0.5)];
        let mut per = [SectionContact::default(); 1];
        let bad = Disc {
            centre_x_m: 0.0,
            centre_z_m: f64::NAN,
            radius_m: 0.1,
        };
        assert_eq!(
            disc_contact(&shapes, &bad, 0.0, &mut per),
            Err(KinError::NonFinite)
        );
        let disc = Disc::new(0.0, 0.0, 0.1).expect("disc");
        assert_eq!(
            disc_contact(&shapes, &disc, -1.0, &mut per),
            Err(KinError::OutOfLimits)
        );
        assert_eq!(
            disc_contact(&shapes, &disc, 0.0, &mut []),
            Err(KinError::SliceLength)
        );
    }
}
