//! `--script FILE`: a small time-stamped file of stick positions and button presses, for
//! demos, tests and reproducible experiments.
//!
//! # Format
//!
//! One event per line: `<time_s> <command> [arguments]`. `#` starts a comment; blank lines
//! are ignored. Times are seconds, non-negative and non-decreasing, counted from the moment
//! the RCS first welcomes the OCU (so a script's timing does not depend on how long the
//! handshake took). Commands:
//!
//! | command | meaning |
//! |---|---|
//! | `stick X Y` | logical stick position, each in [-1, 1] (right, up = +1); no deadzone |
//! | `enable down` / `enable up` | hold / release the deadman (motion needs it held) |
//! | `press ACTION` / `release ACTION` | press / release an action |
//! | `button ACTION` | press and release an action |
//! | `estop`, `rearm` | short for `button estop`, `button rearm` |
//! | `mode NAME` | select a mode: `direct`, `wrap_and_pull`, `curling_reach`, `corralling_sweep`, `tuned_sweep` |
//! | `alpha A` | set alpha (clamped to the configured range) |
//! | `active LIST`, `tuned LIST`, `wrapping LIST` | set a section set: `all`, `none`, or indices `0,2` (0 = base) |
//! | `direct_section I` | the section direct mode drives |
//! | `sweep_side left` / `sweep_side right` | the side the tuned sweep curves toward (default: `[tuned_sweep] side` of the config, the paper's left) |
//! | `speeds C L` | the maximum speeds of the mode in force at this line: curvature 1/(m·s), length m/s |
//! | `speeds MODE C L` | the maximum speeds of `MODE`, whatever mode is in force |
//! | `pad_axis AXIS V` | a raw gamepad axis (`left_stick_x` … `dpad_y`, see `[gamepad]` in `config/ocu.toml`) at V in [-1, 1], **through the mapping** (axis selection, inversion, deadzone) |
//! | `pad_button BUTTON down` / `pad_button BUTTON up` | a raw gamepad button (`south` … `dpad_right`), through the button mapping |
//! | `end` | the run ends here (default: one second after the last event); with `--duration-s`, the earlier of the two ends the run |
//!
//! **Speeds are per mode**, as on the gamepad: `speeds C L` sets the speeds of the mode in
//! force and does not follow a later mode change. A `speeds C L` line followed by a `mode`
//! change before the stick moves is reported as a warning ([`Script::warnings`]; the OCU
//! prints them at start and `ocu --check` lists them): write `speeds MODE C L` for the
//! mode that will move.
//!
//! Actions: `enable estop rearm mode_next mode_prev section_next section_prev section_toggle
//! tuned_toggle boundary_proximal boundary_distal alpha_up alpha_down speed_up speed_down`.
//!
//! ```text
//! # Fig. 3: wrap-and-pull — reach, wrap, pull.
//! 0.00 mode wrap_and_pull
//! 0.00 enable down
//! 0.50 stick 0 1      # elongate (reach)
//! 2.50 stick 1 0      # wrap the tip
//! 4.50 stick 0 -1     # pull
//! 6.50 stick 0 0
//! 7.00 enable up
//! 7.50 end
//! ```
//!
//! Parsing reports the first error with its 1-based line number ([`ScriptError`]).
//! Scripts are exempt from the inactivity rule (they cannot freeze); the RCS watchdog and the
//! enable gating still apply.

use core::time::Duration;

use crate::input::{Action, InputEvent, PadAxis, PadButton, Setting};
use crate::modes::mode_from_name;
use crate::operator::MAX_SECTIONS;

