//! Gamepad input with gilrs: the first pad (or the first whose name contains the configured
//! text), hot-plug, and translation of gilrs events into device-independent
//! [`InputEvent`]s.
//!
//! Only the pad in use produces events. When it disconnects, a
//! [`InputEvent::PadDisconnected`] is emitted (the operator core then zeroes the stick and
//! drops enable — gilrs keeps stale cached axis values, which are never read here) and the
//! next matching connected pad, if any, is taken.
//!
//! gilrs runs without its default filters (deadzone, jitter, d-pad axis → buttons): the
//! mapping applies the configured radial deadzone once, and turns d-pad axes into hat
//! buttons itself.
//!
//! If gilrs cannot start (no input subsystem, e.g. in a container), the OCU runs without a
//! pad and says why ([`GamepadSource::unavailable_reason`]).

use gilrs::{Axis, Button, EventType, GamepadId, Gilrs, GilrsBuilder};

use crate::input::{InputEvent, PadAxis, PadButton};

/// gilrs button → standard-layout [`PadButton`] (gilrs calls the shoulders `LeftTrigger`
/// / `RightTrigger` and the triggers `…Trigger2`).
#[must_use]
pub fn translate_button(b: Button) -> Option<PadButton> {
    Some(match b {
        Button::South => PadButton::South,
        Button::East => PadButton::East,
        Button::North => PadButton::North,
        Button::West => PadButton::West,
        Button::LeftTrigger => PadButton::LeftShoulder,
        Button::LeftTrigger2 => PadButton::LeftTrigger,
        Button::RightTrigger => PadButton::RightShoulder,
        Button::RightTrigger2 => PadButton::RightTrigger,
        Button::Select => PadButton::Select,
        Button::Start => PadButton::Start,
        Button::Mode => PadButton::Mode,
        Button::LeftThumb => PadButton::LeftThumb,
        Button::RightThumb => PadButton::RightThumb,
        Button::DPadUp => PadButton::DPadUp,
        Button::DPadDown => PadButton::DPadDown,
        Button::DPadLeft => PadButton::DPadLeft,
        Button::DPadRight => PadButton::DPadRight,
        Button::C | Button::Z | Button::Unknown => return None,
    })
}

/// gilrs axis → [`PadAxis`].
#[must_use]
pub fn translate_axis(a: Axis) -> Option<PadAxis> {
    Some(match a {
        Axis::LeftStickX => PadAxis::LeftStickX,
        Axis::LeftStickY => PadAxis::LeftStickY,
        Axis::RightStickX => PadAxis::RightStickX,
        Axis::RightStickY => PadAxis::RightStickY,
        Axis::LeftZ => PadAxis::LeftZ,
        Axis::RightZ => PadAxis::RightZ,
        Axis::DPadX => PadAxis::DPadX,
        Axis::DPadY => PadAxis::DPadY,
        Axis::Unknown => return None,
    })
}

/// A gilrs event of the pad in use → an input event (connection events are handled by
/// [`GamepadSource`]).
#[must_use]
pub fn translate_event(ev: &EventType) -> Option<InputEvent> {
    match *ev {
        EventType::ButtonPressed(b, _) => translate_button(b).map(|button| InputEvent::PadButton {
            button,
            pressed: true,
        }),
        EventType::ButtonReleased(b, _) => {
            translate_button(b).map(|button| InputEvent::PadButton {
                button,
                pressed: false,
            })
        }
        EventType::AxisChanged(a, value, _) => {
            translate_axis(a).map(|axis| InputEvent::PadAxis { axis, value })
        }
        _ => None,
    }
}

/// The gamepad event source.
pub struct GamepadSource {
    gilrs: Option<Gilrs>,
    unavailable: Option<String>,
    name_filter: Option<String>,
    active: Option<GamepadId>,
    active_name: Option<String>,
}

impl std::fmt::Debug for GamepadSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GamepadSource")
            .field("available", &self.gilrs.is_some())
            .field("unavailable", &self.unavailable)
            .field("name_filter", &self.name_filter)
            .field("active_name", &self.active_name)
            .finish()
    }
}

