//! The gamepad source of an OCU built without the `gamepad` feature (no gilrs, so no
//! libudev needed): the same API as the gilrs source, never producing an event, and saying
//! why in the header so the operator knows to use the keyboard or a script.

use crate::input::InputEvent;

/// Why there is no pad in a build without the `gamepad` feature.
pub const NOT_BUILT: &str = "gamepad support not built (needs libudev-dev and pkg-config: \
     run `bash scripts/setup`, then build the OCU with its default features)";

/// The gamepad event source: empty in this build.
#[derive(Debug)]
pub struct GamepadSource {
    unavailable: String,
}

impl GamepadSource {
    /// No gilrs in this build: the source is empty and says why.
    #[must_use]
    pub fn new(_name_filter: Option<String>) -> Self {
        Self {
            unavailable: NOT_BUILT.to_string(),
        }
    }

    /// A source with gamepads disabled (`--no-gamepad`, scripts).
    #[must_use]
    pub fn disabled(reason: &str) -> Self {
        Self {
            unavailable: reason.to_string(),
        }
    }

    /// Why there is no gamepad support: always, in this build.
    #[must_use]
    pub fn unavailable_reason(&self) -> Option<&str> {
        Some(&self.unavailable)
    }

    /// The pad in use: never one in this build.
    #[must_use]
    pub fn active_name(&self) -> Option<&str> {
        None
    }

    /// No events in this build.
    pub fn poll(&mut self) -> Vec<InputEvent> {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn says_why_and_polls_nothing() {
        let mut pad = GamepadSource::new(None);
        assert!(pad.unavailable_reason().unwrap().contains("scripts/setup"));
        assert!(pad.poll().is_empty());
        assert_eq!(pad.active_name(), None);
    }
}
