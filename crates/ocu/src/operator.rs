//! The operator state and the pure function that advances it.
//!
//! [`OperatorState::apply`] takes one [`InputEvent`], the configuration and the time, and
//! returns the next state; [`OperatorState::tick`] applies the passage of time alone (the
//! inactivity rule and the re-arm pulse). [`OperatorState::intent`] turns a state into
//! the fields of the next link command. Nothing here reads a clock or a device, so the whole
//! mapping is tested from event sequences (see `tests/mapping_props.rs`).
//!
//! Safety rules, all enforced in [`OperatorState::intent`]:
//! - **Enable gating**: unless the deadman is held (and no e-stop is latched), the command
//!   carries a zero stick and `enable = false`.
//! - **Disconnect**: the stick goes to zero, the cached raw axes are forgotten (gilrs keeps
//!   stale values after a disconnect) and enable drops; the operator must press enable again.
//! - **Inactivity**: if no input event has arrived for `inactivity_timeout` while the stick is
//!   off-centre (a frozen or out-of-range wireless pad), the stick goes to zero and enable
//!   drops.
//! - **E-stop** is latched here until re-arm; re-arm sends the `rearm` flag for a short pulse
//!   and drops enable (the RCS re-arms only with enable released), so motion resumes only
//!   after a fresh enable press.

use core::time::Duration;

use link::Mode;
use serde::Serialize;

use crate::input::{Action, InputEvent, PadAxis, PadButton, Setting};
use crate::mapping::PadMapping;
pub use crate::modes::{MODES, mode_from_name, mode_index, mode_name, mode_title};
use crate::time::MonoTime;

/// Largest number of arm sections (bitmask width used on the wire).
pub const MAX_SECTIONS: u8 = 16;

/// Maximum speeds of one mode (the paper's text boxes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeSpeeds {
    /// Maximum curvature rate at full deflection, 1/(m·s).
    pub curvature_rate_per_m_s: f32,
    /// Maximum length rate at full deflection, m/s.
    pub length_rate_m_s: f32,
}

impl ModeSpeeds {
    fn clamp_to(self, cap: ModeSpeeds) -> ModeSpeeds {
        let c = |v: f32, hi: f32| if v.is_finite() { v.clamp(0.0, hi) } else { 0.0 };
        ModeSpeeds {
            curvature_rate_per_m_s: c(self.curvature_rate_per_m_s, cap.curvature_rate_per_m_s),
            length_rate_m_s: c(self.length_rate_m_s, cap.length_rate_m_s),
        }
    }

    fn scaled(self, k: f32) -> ModeSpeeds {
        ModeSpeeds {
            curvature_rate_per_m_s: self.curvature_rate_per_m_s * k,
            length_rate_m_s: self.length_rate_m_s * k,
        }
    }
}

/// Alpha range and hat step (min ≤ initial ≤ max, step > 0; validated by the config).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaSettings {
    /// The range and step used by alpha up/down.
    pub range: synergy::AlphaRange,
    /// Alpha at start-up.
    pub initial: f32,
}

/// Everything the pure operator core needs from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorConfig {
    /// Pad axes, inversion, deadzone, buttons.
    pub mapping: PadMapping,
    /// Alpha range, step and initial value.
    pub alpha: AlphaSettings,
    /// Start-up maximum speeds per mode, indexed like [`MODES`].
    pub speeds: [ModeSpeeds; 5],
    /// Caps on the maximum speeds per mode (speed up never exceeds them).
    pub speed_caps: [ModeSpeeds; 5],
    /// Factor applied by speed up / speed down (> 1).
    pub speed_step_factor: f32,
    /// The tuned sweep curves right at start-up (the paper's default is left).
    pub sweep_right: bool,
    /// No input for this long with the stick off-centre → zero and drop enable.
    /// `None` disables the rule (used for scripts, which cannot freeze).
    pub inactivity_timeout: Option<Duration>,
    /// How long the `rearm` flag is sent after a re-arm press.
    pub rearm_pulse: Duration,
}

