//! What the RCS believes about its sensors, as configured: the plausibility margins, the
//! windowed failure-rate rules, the start-up and time-step bounds (`[safety]`), and the
//! state estimator's process model and noise settings (`[estimator]`). Kept apart from
//! `mod.rs` so the sensing rules and their validation read in one place
//! (`docs/sensing.md` is the specification).

use config_error::{ConfigError, Ctx, opt_in, opt_int};

use super::raw::{RawEstimator, RawPlant, RawSafety};
use super::{EmulatedConfig, PlantConfig};

/// The `[safety]` settings of the sensing rules (issue 19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingSafety {
    /// A sensed length more than this outside the actuator's `[length_min_m,
    /// length_max_m]` is implausible (m).
    pub length_margin_m: f64,
    /// A sensed pressure below `-pressure_margin_kpa` or above supply + this is
    /// implausible (kPa).
    pub pressure_margin_kpa: f64,
    /// Every actuator must have delivered a valid reading within this time of the first
    /// tick, else the RCS faults (ms).
    pub sensor_startup_timeout_ms: f64,
    /// Length (ticks) of the sliding window of the failure-rate rules.
    pub failure_window_ticks: u32,
    /// More than this percentage of refused valve writes in the window faults.
    pub valve_write_failure_percent: f64,
    /// More than this percentage of invalid readings of one actuator in the window faults.
    pub sensor_invalid_percent: f64,
    /// A tick whose time step (`now` since the previous tick, or the dt handed in) is
    /// longer than this faults (ms).
    pub max_tick_gap_ms: f64,
}

impl SensingSafety {
    /// The shipped defaults (`config/rcs.toml`).
    pub const DEFAULT: Self = Self {
        length_margin_m: 0.005,
        pressure_margin_kpa: 25.0,
        sensor_startup_timeout_ms: 1000.0,
        failure_window_ticks: 250,
        valve_write_failure_percent: 50.0,
        sensor_invalid_percent: 50.0,
        max_tick_gap_ms: 1000.0,
    };

    /// Window failures that trip a rule of `percent`: the smallest count strictly above
    /// `percent` % of the window.
    #[must_use]
    pub fn trip_count(&self, percent: f64) -> u32 {
        let w = f64::from(self.failure_window_ticks);
        ((w * percent / 100.0).floor() as u32).saturating_add(1)
    }
}

/// The state estimator (`[estimator]`): a Kalman filter per actuator in
/// pressure/length space (`crate::estimator`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// Use the estimate for control, arming resync and telemetry (`false`: the newest
    /// valid reading is used as it is; the model gate still runs).
    pub enabled: bool,
    /// Process model: valve pressure lag (s).
    pub valve_time_constant_s: f64,
    /// Process model: valve flow limit (kPa/s).
    pub valve_flow_limit_kpa_per_s: f64,
    /// Process model: actuator length lag (s).
    pub actuator_time_constant_s: f64,
    /// Measurement noise: pressure sensor standard deviation (kPa).
    pub pressure_noise_kpa: f64,
    /// Measurement noise: length sensor standard deviation (m).
    pub length_noise_m: f64,
    /// Process noise of the pressure (kPa per √s).
    pub pressure_process_noise_kpa: f64,
    /// Process noise of the length (m per √s).
    pub length_process_noise_m: f64,
    /// Process noise of the model's length offset (m per √s).
    pub offset_process_noise_m: f64,
    /// Process noise in proportion to the predicted step: the standard deviation of a
    /// step's pressure and length change that the model may get wrong (fraction).
    pub transient_uncertainty: f64,
    /// Process noise of the offset in proportion to the pressure change: the static
    /// map's stroke-gain error the filter allows for (fraction).
    pub stroke_gain_uncertainty: f64,
    /// Largest |length offset| the filter may attribute to model error (m).
    pub offset_limit_m: f64,
    /// Gate: a sensed length this far from the model's open-loop prediction (m) ...
    pub gate_length_m: f64,
    /// ... or a sensed pressure this far from it (kPa) ...
    pub gate_pressure_kpa: f64,
    /// ... for this many ticks in a row makes the reading invalid.
    pub gate_ticks: u32,
    /// Until the estimate has seen this long of readings from every actuator (ms), an
    /// Armed arm leaves its valves as they are and resynchronises its setpoint to the
    /// estimate every tick,
    /// so the setpoint motion starts from is a settled estimate, not a few noisy samples.
    pub settle_ms: f64,
}

