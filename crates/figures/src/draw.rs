//! The filmstrip, drawn with plotters' SVG backend: one panel per chosen time, left to
//! right, in the style of the paper's Figs. 3–6.
//!
//! Each panel shows
//! - the arm at that time, base fixed at the bottom centre on a hatched mount, each section
//!   in its own colour (legend in the title band: base → tip), tip marked by a dot;
//! - the earlier panels' poses in light grey and the tip's path since the first panel, so
//!   time order reads inside every panel as well as across them;
//! - a caption `(k)  t = … s` and the stick the operator held on the way from the previous
//!   panel (the paper's "(1) to (2) joystick up"), in words and as an arrow in a circle
//!   (a dot: centred).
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
/// Height of each panel's caption band (px).
const CAPTION_BAND_PX: u32 = 44;
/// Empty border around each panel's plot area (px).
const PLOT_MARGIN_PX: u32 = 6;
/// Tip marker radius (px).
pub const TIP_RADIUS_PX: u32 = 4;
/// The tip path is drawn from frames at least this far apart (s): keeps the file small.
const PATH_STEP_S: f64 = 0.05;

/// Section colours, base first (repeated past eight sections): distinct in print and for the
/// common colour-vision deficiencies (Okabe–Ito, without its yellow, which vanishes on white).
const SECTION_COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(213, 94, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];
const GHOST: RGBColor = RGBColor(205, 205, 205);
const PATH: RGBColor = RGBColor(150, 150, 150);
const INK: RGBColor = RGBColor(40, 40, 40);

/// The colour of section `i` (0 = base).
#[must_use]
pub fn section_colour(i: usize) -> RGBColor {
    SECTION_COLOURS[i % SECTION_COLOURS.len()]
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
    /// A spec with the default size (260 × 420 px panels).
    #[must_use]
    pub fn new(title: impl Into<String>, times_s: Vec<f64>) -> Self {
        Self {
            title: title.into(),
            times_s,
            panel_width_px: 260,
            height_px: 420,
        }
    }
}

/// One drawn panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption, e.g. `(2)  t = 8.50 s`.
    pub label: String,
    /// The frame drawn (index into the frames given).
    pub frame_index: usize,
    /// Its time (s).
    pub t_s: f64,
    /// The stick held from the previous panel to this one (for the first: at its time).
    pub stick: StickDirection,
    /// The mode in force at this panel (empty before the first command).
    pub mode: String,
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

    let mut panels = Vec::with_capacity(n);
    for (k, area) in body.split_evenly((1, n)).iter().enumerate() {
        let frame = &frames[picked[k]];
        let stick = if k == 0 {
            select::dominant_stick(std::slice::from_ref(frame))
        } else {
            select::dominant_stick(&frames[picked[k - 1] + 1..=picked[k]])
        };
        let label = format!("({})  t = {:.2} s", k + 1, frame.t_s);
        let (caption, plot) = area.split_vertically(CAPTION_BAND_PX);
        draw_caption(&caption, &label, &caption_words(k, stick, frame))
            .map_err(|e| plot_err(&e))?;
        draw_stick(&caption, stick).map_err(|e| plot_err(&e))?;
        let plot = plot.margin(
            PLOT_MARGIN_PX,
            PLOT_MARGIN_PX,
            PLOT_MARGIN_PX,
            PLOT_MARGIN_PX,
        );
        let tip_path_upto = picked[k] - picked[0];
        let map = draw_panel(&plot, window, &poses[k], &poses[..k], &path, tip_path_upto)
            .map_err(|e| plot_err(&e))?;
        let sections_m = poses[k].clone();
        panels.push(Panel {
            label,
            frame_index: picked[k],
            t_s: frame.t_s,
            stick,
            mode: frame
                .command
                .as_ref()
                .map(|c| c.mode.clone())
                .unwrap_or_default(),
            tip_m: backbone::tip(&sections_m),
            sections_m,
            map,
        });
    }
    root.present().map_err(|e| plot_err(&e))?;
    Ok(Filmstrip {
        size_px: (width_px, spec.height_px),
        panels,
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
type PlotResult<T> = Result<T, DrawingAreaErrorKind<std::io::Error>>;

fn draw_title(band: &Area<'_>, title: &str, sections: usize) -> PlotResult<()> {
    band.draw(&Text::new(
        title.to_owned(),
        (10, 8),
        ("sans-serif", 20).into_font().color(&INK),
    ))?;
    let y = 40;
    band.draw(&Text::new(
        "sections, base → tip:",
        (10, y - 7),
        ("sans-serif", 13).into_font().color(&INK),
    ))?;
    let mut x = 150;
    for i in 0..sections {
        let c = section_colour(i);
        band.draw(&PathElement::new(
            vec![(x, y), (x + 22, y)],
            c.stroke_width(4),
        ))?;
        band.draw(&Text::new(
            format!("{i}"),
            (x + 26, y - 7),
            ("sans-serif", 13).into_font().color(&INK),
        ))?;
        x += 44;
    }
    band.draw(&Text::new(
        "grey: earlier panels and the tip's path",
        (x + 10, y - 7),
        ("sans-serif", 13).into_font().color(&INK),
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

/// The caption's second line: the stick held on the way to panel `k` (0-based) and, on a
/// tuned sweep, alpha (the paper's Fig. 5 gives it per panel).
fn caption_words(k: usize, stick: StickDirection, frame: &Frame) -> String {
    let mut words = match (k, stick) {
        (0, StickDirection::Centred) => "start".to_owned(),
        (0, s) => format!("stick {}", s.words()),
        (_, s) => format!("({}) to ({}): stick {}", k, k + 1, s.words()),
    };
    if let Some(c) = frame.command.as_ref().filter(|c| c.mode == TUNED_SWEEP) {
        words.push_str(&format!(", α = {}", c.alpha));
    }
    words
}

fn draw_caption(caption: &Area<'_>, label: &str, words: &str) -> PlotResult<()> {
    caption.draw(&Text::new(
        label.to_owned(),
        (10, 6),
        ("sans-serif", 17).into_font().color(&INK),
    ))?;
    caption.draw(&Text::new(
        words.to_owned(),
        (10, 26),
        ("sans-serif", 13).into_font().color(&INK),
    ))
}

/// The stick as an arrow in a circle at the caption band's right end (a dot: centred).
fn draw_stick(caption: &Area<'_>, stick: StickDirection) -> PlotResult<()> {
    let (w, h) = caption.dim_in_pixel();
    let r: i32 = 15;
    let c = (
        i32::try_from(w).unwrap_or(i32::MAX) - r - 8,
        i32::try_from(h).unwrap_or(0) / 2,
    );
    caption.draw(&Circle::new(c, r.unsigned_abs(), INK.stroke_width(1)))?;
    if stick == StickDirection::Centred {
        return caption.draw(&Circle::new(c, 3, INK.filled()));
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
        let end = (head.0 + (rx * 7.0) as i32, head.1 + (ry * 7.0) as i32);
        caption.draw(&PathElement::new(vec![head, end], INK.stroke_width(2)))?;
    }
    Ok(())
}
