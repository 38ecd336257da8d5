//! `[safety]`: the e-stop action and the consecutive-tick fault counts; the sensing rules
//! of the same table are validated in [`super::sensing`].

use config_error::{Ctx, opt_int};

use super::raw::RawSafety;
use super::{ConfigError, SensingSafety};

/// What the arm does on e-stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstopAction {
    /// Keep the current shape under closed-loop control.
    Hold,
    /// Close every valve (command 0): the arm relaxes to its rest length.
    Vent,
}

/// Safety settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// E-stop action.
    pub estop_action: EstopAction,
    /// Consecutive ticks of missing sensor readings before a plant fault.
    pub sensor_dropout_ticks: u32,
    /// Consecutive valve writes the plant refuses before a plant fault.
    pub valve_write_failure_ticks: u32,
    /// Plausibility margins, failure-rate windows, start-up and time-step bounds.
    pub sensing: SensingSafety,
}

/// `[safety]` at the loop rate `rate_hz` (the tick-gap bound must span two loop periods).
pub(super) fn validate(
    ctx: Ctx<'_>,
    s: &RawSafety,
    rate_hz: f64,
) -> Result<SafetyConfig, ConfigError> {
    let estop_action = match &s.estop_action {
        None => EstopAction::Hold,
        Some(a) => match a.get_ref().as_str() {
            "hold" => EstopAction::Hold,
            "vent" => EstopAction::Vent,
            other => {
                return Err(ctx.at(
                    "safety.estop_action",
                    a.span(),
                    format!("must be \"hold\" or \"vent\", got \"{other}\""),
                ));
            }
        },
    };
    let sensor_dropout_ticks = opt_int(
        ctx,
        "safety.sensor_dropout_ticks",
        s.sensor_dropout_ticks.as_ref(),
        25,
        1,
        100_000,
    )? as u32;
    let valve_write_failure_ticks = opt_int(
        ctx,
        "safety.valve_write_failure_ticks",
        s.valve_write_failure_ticks.as_ref(),
        25,
        1,
        100_000,
    )? as u32;
    Ok(SafetyConfig {
        estop_action,
        sensor_dropout_ticks,
        valve_write_failure_ticks,
        sensing: super::sensing::safety(ctx, s, 1e3 / rate_hz)?,
    })
}
