//! A recorded run drawn and checked against its own log: the real RCS loop (emulated plant)
//! driven by the real OCU replaying a short wrap-and-pull script on loopback (about 5 s of
//! real time), read back through `log_source`, drawn as a filmstrip, and then:
//! - every panel shows the frame nearest its time;
//! - the drawn backbone is the forward kinematics of the logged shape at that time (the tip
//!   against `octarm_kin::forward::tip_pose`, every section end against
//!   `forward::section_end_poses`: closed forms, not the sampler the drawing uses);
//! - the SVG's tip marker sits at the panel's pixel map of that tip, and the map has one
//!   scale across and up;
//! - the panels name the stick the script held between them;
//! - the arm moved (so the checks above are not about a straight arm at rest).

use std::path::Path;

use figures::{FilmstripSpec, StickDirection, draw_filmstrip, read_run};
use octarm_kin::forward;

mod svg_circles;

const SCRIPT: &str = "\
0.0 mode wrap_and_pull
0.0 active all
0.0 wrapping none
0.2 enable down
0.2 stick 0 1
1.7 stick 0 0
1.7 wrapping 2
1.8 stick 1 0
3.3 stick 0 0
3.5 enable up
3.8 end
";

/// Records the script; a run the RCS faulted in (e.g. `commands late` when this shared
/// machine stalls the OCU) is recorded again, up to three times, saying so: this test is
/// about the drawing, the RCS's own tests are about its faults.
fn record_with_retries(script: &Path, logs: &Path) -> std::path::PathBuf {
    for attempt in 1..=3 {
        match figures::record::record(None, script, logs) {
            Ok(log) => return log,
            Err(e @ figures::record::RecordError::Faulted { .. }) if attempt < 3 => {
                eprintln!("attempt {attempt}: {e}; recording again");
            }
            Err(e) => panic!("recording failed: {e}"),
        }
    }
    unreachable!("the last attempt returns or panics")
}

#[test]
fn a_recorded_run_is_drawn_where_the_log_says_the_arm_was() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("reach-wrap.txt");
    std::fs::write(&script, SCRIPT).unwrap();
    let log = record_with_retries(&script, &dir.path().join("logs"));
    let run = read_run(&log).expect("read the log");
    assert!(run.arm_name.contains("OctArm"), "{}", run.arm_name);
    // Frames are the log's checkpoints (every 25th tick: 20 per second at 500 Hz).
    assert!(run.frames.len() > 50, "{} frames", run.frames.len());

    let times = [0.2, 1.7, 3.3];
    let out = dir.path().join("strip.svg");
    let strip = draw_filmstrip(
        &run.frames,
        &FilmstripSpec::new("test", times.to_vec()),
        &out,
    )
    .expect("draw");
    let svg = std::fs::read_to_string(&out).unwrap();
    let markers = svg_circles::filled(&svg);
    assert_eq!(strip.panels.len(), times.len());

    for (panel, &t_s) in strip.panels.iter().zip(&times) {
        let frame = &run.frames[panel.frame_index];
        // The nearest frame: within half a checkpoint interval of the asked time (25 ms at
        // 500 Hz and every 25th tick; a loaded machine can skip a few ticks more).
        assert!((frame.t_s - t_s).abs() < 0.05, "{} vs {t_s}", frame.t_s);
        assert_eq!(panel.t_s, frame.t_s);

        let tip = forward::tip_pose(&frame.shape)
            .expect("logged shape")
            .translation
            .vector;
        assert!(tip[1].abs() < 1e-12, "planar arm off its plane: {tip:?}");
        assert!(
            (panel.tip_m.0 - tip[0]).abs() < 1e-9 && (panel.tip_m.1 - tip[2]).abs() < 1e-9,
            "{}: drawn tip {:?}, forward kinematics {tip:?}",
            panel.label,
            panel.tip_m
        );
        let mut ends = vec![forward::Pose::identity(); frame.shape.len()];
        forward::section_end_poses(&frame.shape, &mut ends).unwrap();
        assert_eq!(panel.sections_m.len(), frame.shape.len());
        for (line, end) in panel.sections_m.iter().zip(&ends) {
            let e = end.translation.vector;
            let last = line.last().unwrap();
            assert!((last.0 - e[0]).abs() < 1e-9 && (last.1 - e[2]).abs() < 1e-9);
        }
        assert_eq!(panel.sections_m[0][0], (0.0, 0.0), "base not at the origin");

        let px = panel.map.to_px(panel.tip_m);
        assert!(
            markers.contains(&px),
            "{}: no tip marker at {px:?} in the SVG (filled circles: {markers:?})",
            panel.label
        );
        let z_scale = f64::from(panel.map.y_px.0 - panel.map.y_px.1)
            / (panel.map.window.z_m.1 - panel.map.window.z_m.0);
        assert!((z_scale / panel.map.px_per_m() - 1.0).abs() < 0.01);
    }

    // What the script held between the panels.
    assert_eq!(strip.panels[1].stick, StickDirection::Up);
    assert_eq!(strip.panels[2].stick, StickDirection::Right);
    assert_eq!(strip.panels[2].mode, "wrap-and-pull");
    for (k, p) in strip.panels.iter().enumerate() {
        let r = figures::STICK_ICON_RADIUS_PX;
        let (cx, _) = p.stick_icon_px;
        assert!(
            cx - r >= p.bounds_px.0 && cx + r <= p.bounds_px.1,
            "panel {k}: icon at {cx} outside {:?}",
            p.bounds_px
        );
        let changed = k == 0 || strip.panels[k - 1].mode != p.mode;
        assert_eq!(p.mode_shown, changed && !p.mode.is_empty(), "panel {k}");
    }
    // The arm reached (longer) and wrapped (the tip section curved right).
    let first = &run.frames[strip.panels[0].frame_index].shape;
    let last = &run.frames[strip.panels[2].frame_index].shape;
    assert!(
        last[0].length_m > first[0].length_m + 0.005,
        "{first:?} -> {last:?}"
    );
    assert!(last[2].signed_curvature_per_m > first[2].signed_curvature_per_m + 0.3);
    let moved = strip.panels[2].tip_m.0 - strip.panels[0].tip_m.0;
    assert!(moved > 0.005, "the tip moved {moved} m to the right");
    assert!(Path::new(&out).metadata().unwrap().len() < 100_000);
}