/// What is wrong with a script line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScriptErrorKind {
    /// The time stamp is not a non-negative number of seconds.
    BadTime,
    /// The time stamp is earlier than the previous line's.
    TimeGoesBackwards,
    /// A line with a time but no command.
    MissingCommand,
    /// The command is not one of the documented ones.
    UnknownCommand,
    /// Too few arguments.
    MissingArgument,
    /// Too many arguments.
    ExtraArgument,
    /// An argument is not a number.
    BadNumber,
    /// A number is outside its documented range.
    OutOfRange,
    /// Not an action name.
    UnknownAction,
    /// Not a mode name.
    UnknownMode,
    /// Not `all`, `none` or a comma-separated list of section indices 0..16.
    BadSectionList,
    /// `enable` needs `down` or `up`.
    BadEnableState,
    /// Not a pad axis or pad button name.
    UnknownPadInput,
    /// An event after `end`.
    AfterEnd,
}

impl core::fmt::Display for ScriptErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::BadTime => "time must be a non-negative number of seconds",
            Self::TimeGoesBackwards => "time is earlier than the previous line's",
            Self::MissingCommand => "missing command after the time",
            Self::UnknownCommand => "unknown command",
            Self::MissingArgument => "missing argument",
            Self::ExtraArgument => "too many arguments",
            Self::BadNumber => "not a number",
            Self::OutOfRange => "number out of range",
            Self::UnknownAction => "unknown action",
            Self::UnknownMode => {
                "unknown mode (direct, wrap_and_pull, curling_reach, corralling_sweep, tuned_sweep)"
            }
            Self::BadSectionList => {
                "expected all, none, or section indices like 0,2 (0 = base, < 16)"
            }
            Self::BadEnableState => "expected `down` or `up`",
            Self::UnknownPadInput => {
                "unknown pad axis or button (the standard-layout names of config/ocu.toml)"
            }
            Self::AfterEnd => "event after `end`",
        })
    }
}

/// A script parse error: line, what, and the offending text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {kind}: `{text}`")]
pub struct ScriptError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub kind: ScriptErrorKind,
    /// The offending token (or the whole line).
    pub text: String,
}

/// A parsed script: events with their times, and the end time.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    /// Events in time order (stable for equal times).
    pub events: Vec<(Duration, InputEvent)>,
    /// When the run ends.
    pub end: Duration,
    /// Lines that are valid but probably not what the author meant (e.g. speeds set for a
    /// mode the script leaves before moving), in words with their line numbers.
    pub warnings: Vec<String>,
}

fn num(tok: &str, line: usize) -> Result<f32, ScriptError> {
    match tok.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ScriptError {
            line,
            kind: ScriptErrorKind::BadNumber,
            text: tok.to_string(),
        }),
    }
}

fn sections(tok: &str, line: usize) -> Result<u32, ScriptError> {
    let bad = || ScriptError {
        line,
        kind: ScriptErrorKind::BadSectionList,
        text: tok.to_string(),
    };
    match tok {
        "all" => Ok(u32::MAX >> (32 - u32::from(MAX_SECTIONS))),
        "none" => Ok(0),
        _ => {
            let mut mask = 0u32;
            for part in tok.split(',') {
                let i: u8 = part.trim().parse().map_err(|_| bad())?;
                if i >= MAX_SECTIONS {
                    return Err(bad());
                }
                mask |= 1 << i;
            }
            Ok(mask)
        }
    }
}

