//! The display rendered with ratatui's TestBackend: the arm and every panel are there.

use link::{DiscTelemetry, FaultReason, RcsState, SectionTelemetry, Telemetry};
use ocu::display::{PadStatus, Snapshot, draw};
use ocu::link_client::{LinkMonitor, LinkState};
use ocu::operator::{OperatorConfig, OperatorState};
use ocu::time::MonoTime;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use std::time::Duration;

fn text(term: &Terminal<TestBackend>) -> String {
    let buf = term.backend().buffer();
    let w = buf.area.width as usize;
    let cells: Vec<&str> = buf.content().iter().map(|c| c.symbol()).collect();
    cells
        .chunks(w)
        .map(|row| row.concat())
        .collect::<Vec<_>>()
        .join("\n")
}

fn snapshot(telemetry: Option<Telemetry>) -> Snapshot {
    let cfg = OperatorConfig::default();
    let op = OperatorState::new(&cfg, 3, MonoTime::ZERO);
    let mut m = LinkMonitor::new(Duration::from_millis(500), Duration::from_secs(1));
    m.on_welcome(MonoTime::ZERO);
    m.on_telemetry(1, 1, MonoTime::from_micros(2500));
    Snapshot {
        operator: op,
        intent: op.intent(MonoTime::ZERO),
        alpha_range: (0.0, 5.0),
        link: LinkState::Up,
        link_stats: m.stats,
        rcs_addr: "127.0.0.1:47800".into(),
        pad: PadStatus::Connected("Test Pad".into()),
        source: "gamepad + keyboard".into(),
        telemetry,
        telemetry_age: Some(Duration::from_millis(20)),
        view_reach_m: 0.0,
        disc_origins_m: Vec::new(),
        log_path: "logs/ocu-x.mcap".into(),
        show_help: false,
    }
}

fn telemetry(state: RcsState, fault: FaultReason) -> Telemetry {
    let mut t = Telemetry {
        state,
        fault,
        section_count: 3,
        ..Telemetry::default()
    };
    for (i, k) in [0.5f32, 2.0, 4.0].iter().enumerate() {
        t.sections[i] = SectionTelemetry {
            length_m: 0.3,
            signed_curvature_per_m: *k,
            ..SectionTelemetry::default()
        };
    }
    t
}

#[test]
fn panels_and_arm_are_drawn() {
    let mut term = Terminal::new(TestBackend::new(120, 36)).unwrap();
    let snap = snapshot(Some(telemetry(RcsState::Moving, FaultReason::None)));
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    for want in [
        "octarm OCU",
        "LINK UP",
        "RCS: MOVING",
        "pad: Test Pad",
        " Mode ",
        "Wrap and pull",
        "Corralling sweep",
        "Tuned sweep",
        "▶ 2 Wrap and pull",
        " Max speeds ",
        "curvature 2.00",
        " Alpha (tuned sweep) ",
        "α = 1.00",
        " Sections ",
        "2 tip",
        "0 base",
        "+4.00",
        " Status ",
        "enable released",
        "E-STOP",
        " Arm ",
    ] {
        assert!(s.contains(want), "missing {want:?} in\n{s}");
    }
    // The arm: braille dots on the canvas, and the tip label with its marks
    // (cursor, active, tuned, wrapping).
    assert!(
        s.chars().any(|c| ('\u{2801}'..='\u{28FF}').contains(&c)),
        "no backbone drawn\n{s}"
    );
    assert!(s.contains(">2ATW"), "tip label missing\n{s}");
    assert!(
        s.contains("0A") && s.contains("1A"),
        "section labels missing\n{s}"
    );
}

#[test]
fn arm_bends_right_for_positive_curvature() {
    // With positive curvature the tip label sits right of the base column.
    let mut term = Terminal::new(TestBackend::new(120, 36)).unwrap();
    term.draw(|f| {
        draw(
            f,
            &snapshot(Some(telemetry(RcsState::Moving, FaultReason::None))),
        )
    })
    .unwrap();
    let s = text(&term);
    let tip_col = s
        .lines()
        .find_map(|l| l.find(">2ATW").map(|c| l[..c].chars().count()))
        .unwrap();
    // Arm panel is the left 55 % (66 columns); its centre is at ~33.
    assert!(tip_col > 34, "tip at column {tip_col}\n{s}");
}

#[test]
fn fault_in_plain_words_and_waiting_without_telemetry() {
    let mut term = Terminal::new(TestBackend::new(120, 36)).unwrap();
    term.draw(|f| {
        draw(
            f,
            &snapshot(Some(telemetry(RcsState::Fault, FaultReason::LinkLost))),
        )
    })
    .unwrap();
    let s = text(&term);
    assert!(s.contains("FAULT — press re-arm"), "{s}");
    assert!(s.contains("link lost: no commands"), "{s}");
    term.draw(|f| draw(f, &snapshot(None))).unwrap();
    let s = text(&term);
    assert!(s.contains("waiting for telemetry"), "{s}");
    assert!(s.contains("RCS: no telemetry"), "{s}");
}

