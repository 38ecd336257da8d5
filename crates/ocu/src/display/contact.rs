//! Discs and contact in the arm panel, from telemetry: each disc's rim in the bend plane
//! (in metres, like the backbone, so both share the canvas scale) and one line of text per
//! disc with the sections touching and penetrating it and the wrap angle
//! (`docs/grasp.md` defines the figures; the RCS computes them every tick), and how far a
//! disc has moved since the OCU first saw it ([`moved_words`]: on the rod plant a free
//! disc is pushed and pulled, and telemetry carries where the RCS sees it now).

use link::DiscTelemetry;
use ratatui::style::Color;

/// Segments of a drawn disc rim (enough to look round at terminal resolution).
pub const OUTLINE_SEGMENTS: usize = 48;

/// The rim of `disc` as a closed polyline `(x_m, z_m)`, `segments + 1` points with the
/// first repeated last. Empty for a disc that cannot be drawn (non-finite, radius ≤ 0, or
/// `segments` < 3); telemetry parsing already refuses those, this only guards hand-made
/// values.
#[must_use]
pub fn disc_outline(disc: &DiscTelemetry, segments: usize) -> Vec<(f64, f64)> {
    let (cx, cz, r) = (
        f64::from(disc.centre_x_m),
        f64::from(disc.centre_z_m),
        f64::from(disc.radius_m),
    );
    if segments < 3 || !(cx.is_finite() && cz.is_finite() && r.is_finite() && r > 0.0) {
        return Vec::new();
    }
    (0..=segments)
        .map(|i| {
            // Exactly back at the start for i = segments, so the outline closes.
            let a = std::f64::consts::TAU * (i % segments) as f64 / segments as f64;
            (cx + r * a.cos(), cz + r * a.sin())
        })
        .collect()
}

/// The sections of a mask, base first, as `0,2`, or `none`.
#[must_use]
pub fn sections_list(mask: u32) -> String {
    let list: Vec<String> = (0..32)
        .filter(|i| mask & (1u32 << i) != 0)
        .map(|i| i.to_string())
        .collect();
    if list.is_empty() {
        "none".to_string()
    } else {
        list.join(",")
    }
}

/// One line for disc `index`: e.g.
/// `disc 0: touching 1,2 · penetrating 2 (2.0 mm) · wrap +85.9°`, or
/// `disc 1: clear by 0.125 m · wrap +0.0°` when no section touches it.
#[must_use]
pub fn contact_line(index: usize, disc: &DiscTelemetry) -> String {
    let wrap_deg = f64::from(disc.wrap_rad).to_degrees();
    let clearance = f64::from(disc.min_clearance_m);
    let contact = if disc.touching == 0 {
        format!("clear by {clearance:.3} m")
    } else if disc.penetrating == 0 {
        format!("touching {}", sections_list(disc.touching))
    } else {
        format!(
            "touching {} · penetrating {} ({:.1} mm)",
            sections_list(disc.touching),
            sections_list(disc.penetrating),
            (-clearance).max(0.0) * 1000.0
        )
    };
    format!("disc {index}: {contact} · wrap {wrap_deg:+.1}°")
}

/// Smallest displacement [`moved_words`] reports (m).
pub const MOVED_MIN_M: f64 = 0.001;

/// How far `disc` is from `origin_m` (`[x, z]`, where the OCU first saw it), e.g.
/// ` moved 23 mm` (the rim is drawn where it is now, which shows the direction); empty
/// under [`MOVED_MIN_M`] or for non-finite values.
#[must_use]
pub fn moved_words(disc: &DiscTelemetry, origin_m: [f32; 2]) -> String {
    let dx = f64::from(disc.centre_x_m) - f64::from(origin_m[0]);
    let dz = f64::from(disc.centre_z_m) - f64::from(origin_m[1]);
    let d = dx.hypot(dz);
    if !(d.is_finite() && d >= MOVED_MIN_M) {
        return String::new();
    }
    format!(" moved {:.0} mm", d * 1000.0)
}

/// [`contact_line`] with how far the disc moved from `origin_m` right after its number
/// (so a narrow panel cuts the wrap, not the movement): `disc 0 moved 23 mm: touching 1`.
#[must_use]
pub fn contact_line_from(index: usize, disc: &DiscTelemetry, origin_m: Option<[f32; 2]>) -> String {
    let line = contact_line(index, disc);
    let moved = origin_m.map_or_else(String::new, |o| moved_words(disc, o));
    let head = format!("disc {index}");
    match line.strip_prefix(&head) {
        Some(rest) => format!("{head}{moved}{rest}"),
        None => line,
    }
}

