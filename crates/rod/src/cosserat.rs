//! The planar discrete Cosserat rod and its position-Verlet integrator.
//!
//! PyElastica's staggered grid reduced to the bend plane (x–z): `n` straight elements
//! between `n + 1` nodes; nodes carry position and velocity, elements an angle θ (from +z
//! toward +x, i.e. the director d3 = (sin θ, cos θ), d1 = (cos θ, −sin θ)) and angular
//! velocity ω. Per element, with `a = (x_{j+1} − x_j)/l0`:
//!
//! - strains `σ1 = a·d1` (shear), `σ3 = a·d3 − 1` (stretch), internal force in the
//!   material frame `n1 = α_c G A σ1`, `n3 = E A (σ3 − σ3⁰)`, in the lab frame
//!   `N = n1 d1 + n3 d3`; node `j` gets `+N`, node `j+1` gets `−N`;
//! - shear couple on the element `l0 (n1 (1 + σ3) − n3 σ1)`;
//! - at bond `k` (node `k`, between element `k−1` and `k`; bond 0 joins the base frame to
//!   element 0 when [`Clamp::BaseFrame`]): moment `M_k = (E I / D_k)(θ_k − θ_{k−1} − φ⁰_k)`
//!   with `D_k` the rest Voronoi length, `+M_k` on element `k−1`, `−M_k` on element `k`.
//!
//! This is the energy `Σ ½ l0 (σ−σ⁰)ᵀS(σ−σ⁰) + Σ ½ (EI/D) (Δθ − φ⁰)²` differentiated
//! exactly, so undamped motion conserves energy to the integrator's bounded error.
//! PyElastica's dilatation factors (`/e`, `/ε³`) are left out: they change forces at
//! the order of the axial strain (1e-4 in the checks).
//!
//! Why planar: the arm's synergies bend it in one plane and the discs' axes are normal
//! to it, so twist and out-of-plane bending are never excited by contact or gravity in
//! the plane; out-of-plane loads (gravity's y part) are carried by the plane (a table).
//!
//! Stepping: position Verlet (half drift, kick, half drift) with PyElastica's analytic
//! damping `v, ω ← exp(−γ h)·(v, ω)` after the kick. [`Rod::advance`] splits any dt into
//! equal sub-steps no longer than [`Rod::max_substep_s`].

use crate::disc::{ContactForce, ContactLaw, Disc, DiscLoad, ground_force};
use crate::math::{ceil, cos, exp, sin, sin_cos, sqrt};
use crate::params::{Clamp, RodError, RodParams, SHEAR_CORRECTION, positive};
use alloc::vec;
use alloc::vec::Vec;

/// Most elements a rod may have.
pub const MAX_ELEMENTS: usize = 4096;
/// Most discs a rod may touch.
pub const MAX_DISCS: usize = 16;

/// The rod: parameters, state, and scratch space (all allocated in [`Rod::new`]).
#[derive(Debug, Clone)]
pub struct Rod {
    pub(crate) p: RodParams,
    pub(crate) n: usize,
    // Nodes (n + 1).
    pub(crate) x: Vec<f64>,
    pub(crate) z: Vec<f64>,
    vx: Vec<f64>,
    vz: Vec<f64>,
    fx: Vec<f64>,
    fz: Vec<f64>,
    mass: Vec<f64>,
    inv_m: Vec<f64>,
    ext_fx: Vec<f64>,
    ext_fz: Vec<f64>,
    // Elements (n).
    pub(crate) th: Vec<f64>,
    c: Vec<f64>,
    s: Vec<f64>,
    w: Vec<f64>,
    tau: Vec<f64>,
    pub(crate) l0: Vec<f64>,
    inv_l0: Vec<f64>,
    ea: Vec<f64>,
    ga: Vec<f64>,
    inertia: Vec<f64>,
    inv_j: Vec<f64>,
    sig0: Vec<f64>,
    nx: Vec<f64>,
    nz: Vec<f64>,
    contact_n: Vec<f64>,
    // Bonds (n): bond k at node k.
    kb: Vec<f64>,
    phi0: Vec<f64>,
    tip_moment_nm: f64,
    discs: Vec<Disc>,
    disc_fx: Vec<f64>,
    disc_fz: Vec<f64>,
    disc_loads: Vec<DiscLoad>,
    law: ContactLaw,
    max_substep_s: f64,
    time_s: f64,
}

