//! `[plant.rod]`: the Cosserat-rod plant's parameters, validated into [`RodPlantConfig`].
//!
//! The valves, the static map's gain error, the start state and the sensor noise are the
//! emulator's (`[plant.emulated]`), so the two plants differ only in the arm's mechanics.
//! Every value is checked with the usual `file:line:col: key: message` errors, and the
//! whole: a rod whose stable sub-step would need more than [`MAX_SUBSTEPS_PER_TICK`]
//! sub-steps per loop period is refused with the figures.

use config_error::{Ctx, int, opt_in};
use rod::{Disc, PneumaticArm, RodError, SectionSpec, ValveParams};
use serde::Deserialize;
use toml::Spanned;

use super::{ArmConfig, ConfigError, EmulatedConfig};

/// Most rod sub-steps one loop period may need.
pub const MAX_SUBSTEPS_PER_TICK: usize = 2000;

/// `[plant.rod]` as written (each key is described in `config/rod.toml` and
/// `docs/physics.md`).
#[allow(missing_docs)]
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRod {
    pub elements_per_section: Option<Spanned<i64>>,
    pub youngs_modulus_pa: Option<Spanned<f64>>,
    pub shear_modulus_pa: Option<Spanned<f64>>,
    pub density_kg_per_m3: Option<Spanned<f64>>,
    pub radius_m: Option<Spanned<f64>>,
    pub damping_per_s: Option<Spanned<f64>>,
    pub gravity_m_per_s2: Option<Spanned<Vec<f64>>>,
    pub buoyancy_factor: Option<Spanned<f64>>,
    pub contact_stiffness_n_per_m: Option<Spanned<f64>>,
    pub contact_damping_n_s_per_m: Option<Spanned<f64>>,
    pub friction_coefficient: Option<Spanned<f64>>,
    pub friction_damping_n_s_per_m: Option<Spanned<f64>>,
    pub stability_fraction: Option<Spanned<f64>>,
}

/// The rod plant: rod parameters plus the emulator's valve and sensor parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodPlantConfig {
    /// Valves, static-map gain error, start state, sensor noise and seed.
    pub emulated: EmulatedConfig,
    /// Elements per section.
    pub elements_per_section: usize,
    /// The rod (the clamp is always the base frame).
    pub rod: rod::RodParams,
}

