//! The arm panel: the planar backbone from telemetry, drawn on a ratatui canvas.
//!
//! The canvas shows the arm's bend plane with the base at the origin, the backbone leaving
//! it along +z (up on the screen) and +x (right bends, positive curvature) to the right.
//! Points come from octarm-kin's backbone sampling by incremental rotation
//! ([`octarm_kin::sample::sample_sections`]). The arm file's discs are drawn on the same
//! canvas in the same metres, with one contact line per disc under it ([`super::contact`]).

use link::SectionTelemetry;
use octarm_kin::PlanarShape;
use octarm_kin::forward::total_length_m;
use octarm_kin::sample::{Point, sample_sections};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::Span;
use ratatui::widgets::canvas::{Canvas, Line as CanvasLine};
use ratatui::widgets::{Block, Borders, Paragraph};

use super::contact::{OUTLINE_SEGMENTS, contact_line_from, disc_colour, disc_outline};
use super::{SECTION_COLOURS, Snapshot};

/// Points sampled per section.
pub const POINTS_PER_SECTION: usize = 12;

/// The planar shapes in telemetry (non-finite or negative lengths read as zero).
#[must_use]
pub fn shapes_from_telemetry(sections: &[SectionTelemetry]) -> Vec<PlanarShape> {
    sections
        .iter()
        .map(|s| {
            let l = f64::from(s.length_m);
            let k = f64::from(s.signed_curvature_per_m);
            PlanarShape {
                length_m: if l.is_finite() && l > 0.0 { l } else { 0.0 },
                signed_curvature_per_m: if k.is_finite() { k } else { 0.0 },
            }
        })
        .collect()
}

/// One polyline per section, `(x_m, z_m)` in the bend plane, base to tip. Sections whose
/// shape octarm-kin refuses are left empty.
#[must_use]
pub fn backbone_polylines(shapes: &[PlanarShape]) -> Vec<Vec<(f64, f64)>> {
    let m = POINTS_PER_SECTION;
    // Sections up to the first refused shape are drawn (later ones hang off it).
    let valid = shapes
        .iter()
        .take_while(|s| s.to_spatial().check().is_ok())
        .count();
    let mut pts = vec![Point::origin(); valid * (m + 1)];
    // Cannot fail: the length matches and every shape was checked above.
    let _ = sample_sections(&shapes[..valid], m, &mut pts);
    let mut out: Vec<Vec<(f64, f64)>> = pts
        .chunks(m + 1)
        .map(|c| c.iter().map(|p| (p.x, p.z)).collect())
        .collect();
    out.resize(shapes.len(), Vec::new());
    out
}

/// The height of the arm view, m: `view_reach_m` (the longest the arm has been), or the
/// arm's current length if that is longer (or unknown), with a 10 % margin.
#[must_use]
pub fn view_reach_m(total_length_m: f64, view_reach_m: f64) -> f64 {
    let v = if view_reach_m.is_finite() {
        view_reach_m
    } else {
        0.0
    };
    total_length_m.max(v).max(0.05) * 1.1
}