#[inline]
fn rotate(c: f64, s: f64, d: f64) -> (f64, f64) {
    // cos/sin of a small angle by series (|d| < 0.05: error < 1e-16), else libm.
    let (cd, sd) = if d.abs() < 0.05 {
        let d2 = d * d;
        (
            1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 / 720.0)),
            d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0))),
        )
    } else {
        (cos(d), sin(d))
    };
    (c * cd - s * sd, s * cd + c * sd)
}

impl Rod {
    /// A straight rod along +z from the origin with element rest lengths `rest_lengths_m`.
    pub fn new(params: RodParams, rest_lengths_m: &[f64]) -> Result<Self, RodError> {
        params.check()?;
        let n = rest_lengths_m.len();
        if n == 0 || n > MAX_ELEMENTS {
            return Err(RodError::ElementCount);
        }
        for &l in rest_lengths_m {
            positive("element rest length", l)?;
        }
        let area = params.area_m2();
        let i2 = params.second_moment_m4();
        let rho = params.density_kg_per_m3;
        let ei = params.youngs_modulus_pa * i2;
        let mut mass = vec![0.0; n + 1];
        let mut z = vec![0.0; n + 1];
        for (j, &l) in rest_lengths_m.iter().enumerate() {
            mass[j] += 0.5 * rho * area * l;
            mass[j + 1] += 0.5 * rho * area * l;
            z[j + 1] = z[j] + l;
        }
        let mut kb = vec![0.0; n];
        for k in 1..n {
            kb[k] = ei / (0.5 * (rest_lengths_m[k - 1] + rest_lengths_m[k]));
        }
        if params.clamp == Clamp::BaseFrame {
            kb[0] = ei / (0.5 * rest_lengths_m[0]);
        }
        let inertia: Vec<f64> = rest_lengths_m.iter().map(|l| rho * i2 * l).collect();
        let mut rod = Self {
            p: params,
            n,
            x: vec![0.0; n + 1],
            z,
            vx: vec![0.0; n + 1],
            vz: vec![0.0; n + 1],
            fx: vec![0.0; n + 1],
            fz: vec![0.0; n + 1],
            inv_m: mass.iter().map(|m| 1.0 / m).collect(),
            mass,
            ext_fx: vec![0.0; n + 1],
            ext_fz: vec![0.0; n + 1],
            th: vec![0.0; n],
            c: vec![1.0; n],
            s: vec![0.0; n],
            w: vec![0.0; n],
            tau: vec![0.0; n],
            l0: rest_lengths_m.to_vec(),
            inv_l0: rest_lengths_m.iter().map(|l| 1.0 / l).collect(),
            ea: vec![params.youngs_modulus_pa * area; n],
            ga: vec![SHEAR_CORRECTION * params.shear_modulus_pa * area; n],
            inv_j: inertia.iter().map(|j| 1.0 / j).collect(),
            inertia,
            sig0: vec![0.0; n],
            nx: vec![0.0; n],
            nz: vec![0.0; n],
            contact_n: vec![0.0; n],
            kb,
            phi0: vec![0.0; n],
            tip_moment_nm: 0.0,
            discs: Vec::with_capacity(MAX_DISCS),
            disc_fx: vec![0.0; MAX_DISCS],
            disc_fz: vec![0.0; MAX_DISCS],
            disc_loads: vec![DiscLoad::default(); MAX_DISCS],
            law: ContactLaw {
                k: params.contact_stiffness_n_per_m,
                nu: params.contact_damping_n_s_per_m,
                mu: params.friction_coefficient,
                c: params.friction_damping_n_s_per_m,
                rod_radius_m: params.radius_m,
            },
            max_substep_s: 0.0,
            time_s: 0.0,
        };
        rod.max_substep_s = rod.stability_limit_s() * params.stability_fraction;
        Ok(rod)
    }

