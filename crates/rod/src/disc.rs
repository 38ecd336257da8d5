//! Cylinders whose axis is normal to the bend plane (the arm file's discs), fixed or
//! free, and the penalty contact between them and the rod's elements.
//!
//! Contact per element and disc, after PyElastica's `RodCylinderContact`: the closest
//! point Q of the element's segment to the disc centre C, penetration
//! `γ = r_rod + R − |C − Q|`; when `γ > 0` the disc receives
//! `F_n = max(0, k γ − ν v_n) n̂` (n̂ from Q to C, `v_n = (v_disc − v_elem)·n̂`, `v_elem`
//! the mean of the element's two node velocities) plus friction
//! `F_t = −min(c |v_t|, μ |F_n|) v̂_t` (viscous below Coulomb saturation: regularised
//! Coulomb), and the element's two nodes receive `−(F_n + F_t)/2` each. Unlike
//! PyElastica, the normal force is never attractive and the end elements split it
//! evenly too. Disc rotation is not modelled.
//!
//! A free disc slides on the ground plane (normal to y) with regularised Coulomb
//! friction `−min(c_g |v|, μ_g m |g_y| b) v̂`, and feels the in-plane gravity `m (g_x, g_z) b`.

use crate::math::sqrt;
use crate::params::{RodError, non_negative, positive};

/// One disc: where it is, how big, and whether it can move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre x (m).
    pub x_m: f64,
    /// Centre z (m).
    pub z_m: f64,
    /// Radius (m).
    pub radius_m: f64,
    /// `None`: fixed; `Some(kg)`: free with that mass.
    pub mass_kg: Option<f64>,
    /// Friction coefficient against the ground plane (free discs).
    pub ground_friction: f64,
    /// Friction regularisation slope against the ground (N·s/m).
    pub ground_friction_damping_n_s_per_m: f64,
    /// Velocity x (m/s).
    pub vx_m_per_s: f64,
    /// Velocity z (m/s).
    pub vz_m_per_s: f64,
}

impl Disc {
    /// A fixed disc.
    pub fn fixed(x_m: f64, z_m: f64, radius_m: f64) -> Result<Self, RodError> {
        Self::free(x_m, z_m, radius_m, None, 0.0)
    }

    /// A disc with `mass_kg` (`None` = fixed) and ground friction `ground_friction`
    /// (regularised with slope `mass · 100/s`, i.e. full Coulomb force at 1 cm/s·μg).
    pub fn free(
        x_m: f64,
        z_m: f64,
        radius_m: f64,
        mass_kg: Option<f64>,
        ground_friction: f64,
    ) -> Result<Self, RodError> {
        if !(x_m.is_finite() && z_m.is_finite()) {
            return Err(RodError::NotFinite("disc centre"));
        }
        positive("disc radius_m", radius_m)?;
        if let Some(m) = mass_kg {
            positive("disc mass_kg", m)?;
        }
        non_negative("disc friction", ground_friction)?;
        Ok(Self {
            x_m,
            z_m,
            radius_m,
            mass_kg,
            ground_friction,
            ground_friction_damping_n_s_per_m: mass_kg.unwrap_or(0.0) * 100.0,
            vx_m_per_s: 0.0,
            vz_m_per_s: 0.0,
        })
    }

    /// `true` if the disc can move.
    #[must_use]
    pub fn is_free(&self) -> bool {
        self.mass_kg.is_some()
    }
}

/// The contact law's constants, copied from the rod's parameters.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContactLaw {
    pub k: f64,
    pub nu: f64,
    pub mu: f64,
    pub c: f64,
    pub rod_radius_m: f64,
}

/// Result of one element–disc contact: force on the disc (x, z), its normal part (as a
/// magnitude and as a vector) and the contact point on the rod's surface.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ContactForce {
    pub fx: f64,
    pub fz: f64,
    pub normal_n: f64,
    pub normal_x_n: f64,
    pub normal_z_n: f64,
    pub point_x_m: f64,
    pub point_z_m: f64,
}