impl Script {
    /// Parse script text.
    pub fn parse(text: &str) -> Result<Self, ScriptError> {
        let mut events = Vec::new();
        let mut last = Duration::ZERO;
        let mut end: Option<Duration> = None;
        let mut warnings = Vec::new();
        // The mode in force as far as the script says (None after mode_next/prev), and a
        // `speeds C L` for it that no stick motion has used yet.
        let mut mode_in_force: Option<link::Mode> = None;
        let mut unused_speeds: Option<(usize, Option<link::Mode>)> = None;
        for (i, raw_line) in text.lines().enumerate() {
            let line = i + 1;
            let content = raw_line.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let mut toks = content.split_whitespace();
            let Some(t_tok) = toks.next() else { continue };
            let t = match t_tok.parse::<f64>() {
                Ok(t) if (0.0..1e9).contains(&t) => Duration::from_secs_f64(t),
                _ => {
                    return Err(ScriptError {
                        line,
                        kind: ScriptErrorKind::BadTime,
                        text: t_tok.to_string(),
                    });
                }
            };
            if t < last {
                return Err(ScriptError {
                    line,
                    kind: ScriptErrorKind::TimeGoesBackwards,
                    text: t_tok.to_string(),
                });
            }
            last = t;
            if end.is_some() {
                return Err(ScriptError {
                    line,
                    kind: ScriptErrorKind::AfterEnd,
                    text: content.to_string(),
                });
            }
            let Some(cmd) = toks.next() else {
                return Err(ScriptError {
                    line,
                    kind: ScriptErrorKind::MissingCommand,
                    text: content.to_string(),
                });
            };
            let args: Vec<&str> = toks.collect();
            let want = |n: usize| -> Result<(), ScriptError> {
                if args.len() < n {
                    Err(ScriptError {
                        line,
                        kind: ScriptErrorKind::MissingArgument,
                        text: content.to_string(),
                    })
                } else if args.len() > n {
                    Err(ScriptError {
                        line,
                        kind: ScriptErrorKind::ExtraArgument,
                        text: args[n].to_string(),
                    })
                } else {
                    Ok(())
                }
            };
            let action = |tok: &str| {
                Action::from_name(tok).ok_or_else(|| ScriptError {
                    line,
                    kind: ScriptErrorKind::UnknownAction,
                    text: tok.to_string(),
                })
            };
            let act = |action, pressed| InputEvent::Action { action, pressed };
            let set = |setting| InputEvent::Set { setting };
            match cmd {
                "stick" => {
                    want(2)?;
                    let x = num(args[0], line)?;
                    let y = num(args[1], line)?;
                    for (v, tok) in [(x, args[0]), (y, args[1])] {
                        if !(-1.0..=1.0).contains(&v) {
                            return Err(ScriptError {
                                line,
                                kind: ScriptErrorKind::OutOfRange,
                                text: tok.to_string(),
                            });
                        }
                    }
                    if x != 0.0 || y != 0.0 {
                        unused_speeds = None;
                    }
                    events.push((t, InputEvent::Stick { x, y }));
                }
                "pad_axis" => {
                    want(2)?;
                    let axis = PadAxis::from_name(args[0]).ok_or_else(|| ScriptError {
                        line,
                        kind: ScriptErrorKind::UnknownPadInput,
                        text: args[0].to_string(),
                    })?;
                    let value = num(args[1], line)?;
                    if !(-1.0..=1.0).contains(&value) {
                        return Err(ScriptError {
                            line,
                            kind: ScriptErrorKind::OutOfRange,
                            text: args[1].to_string(),
                        });
                    }
                    unused_speeds = None;
                    events.push((t, InputEvent::PadAxis { axis, value }));
                }
                "pad_button" => {
                    want(2)?;
                    let button = PadButton::from_name(args[0]).ok_or_else(|| ScriptError {
                        line,
                        kind: ScriptErrorKind::UnknownPadInput,
                        text: args[0].to_string(),
                    })?;
                    let pressed = match args[1] {
                        "down" => true,
                        "up" => false,
                        other => {
                            return Err(ScriptError {
                                line,
                                kind: ScriptErrorKind::BadEnableState,
                                text: other.to_string(),
                            });
                        }
                    };
                    events.push((t, InputEvent::PadButton { button, pressed }));
                }
                "enable" => {
                    want(1)?;
                    let pressed = match args[0] {
                        "down" => true,
                        "up" => false,
                        other => {
                            return Err(ScriptError {
                                line,
                                kind: ScriptErrorKind::BadEnableState,
                                text: other.to_string(),
                            });
                        }
                    };
                    events.push((t, act(Action::Enable, pressed)));
                }
                "press" | "release" => {
                    want(1)?;
                    let a = action(args[0])?;
                    if matches!(a, Action::ModeNext | Action::ModePrev) {
                        mode_in_force = None;
                    }
                    events.push((t, act(a, cmd == "press")));
                }
                "button" => {
                    want(1)?;
                    let a = action(args[0])?;
                    if matches!(a, Action::ModeNext | Action::ModePrev) {
                        mode_in_force = None;
                    }
                    events.push((t, act(a, true)));
                    events.push((t, act(a, false)));
                }
                "estop" | "rearm" => {
                    want(0)?;
                    let a = if cmd == "estop" {
                        Action::EStop
                    } else {
                        Action::Rearm
                    };
                    events.push((t, act(a, true)));
                    events.push((t, act(a, false)));
                }
                "mode" => {
                    want(1)?;
                    let m = mode_from_name(args[0]).ok_or_else(|| ScriptError {
                        line,
                        kind: ScriptErrorKind::UnknownMode,
                        text: args[0].to_string(),
                    })?;
                    if let Some((at, for_mode)) = unused_speeds.take()
                        && for_mode != Some(m)
                    {
                        warnings.push(format!(
                                "line {at}: `speeds` set the speeds of {} only, and line {line} changes the mode before the stick moves: write `speeds {} C L` to set that mode's",
                                for_mode.map_or("the mode then in force", crate::modes::mode_name),
                                crate::modes::mode_name(m),
                            ));
                    }
                    mode_in_force = Some(m);
                    events.push((t, set(Setting::Mode(m))));
                }
                "sweep_side" => {
                    want(1)?;
                    let right = match args[0] {
                        "left" => false,
                        "right" => true,
                        other => {
                            return Err(ScriptError {
                                line,
                                kind: ScriptErrorKind::OutOfRange,
                                text: other.to_string(),
                            });
                        }
                    };
                    events.push((t, set(Setting::SweepRight(right))));
                }
                "alpha" => {
                    want(1)?;
                    let a = num(args[0], line)?;
                    if a < 0.0 {
                        return Err(ScriptError {
                            line,
                            kind: ScriptErrorKind::OutOfRange,
                            text: args[0].to_string(),
                        });
                    }
                    events.push((t, set(Setting::Alpha(a))));
                }
                "active" | "tuned" | "wrapping" => {
                    want(1)?;
                    let m = sections(args[0], line)?;
                    let s = match cmd {
                        "active" => Setting::Active(m),
                        "tuned" => Setting::Tuned(m),
                        _ => Setting::Wrapping(m),
                    };
                    events.push((t, set(s)));
                }
                "direct_section" => {
                    want(1)?;
                    let i: u8 = args[0]
                        .parse()
                        .ok()
                        .filter(|i| *i < MAX_SECTIONS)
                        .ok_or_else(|| ScriptError {
                            line,
                            kind: ScriptErrorKind::OutOfRange,
                            text: args[0].to_string(),
                        })?;
                    events.push((t, set(Setting::DirectSection(i))));
                }
                "speeds" => {
                    let (mode, nums) = match args.len() {
                        3 => {
                            let m = mode_from_name(args[0]).ok_or_else(|| ScriptError {
                                line,
                                kind: ScriptErrorKind::UnknownMode,
                                text: args[0].to_string(),
                            })?;
                            (Some(m), &args[1..])
                        }
                        _ => {
                            want(2)?;
                            (None, &args[..])
                        }
                    };
                    let c = num(nums[0], line)?;
                    let l = num(nums[1], line)?;
                    for (v, tok) in [(c, nums[0]), (l, nums[1])] {
                        if v < 0.0 {
                            return Err(ScriptError {
                                line,
                                kind: ScriptErrorKind::OutOfRange,
                                text: tok.to_string(),
                            });
                        }
                    }
                    if mode.is_none() {
                        unused_speeds = Some((line, mode_in_force));
                    }
                    events.push((
                        t,
                        set(Setting::Speeds {
                            mode,
                            curvature_rate_per_m_s: c,
                            length_rate_m_s: l,
                        }),
                    ));
                }
                "end" => {
                    want(0)?;
                    end = Some(t);
                }
                other => {
                    return Err(ScriptError {
                        line,
                        kind: ScriptErrorKind::UnknownCommand,
                        text: other.to_string(),
                    });
                }
            }
        }
        let end = end.unwrap_or(last + Duration::from_secs(1));
        Ok(Self {
            events,
            end,
            warnings,
        })
    }
}

