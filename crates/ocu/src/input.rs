//! Device-independent input events: what the gamepad, the keyboard, the display and a
//! script all turn into before the operator state sees them.
//!
//! Pad axes and buttons use the standard (SDL / gilrs) layout names, so a mapping file can
//! say `axis_x = "left_stick_x"` whatever the physical device is. Keyboard, display and
//! script sources skip the pad layer and send logical [`InputEvent::Stick`],
//! [`InputEvent::Action`] and [`InputEvent::Set`] events directly.

use link::Mode;
use serde::{Deserialize, Deserializer, Serialize};

/// A gamepad axis in the standard layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PadAxis {
    /// Left stick, right = +1.
    LeftStickX,
    /// Left stick, up = +1.
    LeftStickY,
    /// Right stick, right = +1.
    RightStickX,
    /// Right stick, up = +1.
    RightStickY,
    /// Left analogue trigger / extra axis.
    LeftZ,
    /// Right analogue trigger / extra axis.
    RightZ,
    /// D-pad (hat) reported as an axis, right = +1.
    DPadX,
    /// D-pad (hat) reported as an axis, up = +1.
    DPadY,
}

impl PadAxis {
    /// Every axis, in the order used for numeric indices in the mapping file.
    pub const ALL: [PadAxis; 8] = [
        PadAxis::LeftStickX,
        PadAxis::LeftStickY,
        PadAxis::RightStickX,
        PadAxis::RightStickY,
        PadAxis::LeftZ,
        PadAxis::RightZ,
        PadAxis::DPadX,
        PadAxis::DPadY,
    ];

    /// The name used in the mapping file.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            PadAxis::LeftStickX => "left_stick_x",
            PadAxis::LeftStickY => "left_stick_y",
            PadAxis::RightStickX => "right_stick_x",
            PadAxis::RightStickY => "right_stick_y",
            PadAxis::LeftZ => "left_z",
            PadAxis::RightZ => "right_z",
            PadAxis::DPadX => "dpad_x",
            PadAxis::DPadY => "dpad_y",
        }
    }

    /// Look an axis up by its mapping-file name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// A gamepad button in the standard layout (south = A on an Xbox pad, cross on a
/// PlayStation pad).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PadButton {
    /// A / cross.
    South,
    /// B / circle.
    East,
    /// Y / triangle.
    North,
    /// X / square.
    West,
    /// Left shoulder (LB / L1).
    LeftShoulder,
    /// Left trigger as a button (LT / L2).
    LeftTrigger,
    /// Right shoulder (RB / R1).
    RightShoulder,
    /// Right trigger as a button (RT / R2).
    RightTrigger,
    /// Back / select / share.
    Select,
    /// Start / options.
    Start,
    /// Guide / home.
    Mode,
    /// Left stick pressed.
    LeftThumb,
    /// Right stick pressed.
    RightThumb,
    /// Hat up.
    DPadUp,
    /// Hat down.
    DPadDown,
    /// Hat left.
    DPadLeft,
    /// Hat right.
    DPadRight,
}

impl PadButton {
    /// Every button, in the order used for numeric indices in the mapping file.
    pub const ALL: [PadButton; 17] = [
        PadButton::South,
        PadButton::East,
        PadButton::North,
        PadButton::West,
        PadButton::LeftShoulder,
        PadButton::LeftTrigger,
        PadButton::RightShoulder,
        PadButton::RightTrigger,
        PadButton::Select,
        PadButton::Start,
        PadButton::Mode,
        PadButton::LeftThumb,
        PadButton::RightThumb,
        PadButton::DPadUp,
        PadButton::DPadDown,
        PadButton::DPadLeft,
        PadButton::DPadRight,
    ];

    /// The name used in the mapping file.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            PadButton::South => "south",
            PadButton::East => "east",
            PadButton::North => "north",
            PadButton::West => "west",
            PadButton::LeftShoulder => "left_shoulder",
            PadButton::LeftTrigger => "left_trigger",
            PadButton::RightShoulder => "right_shoulder",
            PadButton::RightTrigger => "right_trigger",
            PadButton::Select => "select",
            PadButton::Start => "start",
            PadButton::Mode => "mode",
            PadButton::LeftThumb => "left_thumb",
            PadButton::RightThumb => "right_thumb",
            PadButton::DPadUp => "dpad_up",
            PadButton::DPadDown => "dpad_down",
            PadButton::DPadLeft => "dpad_left",
            PadButton::DPadRight => "dpad_right",
        }
    }

    /// Look a button up by its mapping-file name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|b| b.name() == name)
    }
}

/// An operator action, bound to a pad button in the mapping file, to a key in the display,
/// or named in a script.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Deadman: motion only while held.
    Enable,
    /// Emergency stop: latched until re-arm.
    EStop,
    /// Clear a latched e-stop here and ask the RCS to re-arm after a fault.
    Rearm,
    /// Next synergy mode (like the paper's drop-down).
    ModeNext,
    /// Previous synergy mode.
    ModePrev,
    /// Move the section cursor one section towards the tip.
    SectionNext,
    /// Move the section cursor one section towards the base.
    SectionPrev,
    /// Toggle the section under the cursor in the active set.
    SectionToggle,
    /// Toggle the section under the cursor in the alpha-tuned set.
    TunedToggle,
    /// Move the wrapping/pulling boundary one section towards the base (more wrapping).
    BoundaryProximal,
    /// Move the wrapping/pulling boundary one section towards the tip (less wrapping).
    BoundaryDistal,
    /// Alpha up by one step (hat up).
    AlphaUp,
    /// Alpha down by one step (hat down).
    AlphaDown,
    /// The current mode's maximum speeds up by the configured factor.
    SpeedUp,
    /// The current mode's maximum speeds down by the configured factor.
    SpeedDown,
}

