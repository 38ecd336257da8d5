//! Pad mapping: which raw pad axis is the stick's x and y, inversion, the radial deadzone,
//! and which pad button performs which [`Action`] (in the spirit of ROS `teleop_twist_joy`).
//!
//! Everything here is pure and device-free; [`crate::operator`] applies it to the event
//! stream.

pub mod deadzone;

pub use deadzone::{Deadzone, DeadzoneError};

use crate::input::{Action, PadAxis, PadButton};

/// Threshold at which a hat reported as an axis (`dpad_x` / `dpad_y`) counts as a press.
pub const HAT_AXIS_THRESHOLD: f32 = 0.5;

/// A validated pad mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadMapping {
    /// Raw axis read as the stick's x (right = +1 after inversion).
    pub axis_x: PadAxis,
    /// Raw axis read as the stick's y (up = +1 after inversion).
    pub axis_y: PadAxis,
    /// Negate x before the deadzone.
    pub invert_x: bool,
    /// Negate y before the deadzone.
    pub invert_y: bool,
    /// Radial deadzone with rescaling.
    pub deadzone: Deadzone,
    /// The button bound to each action, indexed like [`Action::ALL`] (`None` = unbound).
    pub buttons: [Option<PadButton>; Action::ALL.len()],
}

impl Default for PadMapping {
    /// The mapping of `config/ocu.toml` as shipped (an Xbox-layout pad).
    fn default() -> Self {
        let mut buttons = [None; Action::ALL.len()];
        for (action, button) in DEFAULT_BUTTONS {
            buttons[action_index(action)] = Some(button);
        }
        Self {
            axis_x: PadAxis::LeftStickX,
            axis_y: PadAxis::LeftStickY,
            invert_x: false,
            invert_y: false,
            deadzone: Deadzone::default(),
            buttons,
        }
    }
}

/// The default button of every action (Xbox layout names in comments).
pub const DEFAULT_BUTTONS: [(Action, PadButton); 15] = [
    (Action::Enable, PadButton::LeftShoulder), // LB, hold for motion
    (Action::EStop, PadButton::East),          // B
    (Action::Rearm, PadButton::Start),         // Start
    (Action::ModeNext, PadButton::RightShoulder), // RB
    (Action::ModePrev, PadButton::Select),     // Back
    (Action::SectionNext, PadButton::DPadRight), // hat right
    (Action::SectionPrev, PadButton::DPadLeft), // hat left
    (Action::SectionToggle, PadButton::South), // A
    (Action::TunedToggle, PadButton::North),   // Y
    (Action::BoundaryProximal, PadButton::LeftTrigger), // LT
    (Action::BoundaryDistal, PadButton::RightTrigger), // RT
    (Action::AlphaUp, PadButton::DPadUp),      // hat up
    (Action::AlphaDown, PadButton::DPadDown),  // hat down
    (Action::SpeedUp, PadButton::RightThumb),  // right stick click
    (Action::SpeedDown, PadButton::West),      // X
];

/// Index of an action in [`Action::ALL`].
#[must_use]
pub fn action_index(action: Action) -> usize {
    Action::ALL
        .iter()
        .position(|a| *a == action)
        .unwrap_or_default()
}

impl PadMapping {
    /// The action bound to `button`, if any.
    #[must_use]
    pub fn action_for(&self, button: PadButton) -> Option<Action> {
        self.buttons
            .iter()
            .position(|b| *b == Some(button))
            .map(|i| Action::ALL[i])
    }

    /// The button bound to `action`, if any.
    #[must_use]
    pub fn button_for(&self, action: Action) -> Option<PadButton> {
        self.buttons[action_index(action)]
    }

    /// Raw stick axes → shaped stick: inversion, then the radial deadzone.
    #[must_use]
    pub fn shape_stick(&self, raw_x: f32, raw_y: f32) -> (f32, f32) {
        let x = if self.invert_x { -raw_x } else { raw_x };
        let y = if self.invert_y { -raw_y } else { raw_y };
        self.deadzone.apply(x, y)
    }

    /// A hat reported as an axis → the hat "buttons" it holds down, as
    /// `(negative side, positive side)` pressed states.
    #[must_use]
    pub fn hat_buttons(axis: PadAxis, value: f32) -> Option<[(PadButton, bool); 2]> {
        let neg = value.is_finite() && value <= -HAT_AXIS_THRESHOLD;
        let pos = value.is_finite() && value >= HAT_AXIS_THRESHOLD;
        match axis {
            PadAxis::DPadX => Some([(PadButton::DPadLeft, neg), (PadButton::DPadRight, pos)]),
            PadAxis::DPadY => Some([(PadButton::DPadDown, neg), (PadButton::DPadUp, pos)]),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_binds_every_action_to_a_distinct_button() {
        let m = PadMapping::default();
        for a in Action::ALL {
            let b = m.button_for(a).expect("bound");
            assert_eq!(m.action_for(b), Some(a));
        }
    }

    #[test]
    fn inversion_negates_before_deadzone() {
        let m = PadMapping {
            invert_y: true,
            ..PadMapping::default()
        };
        let (x, y) = m.shape_stick(0.0, 1.0);
        assert_eq!(x, 0.0);
        assert!((y + 1.0).abs() < 1e-6);
    }
}