/// Replays a [`Script`] against elapsed time (pure: the caller passes the time).
#[derive(Debug, Clone)]
pub struct ScriptPlayer {
    script: Script,
    next: usize,
}

impl ScriptPlayer {
    /// A player at the start of `script`.
    #[must_use]
    pub fn new(script: Script) -> Self {
        Self { script, next: 0 }
    }

    /// The next event due at `elapsed` (time since the run started), if any; call until
    /// `None` each tick.
    pub fn next_due(&mut self, elapsed: Duration) -> Option<InputEvent> {
        self.next_due_at(elapsed).map(|(_, e)| e)
    }

    /// As [`Self::next_due`], with the time the event was due at (since the run started).
    pub fn next_due_at(&mut self, elapsed: Duration) -> Option<(Duration, InputEvent)> {
        let (t, ev) = self.script.events.get(self.next)?;
        if *t <= elapsed {
            self.next += 1;
            Some((*t, ev.clone()))
        } else {
            None
        }
    }

    /// When the next event is due (since the run started), or the end if every event is
    /// played: the loop sleeps until then, so an event goes out when it is due.
    #[must_use]
    pub fn next_at(&self) -> Duration {
        self.script
            .events
            .get(self.next)
            .map_or(self.script.end, |(t, _)| *t)
    }

