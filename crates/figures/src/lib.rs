//! `figures`: the paper's filmstrip figures (McMahan & Walker, Figs. 3–6) drawn from RCS
//! run logs, and the recordings they are drawn from (std only; the `octarm-figures`
//! binary).
//!
//! # Layers
//! | module | what it does |
//! |---|---|
//! | [`log_source`] | the **only** module that knows the log's encoding: path → [`Run`] of plain [`Frame`]s (time, measured shape, state, the command in force) |
//! | [`select`] | frames nearest the chosen times; the stick direction held between panels |
//! | [`backbone`] | the backbone polylines in the drawing plane, from `octarm_kin::sample` |
//! | [`layout`] | one world window for all panels at equal x/z scale; the world → pixel map |
//! | [`draw`] | the filmstrip in plotters (SVG); returns what it drew ([`Filmstrip`]) |
//! | [`record`] | records a run: the RCS loop (emulated plant) and the OCU replaying a script, in one process on loopback |
//!
//! The drawing never reads the log and the log reader never draws: when the log's encoding
//! changes, only [`log_source`] changes. [`draw_filmstrip`] hands back the polylines it
//! drew (world coordinates, m) and each panel's pixel map, so a test checks the drawn tip
//! against forward kinematics of the logged shape, and the SVG's tip marker against the
//! pixel map, without trusting the drawing code's arithmetic.
//!
//! # Why it depends on `rcs` and `ocu`
//! [`record`] runs their library code (the RCS loop and the OCU's script replay) rather than
//! spawning the two binaries: one process, an ephemeral port read back from the RCS, no
//! key file or port to pick, so a recording is reproducible on a shared machine and in a
//! test. plotters stays out of both binaries: only this crate uses it.
//!
//! # Why plotters, and why SVG only
//! plotters draws lines, circles and text into an SVG with its light SVG backend (no font
//! files: text goes into the SVG as `<text>` and the viewer renders it), which GitHub and
//! any browser show inline in the README. Its bitmap (PNG) backend would need the `ttf`
//! feature for text — font-kit with the system's fontconfig and FreeType libraries, or
//! ab_glyph with a font file we would ship — more build and more system packages for a
//! copy of the same picture, so PNG is left out; `rsvg-convert` or a browser turn the SVG
//! into a bitmap when one is needed.
//!
//! # Use
//! ```sh
//! scripts/figures                                   # record and draw every figure into docs/figures/
//! cargo run -p figures -- make --script config/scripts/fig3-wrap-and-pull.txt \
//!     --times 6.5,8.5,10.5,12.5 --title "Fig. 3" --out /tmp/fig3.svg
//! cargo run -p figures -- draw logs/rcs-20261216T160000Z.mcap --times 1,2,3 --out /tmp/f.svg
//! ```

#![warn(missing_docs)]

pub mod backbone;
pub mod draw;
pub mod layout;
pub mod log_source;
pub mod record;
pub mod select;

pub use draw::{
    DESIGN_WIDTH_PX, DrawError, Filmstrip, FilmstripSpec, Panel, STICK_ICON_RADIUS_PX,
    draw_filmstrip, scale_bar_length_m,
};
pub use log_source::{CommandSample, Frame, LogSourceError, Run, read_run};
pub use select::StickDirection;
