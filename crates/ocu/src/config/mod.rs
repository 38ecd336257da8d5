//! `config/ocu.toml`: the raw serde structs, and their validation into [`OcuConfig`].
//!
//! Two stages, as ripgrep does with its arguments: TOML → raw structs (every value wrapped
//! in [`toml::Spanned`] so it remembers where it was written) → a checked, typed
//! [`OcuConfig`]. Every error — a TOML syntax error, an unknown key, a wrong type or a value
//! out of range — names the file, the dotted key and the line ([`ConfigError`]).
//! The shipped file is embedded ([`DEFAULT_CONFIG_TOML`]), so the defaults used when the file
//! is missing are exactly the file's.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use config_error::{Ctx, opt_in, opt_pos_at_most};
use toml::Spanned;

use crate::input::{Action, PadAxis, PadButton};
use crate::mapping::{Deadzone, PadMapping, action_index};
use crate::modes::{MODES, mode_name};
use crate::operator::{AlphaSettings, MAX_SECTIONS, ModeSpeeds, OperatorConfig};

/// The shipped `config/ocu.toml`, embedded.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../../config/ocu.toml");

/// The default config path, relative to the working directory.
pub const DEFAULT_CONFIG_PATH: &str = "config/ocu.toml";

pub use config_error::ConfigError;

mod raw;
#[cfg(test)]
mod tests;

use raw::{NameOrIndex, RawConfig, V};

/// Keyboard stick settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyboardConfig {
    /// A stick key's direction is held until no repeat arrived for this long.
    pub hold_timeout: Duration,
    /// Deflection of a held stick key, 0..=1.
    pub deflection: f32,
}

/// The validated OCU configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct OcuConfig {
    /// The RCS's UDP address.
    pub rcs_address: SocketAddr,
    /// Local address to send from.
    pub bind_address: SocketAddr,
    /// Key file; `None` = the link crate's default path.
    pub key_file: Option<PathBuf>,
    /// Heartbeat period of the command stream (`link.command_rate_hz`): with no change, a
    /// command goes out this long after the previous one.
    pub command_period: Duration,
    /// Least time between two change commands (`link.min_command_interval_s`): a change is
    /// sent at once unless the previous change went out less than this long ago.
    pub min_command_interval: Duration,
    /// Hello retry period.
    pub hello_retry: Duration,
    /// Link shown down after this long without telemetry.
    pub telemetry_timeout: Duration,
    /// Sections assumed until Welcome.
    pub sections: u8,
    /// Pad name filter (substring); `None` = first pad.
    pub pad_name: Option<String>,
    /// The pure operator core's configuration.
    pub operator: OperatorConfig,
    /// Keyboard stick settings.
    pub keyboard: KeyboardConfig,
    /// Display refresh period.
    pub display_period: Duration,
    /// Run-log folder.
    pub log_folder: PathBuf,
    /// The TOML text this configuration was parsed from (the run log keeps it, so that
    /// `ocu replay` can rebuild the mapping a session ran with).
    pub source_text: String,
}

impl Default for OcuConfig {
    /// The embedded default file, validated.
    fn default() -> Self {
        match Self::parse(DEFAULT_CONFIG_TOML, Path::new("<built-in config/ocu.toml>")) {
            Ok(c) => c,
            // The embedded file is checked by a unit test; this arm cannot be reached.
            Err(e) => unreachable!("embedded config/ocu.toml is invalid: {e}"),
        }
    }
}

/// Checks of the OCU's own value kinds (addresses, pad axes and buttons).
trait OcuChecks {
    fn addr(&self, key: &str, v: &V<String>, default: &str) -> Result<SocketAddr, ConfigError>;
    fn axis(&self, key: &str, v: &V<NameOrIndex>, default: PadAxis)
    -> Result<PadAxis, ConfigError>;
    fn button(&self, key: &str, s: &Spanned<NameOrIndex>)
    -> Result<Option<PadButton>, ConfigError>;
}