    /// True once every event is played and the end time is reached.
    #[must_use]
    pub fn finished(&self, elapsed: Duration) -> bool {
        self.next >= self.script.events.len() && elapsed >= self.script.end
    }

    /// The script's end time.
    #[must_use]
    pub fn end(&self) -> Duration {
        self.script.end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_example() {
        let s = Script::parse(
            "# demo\n0.00 mode wrap_and_pull\n0.00 enable down\n0.50 stick 0 1\n\n2.5 stick 0 0 # stop\n3.0 button mode_next\n3.5 active 0,2\n4 end\n",
        )
        .unwrap();
        assert_eq!(s.end, Duration::from_secs(4));
        assert_eq!(s.events.len(), 7);
        assert_eq!(
            s.events[2],
            (
                Duration::from_millis(500),
                InputEvent::Stick { x: 0.0, y: 1.0 }
            )
        );
        assert_eq!(
            s.events[6].1,
            InputEvent::Set {
                setting: Setting::Active(0b101)
            }
        );
    }

    #[test]
    fn raw_pad_events_parse() {
        let s = Script::parse("0 pad_button left_shoulder down\n0.5 pad_axis left_stick_x -0.25\n")
            .unwrap();
        assert_eq!(
            s.events[0].1,
            InputEvent::PadButton {
                button: PadButton::LeftShoulder,
                pressed: true
            }
        );
        assert_eq!(
            s.events[1],
            (
                Duration::from_millis(500),
                InputEvent::PadAxis {
                    axis: PadAxis::LeftStickX,
                    value: -0.25
                }
            )
        );
    }

    #[test]
    fn errors_carry_line_numbers() {
        let cases = [
            (
                "0 stick 0 0\n\n1 stik 0 0\n",
                3,
                ScriptErrorKind::UnknownCommand,
            ),
            (
                "1 stick 0 0\n0.5 stick 0 0\n",
                2,
                ScriptErrorKind::TimeGoesBackwards,
            ),
            ("-1 stick 0 0\n", 1, ScriptErrorKind::BadTime),
            ("abc stick 0 0\n", 1, ScriptErrorKind::BadTime),
            ("0 stick 0\n", 1, ScriptErrorKind::MissingArgument),
            ("0 stick 0 0 0\n", 1, ScriptErrorKind::ExtraArgument),
            ("0 stick 0 nan\n", 1, ScriptErrorKind::BadNumber),
            ("# c\n0 stick 1.5 0\n", 2, ScriptErrorKind::OutOfRange),
            ("0 button jump\n", 1, ScriptErrorKind::UnknownAction),
            ("0 mode fly\n", 1, ScriptErrorKind::UnknownMode),
            ("0 active 0,99\n", 1, ScriptErrorKind::BadSectionList),
            ("0 enable maybe\n", 1, ScriptErrorKind::BadEnableState),
            ("0 end\n1 stick 0 0\n", 2, ScriptErrorKind::AfterEnd),
            ("0\n", 1, ScriptErrorKind::MissingCommand),
            (
                "0 pad_axis left_stik_x 0.5\n",
                1,
                ScriptErrorKind::UnknownPadInput,
            ),
            (
                "0 pad_axis left_stick_x 2\n",
                1,
                ScriptErrorKind::OutOfRange,
            ),
            (
                "0 pad_button souht down\n",
                1,
                ScriptErrorKind::UnknownPadInput,
            ),
            (
                "0 pad_button south pressed\n",
                1,
                ScriptErrorKind::BadEnableState,
            ),
        ];
        for (text, line, kind) in cases {
            let e = Script::parse(text).unwrap_err();
            assert_eq!((e.line, e.kind), (line, kind), "{text:?}: {e}");
            assert!(e.to_string().starts_with(&format!("line {line}:")));
        }
    }

    #[test]
    fn player_releases_events_when_due() {
        let s = Script::parse("0 enable down\n1 stick 1 0\n2 stick 0 0\n").unwrap();
        let mut p = ScriptPlayer::new(s);
        assert!(p.next_due(Duration::ZERO).is_some());
        assert!(p.next_due(Duration::from_millis(999)).is_none());
        assert!(p.next_due(Duration::from_millis(2500)).is_some());
        assert!(p.next_due(Duration::from_millis(2500)).is_some());
        assert!(p.next_due(Duration::from_millis(2500)).is_none());
        assert!(!p.finished(Duration::from_millis(2500)));
        assert!(p.finished(Duration::from_secs(3)));
    }

    #[test]
    fn speeds_for_a_mode_the_script_leaves_before_moving_are_warned_about() {
        let s = Script::parse(
            "0 mode tuned_sweep\n0 speeds 3 0.02\n1 mode curling_reach\n2 stick -1 0\n",
        )
        .expect("valid");
        assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
        assert!(s.warnings[0].starts_with("line 2:"), "{:?}", s.warnings);
        assert!(
            s.warnings[0].contains("speeds curling_reach C L"),
            "{:?}",
            s.warnings
        );
        // Used by a stick motion first, or set for a named mode: no warning.
        for ok in [
            "0 mode tuned_sweep\n0 speeds 3 0.02\n1 stick -1 0\n2 mode curling_reach\n",
            "0 mode tuned_sweep\n0 speeds curling_reach 3 0.02\n1 mode curling_reach\n",
            "0 mode curling_reach\n0 speeds 3 0.02\n1 mode curling_reach\n",
        ] {
            assert!(
                Script::parse(ok).expect("valid").warnings.is_empty(),
                "{ok}"
            );
        }
    }

    #[test]
    fn speeds_with_a_mode_and_the_sweep_side_parse() {
        let s =
            Script::parse("0 speeds tuned_sweep 1.5 0.01\n0 sweep_side right\n0 sweep_side left\n")
                .expect("valid");
        let set = |setting| InputEvent::Set { setting };
        assert_eq!(
            s.events,
            vec![
                (
                    Duration::ZERO,
                    set(Setting::Speeds {
                        mode: Some(link::Mode::TunedSweep),
                        curvature_rate_per_m_s: 1.5,
                        length_rate_m_s: 0.01,
                    })
                ),
                (Duration::ZERO, set(Setting::SweepRight(true))),
                (Duration::ZERO, set(Setting::SweepRight(false))),
            ]
        );
        for bad in ["0 sweep_side up\n", "0 speeds flying 1 1\n", "0 speeds 1\n"] {
            assert!(Script::parse(bad).is_err(), "{bad}");
        }
    }
}