/// Draw the arm panel.
pub fn draw_arm(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let Some(t) = &snap.telemetry else {
        let block = Block::default()
            .borders(Borders::ALL)
            .title(" Arm (bend plane, base at bottom) ");
        frame.render_widget(
            Paragraph::new("waiting for telemetry from the RCS …").block(block),
            area,
        );
        return;
    };
    let shapes = shapes_from_telemetry(t.active_section_slice());
    let lines = backbone_polylines(&shapes);
    let length = total_length_m(&shapes);
    let reach = view_reach_m(length, snap.view_reach_m);
    let tip = lines.iter().rev().find_map(|p| p.last().copied());
    let title = match tip {
        Some((x, z)) => {
            format!(" Arm (base at bottom) · {length:.3} m · tip x {x:+.3} z {z:+.3} m ")
        }
        None => " Arm (bend plane, base at bottom) ".to_string(),
    };
    let block = Block::default().borders(Borders::ALL).title(title);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    // One contact line per disc under the canvas (as many as fit, the canvas keeps 3 rows).
    let discs = t.active_disc_slice();
    let text_rows = (discs.len() as u16).min(inner.height.saturating_sub(3));
    let [area, text_area] =
        Layout::vertical([Constraint::Min(0), Constraint::Length(text_rows)]).areas(inner);
    let text: Vec<ratatui::text::Line<'_>> = discs
        .iter()
        .enumerate()
        .take(usize::from(text_rows))
        .map(|(i, d)| {
            ratatui::text::Line::styled(
                contact_line_from(i, d, snap.disc_origins_m.get(i).copied()),
                Style::new().fg(disc_colour(d)),
            )
        })
        .collect();
    frame.render_widget(Paragraph::new(text), text_area);
    let rims: Vec<_> = discs
        .iter()
        .map(|d| (disc_outline(d, OUTLINE_SEGMENTS), disc_colour(d)))
        .collect();
    let op = snap.operator;
    // Terminal cells are about twice as tall as wide: widen x so the arm is not squashed.
    let aspect = if area.height > 0 {
        f64::from(area.width) / (2.0 * f64::from(area.height))
    } else {
        1.0
    };
    let x_half = reach * aspect.max(0.2);
    let canvas = Canvas::default()
        .marker(Marker::Braille)
        .x_bounds([-x_half, x_half])
        .y_bounds([-reach * 0.5, reach])
        .paint(move |ctx| {
            // Base plate.
            ctx.draw(&CanvasLine::new(
                -reach * 0.1,
                0.0,
                reach * 0.1,
                0.0,
                Color::DarkGray,
            ));
            for (rim, colour) in &rims {
                for w in rim.windows(2) {
                    ctx.draw(&CanvasLine::new(w[0].0, w[0].1, w[1].0, w[1].1, *colour));
                }
            }
            for (i, pts) in lines.iter().enumerate() {
                let colour = SECTION_COLOURS[i % SECTION_COLOURS.len()];
                for w in pts.windows(2) {
                    ctx.draw(&CanvasLine::new(w[0].0, w[0].1, w[1].0, w[1].1, colour));
                }
            }
            ctx.layer();
            for (i, pts) in lines.iter().enumerate() {
                let Some(&(x, z)) = pts.last() else { continue };
                let bit = 1u32 << i;
                let mut label = format!("{i}");
                if op.cursor as usize == i {
                    label.insert(0, '>');
                }
                for (mask, c) in [(op.active, 'A'), (op.tuned, 'T'), (op.wrapping, 'W')] {
                    if mask & bit != 0 {
                        label.push(c);
                    }
                }
                let colour = SECTION_COLOURS[i % SECTION_COLOURS.len()];
                ctx.print(x, z, Span::styled(label, Style::new().fg(colour)));
            }
        });
    frame.render_widget(canvas, area);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_arm_is_vertical_and_right_curvature_bends_to_plus_x() {
        let straight = [PlanarShape {
            length_m: 0.3,
            signed_curvature_per_m: 0.0,
        }; 3];
        let lines = backbone_polylines(&straight);
        assert_eq!(lines.len(), 3);
        let tip = *lines[2].last().unwrap();
        assert!(tip.0.abs() < 1e-9 && (tip.1 - 0.9).abs() < 1e-9, "{tip:?}");
        let bent = [PlanarShape {
            length_m: 0.3,
            signed_curvature_per_m: 2.0,
        }];
        let tip = *backbone_polylines(&bent)[0].last().unwrap();
        // Reference value from notes/kinematics.md: (0.0873, 0, 0.2823).
        assert!((tip.0 - 0.087_332_192_545).abs() < 1e-9, "{tip:?}");
        assert!((tip.1 - 0.282_321_236_698).abs() < 1e-9, "{tip:?}");
    }
}
