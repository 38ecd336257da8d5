//! The raw stage of `config/ocu.toml`: serde structs mirroring the file, every value wrapped
//! in [`toml::Spanned`] so that validation (in the parent module) can name its line.
//! Unknown keys are refused here (`deny_unknown_fields`).

use serde::Deserialize;
use toml::Spanned;

use crate::input::Action;

pub(super) type V<T> = Option<Spanned<T>>;

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawConfig {
    #[serde(default)]
    pub(super) link: RawLink,
    #[serde(default)]
    pub(super) arm: RawArm,
    #[serde(default)]
    pub(super) gamepad: RawGamepad,
    #[serde(default)]
    pub(super) buttons: RawButtons,
    #[serde(default)]
    pub(super) alpha: RawAlpha,
    #[serde(default)]
    pub(super) tuned_sweep: RawTunedSweep,
    #[serde(default)]
    pub(super) speeds: RawSpeeds,
    #[serde(default)]
    pub(super) keyboard: RawKeyboard,
    #[serde(default)]
    pub(super) display: RawDisplay,
    #[serde(default)]
    pub(super) log: RawLog,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLink {
    pub(super) rcs_address: V<String>,
    pub(super) bind_address: V<String>,
    pub(super) key_file: V<String>,
    pub(super) command_rate_hz: V<f64>,
    pub(super) min_command_interval_s: V<f64>,
    pub(super) hello_retry_s: V<f64>,
    pub(super) telemetry_timeout_s: V<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawArm {
    pub(super) sections: V<i64>,
}

#[derive(Debug, Deserialize, Clone)]
#[serde(untagged)]
pub(super) enum NameOrIndex {
    Name(String),
    Index(i64),
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGamepad {
    pub(super) name: V<String>,
    pub(super) axis_x: V<NameOrIndex>,
    pub(super) axis_y: V<NameOrIndex>,
    pub(super) invert_x: V<bool>,
    pub(super) invert_y: V<bool>,
    pub(super) deadzone: V<f64>,
    pub(super) inactivity_timeout_s: V<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawButtons {
    pub(super) enable: V<NameOrIndex>,
    pub(super) estop: V<NameOrIndex>,
    pub(super) rearm: V<NameOrIndex>,
    pub(super) mode_next: V<NameOrIndex>,
    pub(super) mode_prev: V<NameOrIndex>,
    pub(super) section_next: V<NameOrIndex>,
    pub(super) section_prev: V<NameOrIndex>,
    pub(super) section_toggle: V<NameOrIndex>,
    pub(super) tuned_toggle: V<NameOrIndex>,
    pub(super) boundary_proximal: V<NameOrIndex>,
    pub(super) boundary_distal: V<NameOrIndex>,
    pub(super) alpha_up: V<NameOrIndex>,
    pub(super) alpha_down: V<NameOrIndex>,
    pub(super) speed_up: V<NameOrIndex>,
    pub(super) speed_down: V<NameOrIndex>,
}

impl RawButtons {
    pub(super) fn get(&self, action: Action) -> &V<NameOrIndex> {
        match action {
            Action::Enable => &self.enable,
            Action::EStop => &self.estop,
            Action::Rearm => &self.rearm,
            Action::ModeNext => &self.mode_next,
            Action::ModePrev => &self.mode_prev,
            Action::SectionNext => &self.section_next,
            Action::SectionPrev => &self.section_prev,
            Action::SectionToggle => &self.section_toggle,
            Action::TunedToggle => &self.tuned_toggle,
            Action::BoundaryProximal => &self.boundary_proximal,
            Action::BoundaryDistal => &self.boundary_distal,
            Action::AlphaUp => &self.alpha_up,
            Action::AlphaDown => &self.alpha_down,
            Action::SpeedUp => &self.speed_up,
            Action::SpeedDown => &self.speed_down,
        }
    }
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAlpha {
    pub(super) min: V<f64>,
    pub(super) max: V<f64>,
    pub(super) step: V<f64>,
    pub(super) initial: V<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTunedSweep {
    pub(super) side: V<String>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawModeSpeeds {
    pub(super) curvature_rate_per_m_s: V<f64>,
    pub(super) length_rate_m_s: V<f64>,
    pub(super) max_curvature_rate_per_m_s: V<f64>,
    pub(super) max_length_rate_m_s: V<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpeeds {
    pub(super) step_factor: V<f64>,
    #[serde(default)]
    pub(super) direct: RawModeSpeeds,
    #[serde(default)]
    pub(super) wrap_and_pull: RawModeSpeeds,
    #[serde(default)]
    pub(super) curling_reach: RawModeSpeeds,
    #[serde(default)]
    pub(super) corralling_sweep: RawModeSpeeds,
    #[serde(default)]
    pub(super) tuned_sweep: RawModeSpeeds,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawKeyboard {
    pub(super) hold_timeout_s: V<f64>,
    pub(super) deflection: V<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDisplay {
    pub(super) refresh_hz: V<f64>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLog {
    pub(super) folder: V<String>,
}