    /// A uniform rod of `n` elements and length `length_m`.
    pub fn uniform(params: RodParams, n: usize, length_m: f64) -> Result<Self, RodError> {
        positive("length_m", length_m)?;
        if n == 0 || n > MAX_ELEMENTS {
            return Err(RodError::ElementCount);
        }
        Self::new(params, &vec![length_m / n as f64; n])
    }

    /// Adds a disc (at most [`MAX_DISCS`]); the stability limit is recomputed.
    pub fn add_disc(&mut self, disc: Disc) -> Result<(), RodError> {
        if self.discs.len() >= MAX_DISCS {
            return Err(RodError::Index);
        }
        self.discs.push(disc);
        self.max_substep_s = self.stability_limit_s() * self.p.stability_fraction;
        Ok(())
    }

    /// The largest stable step of this rod (s), before the safety fraction: `2/ω_max`
    /// with the Gershgorin bound
    /// `ω_max² = 4(E + α_c G)/(ρ l0²) + 4 α_c G/(ρ r²) + k/m_node`
    /// (axial and shear waves on the element, the shear–rotation mode of an element,
    /// contact) over the elements, and no more than `2 m/c` for every explicit damper
    /// (contact normal and friction damping on a node, ground friction and rod contact
    /// on a free disc, which may touch up to `π(R + r)/l0 + 2` elements).
    #[must_use]
    pub fn stability_limit_s(&self) -> f64 {
        let p = &self.p;
        let rho = p.density_kg_per_m3;
        let ag = SHEAR_CORRECTION * p.shear_modulus_pa;
        let r = p.radius_m;
        let k = p.contact_stiffness_n_per_m;
        let with_contact = !self.discs.is_empty();
        let mut w2_max: f64 = 0.0;
        let mut dt_damp = f64::INFINITY;
        for j in 0..self.n {
            let l = self.l0[j];
            let m_node = self.mass[j].min(self.mass[j + 1]);
            let mut w2 =
                4.0 * (p.youngs_modulus_pa + ag) / (rho * l * l) + 4.0 * ag / (rho * r * r);
            if with_contact {
                w2 += k / m_node;
                let c = p.contact_damping_n_s_per_m + 2.0 * p.friction_damping_n_s_per_m;
                if c > 0.0 {
                    dt_damp = dt_damp.min(2.0 * m_node / c);
                }
            }
            w2_max = w2_max.max(w2);
        }
        let l_min = self.l0.iter().copied().fold(f64::INFINITY, f64::min);
        for d in &self.discs {
            if let Some(m) = d.mass_kg {
                let touching = core::f64::consts::PI * (d.radius_m + r) / l_min + 2.0;
                w2_max = w2_max.max(k * touching / m);
                let c = d.ground_friction_damping_n_s_per_m
                    + touching * (p.contact_damping_n_s_per_m + 2.0 * p.friction_damping_n_s_per_m);
                if c > 0.0 {
                    dt_damp = dt_damp.min(2.0 * m / c);
                }
            }
        }
        (2.0 / sqrt(w2_max)).min(dt_damp)
    }

    /// The sub-step [`Rod::advance`] never exceeds (s): the stability limit times
    /// `stability_fraction`.
    #[must_use]
    pub fn max_substep_s(&self) -> f64 {
        self.max_substep_s
    }

    /// Advances by `dt_s` in `ceil(dt_s / max_substep_s)` equal position-Verlet steps.
    /// A non-positive or non-finite dt does nothing; more than 10 s is cut to 10 s.
    /// Returns the number of sub-steps taken.
    pub fn advance(&mut self, dt_s: f64) -> usize {
        if !(dt_s > 0.0) || !dt_s.is_finite() {
            return 0;
        }
        let dt = dt_s.min(10.0);
        let steps = ceil(dt / self.max_substep_s).max(1.0) as usize;
        self.steps_of(dt / steps as f64, steps);
        self.time_s += dt;
        steps
    }