impl OcuChecks for Ctx<'_> {
    fn addr(&self, key: &str, v: &V<String>, default: &str) -> Result<SocketAddr, ConfigError> {
        match v {
            None => default
                .parse()
                .map_err(|_| self.at(key, 0..0, "bad built-in default address")),
            Some(s) => s.get_ref().parse().map_err(|e| {
                self.at(
                    key,
                    s.span(),
                    format!("`{}` is not an IP:port socket address ({e})", s.get_ref()),
                )
            }),
        }
    }

    fn axis(
        &self,
        key: &str,
        v: &V<NameOrIndex>,
        default: PadAxis,
    ) -> Result<PadAxis, ConfigError> {
        let Some(s) = v else { return Ok(default) };
        let names: Vec<&str> = PadAxis::ALL.iter().map(|a| a.name()).collect();
        let found = match s.get_ref() {
            NameOrIndex::Name(n) => PadAxis::from_name(n),
            NameOrIndex::Index(i) => usize::try_from(*i)
                .ok()
                .and_then(|i| PadAxis::ALL.get(i).copied()),
        };
        found.ok_or_else(|| {
            self.at(
                key,
                s.span(),
                format!(
                    "unknown axis {}; expected one of {} or an index 0..={}",
                    show(s.get_ref()),
                    names.join(", "),
                    PadAxis::ALL.len() - 1
                ),
            )
        })
    }

    fn button(
        &self,
        key: &str,
        s: &Spanned<NameOrIndex>,
    ) -> Result<Option<PadButton>, ConfigError> {
        let found = match s.get_ref() {
            NameOrIndex::Name(n) if n.is_empty() => return Ok(None),
            NameOrIndex::Name(n) => PadButton::from_name(n),
            NameOrIndex::Index(i) => usize::try_from(*i)
                .ok()
                .and_then(|i| PadButton::ALL.get(i).copied()),
        };
        match found {
            Some(b) => Ok(Some(b)),
            None => {
                let names: Vec<&str> = PadButton::ALL.iter().map(|b| b.name()).collect();
                Err(self.at(
                    key,
                    s.span(),
                    format!(
                        "unknown button {}; expected one of {}, an index 0..={}, or \"\" (unbound)",
                        show(s.get_ref()),
                        names.join(", "),
                        PadButton::ALL.len() - 1
                    ),
                ))
            }
        }
    }
}

fn show(v: &NameOrIndex) -> String {
    match v {
        NameOrIndex::Name(n) => format!("\"{n}\""),
        NameOrIndex::Index(i) => i.to_string(),
    }
}

/// Validated seconds to a `Duration`; saturating, never panics (the ranges are checked
/// before, this only guards against a range check that lets a huge value through).
fn secs(x: f64) -> Duration {
    Duration::try_from_secs_f64(x).unwrap_or(if x > 0.0 {
        Duration::MAX
    } else {
        Duration::ZERO
    })
}