impl GamepadSource {
    /// Start gilrs. Never fails: without gamepad support the source is empty and says why.
    #[must_use]
    pub fn new(name_filter: Option<String>) -> Self {
        // No gilrs default filters: its per-pad radial deadzone would compound with the
        // configured one (`gamepad.deadzone`, applied by the mapping), and its jitter filter
        // hides the small changes that show a stick is alive (the inactivity rule). D-pad
        // axes arrive as `DPadX` / `DPadY` and the mapping turns them into hat buttons.
        match GilrsBuilder::new().with_default_filters(false).build() {
            Ok(g) => Self {
                gilrs: Some(g),
                unavailable: None,
                name_filter,
                active: None,
                active_name: None,
            },
            Err(e) => Self {
                gilrs: None,
                unavailable: Some(e.to_string()),
                name_filter,
                active: None,
                active_name: None,
            },
        }
    }

    /// A source with gamepads disabled (`--no-gamepad`, scripts).
    #[must_use]
    pub fn disabled(reason: &str) -> Self {
        Self {
            gilrs: None,
            unavailable: Some(reason.to_string()),
            name_filter: None,
            active: None,
            active_name: None,
        }
    }

    /// Why there is no gamepad support, if there is none.
    #[must_use]
    pub fn unavailable_reason(&self) -> Option<&str> {
        self.unavailable.as_deref()
    }

    /// The pad in use, by name.
    #[must_use]
    pub fn active_name(&self) -> Option<&str> {
        self.active_name.as_deref()
    }

    fn matches(&self, name: &str) -> bool {
        self.name_filter
            .as_deref()
            .is_none_or(|f| name.to_lowercase().contains(&f.to_lowercase()))
    }

    fn pick(&mut self, out: &mut Vec<InputEvent>) {
        let Some(g) = &self.gilrs else { return };
        if self.active.is_some() {
            return;
        }
        let found = g
            .gamepads()
            .find(|(_, pad)| pad.is_connected() && self.matches(pad.name()))
            .map(|(id, pad)| (id, pad.name().to_string()));
        if let Some((id, name)) = found {
            self.active = Some(id);
            self.active_name = Some(name.clone());
            out.push(InputEvent::PadConnected { name });
        }
    }

    /// Drain pending gilrs events into input events (non-blocking).
    pub fn poll(&mut self) -> Vec<InputEvent> {
        let mut out = Vec::new();
        self.pick(&mut out);
        while let Some(ev) = self.gilrs.as_mut().and_then(Gilrs::next_event) {
            match ev.event {
                EventType::Connected => self.pick(&mut out),
                EventType::Disconnected if Some(ev.id) == self.active => {
                    self.active = None;
                    self.active_name = None;
                    out.push(InputEvent::PadDisconnected);
                    self.pick(&mut out);
                }
                _ if Some(ev.id) == self.active => {
                    if let Some(e) = translate_event(&ev.event) {
                        out.push(e);
                    }
                }
                _ => {}
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shoulders_and_triggers_use_standard_names() {
        assert_eq!(
            translate_button(Button::LeftTrigger),
            Some(PadButton::LeftShoulder)
        );
        assert_eq!(
            translate_button(Button::LeftTrigger2),
            Some(PadButton::LeftTrigger)
        );
        assert_eq!(translate_button(Button::Unknown), None);
        assert_eq!(
            translate_axis(Axis::RightStickY),
            Some(PadAxis::RightStickY)
        );
    }

    #[test]
    fn every_pad_button_is_reachable_from_gilrs() {
        let gilrs_buttons = [
            Button::South,
            Button::East,
            Button::North,
            Button::West,
            Button::LeftTrigger,
            Button::LeftTrigger2,
            Button::RightTrigger,
            Button::RightTrigger2,
            Button::Select,
            Button::Start,
            Button::Mode,
            Button::LeftThumb,
            Button::RightThumb,
            Button::DPadUp,
            Button::DPadDown,
            Button::DPadLeft,
            Button::DPadRight,
        ];
        let mapped: Vec<PadButton> = gilrs_buttons
            .iter()
            .filter_map(|b| translate_button(*b))
            .collect();
        for b in PadButton::ALL {
            assert!(mapped.contains(&b), "{b:?} unreachable");
        }
    }
}
