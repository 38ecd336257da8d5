//! The keyboard in the display: the same operator state as the gamepad, from keys.
//!
//! Terminals report presses and auto-repeats, not releases, so a stick key holds its
//! direction until no repeat of it has arrived for `hold_timeout` (config
//! `keyboard.hold_timeout_s`); then that axis returns to zero. Enable cannot be a true
//! deadman on a keyboard: `e` toggles it, and the inactivity rule and the RCS watchdog still
//! apply.
//!
//! | key | action |
//! |---|---|
//! | arrows or `w` `a` `s` `d` | stick up / left / down / right (hold) |
//! | space | centre the stick |
//! | `e` | enable on / off |
//! | `x` | e-stop (latched) |
//! | `r` | re-arm |
//! | `Tab` / `Shift-Tab` | next / previous mode |
//! | `1` … `5` | select mode (direct, wrap and pull, curling reach, corralling sweep, tuned sweep) |
//! | `]` / `[` | section cursor towards tip / base |
//! | `c` | toggle the cursor section in the active set |
//! | `t` | toggle the cursor section in the tuned set |
//! | `<` / `>` (or `,` / `.`) | wrapping boundary towards base / tip |
//! | `+` / `-` (or PageUp / PageDown) | alpha up / down |
//! | `f` / `v` | current mode's maximum speeds up / down |
//! | `h` or `?` | show / hide this help |
//! | `q`, `Ctrl-C` | quit (sends zero, then stops) |

use core::time::Duration;

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use crate::input::{Action, InputEvent, Setting};
use crate::modes::MODES;
use crate::time::MonoTime;

/// What a key means to the application beyond input events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyOutcome {
    /// Nothing else.
    None,
    /// Quit the OCU.
    Quit,
    /// Show / hide the key help.
    ToggleHelp,
}

/// The keyboard source (pure: time is passed in).
#[derive(Debug, Clone)]
pub struct KeyboardSource {
    hold_timeout: Duration,
    deflection: f32,
    x: f32,
    y: f32,
    x_until: Option<MonoTime>,
    y_until: Option<MonoTime>,
}

/// The key help as (keys, action) rows, for the display.
pub const KEY_HELP: [(&str, &str); 15] = [
    ("arrows / wasd", "stick (hold)"),
    ("space", "centre stick"),
    ("e", "enable on/off"),
    ("x", "E-STOP"),
    ("r", "re-arm"),
    ("Tab / S-Tab", "mode next/prev"),
    ("1-5", "select mode"),
    ("] / [", "cursor tip/base"),
    ("c", "toggle active"),
    ("t", "toggle tuned"),
    ("< / >", "wrap boundary"),
    ("+ / -", "alpha up/down"),
    ("f / v", "speeds up/down"),
    ("h / ?", "help"),
    ("q", "quit"),
];

impl KeyboardSource {
    /// A keyboard source with the configured hold timeout and deflection.
    #[must_use]
    pub fn new(hold_timeout: Duration, deflection: f32) -> Self {
        Self {
            hold_timeout,
            deflection: if deflection.is_finite() {
                deflection.clamp(0.0, 1.0)
            } else {
                0.0
            },
            x: 0.0,
            y: 0.0,
            x_until: None,
            y_until: None,
        }
    }

    fn stick(&self) -> InputEvent {
        InputEvent::Stick {
            x: self.x,
            y: self.y,
        }
    }

