//! The filmstrip, drawn with plotters' SVG backend: one panel per chosen time, left to
//! right, in the style of the paper's Figs. 3–6.
//!
//! Each panel shows
//! - the arm at that time, base fixed at the bottom centre on a hatched mount, each section
//!   in its own colour (legend in the title band: base → tip), tip marked by a dot;
//! - the earlier panels' poses in light grey and the tip's path since the first panel, so
//!   time order reads inside every panel as well as across them;
//! - a caption at the panel's top left: the stick the operator held on the way from the
//!   previous panel (the paper's "(1) to (2) joystick up") as an arrow in a circle (a dot:
//!   centred) right before `(k) … s`, then the stick in words, then the synergy mode on
//!   the first panel and on every panel where it changed;
//! - in the first panel, a scale bar (a round length: 1, 2 or 5 × 10ⁿ m).
//!
//! Designed to be read at [`DESIGN_WIDTH_PX`] (the README's display width): by default the
//! whole strip is that wide and its text 13–17 px at that size. Section colours are those of
//! the OCU and the Foxglove scene (`rcs::logrec::SECTION_RGB`: cyan, yellow, magenta, …),
//! each stroke outlined in dark ink so the light ones read on white.
//!
//! [`draw_filmstrip`] returns what it drew ([`Filmstrip`]): the polylines in world
//! coordinates and each panel's world → pixel map, so a test can check the drawing
//! against the log without trusting this module's arithmetic.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::backbone::{self, PlanePoint};
use crate::layout::{PixelMap, Window};
use crate::log_source::Frame;
use crate::select::{self, SelectError, StickDirection};

/// The tuned sweep's mode name in the log.
const TUNED_SWEEP: &str = "tuned-sweep";
/// Height of the figure's title band (px).
const TITLE_BAND_PX: u32 = 58;
/// Height of each panel's caption band (px): three lines.
const CAPTION_BAND_PX: u32 = 62;
/// The width the figures are designed to be shown at (px): the README's content width.
pub const DESIGN_WIDTH_PX: u32 = 880;
/// Narrowest default panel (px), for strips of many panels.
const MIN_PANEL_WIDTH_PX: u32 = 140;
/// Radius of the stick icon (px).
pub const STICK_ICON_RADIUS_PX: i32 = 11;
/// Empty border around each panel's plot area (px).
const PLOT_MARGIN_PX: u32 = 6;
/// Tip marker radius (px).
pub const TIP_RADIUS_PX: u32 = 4;
/// The tip path is drawn from frames at least this far apart (s): keeps the file small.
const PATH_STEP_S: f64 = 0.05;

/// Outline drawn under each section's colour (so cyan and yellow read on white).
const OUTLINE: RGBColor = RGBColor(60, 60, 60);
const GHOST: RGBColor = RGBColor(205, 205, 205);
const PATH: RGBColor = RGBColor(150, 150, 150);
const INK: RGBColor = RGBColor(40, 40, 40);

/// The colour of section `i` (0 = base): the OCU's and the Foxglove scene's
/// (`rcs::logrec::SECTION_RGB`, cycled).
#[must_use]
pub fn section_colour(i: usize) -> RGBColor {
    let [r, g, b] = rcs::logrec::SECTION_RGB[i % rcs::logrec::SECTION_RGB.len()];
    let byte = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    RGBColor(byte(r), byte(g), byte(b))
}

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct FilmstripSpec {
    /// The figure's title (first line of the title band).
    pub title: String,
    /// The panels' times (s, as in [`Frame::t_s`]), increasing.
    pub times_s: Vec<f64>,
    /// Width of one panel (px).
    pub panel_width_px: u32,
    /// Height of the whole figure (px).
    pub height_px: u32,
}

impl FilmstripSpec {
    /// A spec with the default size: the strip [`DESIGN_WIDTH_PX`] wide (panels at least
    /// 140 px), 420 px high.
    #[must_use]
    pub fn new(title: impl Into<String>, times_s: Vec<f64>) -> Self {
        let n = u32::try_from(times_s.len()).unwrap_or(u32::MAX).max(1);
        Self {
            title: title.into(),
            times_s,
            panel_width_px: (DESIGN_WIDTH_PX / n).max(MIN_PANEL_WIDTH_PX),
            height_px: 420,
        }
    }
}

