//! # ocu — the octarm operator control unit
//!
//! Layers, from the operator's hands to the wire:
//!
//! 1. **Sources** turn devices into device-independent [`input::InputEvent`]s:
//!    [`gamepad`] (gilrs; hot-plug), [`keyboard`] (the display's keys), [`script`]
//!    (`--script FILE`, time-stamped). Nothing above this layer knows which one is in use.
//! 2. **Mapping** ([`mapping`]: axes, inversion, radial deadzone, button → action) and the
//!    **operator state** ([`operator`]): a pure function `(state, event, now) → state` plus
//!    `state → command intent`, carrying the safety rules (enable gating, e-stop latch,
//!    disconnect and inactivity → zero).
//! 3. **Link client** ([`link_client`]): the `link` crate's Hello/Welcome handshake (retried
//!    until welcomed), the signed command stream at a fixed rate, verified telemetry,
//!    round-trip time and loss.
//! 4. **Display** ([`display`]): a ratatui terminal UI (works over SSH) drawing the arm from
//!    telemetry, the mode list, speeds, alpha, sections, link/pad/RCS status; `--headless`
//!    replaces it by periodic tracing status lines.
//! 5. **Run log** ([`runlog`] crate via [`log`]): raw input events, operator state, every
//!    command sent, telemetry received, as MCAP.
//! 6. **App** ([`app`]): the loop tying the above together, sending a command when the
//!    operator's intent changes (rate-limited) with the fixed-rate stream kept as a
//!    heartbeat ([`pacer`]); `main.rs` only parses arguments.
//! 7. **Log tools**, offline over run logs: [`session`] reads an OCU log back as one
//!    timeline; [`replay`] (`ocu replay`) re-feeds its input events through the mapping and
//!    compares the commands; [`latency`] (`ocu latency`) joins it with the RCS's log
//!    ([`rcs_log`], the only module that decodes the RCS's records) into the
//!    input-to-valve latency of each stage.
//!
//! The pure layers (2, the script parser, the display's drawing from a snapshot) take time
//! and inputs as arguments, so they are tested without devices, sockets or clocks.

pub mod app;
pub mod config;
pub mod display;
// The gamepad source needs gilrs and so the system's libudev; without the `gamepad`
// feature the OCU builds anywhere (keyboard and script input) and says why no pad works.
#[cfg(feature = "gamepad")]
pub mod gamepad;
#[cfg(not(feature = "gamepad"))]
#[path = "gamepad_disabled.rs"]
pub mod gamepad;
pub mod input;
pub mod keyboard;
pub mod latency;
pub mod link_client;
pub mod log;
pub mod mapping;
pub mod modes;
pub mod operator;
pub mod pacer;
pub mod rcs_log;
pub mod replay;
pub mod script;
pub mod session;
pub mod time;