impl OcuConfig {
    /// Read and validate a config file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = config_error::read(path)?;
        Self::parse(&text, path)
    }

    /// Validate config text; `path` is only used in error messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let ctx = Ctx {
            file: path,
            src: text,
        };
        let raw: RawConfig = ctx.parse()?;
        Self::validate(ctx, &raw)
    }

    fn validate(ctx: Ctx<'_>, raw: &RawConfig) -> Result<Self, ConfigError> {
        let l = &raw.link;
        let rcs_address = ctx.addr("link.rcs_address", &l.rcs_address, "127.0.0.1:47800")?;
        let bind_address = ctx.addr("link.bind_address", &l.bind_address, "0.0.0.0:0")?;
        let key_file = l
            .key_file
            .as_ref()
            .map(|s| s.get_ref().trim().to_string())
            .filter(|s| !s.is_empty())
            .map(PathBuf::from);
        let rate = opt_pos_at_most(
            ctx,
            "link.command_rate_hz",
            l.command_rate_hz.as_ref(),
            50.0,
            1000.0,
        )?;
        if rate < 2.0 {
            let off = l.command_rate_hz.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at(
                "link.command_rate_hz",
                off,
                "must be at least 2 Hz (the RCS holds after 100 ms without a command)",
            ));
        }
        let min_interval = opt_pos_at_most(
            ctx,
            "link.min_command_interval_s",
            l.min_command_interval_s.as_ref(),
            0.001,
            0.5,
        )?;
        if min_interval < 0.0001 {
            let off = l.min_command_interval_s.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at(
                "link.min_command_interval_s",
                off,
                format!("must be at least 0.0001 s (10 000 commands/s), got {min_interval}"),
            ));
        }
        if min_interval > 1.0 / rate {
            let off = l.min_command_interval_s.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at(
                "link.min_command_interval_s",
                off,
                format!(
                    "must not exceed the heartbeat period 1 / link.command_rate_hz = {} s",
                    1.0 / rate
                ),
            ));
        }
        let hello_retry = opt_pos_at_most(
            ctx,
            "link.hello_retry_s",
            l.hello_retry_s.as_ref(),
            0.5,
            60.0,
        )?;
        let telemetry_timeout = opt_pos_at_most(
            ctx,
            "link.telemetry_timeout_s",
            l.telemetry_timeout_s.as_ref(),
            1.0,
            60.0,
        )?;

        let sections = match &raw.arm.sections {
            None => 3,
            Some(s) => {
                let n = *s.get_ref();
                if (1..=i64::from(MAX_SECTIONS)).contains(&n) {
                    n as u8
                } else {
                    return Err(ctx.at(
                        "arm.sections",
                        s.span(),
                        format!("must be 1..={MAX_SECTIONS}, got {n}"),
                    ));
                }
            }
        };

        let g = &raw.gamepad;
        let pad_name = g
            .name
            .as_ref()
            .map(|s| s.get_ref().trim().to_string())
            .filter(|s| !s.is_empty());
        let axis_x = ctx.axis("gamepad.axis_x", &g.axis_x, PadAxis::LeftStickX)?;
        let axis_y = ctx.axis("gamepad.axis_y", &g.axis_y, PadAxis::LeftStickY)?;
        if axis_x == axis_y {
            let off = g.axis_y.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at(
                "gamepad.axis_y",
                off,
                format!("the same axis ({}) cannot be both x and y", axis_x.name()),
            ));
        }
        let dz = opt_in(
            ctx,
            "gamepad.deadzone",
            g.deadzone.as_ref(),
            0.1,
            0.0,
            f64::from(crate::mapping::deadzone::MAX_DEADZONE),
        )?;
        let deadzone = Deadzone::new(dz as f32).unwrap_or_default();
        let inactivity = opt_in(
            ctx,
            "gamepad.inactivity_timeout_s",
            g.inactivity_timeout_s.as_ref(),
            2.0,
            0.0,
            3600.0,
        )?;

        let mut buttons = [None; Action::ALL.len()];
        // (button, action, offset if written in the file)
        let mut seen: Vec<(PadButton, &str, Option<std::ops::Range<usize>>)> = Vec::new();
        for (action, default) in crate::mapping::DEFAULT_BUTTONS {
            let key = format!("buttons.{}", action.name());
            let written = raw.buttons.get(action);
            let button = match written {
                None => Some(default),
                Some(s) => ctx.button(&key, s)?,
            };
            if let Some(b) = button {
                let off = written.as_ref().map(|s| s.span());
                if let Some((_, other, other_off)) = seen.iter().find(|(sb, _, _)| *sb == b) {
                    // Report at the binding written in the file (the later one if both are).
                    let (at_key, at_off, other_desc) = match (off, other_off) {
                        (Some(o), _) => (key.clone(), o, format!("`{other}`")),
                        (None, Some(o)) => (
                            format!("buttons.{other}"),
                            o.clone(),
                            format!("`{}` (its default; rebind it too)", action.name()),
                        ),
                        (None, None) => (key.clone(), 0..0, format!("`{other}`")),
                    };
                    return Err(ctx.at(
                        &at_key,
                        at_off,
                        format!(
                            "button `{}` is also bound to {other_desc}; one button per action",
                            b.name()
                        ),
                    ));
                }
                seen.push((b, action.name(), off));
            }
            buttons[action_index(action)] = button;
        }
        for (axis, key) in [(axis_x, "gamepad.axis_x"), (axis_y, "gamepad.axis_y")] {
            let hat = matches!(axis, PadAxis::DPadX | PadAxis::DPadY);
            if hat
                && seen.iter().any(|(b, _, _)| {
                    PadMapping::hat_buttons(axis, 0.0)
                        .is_some_and(|hb| hb.iter().any(|(x, _)| x == b))
                })
            {
                let off = if key.ends_with('x') {
                    &g.axis_x
                } else {
                    &g.axis_y
                }
                .as_ref()
                .map_or(0..0, |s| s.span());
                return Err(ctx.at(
                    key,
                    off,
                    format!("axis {} is the hat, whose directions are bound to buttons; unbind them first", axis.name()),
                ));
            }
        }

        let a = &raw.alpha;
        let amin = opt_in(ctx, "alpha.min", a.min.as_ref(), 0.0, 0.0, 1000.0)?;
        let amax = opt_in(ctx, "alpha.max", a.max.as_ref(), 5.0, 0.0, 1000.0)?;
        if amax < amin {
            let off = a.max.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at(
                "alpha.max",
                off,
                format!("must be at least alpha.min ({amin}), got {amax}"),
            ));
        }
        let astep = opt_pos_at_most(ctx, "alpha.step", a.step.as_ref(), 0.5, 1000.0)?;
        let ainit = opt_in(
            ctx,
            "alpha.initial",
            a.initial.as_ref(),
            1.0_f64.clamp(amin, amax),
            amin,
            amax,
        )?;
        let range = synergy::AlphaRange::new(amin, amax, astep).map_err(|e| {
            ctx.at(
                "alpha",
                a.min.as_ref().map_or(0..0, |s| s.span()),
                format!("{e}"),
            )
        })?;

        let sweep_right = match &raw.tuned_sweep.side {
            None => false,
            Some(v) => match v.get_ref().as_str() {
                "left" => false,
                "right" => true,
                other => {
                    return Err(ctx.at(
                        "tuned_sweep.side",
                        v.span(),
                        format!("must be \"left\" or \"right\", got \"{other}\""),
                    ));
                }
            },
        };

        let sp = &raw.speeds;
        let step_factor = opt_in(
            ctx,
            "speeds.step_factor",
            sp.step_factor.as_ref(),
            1.25,
            1.0,
            10.0,
        )?;
        if step_factor <= 1.0 {
            let off = sp.step_factor.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at("speeds.step_factor", off, "must be greater than 1"));
        }
        let mut speeds = [ModeSpeeds {
            curvature_rate_per_m_s: 0.0,
            length_rate_m_s: 0.0,
        }; 5];
        let mut caps = speeds;
        for (i, mode) in MODES.iter().enumerate() {
            let r = match i {
                0 => &sp.direct,
                1 => &sp.wrap_and_pull,
                2 => &sp.curling_reach,
                3 => &sp.corralling_sweep,
                _ => &sp.tuned_sweep,
            };
            let k = |f: &str| format!("speeds.{}.{f}", mode_name(*mode));
            let cap_c = opt_in(
                ctx,
                &k("max_curvature_rate_per_m_s"),
                r.max_curvature_rate_per_m_s.as_ref(),
                8.0,
                0.0,
                1000.0,
            )?;
            let cap_l = opt_in(
                ctx,
                &k("max_length_rate_m_s"),
                r.max_length_rate_m_s.as_ref(),
                0.08,
                0.0,
                10.0,
            )?;
            let c = opt_in(
                ctx,
                &k("curvature_rate_per_m_s"),
                r.curvature_rate_per_m_s.as_ref(),
                2.0_f64.min(cap_c),
                0.0,
                cap_c,
            )?;
            let l = opt_in(
                ctx,
                &k("length_rate_m_s"),
                r.length_rate_m_s.as_ref(),
                0.02_f64.min(cap_l),
                0.0,
                cap_l,
            )?;
            speeds[i] = ModeSpeeds {
                curvature_rate_per_m_s: c as f32,
                length_rate_m_s: l as f32,
            };
            caps[i] = ModeSpeeds {
                curvature_rate_per_m_s: cap_c as f32,
                length_rate_m_s: cap_l as f32,
            };
        }

        let kb = &raw.keyboard;
        let hold = opt_pos_at_most(
            ctx,
            "keyboard.hold_timeout_s",
            kb.hold_timeout_s.as_ref(),
            0.6,
            10.0,
        )?;
        let deflection = opt_in(
            ctx,
            "keyboard.deflection",
            kb.deflection.as_ref(),
            1.0,
            0.0,
            1.0,
        )?;
        let refresh = opt_pos_at_most(
            ctx,
            "display.refresh_hz",
            raw.display.refresh_hz.as_ref(),
            20.0,
            240.0,
        )?;
        let log_folder = raw
            .log
            .folder
            .as_ref()
            .map_or_else(|| "logs".to_string(), |s| s.get_ref().clone());
        if log_folder.trim().is_empty() {
            let off = raw.log.folder.as_ref().map_or(0..0, |s| s.span());
            return Err(ctx.at("log.folder", off, "must not be empty"));
        }

        Ok(OcuConfig {
            rcs_address,
            bind_address,
            key_file,
            command_period: secs(1.0 / rate),
            min_command_interval: secs(min_interval),
            hello_retry: secs(hello_retry),
            telemetry_timeout: secs(telemetry_timeout),
            sections,
            pad_name,
            operator: OperatorConfig {
                mapping: PadMapping {
                    axis_x,
                    axis_y,
                    invert_x: g.invert_x.as_ref().is_some_and(|s| *s.get_ref()),
                    invert_y: g.invert_y.as_ref().is_some_and(|s| *s.get_ref()),
                    deadzone,
                    buttons,
                },
                alpha: AlphaSettings {
                    range,
                    initial: ainit as f32,
                },
                speeds,
                speed_caps: caps,
                speed_step_factor: step_factor as f32,
                sweep_right,
                inactivity_timeout: (inactivity > 0.0).then(|| secs(inactivity)),
                rearm_pulse: Duration::from_millis(500),
            },
            keyboard: KeyboardConfig {
                hold_timeout: secs(hold),
                deflection: deflection as f32,
            },
            display_period: secs(1.0 / refresh),
            log_folder: PathBuf::from(log_folder),
            source_text: ctx.src.to_string(),
        })
    }
}