/// One drawn panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption, e.g. `(2) 8.50 s` (panel 2, at t = 8.50 s).
    pub label: String,
    /// The frame drawn (index into the frames given).
    pub frame_index: usize,
    /// Its time (s).
    pub t_s: f64,
    /// The stick held from the previous panel to this one (for the first: at its time).
    pub stick: StickDirection,
    /// The mode in force at this panel (empty before the first command).
    pub mode: String,
    /// The mode is written in this panel's caption (first panel, or it changed).
    pub mode_shown: bool,
    /// Left and right pixel columns of the whole panel in the image.
    pub bounds_px: (i32, i32),
    /// The stick icon's centre in the image (px); its radius is [`STICK_ICON_RADIUS_PX`].
    pub stick_icon_px: (i32, i32),
    /// The backbone drawn, one polyline per section, world coordinates (m).
    pub sections_m: Vec<Vec<PlanePoint>>,
    /// The tip marker's centre, world coordinates (m).
    pub tip_m: PlanePoint,
    /// This panel's world → pixel map.
    pub map: PixelMap,
}

/// What [`draw_filmstrip`] drew.
#[derive(Debug, Clone, PartialEq)]
pub struct Filmstrip {
    /// Image size (px).
    pub size_px: (u32, u32),
    /// The panels, left to right.
    pub panels: Vec<Panel>,
    /// Length of the scale bar in the first panel (m).
    pub scale_bar_m: f64,
}

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum DrawError {
    /// The times do not fit the log.
    #[error("{0}")]
    Select(#[from] SelectError),
    /// A logged shape is one the kinematics refuses.
    #[error("the shape logged at t = {t_s:.3} s cannot be drawn: {error:?}")]
    Shape {
        /// Its time (s).
        t_s: f64,
        /// The kinematics' reason.
        error: octarm_kin::KinError,
    },
    /// A panel or figure size of zero, or a figure too small for its bands.
    #[error("figure size {width_px}x{height_px} px is too small")]
    Size {
        /// Panel width.
        width_px: u32,
        /// Figure height.
        height_px: u32,
    },
    /// plotters could not draw or write the file.
    #[error("drawing {path}: {message}")]
    Plot {
        /// The output file.
        path: String,
        /// plotters' error.
        message: String,
    },
}

fn polylines_of(frame: &Frame) -> Result<Vec<Vec<PlanePoint>>, DrawError> {
    backbone::section_polylines(&frame.shape).map_err(|error| DrawError::Shape {
        t_s: frame.t_s,
        error,
    })
}

/// Draws `spec` from `frames` into the SVG file `out` and returns what was drawn.
///
/// # Errors
/// [`DrawError`] for times outside the log, an undrawable shape, a bad size, or a file that
/// cannot be written.
pub fn draw_filmstrip(
    frames: &[Frame],
    spec: &FilmstripSpec,
    out: &Path,
) -> Result<Filmstrip, DrawError> {
    let picked = select::frames_at(frames, &spec.times_s)?;
    let n = picked.len();
    let too_small = || DrawError::Size {
        width_px: spec.panel_width_px,
        height_px: spec.height_px,
    };
    // The plot area left in each panel by the bands and margins (at least 40 px a side).
    let plot_h = spec
        .height_px
        .checked_sub(TITLE_BAND_PX + CAPTION_BAND_PX + 2 * PLOT_MARGIN_PX)
        .filter(|h| *h >= 40)
        .ok_or_else(too_small)?;
    let plot_w = spec
        .panel_width_px
        .checked_sub(2 * PLOT_MARGIN_PX)
        .filter(|w| *w >= 40)
        .ok_or_else(too_small)?;
    let width_px = u32::try_from(n)
        .ok()
        .and_then(|n| n.checked_mul(spec.panel_width_px))
        .ok_or_else(too_small)?;

    // Everything drawn, in world coordinates, before any pixel: the window must hold it all.
    let poses = picked
        .iter()
        .map(|&i| polylines_of(&frames[i]))
        .collect::<Result<Vec<_>, _>>()?;
    let path = tip_path(&frames[picked[0]..=picked[n - 1]])?;
    let window = Window::fitting(
        poses
            .iter()
            .flatten()
            .flatten()
            .copied()
            .chain(path.iter().map(|p| p.1)),
        plot_w,
        plot_h,
    );

    let plot_err = |e: &dyn std::fmt::Display| DrawError::Plot {
        path: out.display().to_string(),
        message: e.to_string(),
    };
    let root = SVGBackend::new(out, (width_px, spec.height_px)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(&e))?;
    let (title_band, body) = root.split_vertically(TITLE_BAND_PX);
    draw_title(&title_band, &spec.title, poses[0].len()).map_err(|e| plot_err(&e))?;

    let mut panels: Vec<Panel> = Vec::with_capacity(n);
    let mut scale_bar_m = 0.0;
    for (k, area) in body.split_evenly((1, n)).iter().enumerate() {
        let frame = &frames[picked[k]];
        let stick = if k == 0 {
            select::dominant_stick(std::slice::from_ref(frame))
        } else {
            select::dominant_stick(&frames[picked[k - 1] + 1..=picked[k]])
        };
        let label = format!("({}) {:.2} s", k + 1, frame.t_s);
        let mode = frame
            .command
            .as_ref()
            .map(|c| c.mode.clone())
            .unwrap_or_default();
        let mode_shown = !mode.is_empty() && panels.last().is_none_or(|p| p.mode != mode);
        let (caption, plot) = area.split_vertically(CAPTION_BAND_PX);
        let mode_line = if mode_shown {
            format!("mode: {mode}")
        } else {
            String::new()
        };
        draw_caption(&caption, &label, &caption_words(stick, frame), &mode_line)
            .map_err(|e| plot_err(&e))?;
        let icon = draw_stick(&caption, stick).map_err(|e| plot_err(&e))?;
        let (base_x, base_y) = caption.get_base_pixel();
        let (panel_w, _) = area.dim_in_pixel();
        let bounds_px = (
            base_x,
            base_x + i32::try_from(panel_w).unwrap_or(i32::MAX) - 1,
        );
        let plot = plot.margin(
            PLOT_MARGIN_PX,
            PLOT_MARGIN_PX,
            PLOT_MARGIN_PX,
            PLOT_MARGIN_PX,
        );
        let tip_path_upto = picked[k] - picked[0];
        let map = draw_panel(&plot, window, &poses[k], &poses[..k], &path, tip_path_upto)
            .map_err(|e| plot_err(&e))?;
        if k == 0 {
            scale_bar_m = draw_scale_bar(&plot, &map).map_err(|e| plot_err(&e))?;
        }
        let sections_m = poses[k].clone();
        panels.push(Panel {
            label,
            frame_index: picked[k],
            t_s: frame.t_s,
            stick,
            mode,
            mode_shown,
            bounds_px,
            stick_icon_px: (base_x + icon.0, base_y + icon.1),
            tip_m: backbone::tip(&sections_m),
            sections_m,
            map,
        });
    }
    root.present().map_err(|e| plot_err(&e))?;
    Ok(Filmstrip {
        size_px: (width_px, spec.height_px),
        panels,
        scale_bar_m,
    })
}

/// The tip over `frames`, one point per [`PATH_STEP_S`] (with each point's frame index
/// relative to `frames`).
fn tip_path(frames: &[Frame]) -> Result<Vec<(usize, PlanePoint)>, DrawError> {
    let mut out = Vec::new();
    let mut next_t = f64::NEG_INFINITY;
    for (i, f) in frames.iter().enumerate() {
        if f.t_s >= next_t || i + 1 == frames.len() {
            out.push((i, backbone::tip(&polylines_of(f)?)));
            next_t = f.t_s + PATH_STEP_S;
        }
    }
    Ok(out)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A sans-serif font whose SVG `font-size` is `px` (plotters' SVG backend writes a font's
/// size divided by 1.24).
fn font(px: f64) -> FontDesc<'static> {
    ("sans-serif", px * 1.24).into_font()
}
type PlotResult<T> = Result<T, DrawingAreaErrorKind<std::io::Error>>;

fn draw_title(band: &Area<'_>, title: &str, sections: usize) -> PlotResult<()> {
    band.draw(&Text::new(
        title.to_owned(),
        (10, 8),
        font(17.0).color(&INK),
    ))?;
    let y = 42;
    band.draw(&Text::new(
        "sections, base → tip:",
        (10, y - 8),
        font(14.0).color(&INK),
    ))?;
    let mut x = 160;
    for i in 0..sections {
        let c = section_colour(i);
        band.draw(&PathElement::new(
            vec![(x, y), (x + 22, y)],
            OUTLINE.stroke_width(7),
        ))?;
        band.draw(&PathElement::new(
            vec![(x, y), (x + 22, y)],
            c.stroke_width(5),
        ))?;
        band.draw(&Text::new(
            format!("{i}"),
            (x + 26, y - 8),
            font(14.0).color(&INK),
        ))?;
        x += 44;
    }
    band.draw(&Text::new(
        "grey: earlier panels, tip's path",
        (x + 10, y - 8),
        font(14.0).color(&INK),
    ))
}

/// Draws one panel's arm (`current`), the `earlier` panels' poses and the tip's path up to
/// path index `tip_path_upto`; returns the panel's pixel map.
fn draw_panel(
    plot: &Area<'_>,
    window: Window,
    current: &[Vec<PlanePoint>],
    earlier: &[Vec<Vec<PlanePoint>>],
    path: &[(usize, PlanePoint)],
    tip_path_upto: usize,
) -> PlotResult<PixelMap> {
    let mut chart = ChartBuilder::on(plot)
        .margin(0)
        .build_cartesian_2d(window.x_m.0..window.x_m.1, window.z_m.0..window.z_m.1)?;
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    // plotters maps x onto the first..last column and y onto the last..first row of the
    // area (its ranges are end-exclusive).
    let map = PixelMap {
        window,
        x_px: (xr.start, xr.end - 1),
        y_px: (yr.end - 1, yr.start),
    };
    let px_per_m = map.px_per_m();

    // The mount: a bar across the base with hatching under it.
    let half_m = 0.06 * (window.x_m.1 - window.x_m.0);
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(-half_m, 0.0), (half_m, 0.0)],
        INK.stroke_width(3),
    )))?;
    let hatch_m = 8.0 / px_per_m;
    chart.draw_series((0..=6).map(|j| {
        let x = -half_m + f64::from(j) * half_m / 3.0;
        PathElement::new(vec![(x, 0.0), (x - hatch_m, -hatch_m)], INK.stroke_width(1))
    }))?;

    for pose in earlier {
        for section in pose {
            chart.draw_series(LineSeries::new(
                section.iter().copied(),
                GHOST.stroke_width(3),
            ))?;
        }
    }
    chart.draw_series(LineSeries::new(
        path.iter()
            .take_while(|(i, _)| *i <= tip_path_upto)
            .map(|p| p.1),
        PATH.stroke_width(1),
    ))?;
    for section in current {
        chart.draw_series(LineSeries::new(
            section.iter().copied(),
            OUTLINE.stroke_width(7),
        ))?;
    }
    for (i, section) in current.iter().enumerate() {
        chart.draw_series(LineSeries::new(
            section.iter().copied(),
            section_colour(i).stroke_width(5),
        ))?;
    }
    let tip = backbone::tip(current);
    chart.draw_series(std::iter::once(Circle::new(
        tip,
        TIP_RADIUS_PX,
        INK.filled(),
    )))?;

    Ok(map)
}

