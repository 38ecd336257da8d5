//! Properties of the filmstrip over random arms (no recording: frames made here):
//! whatever the shapes, every drawn point lies inside its panel's plot area, the drawn tip
//! is the forward kinematics of the frame's shape, the SVG has a tip marker where the pixel
//! map puts it, the scale is the same across and up; and times outside the log, out of
//! order or not finite are refused with the reason.

use figures::select::SelectError;
use figures::{CommandSample, DrawError, FilmstripSpec, Frame, draw_filmstrip};
use octarm_kin::{PlanarShape, forward};
use proptest::prelude::*;

mod svg_circles;

fn frames_of(shapes: &[Vec<PlanarShape>]) -> Vec<Frame> {
    shapes
        .iter()
        .enumerate()
        .map(|(i, shape)| Frame {
            t_s: i as f64 * 0.5,
            shape: shape.clone(),
            state: "moving".into(),
            command: Some(CommandSample {
                mode: "curling-reach".into(),
                stick_x: -1.0,
                stick_y: 0.0,
                enable: true,
                alpha: 1.0,
            }),
        })
        .collect()
}

fn arm(sections: usize) -> impl Strategy<Value = Vec<PlanarShape>> {
    prop::collection::vec(
        (0.1f64..0.4, -9.0f64..9.0).prop_map(|(length_m, k)| PlanarShape {
            length_m,
            signed_curvature_per_m: k,
        }),
        sections,
    )
}

fn arms() -> impl Strategy<Value = Vec<Vec<PlanarShape>>> {
    (1usize..=6).prop_flat_map(|n| prop::collection::vec(arm(n), 1..=4))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn every_drawn_point_is_in_its_panel_and_the_tip_is_forward_kinematics(
        shapes in arms(),
        panel_width_px in 160u32..400,
        height_px in 260u32..600,
    ) {
        let frames = frames_of(&shapes);
        let times: Vec<f64> = frames.iter().map(|f| f.t_s).collect();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("f.svg");
        let spec = FilmstripSpec { title: "p".into(), times_s: times, panel_width_px, height_px };
        let strip = draw_filmstrip(&frames, &spec, &out).unwrap();
        let markers = svg_circles::filled(&std::fs::read_to_string(&out).unwrap());
        prop_assert_eq!(strip.size_px, (panel_width_px * shapes.len() as u32, height_px));
        for (k, panel) in strip.panels.iter().enumerate() {
            prop_assert_eq!(panel.frame_index, k);
            let m = panel.map;
            prop_assert!(m.x_px.0 >= k as i32 * panel_width_px as i32);
            prop_assert!(m.x_px.1 <= (k as i32 + 1) * panel_width_px as i32);
            prop_assert!(m.y_px.1 >= 0 && m.y_px.0 <= height_px as i32);
            for p in panel.sections_m.iter().flatten() {
                let (x, y) = m.to_px(*p);
                prop_assert!(x >= m.x_px.0 && x <= m.x_px.1, "x {} outside {:?}", x, m.x_px);
                prop_assert!(y >= m.y_px.1 && y <= m.y_px.0, "y {} outside {:?}", y, m.y_px);
            }
            let tip = forward::tip_pose(&shapes[k]).unwrap().translation.vector;
            prop_assert!((panel.tip_m.0 - tip[0]).abs() < 1e-9);
            prop_assert!((panel.tip_m.1 - tip[2]).abs() < 1e-9);
            let px = m.to_px(panel.tip_m);
            prop_assert!(
                markers.contains(&px),
                "no marker at {:?}: {:?}", px, markers
            );
            // The stick icon lies inside its own panel (not at the next one's edge).
            let r = figures::STICK_ICON_RADIUS_PX;
            let (cx, cy) = panel.stick_icon_px;
            prop_assert_eq!(panel.bounds_px.0, k as i32 * panel_width_px as i32);
            prop_assert_eq!(panel.bounds_px.1, (k as i32 + 1) * panel_width_px as i32 - 1);
            prop_assert!(cx - r >= panel.bounds_px.0 && cx + r <= panel.bounds_px.1,
                "icon at x {} outside panel {:?}", cx, panel.bounds_px);
            prop_assert!(cx + r < m.x_px.0 + (m.x_px.1 - m.x_px.0) / 2,
                "icon not at its panel's left, where its label is");
            prop_assert!(cy - r >= 0 && cy + r < m.y_px.1, "icon at y {} not in the caption", cy);
            let z_scale = f64::from(m.y_px.0 - m.y_px.1) / (m.window.z_m.1 - m.window.z_m.0);
            prop_assert!((z_scale / m.px_per_m() - 1.0).abs() < 0.01);
            // One window for all panels: sizes compare across the strip.
            prop_assert_eq!(m.window, strip.panels[0].map.window);
        }
    }
}