    /// `steps` position-Verlet steps of exactly `h` seconds each, as [`Rod::advance`]
    /// takes them, with no stability check (for fixed-step comparisons: keep
    /// `h <= max_substep_s()`). Non-positive or non-finite `h` does nothing.
    pub fn advance_steps(&mut self, h: f64, steps: usize) {
        if !(h > 0.0) || !h.is_finite() || steps == 0 {
            return;
        }
        self.steps_of(h, steps);
        self.time_s += h * steps as f64;
    }

    fn steps_of(&mut self, h: f64, steps: usize) {
        self.resync_directors();
        // Position Verlet with the half drifts of consecutive steps fused into one.
        let damp = exp(-self.p.damping_per_s * h);
        self.drift(0.5 * h);
        for k in 0..steps {
            self.compute_forces();
            self.kick(h, damp);
            self.drift(if k + 1 == steps { 0.5 * h } else { h });
        }
    }

    /// Recomputes each element's cos θ, sin θ from θ (the steps update them
    /// incrementally).
    fn resync_directors(&mut self) {
        for ((c, s), th) in self.c.iter_mut().zip(&mut self.s).zip(&self.th) {
            let (sn, cs) = sin_cos(*th);
            *c = cs;
            *s = sn;
        }
    }

    /// One position-Verlet step of exactly `h` seconds (no stability check: use
    /// [`Rod::advance`] unless `h <= max_substep_s()`).
    pub fn step(&mut self, h: f64) {
        let half = 0.5 * h;
        self.drift(half);
        self.compute_forces();
        self.kick(h, exp(-self.p.damping_per_s * h));
        self.drift(half);
    }

    /// Velocities from forces over `h`, then damping and the clamp.
    fn kick(&mut self, h: f64, damp: f64) {
        for (((v, f), im), (w, fz)) in self
            .vx
            .iter_mut()
            .zip(&self.fx)
            .zip(&self.inv_m)
            .zip(self.vz.iter_mut().zip(&self.fz))
        {
            *v = (*v + h * f * im) * damp;
            *w = (*w + h * fz * im) * damp;
        }
        for ((w, t), ij) in self.w.iter_mut().zip(&self.tau).zip(&self.inv_j) {
            *w = (*w + h * t * ij) * damp;
        }
        for (k, d) in self.discs.iter_mut().enumerate() {
            if let Some(m) = d.mass_kg {
                d.vx_m_per_s += h * self.disc_fx[k] / m;
                d.vz_m_per_s += h * self.disc_fz[k] / m;
            }
        }
        self.vx[0] = 0.0;
        self.vz[0] = 0.0;
        if self.p.clamp == Clamp::FirstElement {
            self.w[0] = 0.0;
        }
    }

    fn drift(&mut self, h: f64) {
        for ((x, v), (z, w)) in self
            .x
            .iter_mut()
            .zip(&self.vx)
            .zip(self.z.iter_mut().zip(&self.vz))
            .skip(1)
        {
            *x += h * v;
            *z += h * w;
        }
        for (((th, w), c), s) in self
            .th
            .iter_mut()
            .zip(&self.w)
            .zip(self.c.iter_mut())
            .zip(self.s.iter_mut())
        {
            let d = h * w;
            *th += d;
            (*c, *s) = rotate(*c, *s, d);
        }
        for d in &mut self.discs {
            if d.is_free() {
                d.x_m += h * d.vx_m_per_s;
                d.z_m += h * d.vz_m_per_s;
            }
        }
    }