/// The caption's second line: the stick held on the way to this panel (the first panel:
/// at its time) and, on a tuned sweep, alpha (the paper's Fig. 5 gives it per panel).
fn caption_words(stick: StickDirection, frame: &Frame) -> String {
    let mut words = format!("stick {}", stick.words());
    if let Some(c) = frame.command.as_ref().filter(|c| c.mode == TUNED_SWEEP) {
        words.push_str(&format!(", α = {}", c.alpha));
    }
    words
}

/// Left edge of the caption's text (px): after the stick icon.
const CAPTION_TEXT_X_PX: i32 = 2 * STICK_ICON_RADIUS_PX + 14;

fn draw_caption(caption: &Area<'_>, label: &str, words: &str, mode: &str) -> PlotResult<()> {
    caption.draw(&Text::new(
        label.to_owned(),
        (CAPTION_TEXT_X_PX, 6),
        font(15.0).color(&INK),
    ))?;
    caption.draw(&Text::new(
        words.to_owned(),
        (8, 27),
        font(13.0).color(&INK),
    ))?;
    caption.draw(&Text::new(mode.to_owned(), (8, 44), font(13.0).color(&INK)))
}

/// The stick as an arrow in a circle at the caption's top left, before the panel's label (a
/// dot: centred); returns the icon's centre in the caption band (px).
fn draw_stick(caption: &Area<'_>, stick: StickDirection) -> PlotResult<(i32, i32)> {
    let r = STICK_ICON_RADIUS_PX;
    let c = (6 + r, 4 + r);
    caption.draw(&Circle::new(c, r.unsigned_abs(), INK.stroke_width(1)))?;
    if stick == StickDirection::Centred {
        caption.draw(&Circle::new(c, 3, INK.filled()))?;
        return Ok(c);
    }
    // Stick y is up; pixel rows grow down.
    let (ux, uy) = stick.unit();
    let len = f64::from(r - 3);
    let at = |f: f64| (c.0 + (f * ux * len) as i32, c.1 - (f * uy * len) as i32);
    let head = at(1.0);
    caption.draw(&PathElement::new(vec![at(-1.0), head], INK.stroke_width(2)))?;
    // Arrow head: two strokes back from the head at ±35°.
    let (bx, by) = (-ux, uy);
    for a in [-35f64.to_radians(), 35f64.to_radians()] {
        let (rx, ry) = (bx * a.cos() - by * a.sin(), bx * a.sin() + by * a.cos());
        let end = (head.0 + (rx * 6.0) as i32, head.1 + (ry * 6.0) as i32);
        caption.draw(&PathElement::new(vec![head, end], INK.stroke_width(2)))?;
    }
    Ok(c)
}