/// Validates the sensing keys of `[safety]`; `period_ms`: the loop period.
pub(super) fn safety(
    ctx: Ctx<'_>,
    s: &RawSafety,
    period_ms: f64,
) -> Result<SensingSafety, ConfigError> {
    let d = SensingSafety::DEFAULT;
    let out = SensingSafety {
        length_margin_m: opt_in(
            ctx,
            "safety.length_margin_m",
            s.length_margin_m.as_ref(),
            d.length_margin_m,
            0.0,
            0.1,
        )?,
        pressure_margin_kpa: opt_in(
            ctx,
            "safety.pressure_margin_kpa",
            s.pressure_margin_kpa.as_ref(),
            d.pressure_margin_kpa,
            0.0,
            1000.0,
        )?,
        sensor_startup_timeout_ms: opt_in(
            ctx,
            "safety.sensor_startup_timeout_ms",
            s.sensor_startup_timeout_ms.as_ref(),
            d.sensor_startup_timeout_ms,
            1.0,
            600_000.0,
        )?,
        failure_window_ticks: opt_int(
            ctx,
            "safety.failure_window_ticks",
            s.failure_window_ticks.as_ref(),
            i64::from(d.failure_window_ticks),
            2,
            100_000,
        )? as u32,
        valve_write_failure_percent: opt_in(
            ctx,
            "safety.valve_write_failure_percent",
            s.valve_write_failure_percent.as_ref(),
            d.valve_write_failure_percent,
            1.0,
            99.0,
        )?,
        sensor_invalid_percent: opt_in(
            ctx,
            "safety.sensor_invalid_percent",
            s.sensor_invalid_percent.as_ref(),
            d.sensor_invalid_percent,
            1.0,
            99.0,
        )?,
        max_tick_gap_ms: opt_in(
            ctx,
            "safety.max_tick_gap_ms",
            s.max_tick_gap_ms.as_ref(),
            d.max_tick_gap_ms,
            1.0,
            60_000.0,
        )?,
    };
    if let Some(v) = &s.max_tick_gap_ms
        && out.max_tick_gap_ms < 2.0 * period_ms
    {
        return Err(ctx.at(
            "safety.max_tick_gap_ms",
            v.span(),
            format!("must be at least two loop periods ({} ms)", 2.0 * period_ms),
        ));
    }
    Ok(out)
}

/// The process-model keys a SocketCAN configuration must set: the real valves' and
/// actuators' model has no default (the emulator's would be a guess about the real arm).
pub const CAN_REQUIRED_KEYS: [&str; 3] = [
    "estimator.valve_time_constant_s",
    "estimator.valve_flow_limit_kpa_per_s",
    "estimator.actuator_time_constant_s",
];

/// The standard deviation of rounding to a count of `step` (uniform error): the least
/// noise a sensor read through such counts can have.
#[must_use]
pub fn quantisation_sigma(step: f64) -> f64 {
    step / 12f64.sqrt()
}

/// Validates `[estimator]`. On the emulated (and rod) plant the process model defaults to
/// the emulator's (`e`, the validated `[plant.emulated]`), so the filter matches its plant.
/// On SocketCAN (`plant`) the process model must be given ([`CAN_REQUIRED_KEYS`], error
/// at `plant.kind`), and the sensor noise settings may not be below the quantisation of
/// the nodes' counts (`pressure_kpa_per_count`, `length_m_per_count`).
pub(super) fn estimator(
    ctx: Ctx<'_>,
    r: &RawEstimator,
    e: &EmulatedConfig,
    plant: &PlantConfig,
    raw_plant: &RawPlant,
) -> Result<EstimatorConfig, ConfigError> {
    let f = |key: &str, v: &Option<toml::Spanned<f64>>, default: f64, lo: f64, hi: f64| {
        opt_in(ctx, key, v.as_ref(), default, lo, hi)
    };
    let out = estimator_values(ctx, r, e, &f)?;
    if let PlantConfig::SocketCan(can) = plant {
        let span = raw_plant.kind.as_ref().map_or(0..0, toml::Spanned::span);
        let given = [
            &r.valve_time_constant_s,
            &r.valve_flow_limit_kpa_per_s,
            &r.actuator_time_constant_s,
        ];
        for (key, v) in CAN_REQUIRED_KEYS.iter().zip(given) {
            if v.is_none() {
                return Err(ctx.at(
                    key,
                    span.clone(),
                    "required with plant.kind = \"socketcan\": the real valves' and actuators' \
                     model (measure it; the emulator's is no default for a real arm, \
                     docs/sensing.md section 3)",
                ));
            }
        }
        for (key, v, sigma, step) in [
            (
                "estimator.pressure_noise_kpa",
                &r.pressure_noise_kpa,
                out.pressure_noise_kpa,
                can.bus.pressure_kpa_per_count,
            ),
            (
                "estimator.length_noise_m",
                &r.length_noise_m,
                out.length_noise_m,
                can.bus.length_m_per_count,
            ),
        ] {
            let least = quantisation_sigma(step);
            if sigma < least {
                let span = v.as_ref().map_or(span.clone(), toml::Spanned::span);
                return Err(ctx.at(
                    key,
                    span,
                    format!(
                        "{sigma} is below the quantisation noise of the CAN counts ({least:.3e}, \
                         one count / sqrt 12)"
                    ),
                ));
            }
        }
    }
    Ok(out)
}