    fn compute_forces(&mut self) {
        let n = self.n;
        let (gx, gz) = self.p.planar_gravity_m_per_s2();
        // Stretch and shear: lab-frame internal force and shear couple per element.
        let (x0, x1) = (&self.x[..n], &self.x[1..]);
        let (z0, z1) = (&self.z[..n], &self.z[1..]);
        for (j, (((nx, nz), tau), ((c, s), sig0))) in self
            .nx
            .iter_mut()
            .zip(self.nz.iter_mut())
            .zip(self.tau.iter_mut())
            .zip(self.c.iter().zip(&self.s).zip(&self.sig0))
            .enumerate()
        {
            let il = self.inv_l0[j];
            let ax = (x1[j] - x0[j]) * il;
            let az = (z1[j] - z0[j]) * il;
            let s1 = ax * c - az * s;
            let s3 = ax * s + az * c - 1.0;
            let n1 = self.ga[j] * s1;
            let n3 = self.ea[j] * (s3 - sig0);
            *nx = n1 * c + n3 * s;
            *nz = n3 * c - n1 * s;
            *tau = self.l0[j] * (n1 * (1.0 + s3) - n3 * s1);
        }
        // Node i: gravity, external load, +N_i − N_{i−1}.
        for (((f, g), (m, e)), (a, b)) in self.fx[1..n]
            .iter_mut()
            .zip(self.fz[1..n].iter_mut())
            .zip(
                self.mass[1..n]
                    .iter()
                    .zip(self.ext_fx[1..n].iter().zip(&self.ext_fz[1..n])),
            )
            .zip(self.nx.windows(2).zip(self.nz.windows(2)))
        {
            *f = m * gx + e.0 + a[1] - a[0];
            *g = m * gz + e.1 + b[1] - b[0];
        }
        self.fx[0] = self.mass[0] * gx + self.ext_fx[0] + self.nx[0];
        self.fz[0] = self.mass[0] * gz + self.ext_fz[0] + self.nz[0];
        self.fx[n] = self.mass[n] * gx + self.ext_fx[n] - self.nx[n - 1];
        self.fz[n] = self.mass[n] * gz + self.ext_fz[n] - self.nz[n - 1];
        // Bend: bond k between element k-1 (base frame for k = 0) and element k; the
        // moments go to the scratch `nx` (free again), then onto the elements.
        let m = &mut self.nx;
        m[0] = self.kb[0] * (self.th[0] - self.phi0[0]);
        for (((mk, kb), phi0), th) in m[1..]
            .iter_mut()
            .zip(&self.kb[1..])
            .zip(&self.phi0[1..])
            .zip(self.th.windows(2))
        {
            *mk = kb * (th[1] - th[0] - phi0);
        }
        for (tau, mm) in self.tau.iter_mut().zip(m.windows(2)) {
            *tau += mm[1] - mm[0];
        }
        self.tau[n - 1] -= m[n - 1];
        self.tau[n - 1] += self.tip_moment_nm;
        if !self.discs.is_empty() {
            self.contact_forces();
        }
    }

    fn contact_forces(&mut self) {
        let g_plane = self.p.planar_gravity_m_per_s2();
        let g_normal = self.p.gravity_m_per_s2[1] * self.p.buoyancy_factor;
        for (k, d) in self.discs.iter().enumerate() {
            let (gfx, gfz) = ground_force(d, g_plane, g_normal);
            self.disc_fx[k] = gfx;
            self.disc_fz[k] = gfz;
            self.disc_loads[k] = DiscLoad::default();
        }
        for j in 0..self.n {
            self.contact_n[j] = 0.0;
            let p0 = (self.x[j], self.z[j]);
            let p1 = (self.x[j + 1], self.z[j + 1]);
            let v = (
                0.5 * (self.vx[j] + self.vx[j + 1]),
                0.5 * (self.vz[j] + self.vz[j + 1]),
            );
            for (k, d) in self.discs.iter().enumerate() {
                if let Some(cf) = self.law.element(d, p0, p1, v) {
                    let ContactForce {
                        fx, fz, normal_n, ..
                    } = cf;
                    self.disc_fx[k] += fx;
                    self.disc_fz[k] += fz;
                    self.disc_loads[k].add(&cf);
                    self.contact_n[j] += normal_n;
                    self.fx[j] -= 0.5 * fx;
                    self.fz[j] -= 0.5 * fz;
                    self.fx[j + 1] -= 0.5 * fx;
                    self.fz[j + 1] -= 0.5 * fz;
                }
            }
        }
    }