/// The scale bar's length for a plot `width_m` wide: the largest 1, 2 or 5 × 10ⁿ m not over
/// 40 % of it.
#[must_use]
pub fn scale_bar_length_m(width_m: f64) -> f64 {
    let most = 0.4 * width_m;
    if !(most > 0.0 && most.is_finite()) {
        return 0.0;
    }
    let decade = 10f64.powf(most.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|f| f * decade)
        .find(|&l| l <= most)
        .unwrap_or(decade)
}

/// The scale bar at the plot's bottom left, labelled in cm (or mm); returns its length (m).
fn draw_scale_bar(plot: &Area<'_>, map: &PixelMap) -> PlotResult<f64> {
    let length_m = scale_bar_length_m(map.window.x_m.1 - map.window.x_m.0);
    let px = (length_m * map.px_per_m()).round() as i32;
    let (_, h) = plot.dim_in_pixel();
    let y = i32::try_from(h).unwrap_or(0) - 8;
    let x0 = 4;
    plot.draw(&PathElement::new(
        vec![(x0, y), (x0 + px, y)],
        INK.stroke_width(2),
    ))?;
    for x in [x0, x0 + px] {
        plot.draw(&PathElement::new(
            vec![(x, y - 4), (x, y + 2)],
            INK.stroke_width(2),
        ))?;
    }
    let label = if length_m >= 0.01 {
        format!("{} cm", (length_m * 1000.0).round() / 10.0)
    } else {
        format!("{} mm", (length_m * 10_000.0).round() / 10.0)
    };
    plot.draw(&Text::new(label, (x0, y - 20), font(13.0).color(&INK)))?;
    Ok(length_m)
}