/// What the rod does to one disc in the last force evaluation (the last sub-step of an
/// `advance`): the sums over every element touching it. Forces act **on the disc** (the
/// rod feels the opposite), in the base frame's bend plane `(x, z)`, in N.
///
/// This is the contact-force record other layers read (the RCS's log and 3D view,
/// reflexes): `Rod::disc_loads`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DiscLoad {
    /// Sum of the normal forces `F_n` (x, z) (N), pushing the disc away from the rod.
    pub normal_n: (f64, f64),
    /// Sum of the friction forces `F_t` (x, z) (N), along the rod's surface.
    pub friction_n: (f64, f64),
    /// Sum of the normal forces' magnitudes (N) (≥ |`normal_n`|: opposite pushes cancel
    /// in the vector sum, not here).
    pub normal_magnitude_n: f64,
    /// Contact point (x, z) (m): the mean of the elements' contact points (the point of
    /// the element's centre line closest to the disc centre, moved by the rod radius
    /// toward the centre), weighted by their normal force magnitudes; `None` without
    /// contact (or with contact but zero normal force).
    pub point_m: Option<(f64, f64)>,
    /// Elements touching the disc.
    pub elements: u32,
}

impl DiscLoad {
    /// Adds one element's contact.
    #[inline]
    pub(crate) fn add(&mut self, c: &ContactForce) {
        self.normal_n.0 += c.normal_x_n;
        self.normal_n.1 += c.normal_z_n;
        self.friction_n.0 += c.fx - c.normal_x_n;
        self.friction_n.1 += c.fz - c.normal_z_n;
        // A running weighted mean: no division by a zero total.
        let w = c.normal_n;
        self.normal_magnitude_n += w;
        if w > 0.0 {
            let (px, pz) = self.point_m.unwrap_or((c.point_x_m, c.point_z_m));
            let t = w / self.normal_magnitude_n;
            self.point_m = Some((px + t * (c.point_x_m - px), pz + t * (c.point_z_m - pz)));
        }
        self.elements += 1;
    }
}

impl ContactLaw {
    /// The force on `disc` from the segment `p0 → p1` whose mean velocity is `(vx, vz)`,
    /// or `None` without contact.
    #[inline]
    pub fn element(
        &self,
        disc: &Disc,
        p0: (f64, f64),
        p1: (f64, f64),
        v: (f64, f64),
    ) -> Option<ContactForce> {
        let reach = self.rod_radius_m + disc.radius_m;
        let (ex, ez) = (p1.0 - p0.0, p1.1 - p0.1);
        let (cx, cz) = (disc.x_m - p0.0, disc.z_m - p0.1);
        // Cheap reject: the centre farther from p0 than reach + segment length.
        let ee = ex * ex + ez * ez;
        let cc = cx * cx + cz * cz;
        let lim = reach + sqrt(ee);
        if cc >= lim * lim {
            return None;
        }
        let t = if ee > 0.0 {
            ((cx * ex + cz * ez) / ee).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (dx, dz) = (cx - t * ex, cz - t * ez);
        let d = sqrt(dx * dx + dz * dz);
        let gamma = reach - d;
        if !(gamma > 0.0) || !(d > 0.0) {
            return None;
        }
        let (nx, nz) = (dx / d, dz / d);
        let (rvx, rvz) = (disc.vx_m_per_s - v.0, disc.vz_m_per_s - v.1);
        let vn = rvx * nx + rvz * nz;
        let fnorm = (self.k * gamma - self.nu * vn).max(0.0);
        let (tx, tz) = (rvx - vn * nx, rvz - vn * nz);
        let vt = sqrt(tx * tx + tz * tz);
        let ft = (self.c * vt).min(self.mu * fnorm);
        let (ux, uz) = if vt > 0.0 {
            (tx / vt, tz / vt)
        } else {
            (0.0, 0.0)
        };
        Some(ContactForce {
            fx: fnorm * nx - ft * ux,
            fz: fnorm * nz - ft * uz,
            normal_n: fnorm,
            normal_x_n: fnorm * nx,
            normal_z_n: fnorm * nz,
            point_x_m: p0.0 + t * ex + self.rod_radius_m * nx,
            point_z_m: p0.1 + t * ez + self.rod_radius_m * nz,
        })
    }
}

/// Ground friction and in-plane gravity on a free disc `(fx, fz)` (N).
#[inline]
pub(crate) fn ground_force(disc: &Disc, g_plane: (f64, f64), g_normal: f64) -> (f64, f64) {
    let Some(m) = disc.mass_kg else {
        return (0.0, 0.0);
    };
    let (vx, vz) = (disc.vx_m_per_s, disc.vz_m_per_s);
    let v = sqrt(vx * vx + vz * vz);
    let f =
        (disc.ground_friction_damping_n_s_per_m * v).min(disc.ground_friction * m * g_normal.abs());
    let (ux, uz) = if v > 0.0 {
        (vx / v, vz / v)
    } else {
        (0.0, 0.0)
    };
    (m * g_plane.0 - f * ux, m * g_plane.1 - f * uz)
}