pub(crate) fn validate(
    ctx: Ctx<'_>,
    r: &RawRod,
    arm: &ArmConfig,
    period_s: f64,
    kind_span: core::ops::Range<usize>,
    emulated: EmulatedConfig,
) -> Result<RodPlantConfig, ConfigError> {
    let f = |key: &str, v: &Option<Spanned<f64>>, default: f64, lo: f64, hi: f64| {
        opt_in(
            ctx,
            &format!("plant.rod.{key}"),
            v.as_ref(),
            default,
            lo,
            hi,
        )
    };
    let elements_per_section: usize = int(
        ctx,
        "plant.rod.elements_per_section",
        r.elements_per_section.as_ref(),
        8,
        1,
        64,
    )?;
    let e = f("youngs_modulus_pa", &r.youngs_modulus_pa, 1e7, 1e3, 1e11)?;
    let gravity = match &r.gravity_m_per_s2 {
        None => [0.0, -9.80665, 0.0],
        Some(g) => match g.get_ref().as_slice() {
            &[x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => [x, y, z],
            other => {
                return Err(ctx.at(
                    "plant.rod.gravity_m_per_s2",
                    g.span(),
                    format!("must be three finite numbers [x, y, z], got {other:?}"),
                ));
            }
        },
    };
    let params = rod::RodParams {
        youngs_modulus_pa: e,
        shear_modulus_pa: f("shear_modulus_pa", &r.shear_modulus_pa, e / 3.0, 1e2, 1e11)?,
        density_kg_per_m3: f("density_kg_per_m3", &r.density_kg_per_m3, 1000.0, 1.0, 1e5)?,
        radius_m: f("radius_m", &r.radius_m, 0.04, 1e-3, 1.0)?,
        damping_per_s: f("damping_per_s", &r.damping_per_s, 15.0, 0.0, 1e4)?,
        gravity_m_per_s2: gravity,
        buoyancy_factor: f("buoyancy_factor", &r.buoyancy_factor, 1.0, -10.0, 1.0)?,
        contact_stiffness_n_per_m: f(
            "contact_stiffness_n_per_m",
            &r.contact_stiffness_n_per_m,
            2e4,
            0.0,
            1e9,
        )?,
        contact_damping_n_s_per_m: f(
            "contact_damping_n_s_per_m",
            &r.contact_damping_n_s_per_m,
            10.0,
            0.0,
            1e6,
        )?,
        friction_coefficient: f(
            "friction_coefficient",
            &r.friction_coefficient,
            0.5,
            0.0,
            10.0,
        )?,
        friction_damping_n_s_per_m: f(
            "friction_damping_n_s_per_m",
            &r.friction_damping_n_s_per_m,
            10.0,
            0.0,
            1e6,
        )?,
        stability_fraction: f("stability_fraction", &r.stability_fraction, 0.5, 1e-3, 1.0)?,
        clamp: rod::Clamp::BaseFrame,
    };
    let cfg = RodPlantConfig {
        emulated,
        elements_per_section,
        rod: params,
    };
    let model =
        arm_model(arm, &cfg).map_err(|e| ctx.at("plant.rod", kind_span.clone(), e.to_string()))?;
    let h = model.rod().max_substep_s();
    let per_tick = (period_s / h).ceil();
    if !(per_tick <= MAX_SUBSTEPS_PER_TICK as f64) {
        let span = r.youngs_modulus_pa.as_ref().map_or(kind_span, |v| v.span());
        return Err(ctx.at(
            "plant.rod.youngs_modulus_pa",
            span,
            format!(
                "the stable sub-step of this rod is {h:.3e} s: {per_tick} sub-steps per loop \
                 period, at most {MAX_SUBSTEPS_PER_TICK} (lower the stiffness, raise the \
                 density or use fewer elements)"
            ),
        ));
    }
    Ok(cfg)
}

/// The rod model of `arm` (its sections and discs) with `cfg`, at rest in its start state
/// (what `crate::plant::rod::RodPlant` runs).
pub fn arm_model(arm: &ArmConfig, cfg: &RodPlantConfig) -> Result<PneumaticArm, RodError> {
    let sections: Vec<SectionSpec> = arm
        .sections
        .iter()
        .map(|s| {
            let g = &s.geometry;
            let r = g.length_limits();
            SectionSpec {
                actuator_radius_m: g.actuator_radius_m(),
                actuator_angles_rad: g.actuator_angles_rad(),
                length_min_m: r.min_m,
                length_max_m: r.max_m,
                full_stroke_pressure_kpa: s.full_stroke_pressure_kpa,
            }
        })
        .collect();
    let e = cfg.emulated;
    let valves = ValveParams {
        supply_pressure_kpa: arm.supply_pressure_kpa,
        valve_time_constant_s: e.valve_time_constant_s,
        valve_flow_limit_kpa_per_s: e.valve_flow_limit_kpa_per_s,
        stroke_gain_error: e.stroke_gain_error,
        initial_stroke_fraction: e.initial_stroke_fraction,
    };
    let mut pa = PneumaticArm::new(cfg.rod, cfg.elements_per_section, &sections, valves)?;
    for (i, d) in arm.discs.iter().enumerate() {
        let body = arm.disc_bodies.get(i).copied().unwrap_or_default();
        pa.rod_mut().add_disc(Disc::free(
            d.centre_x_m,
            d.centre_z_m,
            d.radius_m,
            body.mass_kg,
            body.friction,
        )?)?;
    }
    Ok(pa)
}
