//! The TOML files as serde sees them: every leaf that validation may refuse is wrapped in
//! [`Spanned`] so that a semantically bad value (e.g. `length_min_m > length_max_m`) is
//! reported with its line, just like a syntax error. Optional fields take the defaults of
//! validation in [`super`] (the defaults equal `config/rcs.toml`). Unknown keys are refused (`deny_unknown_fields`), so a typo is an
//! error rather than a silently ignored setting.

use serde::Deserialize;
use toml::Spanned;

/// `config/rcs.toml`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRcs {
    /// Path of the arm file, relative to the RCS file's folder.
    pub arm: Spanned<String>,
    #[serde(rename = "loop", default)]
    pub loop_: RawLoop,
    #[serde(default)]
    pub link: RawLink,
    #[serde(default)]
    pub watchdog: RawWatchdog,
    #[serde(default)]
    pub safety: RawSafety,
    #[serde(default)]
    pub plant: RawPlant,
    #[serde(default)]
    pub estimator: RawEstimator,
    #[serde(default)]
    pub controller: RawController,
    #[serde(default)]
    pub synergy: RawSynergy,
    #[serde(default)]
    pub log: RawLog,
    #[serde(default)]
    pub realtime: RawRealtime,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLoop {
    pub rate_hz: Option<Spanned<f64>>,
    pub max_dt_periods: Option<Spanned<f64>>,
    pub baseline_s: Option<Spanned<f64>>,
    pub status_interval_s: Option<Spanned<f64>>,
    pub wait: Option<Spanned<String>>,
    pub spin_us: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLink {
    pub bind: Option<Spanned<String>>,
    pub key_file: Option<Spanned<String>>,
    pub create_key_if_missing: Option<bool>,
    pub telemetry_rate_hz: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWatchdog {
    pub stale_ms: Option<Spanned<f64>>,
    pub lost_ms: Option<Spanned<f64>>,
    pub max_command_delay_ms: Option<Spanned<f64>>,
    pub clock_drift_ppm: Option<Spanned<i64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSafety {
    pub estop_action: Option<Spanned<String>>,
    pub sensor_dropout_ticks: Option<Spanned<i64>>,
    pub valve_write_failure_ticks: Option<Spanned<i64>>,
    pub length_margin_m: Option<Spanned<f64>>,
    pub pressure_margin_kpa: Option<Spanned<f64>>,
    pub sensor_startup_timeout_ms: Option<Spanned<f64>>,
    pub failure_window_ticks: Option<Spanned<i64>>,
    pub valve_write_failure_percent: Option<Spanned<f64>>,
    pub sensor_invalid_percent: Option<Spanned<f64>>,
    pub max_tick_gap_ms: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEstimator {
    pub enabled: Option<bool>,
    pub valve_time_constant_s: Option<Spanned<f64>>,
    pub valve_flow_limit_kpa_per_s: Option<Spanned<f64>>,
    pub actuator_time_constant_s: Option<Spanned<f64>>,
    pub pressure_noise_kpa: Option<Spanned<f64>>,
    pub length_noise_m: Option<Spanned<f64>>,
    pub pressure_process_noise_kpa: Option<Spanned<f64>>,
    pub length_process_noise_m: Option<Spanned<f64>>,
    pub offset_process_noise_m: Option<Spanned<f64>>,
    pub transient_uncertainty: Option<Spanned<f64>>,
    pub stroke_gain_uncertainty: Option<Spanned<f64>>,
    pub offset_limit_m: Option<Spanned<f64>>,
    pub gate_length_m: Option<Spanned<f64>>,
    pub gate_pressure_kpa: Option<Spanned<f64>>,
    pub gate_ticks: Option<Spanned<i64>>,
    pub settle_ms: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlant {
    pub kind: Option<Spanned<String>>,
    #[serde(default)]
    pub emulated: RawEmulated,
    #[serde(default)]
    pub socketcan: RawSocketCan,
    #[serde(default)]
    pub rod: super::rod::RawRod,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEmulated {
    pub seed: Option<Spanned<i64>>,
    pub valve_time_constant_s: Option<Spanned<f64>>,
    pub valve_flow_limit_kpa_per_s: Option<Spanned<f64>>,
    pub actuator_time_constant_s: Option<Spanned<f64>>,
    pub stroke_gain_error: Option<Spanned<f64>>,
    pub pressure_noise_kpa: Option<Spanned<f64>>,
    pub length_noise_m: Option<Spanned<f64>>,
    pub pressure_resolution_kpa: Option<Spanned<f64>>,
    pub length_resolution_m: Option<Spanned<f64>>,
    pub initial_stroke_fraction: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawController {
    pub kp_per_m: Option<Spanned<f64>>,
    pub ki_per_m_s: Option<Spanned<f64>>,
    pub integral_limit: Option<Spanned<f64>>,
    pub hold_after_s: Option<Spanned<f64>>,
    pub hold_engage_m: Option<Spanned<f64>>,
    pub hold_release_m: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSynergy {
    #[serde(default)]
    pub alpha: RawAlpha,
    #[serde(default)]
    pub speed_caps: RawSpeedCaps,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAlpha {
    pub min: Option<Spanned<f64>>,
    pub max: Option<Spanned<f64>>,
    pub step: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpeedCaps {
    pub direct: Option<RawSpeed>,
    pub wrap_and_pull: Option<RawSpeed>,
    pub curling_reach: Option<RawSpeed>,
    pub corralling_sweep: Option<RawSpeed>,
    pub tuned_sweep: Option<RawSpeed>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpeed {
    pub curvature_rate_per_m_s: Option<Spanned<f64>>,
    pub length_rate_m_s: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLog {
    pub dir: Option<Spanned<String>>,
    pub enabled: Option<bool>,
    pub channel_capacity: Option<Spanned<i64>>,
    pub scene_rate_hz: Option<Spanned<f64>>,
    pub checkpoint_every_ticks: Option<Spanned<i64>>,
    pub readings_every_tick: Option<Spanned<bool>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRealtime {
    pub sched_fifo_priority: Option<Spanned<i64>>,
    pub cpu_affinity: Option<Spanned<Vec<i64>>>,
    pub mlockall: Option<bool>,
}

/// The arm file (e.g. `config/octarm-v.toml`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawArm {
    pub name: Spanned<String>,
    pub supply_pressure_kpa: Spanned<f64>,
    pub section: Spanned<Vec<RawSection>>,
    pub contact_tolerance_m: Option<Spanned<f64>>,
    pub disc: Option<Spanned<Vec<RawDisc>>>,
}

/// `[[disc]]`: an object in the arm's bend plane (`docs/grasp.md`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDisc {
    pub centre_x_m: Spanned<f64>,
    pub centre_z_m: Spanned<f64>,
    pub radius_m: Spanned<f64>,
    pub mass_kg: Option<Spanned<f64>>,
    pub friction: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSection {
    pub name: Option<Spanned<String>>,
    pub actuator_radius_m: Spanned<f64>,
    pub length_min_m: Spanned<f64>,
    pub length_max_m: Spanned<f64>,
    pub curvature_cap_per_m: Option<Spanned<f64>>,
    pub full_stroke_pressure_kpa: Spanned<f64>,
}

/// `[plant.socketcan]`: the CANopen valve bus (see `docs/can-protocol.md`).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSocketCan {
    pub interface: Option<Spanned<String>>,
    pub bitrate: Option<Spanned<i64>>,
    pub node_ids: Option<Spanned<Vec<i64>>>,
    pub manager_id: Option<Spanned<i64>>,
    pub sync_divisor: Option<Spanned<i64>>,
    pub heartbeat_ms: Option<Spanned<i64>>,
    pub heartbeat_timeout_ms: Option<Spanned<i64>>,
    pub tpdo_timeout_ms: Option<Spanned<i64>>,
    pub frozen_tpdo_ms: Option<Spanned<i64>>,
    pub node_command_timeout_ms: Option<Spanned<i64>>,
    pub on_communication_loss: Option<Spanned<String>>,
    pub max_bus_load: Option<Spanned<f64>>,
    pub startup_timeout_ms: Option<Spanned<i64>>,
    pub sdo_timeout_ms: Option<Spanned<i64>>,
    pub vendor_id: Option<Spanned<i64>>,
    pub product_code: Option<Spanned<i64>>,
    pub valve_full_scale: Option<Spanned<i64>>,
    pub pressure_kpa_per_count: Option<Spanned<f64>>,
    pub length_m_per_count: Option<Spanned<f64>>,
    pub rpdo1: Option<Spanned<Vec<i64>>>,
    pub rpdo2: Option<Spanned<Vec<i64>>>,
    pub tpdo1: Option<Spanned<Vec<i64>>>,
    pub tpdo2: Option<Spanned<Vec<i64>>>,
    pub tpdo3: Option<Spanned<Vec<i64>>>,
}