/// The rim colour: red when a section penetrates, yellow when one touches, grey when clear.
#[must_use]
pub fn disc_colour(disc: &DiscTelemetry) -> Color {
    if disc.penetrating != 0 {
        Color::Red
    } else if disc.touching != 0 {
        Color::Yellow
    } else {
        Color::DarkGray
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn disc(touching: u32, penetrating: u32, min_clearance_m: f32, wrap_rad: f32) -> DiscTelemetry {
        DiscTelemetry {
            centre_x_m: 0.2,
            centre_z_m: 0.6,
            radius_m: 0.15,
            touching,
            penetrating,
            min_clearance_m,
            wrap_rad,
        }
    }

    proptest! {
        /// Every rim point is one radius from the centre, and the outline is closed.
        #[test]
        fn outline_is_a_closed_circle_of_the_disc(
            cx in -2.0f32..2.0, cz in -2.0f32..2.0, r in 1e-3f32..1.0, segments in 3usize..200,
        ) {
            let d = DiscTelemetry { centre_x_m: cx, centre_z_m: cz, radius_m: r, ..disc(0, 0, 0.0, 0.0) };
            let pts = disc_outline(&d, segments);
            prop_assert_eq!(pts.len(), segments + 1);
            prop_assert_eq!(pts[0], pts[segments]);
            for (x, z) in &pts {
                let dist = (x - f64::from(cx)).hypot(z - f64::from(cz));
                prop_assert!((dist - f64::from(r)).abs() < 1e-9 * (1.0 + f64::from(r)));
            }
            // It spans the full diameter in x (a rim point at angle 0 and at π).
            let max_x = pts.iter().map(|p| p.0).fold(f64::MIN, f64::max);
            prop_assert!((max_x - f64::from(cx) - f64::from(r)).abs() < 1e-9);
        }
    }

    #[test]
    fn undrawable_discs_give_no_outline() {
        for d in [
            DiscTelemetry {
                radius_m: 0.0,
                ..disc(0, 0, 0.0, 0.0)
            },
            DiscTelemetry {
                centre_x_m: f32::NAN,
                ..disc(0, 0, 0.0, 0.0)
            },
        ] {
            assert!(disc_outline(&d, OUTLINE_SEGMENTS).is_empty());
        }
        assert!(disc_outline(&disc(0, 0, 0.0, 0.0), 2).is_empty());
    }

    #[test]
    fn lines_name_the_sections_and_the_wrap_in_degrees() {
        assert_eq!(
            contact_line(0, &disc(0b110, 0b100, -0.002, std::f32::consts::FRAC_PI_2)),
            "disc 0: touching 1,2 · penetrating 2 (2.0 mm) · wrap +90.0°"
        );
        assert_eq!(
            contact_line(3, &disc(0b1, 0, 0.001, -0.5)),
            "disc 3: touching 0 · wrap -28.6°"
        );
        assert_eq!(
            contact_line(1, &disc(0, 0, 0.125, 0.0)),
            "disc 1: clear by 0.125 m · wrap +0.0°"
        );
        assert_eq!(sections_list(0x8001), "0,15");
        assert_eq!(sections_list(0), "none");
    }

    #[test]
    fn a_moved_disc_says_how_far_and_which_way() {
        let d = disc(0, 0, 0.1, 0.0);
        assert_eq!(moved_words(&d, [0.2, 0.6]), "");
        assert_eq!(moved_words(&d, [0.2005, 0.6]), "");
        assert_eq!(moved_words(&d, [0.18, 0.611]), " moved 23 mm");
        assert_eq!(moved_words(&d, [f32::NAN, 0.6]), "");
        assert_eq!(
            contact_line_from(2, &d, Some([0.18, 0.611])),
            "disc 2 moved 23 mm: clear by 0.100 m · wrap +0.0°"
        );
        assert_eq!(contact_line_from(2, &d, None), contact_line(2, &d));
    }

    #[test]
    fn colour_says_penetrating_touching_or_clear() {
        assert_eq!(disc_colour(&disc(1, 1, -0.01, 0.0)), Color::Red);
        assert_eq!(disc_colour(&disc(1, 0, 0.0, 0.0)), Color::Yellow);
        assert_eq!(disc_colour(&disc(0, 0, 0.1, 0.0)), Color::DarkGray);
    }
}