#[test]
fn small_terminal_does_not_panic() {
    for (w, h) in [(20, 8), (1, 1), (40, 12)] {
        let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
        term.draw(|f| {
            draw(
                f,
                &snapshot(Some(telemetry(RcsState::Armed, FaultReason::None))),
            )
        })
        .unwrap();
    }
}

#[test]
fn key_hint_and_full_help_fit_on_a_40_row_terminal() {
    // Without help, the one-line key hint is visible; with help, every key is listed.
    let mut term = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut snap = snapshot(Some(telemetry(RcsState::Armed, FaultReason::None)));
    snap.show_help = false;
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    assert!(s.contains("h: all keys"), "key hint missing\n{s}");
    assert!(s.contains("keyboard: e"), "enable hint missing\n{s}");
    snap.show_help = true;
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    for (keys, action) in ocu::keyboard::KEY_HELP {
        assert!(
            s.contains(&format!("{keys:>15}  {action}")),
            "help row {keys:?} missing\n{s}"
        );
    }
}

#[test]
fn link_loss_is_shown_in_plain_words_not_the_last_state() {
    let mut term = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut snap = snapshot(Some(telemetry(RcsState::Moving, FaultReason::None)));
    snap.link = LinkState::Stale;
    snap.telemetry_age = Some(Duration::from_millis(3400));
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    assert!(s.contains("LINK LOST"), "{s}");
    assert!(s.contains("not heard from for 3.4 s (last: moving)"), "{s}");
    assert!(
        !s.contains("RCS: MOVING"),
        "stale state shown as current\n{s}"
    );
    assert!(s.contains("is it running?"), "{s}");
}

#[test]
fn fault_line_is_not_pushed_out_by_a_long_gate_line() {
    let mut term = Terminal::new(TestBackend::new(100, 40)).unwrap();
    let snap = snapshot(Some(telemetry(
        RcsState::Fault,
        FaultReason::LimitViolation,
    )));
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    assert!(s.contains("Fault: limit violation"), "{s}");
    assert!(s.contains("h: all keys"), "{s}");
}

#[test]
fn arm_view_keeps_its_scale_so_lengthening_shows() {
    // The same 0.3 m arm drawn in a view sized for 1.2 m is about a quarter as tall as when
    // the view fits it.
    fn rows_with_dots(s: &str) -> usize {
        s.lines()
            .filter(|l| {
                l.chars()
                    .take(60)
                    .any(|c| ('\u{2801}'..='\u{28FF}').contains(&c))
            })
            .count()
    }
    let mut t = telemetry(RcsState::Armed, FaultReason::None);
    for s in &mut t.sections[..3] {
        s.length_m = 0.1;
        s.signed_curvature_per_m = 0.0;
    }
    let mut term = Terminal::new(TestBackend::new(120, 40)).unwrap();
    let mut snap = snapshot(Some(t));
    term.draw(|f| draw(f, &snap)).unwrap();
    let fit = rows_with_dots(&text(&term));
    snap.view_reach_m = 1.2;
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    let fixed = rows_with_dots(&s);
    assert!(
        fixed * 2 < fit,
        "fit {fit} rows, fixed view {fixed} rows\n{s}"
    );
    assert!(s.contains("0.300 m"), "arm length in the title\n{s}");
}

/// Telemetry that says the commands arrive late: the operator reads it, by how much, and
/// that a new session is being started.
#[test]
fn late_commands_are_shown_with_the_lateness_and_the_new_session() {
    let mut term = Terminal::new(TestBackend::new(160, 36)).unwrap();
    let mut t = telemetry(RcsState::Fault, FaultReason::CommandsLate);
    t.link_status.commands_late = true;
    t.link_status.last_excess_delay_us = 152_000;
    let mut snap = snapshot(Some(t));
    snap.link_stats.last_new_session = Some(ocu::link_client::NewSessionReason::CommandsLate);
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    assert!(s.contains("Commands arrive 152 ms late"), "{s}");
    assert!(s.contains("starting a new session"), "{s}");
    // Once the new session's commands are used, the fault itself is shown in words.
    let mut t = telemetry(RcsState::Fault, FaultReason::CommandsLate);
    t.link_status.commands_late = false;
    let snap = snapshot(Some(t));
    term.draw(|f| draw(f, &snap)).unwrap();
    let s = text(&term);
    assert!(s.contains("commands arrive late"), "{s}");
    assert!(s.contains("press re-arm"), "{s}");
}

/// The tuned sweep's side is shown with alpha.
#[test]
fn the_tuned_sweep_side_is_shown() {
    let mut term = Terminal::new(TestBackend::new(160, 36)).unwrap();
    let mut snap = snapshot(Some(telemetry(RcsState::Moving, FaultReason::None)));
    term.draw(|f| draw(f, &snap)).unwrap();
    assert!(text(&term).contains("right bends left"));
    snap.operator.sweep_right = true;
    term.draw(|f| draw(f, &snap)).unwrap();
    assert!(text(&term).contains("right bends RIGHT"));
}