impl Default for OperatorConfig {
    /// The values of `config/ocu.toml` as shipped.
    fn default() -> Self {
        let s = |c: f32, l: f32| ModeSpeeds {
            curvature_rate_per_m_s: c,
            length_rate_m_s: l,
        };
        Self {
            mapping: PadMapping::default(),
            alpha: AlphaSettings {
                range: synergy::AlphaRange::default(),
                initial: 1.0,
            },
            speeds: [
                s(2.0, 0.02),
                s(2.0, 0.02),
                s(2.0, 0.02),
                s(2.0, 0.02),
                s(2.0, 0.02),
            ],
            speed_caps: [
                s(8.0, 0.08),
                s(8.0, 0.08),
                s(8.0, 0.08),
                s(8.0, 0.08),
                s(8.0, 0.08),
            ],
            speed_step_factor: 1.25,
            sweep_right: false,
            inactivity_timeout: Some(Duration::from_secs(2)),
            rearm_pulse: Duration::from_millis(500),
        }
    }
}

/// Why the stick is being held at zero (shown to the operator).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Gate {
    /// Motion allowed: enable held, nothing latched.
    Open,
    /// Enable (deadman) not held.
    EnableReleased,
    /// E-stop pressed; press re-arm.
    EStopLatched,
    /// Zeroed after the inactivity timeout; release and press enable again.
    Inactive,
    /// Zeroed after the pad disconnected; press enable again.
    PadLost,
}

/// The whole operator state (Copy: the core is a value-to-value function).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OperatorState {
    /// Number of arm sections (from the RCS's Welcome, else the config).
    pub section_count: u8,
    /// Selected synergy mode.
    #[serde(serialize_with = "ser_mode")]
    pub mode: Mode,
    /// Raw pad axes as last reported, indexed like [`PadAxis::ALL`].
    pub raw_axes: [f32; 8],
    /// Shaped stick x (after axis selection, inversion, deadzone), right = +1.
    pub stick_x: f32,
    /// Shaped stick y, up = +1.
    pub stick_y: f32,
    /// Deadman held.
    pub enable_held: bool,
    /// E-stop latched (until re-arm).
    pub estop_latched: bool,
    /// `rearm` flag sent until this time.
    pub rearm_until: Option<MonoTime>,
    /// The stick was zeroed by the inactivity rule (cleared on the next enable press).
    pub inactive_tripped: bool,
    /// Enable dropped because the pad went away (cleared on the next enable press).
    pub pad_lost: bool,
    /// A gamepad is connected.
    pub pad_connected: bool,
    /// Active sections (bit 0 = base).
    pub active: u32,
    /// Alpha-tuned sections.
    pub tuned: u32,
    /// Wrapping sections (pulling = active and not wrapping).
    pub wrapping: u32,
    /// The section cursor; direct mode drives this section.
    pub cursor: u8,
    /// Tuned-sweep alpha.
    pub alpha: f32,
    /// Current maximum speeds per mode, indexed like [`MODES`].
    pub speeds: [ModeSpeeds; 5],
    /// The tuned sweep curves right (else left, the paper's default).
    pub sweep_right: bool,
    /// Time of the last input event.
    pub last_input_at: MonoTime,
}

fn ser_mode<S: serde::Serializer>(mode: &Mode, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(mode_name(*mode))
}

/// The operator's part of the next link command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CommandIntent {
    /// Selected mode.
    #[serde(serialize_with = "ser_mode")]
    pub mode: Mode,
    /// Stick x, zero unless motion is allowed.
    pub stick_x: f32,
    /// Stick y, zero unless motion is allowed.
    pub stick_y: f32,
    /// Active sections.
    pub active_sections: u32,
    /// Alpha-tuned sections.
    pub tuned_sections: u32,
    /// Wrapping sections.
    pub wrapping_sections: u32,
    /// The section direct mode drives.
    pub direct_section: u8,
    /// Tuned-sweep alpha.
    pub alpha: f32,
    /// Maximum curvature rate of the selected mode, 1/(m·s).
    pub max_curvature_rate_per_m_s: f32,
    /// Maximum length rate of the selected mode, m/s.
    pub max_length_rate_m_s: f32,
    /// Deadman held and nothing latched.
    pub enable: bool,
    /// E-stop latched.
    pub estop: bool,
    /// Re-arm requested.
    pub rearm: bool,
    /// The tuned sweep curves right (else left).
    pub sweep_right: bool,
}

