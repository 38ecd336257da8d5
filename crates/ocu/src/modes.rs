//! The synergy modes as the OCU names and orders them: the drop-down order ([`MODES`]), the
//! names of the config file, scripts and OCU log (`wrap_and_pull`, …) and the titles shown
//! to the operator. Its own module so that the input events (which carry a mode) and the
//! operator state (which cycles through them) both take it from below, not from each other.

use link::Mode;

/// The synergy modes in drop-down order.
pub const MODES: [Mode; 5] = [
    Mode::Direct,
    Mode::WrapAndPull,
    Mode::CurlingReach,
    Mode::CorrallingSweep,
    Mode::TunedSweep,
];

/// Index of a mode in [`MODES`].
#[must_use]
pub fn mode_index(mode: Mode) -> usize {
    MODES.iter().position(|m| *m == mode).unwrap_or_default()
}

/// The name of a mode in the config file and scripts (`wrap_and_pull`, …).
#[must_use]
pub fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Direct => "direct",
        Mode::WrapAndPull => "wrap_and_pull",
        Mode::CurlingReach => "curling_reach",
        Mode::CorrallingSweep => "corralling_sweep",
        Mode::TunedSweep => "tuned_sweep",
    }
}

/// The mode shown to the operator ("Wrap and pull", …).
#[must_use]
pub fn mode_title(mode: Mode) -> &'static str {
    match mode {
        Mode::Direct => "Direct (one section)",
        Mode::WrapAndPull => "Wrap and pull",
        Mode::CurlingReach => "Curling reach and pull",
        Mode::CorrallingSweep => "Corralling sweep",
        Mode::TunedSweep => "Tuned sweep",
    }
}

/// Look a mode up by its config/script name.
#[must_use]
pub fn mode_from_name(name: &str) -> Option<Mode> {
    MODES.into_iter().find(|m| mode_name(*m) == name)
}