/// Telemetry of the arm with a penetrated disc on its right and a clear one on its left.
fn telemetry_with_discs() -> Telemetry {
    let mut t = telemetry(RcsState::Moving, FaultReason::None);
    t.disc_count = 2;
    t.discs[0] = DiscTelemetry {
        centre_x_m: 0.3,
        centre_z_m: 0.6,
        radius_m: 0.1,
        touching: 0b110,
        penetrating: 0b100,
        min_clearance_m: -0.004,
        wrap_rad: 1.0,
    };
    t.discs[1] = DiscTelemetry {
        centre_x_m: -0.4,
        centre_z_m: 0.3,
        radius_m: 0.05,
        touching: 0,
        penetrating: 0,
        min_clearance_m: 0.3,
        wrap_rad: 0.0,
    };
    t
}

#[test]
fn discs_are_drawn_in_the_arm_panel_with_their_contact() {
    let mut term = Terminal::new(TestBackend::new(120, 36)).unwrap();
    term.draw(|f| draw(f, &snapshot(Some(telemetry_with_discs()))))
        .unwrap();
    let s = text(&term);
    if std::env::var_os("OCU_PRINT_DISPLAY").is_some() {
        println!("{s}");
    }
    assert!(
        s.contains("disc 0: touching 1,2 · penetrating 2 (4.0 mm) · wrap +57.3°"),
        "{s}"
    );
    assert!(s.contains("disc 1: clear by 0.300 m · wrap +0.0°"), "{s}");
    // A disc the rod plant has pushed says how far it moved since the OCU first saw it.
    let mut moved = snapshot(Some(telemetry_with_discs()));
    moved.disc_origins_m = vec![[0.25, 0.6], [-0.4, 0.3]];
    let mut term2 = Terminal::new(TestBackend::new(120, 36)).unwrap();
    term2.draw(|f| draw(f, &moved)).unwrap();
    let m = text(&term2);
    assert!(m.contains("disc 0 moved 50 mm: touching 1,2"), "{m}");
    assert!(m.contains("disc 1: clear by 0.300 m"), "not moved: {m}");
    // The rims: red (penetrated) right of the base column, grey (clear) left of it, both
    // inside the arm panel (the left 66 columns).
    let buf = term.backend().buffer();
    let cols_with = |colour: Color| -> Vec<u16> {
        (0..buf.area.height)
            .flat_map(|y| (1..65).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let c = &buf[(x, y)];
                c.fg == colour
                    && c.symbol()
                        .chars()
                        .all(|ch| ('\u{2801}'..='\u{28ff}').contains(&ch))
            })
            .map(|(x, _)| x)
            .collect()
    };
    let red = cols_with(Color::Red);
    let grey = cols_with(Color::DarkGray);
    assert!(
        !red.is_empty() && red.iter().all(|&x| x > 33),
        "red rim at {red:?}\n{s}"
    );
    assert!(grey.iter().any(|&x| x < 30), "grey rim at {grey:?}\n{s}");
    // Without discs there is no disc line and no red.
    term.draw(|f| {
        draw(
            f,
            &snapshot(Some(telemetry(RcsState::Moving, FaultReason::None))),
        )
    })
    .unwrap();
    assert!(!text(&term).contains("disc 0"));
    // Small terminals with discs do not panic.
    for (w, h) in [(20, 8), (1, 1), (40, 6)] {
        let mut term = Terminal::new(TestBackend::new(w, h)).unwrap();
        term.draw(|f| draw(f, &snapshot(Some(telemetry_with_discs()))))
            .unwrap();
    }
}

/// Protocol v4: the e-stop action the RCS applies (telemetry's `estop_vents`) and the
/// loop's achieved rate (`loop_rate_hz`) are shown.
#[test]
fn the_estop_action_and_the_loop_rate_are_shown() {
    let mut term = Terminal::new(TestBackend::new(140, 36)).unwrap();
    for (vents, want) in [(true, "arm vented"), (false, "shape held")] {
        let mut t = telemetry(RcsState::Fault, FaultReason::EStop);
        t.estop_vents = vents;
        t.loop_rate_hz = 412.4;
        term.draw(|f| draw(f, &snapshot(Some(t)))).unwrap();
        let s = text(&term);
        assert!(s.contains(want), "{s}");
        assert!(s.contains("loop 412 Hz"), "{s}");
    }
    // Another fault says nothing about the e-stop; an unknown rate is not shown.
    let mut t = telemetry(RcsState::Fault, FaultReason::LinkLost);
    t.estop_vents = true;
    t.loop_rate_hz = f32::NAN;
    term.draw(|f| draw(f, &snapshot(Some(t)))).unwrap();
    let s = text(&term);
    assert!(!s.contains("vented") && !s.contains(" Hz │"), "{s}");
}