    /// Sets the rest stretch σ3⁰ of element `j` (0 = rest length).
    pub fn set_rest_stretch(&mut self, j: usize, stretch: f64) -> Result<(), RodError> {
        if !stretch.is_finite() {
            return Err(RodError::NotFinite("rest stretch"));
        }
        *self.sig0.get_mut(j).ok_or(RodError::Index)? = stretch;
        Ok(())
    }

    /// Sets the rest turn φ⁰ (rad) of bond `k` (node `k`; bond 0 is the base bond, only
    /// used with [`Clamp::BaseFrame`]): rest curvature times the rest Voronoi length.
    pub fn set_rest_turn(&mut self, k: usize, turn_rad: f64) -> Result<(), RodError> {
        if !turn_rad.is_finite() {
            return Err(RodError::NotFinite("rest turn"));
        }
        *self.phi0.get_mut(k).ok_or(RodError::Index)? = turn_rad;
        Ok(())
    }

    /// An end moment on the last element (N·m, about +y: positive turns toward +x).
    pub fn set_tip_moment(&mut self, moment_nm: f64) -> Result<(), RodError> {
        if !moment_nm.is_finite() {
            return Err(RodError::NotFinite("tip moment"));
        }
        self.tip_moment_nm = moment_nm;
        Ok(())
    }

    /// A constant external force on node `i` (N).
    pub fn set_node_force(&mut self, i: usize, fx_n: f64, fz_n: f64) -> Result<(), RodError> {
        if !(fx_n.is_finite() && fz_n.is_finite()) {
            return Err(RodError::NotFinite("node force"));
        }
        if i > self.n {
            return Err(RodError::Index);
        }
        self.ext_fx[i] = fx_n;
        self.ext_fz[i] = fz_n;
        Ok(())
    }