fn straight_frames() -> Vec<Frame> {
    let straight = vec![PlanarShape {
        length_m: 0.3,
        signed_curvature_per_m: 0.0,
    }];
    frames_of(&vec![straight; 3])
}

fn refusal(times_s: Vec<f64>) -> SelectError {
    let dir = tempfile::tempdir().unwrap();
    let spec = FilmstripSpec::new("r", times_s);
    match draw_filmstrip(&straight_frames(), &spec, &dir.path().join("r.svg")) {
        Err(DrawError::Select(e)) => e,
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn times_outside_the_log_out_of_order_or_not_finite_are_refused() {
    // The frames are at 0, 0.5 and 1 s.
    assert!(matches!(
        refusal(vec![0.5, 1.5]),
        SelectError::OutOfRange { t_s: 1.5, .. }
    ));
    assert!(matches!(
        refusal(vec![f64::NAN]),
        SelectError::OutOfRange { .. }
    ));
    assert_eq!(
        refusal(vec![0.5, 0.5]),
        SelectError::NotIncreasing { t_s: 0.5 }
    );
    assert_eq!(refusal(vec![]), SelectError::NoTimes);
    let msg = refusal(vec![2.0]).to_string();
    assert!(msg.contains("2 s") && msg.contains("1.000 s"), "{msg}");
}

#[test]
fn a_shape_the_kinematics_refuses_is_named_by_its_time() {
    let mut frames = straight_frames();
    frames[1].shape[0].length_m = -0.1;
    let dir = tempfile::tempdir().unwrap();
    let spec = FilmstripSpec::new("bad", vec![0.0, 0.5]);
    match draw_filmstrip(&frames, &spec, &dir.path().join("b.svg")) {
        Err(e @ DrawError::Shape { .. }) => assert!(e.to_string().contains("0.500 s"), "{e}"),
        other => panic!("expected a shape error, got {other:?}"),
    }
}

#[test]
fn the_default_strip_is_the_readme_width_and_has_a_round_scale_bar() {
    let spec = FilmstripSpec::new("w", vec![0.0, 0.5, 1.0, 1.5]);
    assert_eq!(spec.panel_width_px * 4, figures::DESIGN_WIDTH_PX);
    assert_eq!(figures::scale_bar_length_m(0.5), 0.2);
    assert_eq!(figures::scale_bar_length_m(0.2), 0.05);
    assert_eq!(figures::scale_bar_length_m(0.1), 0.02);
    let dir = tempfile::tempdir().unwrap();
    let strip = draw_filmstrip(
        &straight_frames(),
        &FilmstripSpec::new("w", vec![0.0, 1.0]),
        &dir.path().join("w.svg"),
    )
    .unwrap();
    assert!(strip.scale_bar_m > 0.0);
    let svg = std::fs::read_to_string(dir.path().join("w.svg")).unwrap();
    let label = if strip.scale_bar_m >= 0.01 {
        format!("\n{} cm\n", (strip.scale_bar_m * 1000.0).round() / 10.0)
    } else {
        format!("\n{} mm\n", (strip.scale_bar_m * 10_000.0).round() / 10.0)
    };
    assert!(svg.contains(&label), "scale bar label {label}");
    // Text sizes are true pixels at the design width: none under 13 px.
    for size in svg.split("font-size=\"").skip(1) {
        let px: f64 = size.split('"').next().unwrap().parse().unwrap();
        assert!(px >= 12.99, "text of {px} px");
    }
}

#[test]
fn a_figure_too_small_for_its_bands_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = FilmstripSpec {
        height_px: 100,
        ..FilmstripSpec::new("small", vec![0.0])
    };
    assert!(matches!(
        draw_filmstrip(&straight_frames(), &spec, &dir.path().join("s.svg")),
        Err(DrawError::Size { .. })
    ));
}
