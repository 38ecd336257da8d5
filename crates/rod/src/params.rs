//! The rod's physical parameters and their validation: material, damping, gravity,
//! contact. Every value is checked once here, so a [`crate::Rod`] in hand is usable.

use core::fmt;

/// Shear correction factor of a circular cross-section (Kaneko 1975), as PyElastica.
pub const SHEAR_CORRECTION: f64 = 27.0 / 28.0;

/// A parameter the rod refuses (small, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum RodError {
    /// A value that must be finite and > 0 is not.
    NotPositive(&'static str),
    /// A value that must be finite and >= 0 is not.
    Negative(&'static str),
    /// A value that must be finite is not.
    NotFinite(&'static str),
    /// No elements, or more than [`crate::MAX_ELEMENTS`].
    ElementCount,
    /// A slice handed to the rod has the wrong length.
    SliceLength,
    /// An index (element, node, disc, section) out of range.
    Index,
    /// The buoyancy factor lies outside `[-10, 1]`.
    Buoyancy,
}

impl fmt::Display for RodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotPositive(k) => write!(f, "{k} must be finite and > 0"),
            Self::Negative(k) => write!(f, "{k} must be finite and >= 0"),
            Self::NotFinite(k) => write!(f, "{k} must be finite"),
            Self::ElementCount => write!(f, "element count must be 1..={}", crate::MAX_ELEMENTS),
            Self::SliceLength => f.write_str("slice of the wrong length"),
            Self::Index => f.write_str("index out of range"),
            Self::Buoyancy => f.write_str("buoyancy_factor must lie in [-10, 1]"),
        }
    }
}

impl core::error::Error for RodError {}

pub(crate) fn positive(name: &'static str, v: f64) -> Result<f64, RodError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(RodError::NotPositive(name))
    }
}

pub(crate) fn non_negative(name: &'static str, v: f64) -> Result<f64, RodError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(RodError::Negative(name))
    }
}

/// How the base (node 0) is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clamp {
    /// PyElastica's `OneEndFixedBC`: node 0 and the director of element 0 are fixed, so
    /// element 0 never bends (an end moment turns the rod by `(n-1)/n` of the
    /// closed-form angle).
    FirstElement,
    /// The base frame (pointing +z) is fixed at node 0 and joined to element 0 by a
    /// half-element bending spring (rest length `l0/2`): a rod with a constant rest
    /// curvature then rests exactly as the chord polygon of the constant-curvature arc.
    /// The arm uses this.
    BaseFrame,
}

/// Everything about the rod but its element lengths. Units in the names; the bend plane
/// is x–z of the base frame, the straight rod points along +z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodParams {
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Shear modulus G (Pa); PyElastica's default is E/3.
    pub shear_modulus_pa: f64,
    /// Density ρ (kg/m³).
    pub density_kg_per_m3: f64,
    /// Cross-section radius r (m), for area, second moment and contact.
    pub radius_m: f64,
    /// Uniform damping γ (1/s): velocities and angular velocities are multiplied by
    /// `exp(-γ dt)` every step (PyElastica's `AnalyticalLinearDamper`).
    pub damping_per_s: f64,
    /// Gravity in the base frame `[x, y, z]` (m/s²). x and z act on the rod and the free
    /// discs; y (normal to the bend plane) presses the free discs onto the ground plane.
    pub gravity_m_per_s2: [f64; 3],
    /// Gravity is scaled by this factor: 1 in air, `1 - ρ_fluid/ρ` under water.
    pub buoyancy_factor: f64,
    /// Contact penalty stiffness k per element (N/m of penetration).
    pub contact_stiffness_n_per_m: f64,
    /// Contact normal damping ν per element (N·s/m).
    pub contact_damping_n_s_per_m: f64,
    /// Coulomb friction coefficient μ between the rod and the discs.
    pub friction_coefficient: f64,
    /// Friction regularisation: below Coulomb saturation, friction is viscous with this
    /// slope per element (N·s/m of slip speed); PyElastica's `velocity_damping_coefficient`.
    pub friction_damping_n_s_per_m: f64,
    /// The sub-step is this fraction of the computed stability limit (0, 1].
    pub stability_fraction: f64,
    /// How the base is held.
    pub clamp: Clamp,
}

impl RodParams {
    /// PyElastica's soft-arm case (Elastica-RL-control Case1): E = 10 MPa, G = E/3,
    /// ρ = 1000, r = 0.05 m, no gravity, damping 2/s, contact k = 1e4 N/m, ν = 10.
    #[must_use]
    pub fn soft_arm() -> Self {
        Self {
            youngs_modulus_pa: 1e7,
            shear_modulus_pa: 1e7 / 3.0,
            density_kg_per_m3: 1000.0,
            radius_m: 0.05,
            damping_per_s: 2.0,
            gravity_m_per_s2: [0.0; 3],
            buoyancy_factor: 1.0,
            contact_stiffness_n_per_m: 1e4,
            contact_damping_n_s_per_m: 10.0,
            friction_coefficient: 0.0,
            friction_damping_n_s_per_m: 0.0,
            stability_fraction: 0.5,
            clamp: Clamp::FirstElement,
        }
    }

    /// Checks every value.
    pub fn check(&self) -> Result<(), RodError> {
        positive("youngs_modulus_pa", self.youngs_modulus_pa)?;
        positive("shear_modulus_pa", self.shear_modulus_pa)?;
        positive("density_kg_per_m3", self.density_kg_per_m3)?;
        positive("radius_m", self.radius_m)?;
        non_negative("damping_per_s", self.damping_per_s)?;
        if !self.gravity_m_per_s2.iter().all(|g| g.is_finite()) {
            return Err(RodError::NotFinite("gravity_m_per_s2"));
        }
        if !(self.buoyancy_factor >= -10.0 && self.buoyancy_factor <= 1.0) {
            return Err(RodError::Buoyancy);
        }
        non_negative("contact_stiffness_n_per_m", self.contact_stiffness_n_per_m)?;
        non_negative("contact_damping_n_s_per_m", self.contact_damping_n_s_per_m)?;
        non_negative("friction_coefficient", self.friction_coefficient)?;
        non_negative(
            "friction_damping_n_s_per_m",
            self.friction_damping_n_s_per_m,
        )?;
        positive("stability_fraction", self.stability_fraction)?;
        if self.stability_fraction > 1.0 {
            return Err(RodError::NotPositive("stability_fraction (<= 1)"));
        }
        Ok(())
    }

    /// Cross-section area A = πr² (m²).
    #[must_use]
    pub fn area_m2(&self) -> f64 {
        core::f64::consts::PI * self.radius_m * self.radius_m
    }

    /// Second moment of area I = πr⁴/4 (m⁴).
    #[must_use]
    pub fn second_moment_m4(&self) -> f64 {
        self.area_m2() * self.radius_m * self.radius_m / 4.0
    }

    /// Bending stiffness EI (N·m²).
    #[must_use]
    pub fn bend_stiffness_nm2(&self) -> f64 {
        self.youngs_modulus_pa * self.second_moment_m4()
    }

    /// Gravity in the bend plane after buoyancy, `(g_x, g_z)` (m/s²).
    #[must_use]
    pub fn planar_gravity_m_per_s2(&self) -> (f64, f64) {
        let b = self.buoyancy_factor;
        (self.gravity_m_per_s2[0] * b, self.gravity_m_per_s2[2] * b)
    }
}