    /// Number of elements.
    #[must_use]
    pub fn elements(&self) -> usize {
        self.n
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &RodParams {
        &self.p
    }

    /// Node positions `(x, z)` (m), base first.
    pub fn nodes(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().copied().zip(self.z.iter().copied())
    }

    /// Node `i`'s position `(x, z)` (m).
    #[must_use]
    pub fn node(&self, i: usize) -> Option<(f64, f64)> {
        Some((*self.x.get(i)?, *self.z.get(i)?))
    }

    /// The tip (last node) `(x, z)` (m).
    #[must_use]
    pub fn tip(&self) -> (f64, f64) {
        (self.x[self.n], self.z[self.n])
    }

    /// Element angles θ (rad, from +z toward +x).
    #[must_use]
    pub fn angles_rad(&self) -> &[f64] {
        &self.th
    }

    /// Internal force of element `j` in the lab frame `(x, z)` (N), of the last force
    /// evaluation; at rest, element 0's is the base reaction (every external load).
    #[must_use]
    pub fn internal_force_n(&self, j: usize) -> Option<(f64, f64)> {
        if j >= self.n {
            return None;
        }
        // `nx` holds the bend moments after the force pass; recompute from the state.
        let ax = (self.x[j + 1] - self.x[j]) * self.inv_l0[j];
        let az = (self.z[j + 1] - self.z[j]) * self.inv_l0[j];
        let (s, c) = sin_cos(self.th[j]);
        let n1 = self.ga[j] * (ax * c - az * s);
        let n3 = self.ea[j] * (ax * s + az * c - 1.0 - self.sig0[j]);
        Some((n1 * c + n3 * s, n3 * c - n1 * s))
    }

    /// Normal contact force per element (N), summed over the discs, of the last step.
    #[must_use]
    pub fn contact_forces_n(&self) -> &[f64] {
        &self.contact_n
    }

    /// The discs (positions and velocities move for free discs).
    #[must_use]
    pub fn discs(&self) -> &[Disc] {
        &self.discs
    }

    /// Total normal contact force on disc `k` (N) in the last step.
    #[must_use]
    pub fn disc_contact_force_n(&self, k: usize) -> f64 {
        self.disc_loads.get(k).map_or(0.0, |l| l.normal_magnitude_n)
    }

    /// What the rod did to each disc in the last force evaluation (one entry per disc, in
    /// the order they were added): normal and friction force on the disc, contact point.
    #[must_use]
    pub fn disc_loads(&self) -> &[DiscLoad] {
        &self.disc_loads[..self.discs.len()]
    }

    /// Simulated time (s).
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Kinetic energy of rod and free discs (J).
    #[must_use]
    pub fn kinetic_energy_j(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..=self.n {
            e += 0.5 * self.mass[i] * (self.vx[i] * self.vx[i] + self.vz[i] * self.vz[i]);
        }
        for j in 0..self.n {
            e += 0.5 * self.inertia[j] * self.w[j] * self.w[j];
        }
        for d in &self.discs {
            if let Some(m) = d.mass_kg {
                e += 0.5 * m * (d.vx_m_per_s * d.vx_m_per_s + d.vz_m_per_s * d.vz_m_per_s);
            }
        }
        e
    }

    /// Elastic energy plus the potential of gravity and of the constant node forces and
    /// tip moment (J); without contact and damping, kinetic + this is conserved.
    #[must_use]
    pub fn potential_energy_j(&self) -> f64 {
        let (gx, gz) = self.p.planar_gravity_m_per_s2();
        let mut e = 0.0;
        for j in 0..self.n {
            let ax = (self.x[j + 1] - self.x[j]) / self.l0[j];
            let az = (self.z[j + 1] - self.z[j]) / self.l0[j];
            let (s, c) = sin_cos(self.th[j]);
            let s1 = ax * c - az * s;
            let s3 = ax * s + az * c - 1.0 - self.sig0[j];
            e += 0.5 * self.l0[j] * (self.ga[j] * s1 * s1 + self.ea[j] * s3 * s3);
        }
        let base = self.th[0] - self.phi0[0];
        e += 0.5 * self.kb[0] * base * base;
        for k in 1..self.n {
            let d = self.th[k] - self.th[k - 1] - self.phi0[k];
            e += 0.5 * self.kb[k] * d * d;
        }
        for i in 0..=self.n {
            e -= (self.mass[i] * gx + self.ext_fx[i]) * self.x[i]
                + (self.mass[i] * gz + self.ext_fz[i]) * self.z[i];
        }
        e - self.tip_moment_nm * self.th[self.n - 1]
    }
}

impl Rod {
    /// Puts the rod at rest in its rest shape (rest turns and stretches, no shear), base
    /// at the origin: where an unloaded, gravity-free rod settles.
    pub fn place_at_rest(&mut self) {
        let mut th = if self.p.clamp == Clamp::BaseFrame {
            self.phi0[0]
        } else {
            0.0
        };
        self.x[0] = 0.0;
        self.z[0] = 0.0;
        for j in 0..self.n {
            if j > 0 {
                th += self.phi0[j];
            }
            self.th[j] = th;
            let (s, c) = sin_cos(th);
            self.c[j] = c;
            self.s[j] = s;
            let l = self.l0[j] * (1.0 + self.sig0[j]);
            self.x[j + 1] = self.x[j] + l * s;
            self.z[j + 1] = self.z[j] + l * c;
            self.w[j] = 0.0;
        }
        self.vx.iter_mut().for_each(|v| *v = 0.0);
        self.vz.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Rest turn of bond `k` (rad).
    #[must_use]
    pub fn rest_turn_rad(&self, k: usize) -> f64 {
        self.phi0.get(k).copied().unwrap_or(0.0)
    }
}
