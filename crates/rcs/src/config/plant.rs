//! `[plant]`: which plant the loop drives (emulated, rod, SocketCAN) and the emulated
//! valve/actuator/sensor parameters the others reuse as their node or valve model. The
//! rod and CAN tables are validated in [`super::rod`] and [`super::can`].

use config_error::{Ctx, opt_in, opt_int};

use super::raw::{RawEmulated, RawPlant};
use super::{ArmConfig, ConfigError};

/// Emulated plant parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmulatedConfig {
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Valve pressure lag time constant (s).
    pub valve_time_constant_s: f64,
    /// Largest rate of pressure change (kPa/s) the valve's flow allows.
    pub valve_flow_limit_kpa_per_s: f64,
    /// Actuator length lag time constant (s).
    pub actuator_time_constant_s: f64,
    /// Relative error of the real stroke vs the static map (0.05 = 5 % more stroke per
    /// kPa), so the feedback has something to correct.
    pub stroke_gain_error: f64,
    /// Standard deviation of pressure sensor noise (kPa).
    pub pressure_noise_kpa: f64,
    /// Standard deviation of length sensor noise (m).
    pub length_noise_m: f64,
    /// Resolution of the pressure readings (kPa): each reading is the nearest whole multiple
    /// of it, as the CAN nodes' 0.1 kPa counts (default 0.1; 0 = not quantised).
    pub pressure_resolution_kpa: f64,
    /// Resolution of the length readings (m): as the CAN nodes' 0.1 mm counts (default
    /// 0.0001; 0 = not quantised).
    pub length_resolution_m: f64,
    /// Where every actuator starts, as a fraction of its stroke: 0 = fully contracted
    /// (`length_min_m`, vented, no curvature feasible), 0.5 = mid-stroke (the default: a
    /// straight, pre-pressurised arm that can bend either way, like the paper's), 1 = full
    /// stroke. The emulator starts with the pressures (and valve commands) that hold it
    /// there.
    pub initial_stroke_fraction: f64,
}

/// Plant selection. (`Copy` on purpose: the CAN variant is larger, but the
/// configuration is built once.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantConfig {
    /// The emulated nine-valve (3 per section) plant.
    Emulated(EmulatedConfig),
    /// Real valves: CANopen CiA 401 nodes on a CAN bus (SocketCAN on Linux).
    SocketCan(super::can::SocketCanConfig),
    /// The emulator's valves and sensors on a Cosserat rod with gravity and contact.
    Rod(super::rod::RodPlantConfig),
}

/// `[plant.emulated]`.
pub(super) fn validate_emulated(
    ctx: Ctx<'_>,
    e: &RawEmulated,
) -> Result<EmulatedConfig, ConfigError> {
    Ok(EmulatedConfig {
        seed: opt_int(ctx, "plant.emulated.seed", e.seed.as_ref(), 1, 0, i64::MAX)? as u64,
        valve_time_constant_s: opt_in(
            ctx,
            "plant.emulated.valve_time_constant_s",
            e.valve_time_constant_s.as_ref(),
            0.05,
            1e-4,
            10.0,
        )?,
        valve_flow_limit_kpa_per_s: opt_in(
            ctx,
            "plant.emulated.valve_flow_limit_kpa_per_s",
            e.valve_flow_limit_kpa_per_s.as_ref(),
            2000.0,
            1.0,
            1e6,
        )?,
        actuator_time_constant_s: opt_in(
            ctx,
            "plant.emulated.actuator_time_constant_s",
            e.actuator_time_constant_s.as_ref(),
            0.15,
            1e-4,
            10.0,
        )?,
        stroke_gain_error: opt_in(
            ctx,
            "plant.emulated.stroke_gain_error",
            e.stroke_gain_error.as_ref(),
            0.05,
            -0.5,
            0.5,
        )?,
        pressure_noise_kpa: opt_in(
            ctx,
            "plant.emulated.pressure_noise_kpa",
            e.pressure_noise_kpa.as_ref(),
            0.5,
            0.0,
            100.0,
        )?,
        length_noise_m: opt_in(
            ctx,
            "plant.emulated.length_noise_m",
            e.length_noise_m.as_ref(),
            0.0002,
            0.0,
            0.01,
        )?,
        pressure_resolution_kpa: opt_in(
            ctx,
            "plant.emulated.pressure_resolution_kpa",
            e.pressure_resolution_kpa.as_ref(),
            0.1,
            0.0,
            10.0,
        )?,
        length_resolution_m: opt_in(
            ctx,
            "plant.emulated.length_resolution_m",
            e.length_resolution_m.as_ref(),
            0.0001,
            0.0,
            0.01,
        )?,
        initial_stroke_fraction: opt_in(
            ctx,
            "plant.emulated.initial_stroke_fraction",
            e.initial_stroke_fraction.as_ref(),
            0.5,
            0.0,
            1.0,
        )?,
    })
}

/// `plant.kind` and the table of the chosen plant, for `arm` at the loop rate `rate_hz`;
/// `emulated` is the validated `[plant.emulated]`.
pub(super) fn validate(
    ctx: Ctx<'_>,
    p: &RawPlant,
    arm: &ArmConfig,
    rate_hz: f64,
    emulated: EmulatedConfig,
) -> Result<PlantConfig, ConfigError> {
    Ok(match &p.kind {
        None => PlantConfig::Emulated(emulated),
        Some(kind) => match kind.get_ref().as_str() {
            "emulated" => PlantConfig::Emulated(emulated),
            "rod" => PlantConfig::Rod(super::rod::validate(
                ctx,
                &p.rod,
                arm,
                1.0 / rate_hz,
                kind.span(),
                emulated,
            )?),
            "socketcan" => PlantConfig::SocketCan(super::can::validate(
                ctx,
                &p.socketcan,
                arm.section_count(),
                rate_hz,
                kind.span(),
                emulated,
            )?),
            other => {
                return Err(ctx.at(
                    "plant.kind",
                    kind.span(),
                    format!("must be \"emulated\", \"rod\" or \"socketcan\", got \"{other}\""),
                ));
            }
        },
    })
}