type Field<'a> =
    dyn Fn(&str, &Option<toml::Spanned<f64>>, f64, f64, f64) -> Result<f64, ConfigError> + 'a;

fn estimator_values(
    ctx: Ctx<'_>,
    r: &RawEstimator,
    e: &EmulatedConfig,
    f: &Field<'_>,
) -> Result<EstimatorConfig, ConfigError> {
    Ok(EstimatorConfig {
        enabled: r.enabled.unwrap_or(true),
        valve_time_constant_s: f(
            "estimator.valve_time_constant_s",
            &r.valve_time_constant_s,
            e.valve_time_constant_s,
            1e-4,
            10.0,
        )?,
        valve_flow_limit_kpa_per_s: f(
            "estimator.valve_flow_limit_kpa_per_s",
            &r.valve_flow_limit_kpa_per_s,
            e.valve_flow_limit_kpa_per_s,
            1.0,
            1e6,
        )?,
        actuator_time_constant_s: f(
            "estimator.actuator_time_constant_s",
            &r.actuator_time_constant_s,
            e.actuator_time_constant_s,
            1e-4,
            10.0,
        )?,
        pressure_noise_kpa: f(
            "estimator.pressure_noise_kpa",
            &r.pressure_noise_kpa,
            0.5,
            1e-3,
            100.0,
        )?,
        length_noise_m: f(
            "estimator.length_noise_m",
            &r.length_noise_m,
            0.0002,
            1e-6,
            0.01,
        )?,
        pressure_process_noise_kpa: f(
            "estimator.pressure_process_noise_kpa",
            &r.pressure_process_noise_kpa,
            5.0,
            1e-6,
            1e4,
        )?,
        length_process_noise_m: f(
            "estimator.length_process_noise_m",
            &r.length_process_noise_m,
            0.0001,
            1e-9,
            1.0,
        )?,
        offset_process_noise_m: f(
            "estimator.offset_process_noise_m",
            &r.offset_process_noise_m,
            0.00005,
            0.0,
            1.0,
        )?,
        transient_uncertainty: f(
            "estimator.transient_uncertainty",
            &r.transient_uncertainty,
            0.2,
            0.0,
            1.0,
        )?,
        stroke_gain_uncertainty: f(
            "estimator.stroke_gain_uncertainty",
            &r.stroke_gain_uncertainty,
            0.2,
            0.0,
            1.0,
        )?,
        offset_limit_m: f(
            "estimator.offset_limit_m",
            &r.offset_limit_m,
            0.01,
            0.0,
            0.5,
        )?,
        gate_length_m: f(
            "estimator.gate_length_m",
            &r.gate_length_m,
            0.012,
            1e-4,
            1.0,
        )?,
        gate_pressure_kpa: f(
            "estimator.gate_pressure_kpa",
            &r.gate_pressure_kpa,
            40.0,
            0.1,
            1e4,
        )?,
        gate_ticks: opt_int(
            ctx,
            "estimator.gate_ticks",
            r.gate_ticks.as_ref(),
            25,
            1,
            100_000,
        )? as u32,
        settle_ms: f("estimator.settle_ms", &r.settle_ms, 500.0, 0.0, 60_000.0)?,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::{BUILTIN_ARM_TOML, PlantConfig, RcsConfig};

    /// The process model a SocketCAN configuration must give (the emulator's values).
    pub(crate) const CAN_ESTIMATOR: &str = "[estimator]\nvalve_time_constant_s = 0.05\nvalve_flow_limit_kpa_per_s = 2000.0\nactuator_time_constant_s = 0.15\n";

    #[test]
    fn socketcan_needs_its_own_process_model_and_noise_above_the_counts() {
        let can = "[plant]\nkind = \"socketcan\"\n";
        // No [estimator] process model: refused at plant.kind (line 3), naming the key.
        let src = format!("arm = \"a.toml\"\n{can}");
        let e = RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect_err("no model");
        assert_eq!(
            (e.key(), e.line()),
            (Some(CAN_REQUIRED_KEYS[0]), Some(3)),
            "{e}"
        );
        assert!(e.to_string().contains("required"), "{e}");
        // Two of the three given: the third is named.
        let src = format!(
            "arm = \"a.toml\"\n[estimator]\nvalve_time_constant_s = 0.05\nactuator_time_constant_s = 0.2\n{can}"
        );
        let e = RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect_err("one missing");
        assert_eq!(e.key(), Some(CAN_REQUIRED_KEYS[1]), "{e}");
        // The model given: accepted, with the given values (not the emulator's).
        let src = format!(
            "arm = \"a.toml\"\n[estimator]\nvalve_time_constant_s = 0.08\nvalve_flow_limit_kpa_per_s = 900.0\nactuator_time_constant_s = 0.3\n{can}"
        );
        let c = RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect("valid");
        assert_eq!(c.estimator.valve_time_constant_s, 0.08);
        assert_eq!(c.estimator.valve_flow_limit_kpa_per_s, 900.0);
        assert_eq!(c.estimator.actuator_time_constant_s, 0.3);
        // Noise below one count / sqrt 12 of the CAN scaling (0.1 mm: 2.9e-5 m): refused
        // at the key's line.
        let src = format!("arm = \"a.toml\"\n{CAN_ESTIMATOR}length_noise_m = 0.00001\n{can}");
        let e = RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect_err("below counts");
        assert_eq!(
            (e.key(), e.line()),
            (Some("estimator.length_noise_m"), Some(6)),
            "{e}"
        );
        // The same noise on the emulated plant is accepted (no counts there to check).
        let src = "arm = \"a.toml\"\n[estimator]\nlength_noise_m = 0.00001\n";
        RcsConfig::from_strs(src, BUILTIN_ARM_TOML).expect("emulated");
        // The shipped config/rcs.toml switched to socketcan carries the model: valid.
        let shipped =
            crate::config::BUILTIN_RCS_TOML.replace("kind = \"emulated\"", "kind = \"socketcan\"");
        RcsConfig::from_strs(&shipped, BUILTIN_ARM_TOML).expect("shipped on CAN");
    }

    #[test]
    fn shipped_values_are_the_defaults_and_the_model_follows_the_emulator() {
        let c = RcsConfig::builtin().expect("valid");
        assert_eq!(c.safety.sensing, SensingSafety::DEFAULT);
        let PlantConfig::Emulated(e) = c.plant else {
            panic!("emulated")
        };
        assert_eq!(c.estimator.valve_time_constant_s, e.valve_time_constant_s);
        assert_eq!(
            c.estimator.actuator_time_constant_s,
            e.actuator_time_constant_s
        );
        // 50 % of 250 ticks: 126 refusals trip (more than half).
        assert_eq!(c.safety.sensing.trip_count(50.0), 126);
        let bare = RcsConfig::from_strs("arm = \"a.toml\"\n", BUILTIN_ARM_TOML).expect("valid");
        assert_eq!(bare.safety.sensing, c.safety.sensing);
        assert_eq!(bare.estimator, c.estimator);
    }

    #[test]
    fn bad_values_name_key_and_line() {
        let cases = [
            (
                "[safety]\nfailure_window_ticks = 1\n",
                "safety.failure_window_ticks",
                2,
            ),
            (
                "[safety]\n\nvalve_write_failure_percent = 100\n",
                "safety.valve_write_failure_percent",
                3,
            ),
            (
                "[safety]\nmax_tick_gap_ms = 3\n",
                "safety.max_tick_gap_ms",
                2,
            ),
            ("[estimator]\ngate_ticks = 0\n", "estimator.gate_ticks", 2),
            (
                "[estimator]\nlength_noise_m = -1.0\n",
                "estimator.length_noise_m",
                2,
            ),
        ];
        for (body, key, line) in cases {
            let src = format!("arm = \"a.toml\"\n{body}");
            let e = RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect_err(body);
            assert_eq!(
                (e.key(), e.line()),
                (Some(key), Some(line + 1)),
                "{body}: {e}"
            );
        }
    }
}