    /// A key event at `now`; `enable_held` is the operator state's current enable (so `e`
    /// toggles from the real state, e.g. after the inactivity rule dropped it).
    pub fn on_key(
        &mut self,
        key: KeyEvent,
        now: MonoTime,
        enable_held: bool,
        out: &mut Vec<InputEvent>,
    ) -> KeyOutcome {
        if key.kind == KeyEventKind::Release {
            return KeyOutcome::None;
        }
        let press = |a: Action, out: &mut Vec<InputEvent>| {
            out.push(InputEvent::Action {
                action: a,
                pressed: true,
            });
            out.push(InputEvent::Action {
                action: a,
                pressed: false,
            });
        };
        let until = Some(now.saturating_add(self.hold_timeout));
        let d = self.deflection;
        if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
            return KeyOutcome::Quit;
        }
        match key.code {
            KeyCode::Up | KeyCode::Char('w') => {
                self.y = d;
                self.y_until = until;
                out.push(self.stick());
            }
            KeyCode::Down | KeyCode::Char('s') => {
                self.y = -d;
                self.y_until = until;
                out.push(self.stick());
            }
            KeyCode::Left | KeyCode::Char('a') => {
                self.x = -d;
                self.x_until = until;
                out.push(self.stick());
            }
            KeyCode::Right | KeyCode::Char('d') => {
                self.x = d;
                self.x_until = until;
                out.push(self.stick());
            }
            KeyCode::Char(' ') => {
                self.x = 0.0;
                self.y = 0.0;
                self.x_until = None;
                self.y_until = None;
                out.push(self.stick());
            }
            KeyCode::Char('e') => out.push(InputEvent::Action {
                action: Action::Enable,
                pressed: !enable_held,
            }),
            KeyCode::Char('x') => press(Action::EStop, out),
            KeyCode::Char('r') => press(Action::Rearm, out),
            KeyCode::Tab => press(Action::ModeNext, out),
            KeyCode::BackTab => press(Action::ModePrev, out),
            KeyCode::Char(c @ '1'..='5') => {
                let i = (c as usize) - ('1' as usize);
                out.push(InputEvent::Set {
                    setting: Setting::Mode(MODES[i]),
                });
            }
            KeyCode::Char(']') => press(Action::SectionNext, out),
            KeyCode::Char('[') => press(Action::SectionPrev, out),
            KeyCode::Char('c') => press(Action::SectionToggle, out),
            KeyCode::Char('t') => press(Action::TunedToggle, out),
            KeyCode::Char('<' | ',') => press(Action::BoundaryProximal, out),
            KeyCode::Char('>' | '.') => press(Action::BoundaryDistal, out),
            KeyCode::Char('+' | '=') | KeyCode::PageUp => press(Action::AlphaUp, out),
            KeyCode::Char('-' | '_') | KeyCode::PageDown => press(Action::AlphaDown, out),
            KeyCode::Char('f') => press(Action::SpeedUp, out),
            KeyCode::Char('v') => press(Action::SpeedDown, out),
            KeyCode::Char('h' | '?') => return KeyOutcome::ToggleHelp,
            KeyCode::Char('q') => return KeyOutcome::Quit,
            _ => {}
        }
        KeyOutcome::None
    }

    /// Time passing: a stick axis whose key has not repeated within the hold timeout
    /// returns to zero.
    pub fn tick(&mut self, now: MonoTime, out: &mut Vec<InputEvent>) {
        let mut changed = false;
        if self.x_until.is_some_and(|t| now >= t) {
            self.x = 0.0;
            self.x_until = None;
            changed = true;
        }
        if self.y_until.is_some_and(|t| now >= t) {
            self.y = 0.0;
            self.y_until = None;
            changed = true;
        }
        if changed {
            out.push(self.stick());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(c: KeyCode) -> KeyEvent {
        KeyEvent::new(c, KeyModifiers::NONE)
    }

    #[test]
    fn held_arrow_releases_after_timeout() {
        let mut k = KeyboardSource::new(Duration::from_millis(600), 1.0);
        let mut out = Vec::new();
        k.on_key(key(KeyCode::Up), MonoTime::from_micros(0), false, &mut out);
        assert_eq!(out.pop(), Some(InputEvent::Stick { x: 0.0, y: 1.0 }));
        k.on_key(
            key(KeyCode::Up),
            MonoTime::from_micros(500_000),
            false,
            &mut out,
        );
        out.clear();
        k.tick(MonoTime::from_micros(1_000_000), &mut out);
        assert!(out.is_empty(), "repeat extended the hold");
        k.tick(MonoTime::from_micros(1_100_000), &mut out);
        assert_eq!(out.pop(), Some(InputEvent::Stick { x: 0.0, y: 0.0 }));
    }

    #[test]
    fn enable_toggles_from_the_real_state_and_quit() {
        let mut k = KeyboardSource::new(Duration::from_millis(600), 1.0);
        let mut out = Vec::new();
        k.on_key(key(KeyCode::Char('e')), MonoTime::ZERO, false, &mut out);
        assert_eq!(
            out.pop(),
            Some(InputEvent::Action {
                action: Action::Enable,
                pressed: true
            })
        );
        k.on_key(key(KeyCode::Char('e')), MonoTime::ZERO, true, &mut out);
        assert_eq!(
            out.pop(),
            Some(InputEvent::Action {
                action: Action::Enable,
                pressed: false
            })
        );
        assert_eq!(
            k.on_key(key(KeyCode::Char('q')), MonoTime::ZERO, true, &mut out),
            KeyOutcome::Quit
        );
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(
            k.on_key(ctrl_c, MonoTime::ZERO, true, &mut out),
            KeyOutcome::Quit
        );
        k.on_key(key(KeyCode::Char('3')), MonoTime::ZERO, true, &mut out);
        assert_eq!(
            out.pop(),
            Some(InputEvent::Set {
                setting: Setting::Mode(link::Mode::CurlingReach)
            })
        );
    }
}