/// Mask of the first `n` sections.
#[must_use]
pub fn all_sections(n: u8) -> u32 {
    let n = u32::from(n.min(MAX_SECTIONS));
    if n >= 32 { u32::MAX } else { (1u32 << n) - 1 }
}

fn clean_unit(v: f32) -> f32 {
    if v.is_finite() {
        v.clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

impl OperatorState {
    /// The start-up state for an arm of `section_count` sections: Direct mode is avoided
    /// (wrap-and-pull, as in the paper's Fig. 3), all sections active, the tip tuned and
    /// wrapping, enable released.
    #[must_use]
    pub fn new(cfg: &OperatorConfig, section_count: u8, now: MonoTime) -> Self {
        let n = section_count.clamp(1, MAX_SECTIONS);
        let tip = 1u32 << (n - 1);
        Self {
            section_count: n,
            mode: Mode::WrapAndPull,
            raw_axes: [0.0; 8],
            stick_x: 0.0,
            stick_y: 0.0,
            enable_held: false,
            estop_latched: false,
            rearm_until: None,
            inactive_tripped: false,
            pad_lost: false,
            pad_connected: false,
            active: all_sections(n),
            tuned: tip,
            wrapping: tip,
            cursor: n - 1,
            alpha: cfg.alpha.range.clamp(f64::from(cfg.alpha.initial)) as f32,
            speeds: cfg.speeds,
            sweep_right: cfg.sweep_right,
            last_input_at: now,
        }
    }

    /// The same state for an arm of `n` sections (after the RCS's Welcome). If `n` differs,
    /// the section sets go back to their defaults for `n`; everything else is kept.
    #[must_use]
    pub fn with_section_count(self, cfg: &OperatorConfig, n: u8) -> Self {
        let n = n.clamp(1, MAX_SECTIONS);
        if n == self.section_count {
            return self;
        }
        let fresh = Self::new(cfg, n, self.last_input_at);
        Self {
            section_count: n,
            active: fresh.active,
            tuned: fresh.tuned,
            wrapping: fresh.wrapping,
            cursor: fresh.cursor,
            ..self
        }
    }

    /// Why the stick is (or is not) held at zero.
    #[must_use]
    pub fn gate(&self) -> Gate {
        if self.estop_latched {
            Gate::EStopLatched
        } else if self.inactive_tripped {
            Gate::Inactive
        } else if self.pad_lost {
            Gate::PadLost
        } else if !self.enable_held {
            Gate::EnableReleased
        } else {
            Gate::Open
        }
    }

    /// The maximum speeds of the selected mode.
    #[must_use]
    pub fn mode_speeds(&self) -> ModeSpeeds {
        self.speeds[mode_index(self.mode)]
    }

    /// The next state after one input event at time `now`.
    #[must_use]
    pub fn apply(&self, cfg: &OperatorConfig, event: &InputEvent, now: MonoTime) -> Self {
        let mut s = *self;
        s.last_input_at = now;
        match event {
            InputEvent::PadConnected { .. } => {
                s.pad_connected = true;
                s.raw_axes = [0.0; 8];
            }
            InputEvent::PadDisconnected => {
                s.pad_connected = false;
                // Never trust cached axis values after a disconnect.
                s.raw_axes = [0.0; 8];
                s.stick_x = 0.0;
                s.stick_y = 0.0;
                if s.enable_held {
                    s.pad_lost = true;
                }
                s.enable_held = false;
            }
            InputEvent::PadAxis { axis, value } => {
                let v = clean_unit(*value);
                let idx = PadAxis::ALL
                    .iter()
                    .position(|a| a == axis)
                    .unwrap_or_default();
                let old = s.raw_axes[idx];
                s.raw_axes[idx] = v;
                let m = &cfg.mapping;
                if *axis == m.axis_x || *axis == m.axis_y {
                    let rx = s.raw_axes[PadAxis::ALL
                        .iter()
                        .position(|a| *a == m.axis_x)
                        .unwrap_or_default()];
                    let ry = s.raw_axes[PadAxis::ALL
                        .iter()
                        .position(|a| *a == m.axis_y)
                        .unwrap_or_default()];
                    (s.stick_x, s.stick_y) = m.shape_stick(rx, ry);
                } else if let (Some(before), Some(after)) = (
                    PadMapping::hat_buttons(*axis, old),
                    PadMapping::hat_buttons(*axis, v),
                ) {
                    for (b, a) in before.iter().zip(after.iter()) {
                        if b.1 != a.1 {
                            s = s.pad_button(cfg, a.0, a.1, now);
                        }
                    }
                }
            }
            InputEvent::PadButton { button, pressed } => {
                s = s.pad_button(cfg, *button, *pressed, now);
            }
            InputEvent::Stick { x, y } => {
                s.stick_x = clean_unit(*x);
                s.stick_y = clean_unit(*y);
            }
            InputEvent::Action { action, pressed } => {
                s = s.action(cfg, *action, *pressed, now);
            }
            InputEvent::Set { setting } => s = s.set(cfg, *setting),
        }
        s
    }

    fn pad_button(
        self,
        cfg: &OperatorConfig,
        button: PadButton,
        pressed: bool,
        now: MonoTime,
    ) -> Self {
        match cfg.mapping.action_for(button) {
            Some(action) => self.action(cfg, action, pressed, now),
            None => self,
        }
    }

    fn action(self, cfg: &OperatorConfig, action: Action, pressed: bool, now: MonoTime) -> Self {
        let mut s = self;
        let n = s.section_count;
        let all = all_sections(n);
        if action == Action::Enable {
            if pressed {
                s.enable_held = true;
                s.inactive_tripped = false;
                s.pad_lost = false;
            } else {
                s.enable_held = false;
            }
            return s;
        }
        if !pressed {
            return s; // every other action fires on press
        }
        match action {
            Action::Enable => {}
            Action::EStop => {
                s.estop_latched = true;
                s.enable_held = false;
                s.rearm_until = None;
            }
            Action::Rearm => {
                // The RCS re-arms only with enable released (and, once armed, waits for a
                // fresh press), so re-arm drops enable here: the operator presses it again.
                s.estop_latched = false;
                s.enable_held = false;
                s.rearm_until = Some(now.saturating_add(cfg.rearm_pulse));
            }
            Action::ModeNext => s.mode = MODES[(mode_index(s.mode) + 1) % MODES.len()],
            Action::ModePrev => {
                s.mode = MODES[(mode_index(s.mode) + MODES.len() - 1) % MODES.len()];
            }
            Action::SectionNext => s.cursor = (s.cursor + 1).min(n - 1),
            Action::SectionPrev => s.cursor = s.cursor.saturating_sub(1),
            Action::SectionToggle => s.active = (s.active ^ (1 << s.cursor)) & all,
            Action::TunedToggle => s.tuned = (s.tuned ^ (1 << s.cursor)) & all,
            Action::BoundaryProximal | Action::BoundaryDistal => {
                // Boundary b: sections b..n wrap (distal), 0..b pull (proximal).
                let b = if s.wrapping & all == 0 {
                    n
                } else {
                    (s.wrapping & all).trailing_zeros() as u8
                };
                let b = if action == Action::BoundaryProximal {
                    b.saturating_sub(1)
                } else {
                    (b + 1).min(n)
                };
                s.wrapping = all & !all_sections(b);
            }
            Action::AlphaUp => s.alpha = cfg.alpha.range.step_up(f64::from(s.alpha)) as f32,
            Action::AlphaDown => s.alpha = cfg.alpha.range.step_down(f64::from(s.alpha)) as f32,
            Action::SpeedUp | Action::SpeedDown => {
                let i = mode_index(s.mode);
                let k = if action == Action::SpeedUp {
                    cfg.speed_step_factor
                } else {
                    1.0 / cfg.speed_step_factor
                };
                s.speeds[i] = s.speeds[i].scaled(k).clamp_to(cfg.speed_caps[i]);
            }
        }
        s
    }

    fn set(self, cfg: &OperatorConfig, setting: Setting) -> Self {
        let mut s = self;
        let all = all_sections(s.section_count);
        match setting {
            Setting::Mode(m) => s.mode = m,
            Setting::Alpha(a) => {
                if a.is_finite() {
                    s.alpha = cfg.alpha.range.clamp(f64::from(a)) as f32;
                }
            }
            Setting::Active(m) => s.active = m & all,
            Setting::Tuned(m) => s.tuned = m & all,
            Setting::Wrapping(m) => s.wrapping = m & all,
            Setting::DirectSection(i) => s.cursor = i.min(s.section_count - 1),
            Setting::SweepRight(right) => s.sweep_right = right,
            Setting::Speeds {
                mode,
                curvature_rate_per_m_s,
                length_rate_m_s,
            } => {
                let i = mode_index(mode.unwrap_or(s.mode));
                s.speeds[i] = ModeSpeeds {
                    curvature_rate_per_m_s,
                    length_rate_m_s,
                }
                .clamp_to(cfg.speed_caps[i]);
            }
        }
        s
    }

    /// The next state after time alone has passed (no event): the inactivity rule and the
    /// end of the re-arm pulse.
    #[must_use]
    pub fn tick(&self, cfg: &OperatorConfig, now: MonoTime) -> Self {
        let mut s = *self;
        if let Some(until) = s.rearm_until
            && now >= until
        {
            s.rearm_until = None;
        }
        if let Some(timeout) = cfg.inactivity_timeout {
            let off_centre = s.stick_x != 0.0 || s.stick_y != 0.0;
            if off_centre && now.saturating_since(s.last_input_at) >= timeout {
                s.stick_x = 0.0;
                s.stick_y = 0.0;
                s.raw_axes = [0.0; 8];
                if s.enable_held {
                    s.inactive_tripped = true;
                }
                s.enable_held = false;
            }
        }
        s
    }

    /// The operator's part of the next command at time `now`.
    #[must_use]
    pub fn intent(&self, now: MonoTime) -> CommandIntent {
        let open = self.gate() == Gate::Open;
        let speeds = self.mode_speeds();
        let all = all_sections(self.section_count);
        CommandIntent {
            mode: self.mode,
            stick_x: if open { clean_unit(self.stick_x) } else { 0.0 },
            stick_y: if open { clean_unit(self.stick_y) } else { 0.0 },
            active_sections: self.active & all,
            tuned_sections: self.tuned & all,
            wrapping_sections: self.wrapping & all,
            direct_section: self.cursor,
            alpha: self.alpha,
            max_curvature_rate_per_m_s: speeds.curvature_rate_per_m_s,
            max_length_rate_m_s: speeds.length_rate_m_s,
            enable: open,
            estop: self.estop_latched,
            rearm: self.rearm_until.is_some_and(|t| now < t),
            sweep_right: self.sweep_right,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ms: u64) -> MonoTime {
        MonoTime::from_micros(ms * 1000)
    }

    fn press(a: Action) -> InputEvent {
        InputEvent::Action {
            action: a,
            pressed: true,
        }
    }

    #[test]
    fn boundary_moves_and_stays_in_range() {
        let cfg = OperatorConfig::default();
        let mut s = OperatorState::new(&cfg, 3, t(0));
        assert_eq!(s.wrapping, 0b100);
        s = s.apply(&cfg, &press(Action::BoundaryProximal), t(1));
        assert_eq!(s.wrapping, 0b110);
        s = s.apply(&cfg, &press(Action::BoundaryProximal), t(2));
        s = s.apply(&cfg, &press(Action::BoundaryProximal), t(3));
        assert_eq!(s.wrapping, 0b111);
        for i in 0..5 {
            s = s.apply(&cfg, &press(Action::BoundaryDistal), t(4 + i));
        }
        assert_eq!(s.wrapping, 0);
    }

    #[test]
    fn mode_cycles_both_ways() {
        let cfg = OperatorConfig::default();
        let mut s = OperatorState::new(&cfg, 3, t(0));
        for _ in 0..5 {
            s = s.apply(&cfg, &press(Action::ModeNext), t(1));
        }
        assert_eq!(s.mode, Mode::WrapAndPull);
        s = s.apply(&cfg, &press(Action::ModePrev), t(2));
        assert_eq!(s.mode, Mode::Direct);
        s = s.apply(&cfg, &press(Action::ModePrev), t(3));
        assert_eq!(s.mode, Mode::TunedSweep);
    }

    #[test]
    fn estop_latches_until_rearm_and_rearm_pulses() {
        let cfg = OperatorConfig::default();
        let mut s = OperatorState::new(&cfg, 3, t(0));
        s = s.apply(&cfg, &press(Action::Enable), t(1));
        s = s.apply(&cfg, &InputEvent::Stick { x: 1.0, y: 0.0 }, t(2));
        assert!(s.intent(t(2)).enable);
        s = s.apply(&cfg, &press(Action::EStop), t(3));
        let i = s.intent(t(3));
        assert!(i.estop && !i.enable && i.stick_x == 0.0);
        s = s.apply(&cfg, &press(Action::Enable), t(4));
        assert!(
            !s.intent(t(4)).enable,
            "e-stop stays latched while enable is pressed"
        );
        s = s.apply(&cfg, &press(Action::Rearm), t(5));
        assert!(s.intent(t(5)).rearm);
        assert!(
            !s.intent(t(5)).enable,
            "re-arm goes out with enable released"
        );
        assert!(!s.intent(t(5)).estop);
        let s2 = s.tick(&cfg, t(5 + 600));
        assert!(!s2.intent(t(5 + 600)).rearm);
    }

    #[test]
    fn rearm_with_enable_held_drops_enable_until_pressed_again() {
        let cfg = OperatorConfig::default();
        let release = |a: Action| InputEvent::Action {
            action: a,
            pressed: false,
        };
        let mut s = OperatorState::new(&cfg, 3, t(0));
        s = s.apply(&cfg, &press(Action::Enable), t(1));
        s = s.apply(&cfg, &InputEvent::Stick { x: 0.5, y: 0.0 }, t(1));
        s = s.apply(&cfg, &press(Action::Rearm), t(2));
        let i = s.intent(t(2));
        assert!(i.rearm && !i.enable && i.stick_x == 0.0, "{i:?}");
        // Still physically held: nothing moves until a release and a fresh press.
        s = s.apply(&cfg, &release(Action::Rearm), t(3));
        assert!(!s.intent(t(3)).enable);
        s = s.apply(&cfg, &release(Action::Enable), t(4));
        s = s.apply(&cfg, &press(Action::Enable), t(5));
        assert!(s.intent(t(5)).enable);
        assert_eq!(s.intent(t(5)).stick_x, 0.5);
    }

    #[test]
    fn speed_steps_are_capped() {
        let cfg = OperatorConfig::default();
        let mut s = OperatorState::new(&cfg, 3, t(0));
        for _ in 0..50 {
            s = s.apply(&cfg, &press(Action::SpeedUp), t(1));
        }
        assert_eq!(s.mode_speeds(), cfg.speed_caps[mode_index(s.mode)]);
    }
}
