//! How the arm is driven: `[controller]` (the per-actuator PI gains) and `[synergy]`
//! (the alpha range and step, the speed cap of each mode, keyed by [`MODE_KEYS`]).

use config_error::{Ctx, opt_in};
use toml::Spanned;

use super::ConfigError;
use super::raw::{RawController, RawSynergy};

/// Per-actuator PI gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerGains {
    /// Proportional gain: valve command per metre of length error (1/m).
    pub kp_per_m: f64,
    /// Integral gain: valve command per metre-second of length error (1/(m·s)).
    pub ki_per_m_s: f64,
    /// Largest magnitude of the integral term (valve command units, 0..1).
    pub integral_limit: f64,
    /// Hold: once an actuator's length setpoint has not changed for this long (s) and
    /// its length error is within `hold_engage_m`, its valve command is held at the
    /// average of its recent commands (`crate::control`).
    pub hold_after_s: f64,
    /// Largest length error (m) at which a hold starts; 0 turns the hold off.
    pub hold_engage_m: f64,
    /// A held actuator whose length error exceeds this (m) is controlled again.
    pub hold_release_m: f64,
}

/// Speed cap of one synergy mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedCap {
    /// Curvature rate (1/(m·s)).
    pub curvature_rate_per_m_s: f64,
    /// Length rate (m/s).
    pub length_rate_m_s: f64,
}

/// Synergy limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynergyConfig {
    /// Alpha (tuned-sweep ratio) range: min, max, hat step.
    pub alpha_min: f64,
    /// Largest alpha.
    pub alpha_max: f64,
    /// Alpha step of the hat switch.
    pub alpha_step: f64,
    /// Speed caps, indexed by mode code (direct, wrap-and-pull, curling reach,
    /// corralling sweep, tuned sweep).
    pub speed_caps: [SpeedCap; 5],
}

/// Mode names as they appear under `[synergy.speed_caps]`, in mode-code order.
pub const MODE_KEYS: [&str; 5] = [
    "direct",
    "wrap_and_pull",
    "curling_reach",
    "corralling_sweep",
    "tuned_sweep",
];

/// `[controller]`: `hold_release_m` must not be below `hold_engage_m`.
pub(super) fn validate_controller(
    ctx: Ctx<'_>,
    c: &RawController,
) -> Result<ControllerGains, ConfigError> {
    let gains = ControllerGains {
        kp_per_m: opt_in(
            ctx,
            "controller.kp_per_m",
            c.kp_per_m.as_ref(),
            20.0,
            0.0,
            1e5,
        )?,
        ki_per_m_s: opt_in(
            ctx,
            "controller.ki_per_m_s",
            c.ki_per_m_s.as_ref(),
            40.0,
            0.0,
            1e6,
        )?,
        integral_limit: opt_in(
            ctx,
            "controller.integral_limit",
            c.integral_limit.as_ref(),
            0.3,
            0.0,
            1.0,
        )?,
        hold_after_s: opt_in(
            ctx,
            "controller.hold_after_s",
            c.hold_after_s.as_ref(),
            3.5,
            0.0,
            3600.0,
        )?,
        hold_engage_m: opt_in(
            ctx,
            "controller.hold_engage_m",
            c.hold_engage_m.as_ref(),
            5e-5,
            0.0,
            0.1,
        )?,
        hold_release_m: opt_in(
            ctx,
            "controller.hold_release_m",
            c.hold_release_m.as_ref(),
            5e-4,
            0.0,
            0.1,
        )?,
    };
    if gains.hold_release_m < gains.hold_engage_m {
        let span = c.hold_release_m.as_ref().map_or(0..0, Spanned::span);
        return Err(ctx.at(
            "controller.hold_release_m",
            span,
            format!(
                "must be >= controller.hold_engage_m ({})",
                gains.hold_engage_m
            ),
        ));
    }
    Ok(gains)
}

/// `[synergy]`: `alpha.max` must not be below `alpha.min`.
pub(super) fn validate_synergy(
    ctx: Ctx<'_>,
    sy: &RawSynergy,
) -> Result<SynergyConfig, ConfigError> {
    let alpha_min = opt_in(
        ctx,
        "synergy.alpha.min",
        sy.alpha.min.as_ref(),
        0.0,
        0.0,
        synergy::ALPHA_MAX,
    )?;
    let alpha_max = opt_in(
        ctx,
        "synergy.alpha.max",
        sy.alpha.max.as_ref(),
        5.0,
        0.0,
        synergy::ALPHA_MAX,
    )?;
    if alpha_max < alpha_min {
        let span = sy.alpha.max.as_ref().map_or(0..0, Spanned::span);
        return Err(ctx.at(
            "synergy.alpha.max",
            span,
            format!("must be >= synergy.alpha.min ({alpha_min})"),
        ));
    }
    let alpha_step = opt_in(
        ctx,
        "synergy.alpha.step",
        sy.alpha.step.as_ref(),
        0.5,
        1e-6,
        synergy::ALPHA_MAX,
    )?;
    let caps = &sy.speed_caps;
    let raw_caps = [
        &caps.direct,
        &caps.wrap_and_pull,
        &caps.curling_reach,
        &caps.corralling_sweep,
        &caps.tuned_sweep,
    ];
    let mut speed_caps = [SpeedCap {
        curvature_rate_per_m_s: 3.0,
        length_rate_m_s: 0.06,
    }; 5];
    for (i, rc) in raw_caps.iter().enumerate() {
        if let Some(rc) = rc {
            let key = |f: &str| format!("synergy.speed_caps.{}.{f}", MODE_KEYS[i]);
            speed_caps[i] = SpeedCap {
                curvature_rate_per_m_s: opt_in(
                    ctx,
                    &key("curvature_rate_per_m_s"),
                    rc.curvature_rate_per_m_s.as_ref(),
                    3.0,
                    0.0,
                    1000.0,
                )?,
                length_rate_m_s: opt_in(
                    ctx,
                    &key("length_rate_m_s"),
                    rc.length_rate_m_s.as_ref(),
                    0.06,
                    0.0,
                    10.0,
                )?,
            };
        }
    }
    Ok(SynergyConfig {
        alpha_min,
        alpha_max,
        alpha_step,
        speed_caps,
    })
}