impl Action {
    /// Every action, in mapping-file order.
    pub const ALL: [Action; 15] = [
        Action::Enable,
        Action::EStop,
        Action::Rearm,
        Action::ModeNext,
        Action::ModePrev,
        Action::SectionNext,
        Action::SectionPrev,
        Action::SectionToggle,
        Action::TunedToggle,
        Action::BoundaryProximal,
        Action::BoundaryDistal,
        Action::AlphaUp,
        Action::AlphaDown,
        Action::SpeedUp,
        Action::SpeedDown,
    ];

    /// The name used in the mapping file (`[buttons]` keys) and in scripts.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Action::Enable => "enable",
            Action::EStop => "estop",
            Action::Rearm => "rearm",
            Action::ModeNext => "mode_next",
            Action::ModePrev => "mode_prev",
            Action::SectionNext => "section_next",
            Action::SectionPrev => "section_prev",
            Action::SectionToggle => "section_toggle",
            Action::TunedToggle => "tuned_toggle",
            Action::BoundaryProximal => "boundary_proximal",
            Action::BoundaryDistal => "boundary_distal",
            Action::AlphaUp => "alpha_up",
            Action::AlphaDown => "alpha_down",
            Action::SpeedUp => "speed_up",
            Action::SpeedDown => "speed_down",
        }
    }

    /// Look an action up by name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// A setting changed directly (from the display or a script) rather than by stepping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Setting {
    /// Select a synergy mode.
    Mode(#[serde(serialize_with = "ser_mode", deserialize_with = "de_mode")] Mode),
    /// Set alpha (clamped to the configured range).
    Alpha(f32),
    /// Set the active section mask (bit 0 = base), masked to the arm's sections.
    Active(u32),
    /// Set the alpha-tuned section mask.
    Tuned(u32),
    /// Set the wrapping section mask (pulling = active and not wrapping).
    Wrapping(u32),
    /// Set the section direct mode drives (clamped to the arm).
    DirectSection(u8),
    /// The side the tuned sweep curves toward: right (`true`) or left.
    SweepRight(bool),
    /// Set a mode's maximum speeds (clamped to the configured caps).
    Speeds {
        /// The mode (None: the mode in force).
        #[serde(
            default,
            skip_serializing_if = "Option::is_none",
            serialize_with = "ser_opt_mode",
            deserialize_with = "de_opt_mode"
        )]
        mode: Option<Mode>,
        /// Maximum curvature rate, 1/(m·s).
        curvature_rate_per_m_s: f32,
        /// Maximum length rate, m/s.
        length_rate_m_s: f32,
    },
}

fn ser_opt_mode<S: serde::Serializer>(mode: &Option<Mode>, s: S) -> Result<S::Ok, S::Error> {
    match mode {
        Some(m) => s.serialize_str(crate::modes::mode_name(*m)),
        None => s.serialize_none(),
    }
}

fn ser_mode<S: serde::Serializer>(mode: &Mode, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(crate::modes::mode_name(*mode))
}

/// A mode by its config/script name (the inverse of `ser_mode`; the run log is read back
/// by `ocu replay`).
fn de_mode<'de, D: Deserializer<'de>>(d: D) -> Result<Mode, D::Error> {
    let name = String::deserialize(d)?;
    crate::modes::mode_from_name(&name)
        .ok_or_else(|| serde::de::Error::custom(format!("unknown mode `{name}`")))
}

fn de_opt_mode<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Mode>, D::Error> {
    de_mode(d).map(Some)
}

/// One input event, whatever its source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum InputEvent {
    /// A gamepad connected (or was present at start-up).
    PadConnected {
        /// The pad's name as the OS reports it.
        name: String,
    },
    /// The gamepad in use went away: the stick goes to zero and enable drops.
    PadDisconnected,
    /// A raw pad axis value in [-1, 1] (before axis selection, inversion and deadzone).
    PadAxis {
        /// Which axis.
        axis: PadAxis,
        /// Raw value.
        value: f32,
    },
    /// A raw pad button.
    PadButton {
        /// Which button.
        button: PadButton,
        /// True on press, false on release.
        pressed: bool,
    },
    /// A logical stick position (keyboard, script), each component in [-1, 1]
    /// (clamped; non-finite treated as zero). No deadzone is applied.
    Stick {
        /// Right = +1.
        x: f32,
        /// Up = +1.
        y: f32,
    },
    /// A logical action press or release.
    Action {
        /// Which action.
        action: Action,
        /// True on press, false on release.
        pressed: bool,
    },
    /// A setting changed directly.
    Set {
        /// The new value.
        setting: Setting,
    },
}
