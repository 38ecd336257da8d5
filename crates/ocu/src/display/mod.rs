//! The operator display: a ratatui terminal UI (so it runs over SSH too).
//!
//! [`draw`] renders one [`Snapshot`] — plain data gathered by the app each refresh — into a
//! frame; it reads no clock, socket or device, so it is tested with ratatui's `TestBackend`.
//! [`terminal`] owns the real terminal (raw mode, alternate screen, restore on exit).
//!
//! Panels, after the paper's GUI (Fig. 2):
//! - **Arm**: the planar backbone from telemetry (octarm-kin forward kinematics), one colour
//!   per section, each section labelled with its index and marks `A` active, `T` tuned,
//!   `W` wrapping, `>` the section cursor; the arm file's discs (grey clear, yellow
//!   touched, red penetrated) with a line per disc: sections touching and penetrating, wrap
//!   angle in degrees;
//! - **Mode**: the mode list like the paper's drop-down, the selected one highlighted;
//! - **Speeds** of the selected mode (requested, and what the RCS has in force);
//! - **Alpha** as a slider (gauge over the configured range);
//! - **Sections** table: sets, curvature and length per section;
//! - **Status**: link (RTT, loss, rejects), gamepad, RCS state and fault in plain words,
//!   stick and enable gate, and a one-line key hint;
//! - **Help** (`h`): every key, drawn over the arm and side panels.

pub mod arm;
pub mod contact;
pub mod terminal;

use link::{FaultReason, RcsState, Telemetry};
use ratatui::Frame;
use std::time::Duration;

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Gauge, List, ListItem, Paragraph, Row, Table, Wrap};

use crate::keyboard::KEY_HELP;
use crate::link_client::{LinkState, LinkStats};
use crate::modes::{MODES, mode_title};
use crate::operator::{CommandIntent, Gate, OperatorState};

/// Colours of sections 0, 1, 2, … (cycled).
pub const SECTION_COLOURS: [Color; 8] = [
    Color::Cyan,
    Color::Yellow,
    Color::Magenta,
    Color::Green,
    Color::LightRed,
    Color::LightBlue,
    Color::White,
    Color::LightGreen,
];

/// Gamepad status for the display.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PadStatus {
    /// A pad is in use.
    Connected(String),
    /// Gamepad support works, but no (matching) pad is connected.
    NoPad,
    /// No gamepad support, with the reason.
    Unavailable(String),
}

/// Everything one frame shows.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Operator state.
    pub operator: OperatorState,
    /// What the next command says.
    pub intent: CommandIntent,
    /// Alpha range (min, max) for the slider.
    pub alpha_range: (f32, f32),
    /// Link state.
    pub link: LinkState,
    /// Link statistics.
    pub link_stats: LinkStats,
    /// The RCS address.
    pub rcs_addr: String,
    /// Gamepad status.
    pub pad: PadStatus,
    /// Where input comes from ("gamepad + keyboard", "script FILE", …).
    pub source: String,
    /// The latest telemetry, if any.
    pub telemetry: Option<Telemetry>,
    /// How long ago the RCS was last heard from (`None`: never).
    pub telemetry_age: Option<Duration>,
    /// Height of the arm view, m: the longest the arm has been in this run (so the picture
    /// grows as the arm lengthens instead of being rescaled to fit); 0 = fit the arm.
    pub view_reach_m: f64,
    /// Where the OCU first saw each disc (`[x_m, z_m]`, telemetry order), to say how far a
    /// pushed disc has moved; empty: not shown.
    pub disc_origins_m: Vec<[f32; 2]>,
    /// The run-log file.
    pub log_path: String,
    /// Show the key help.
    pub show_help: bool,
}

/// The RCS state in plain words.
#[must_use]
pub fn rcs_state_words(state: RcsState) -> &'static str {
    match state {
        RcsState::Idle => "IDLE — waiting for an operator",
        RcsState::Armed => "ARMED — enable to move",
        RcsState::Moving => "MOVING",
        RcsState::Holding => "HOLDING — commands late, shape held",
        RcsState::Fault => "FAULT — press re-arm",
    }
}

/// The RCS state in one word.
#[must_use]
pub fn rcs_state_short(state: RcsState) -> &'static str {
    match state {
        RcsState::Idle => "idle",
        RcsState::Armed => "armed",
        RcsState::Moving => "moving",
        RcsState::Holding => "holding",
        RcsState::Fault => "fault",
    }
}

/// A fault reason in plain words.
#[must_use]
pub fn fault_words(fault: FaultReason) -> &'static str {
    match fault {
        FaultReason::None => "no fault",
        FaultReason::LinkLost => "link lost: no commands from the OCU for too long",
        FaultReason::PlantFault => "plant fault: valve or sensor problem on the arm",
        FaultReason::EStop => "emergency stop pressed",
        FaultReason::LimitViolation => "limit violation: the arm reached a safety limit",
        FaultReason::ConfigMismatch => "configuration mismatch between OCU and RCS",
        FaultReason::CommandsLate => {
            "commands arrive late: the network delay grew, or this computer slept"
        }
        FaultReason::SensorFault => {
            "sensor fault: an actuator's readings were invalid (the RCS status names it)"
        }
        FaultReason::SensorsAbsent => {
            "no sensor readings at start-up: the RCS never took control of the valves"
        }
        FaultReason::TimeStep => "the RCS's clock misbehaved (time went back or stalled)",
    }
}

/// What the RCS's e-stop does, for an e-stop fault (telemetry's `estop_vents`); empty
/// for other faults.
#[must_use]
pub fn estop_action_words(t: &Telemetry) -> &'static str {
    match (t.fault, t.estop_vents) {
        (FaultReason::EStop, true) => " (arm vented: every valve at 0)",
        (FaultReason::EStop, false) => " (shape held under control)",
        _ => "",
    }
}

/// The enable gate in plain words.
#[must_use]
pub fn gate_words(gate: Gate) -> &'static str {
    match gate {
        Gate::Open => "ENABLED",
        Gate::EnableReleased => "enable released: hold the enable button (keyboard: e) to move",
        Gate::EStopLatched => "E-STOP latched (press re-arm, keyboard: r)",
        Gate::Inactive => {
            "zeroed: no pad input for the inactivity timeout with the stick off-centre \
             (press enable again)"
        }
        Gate::PadLost => "zeroed: gamepad disconnected (press enable again)",
    }
}

fn mask_str(mask: u32, n: u8) -> String {
    (0..n)
        .map(|i| {
            if mask & (1 << i) != 0 {
                char::from(b'0' + (i % 10))
            } else {
                '·'
            }
        })
        .collect()
}

/// Draw one frame.
pub fn draw(frame: &mut Frame<'_>, snap: &Snapshot) {
    let [top, body, bottom] = Layout::vertical([
        Constraint::Length(3),
        Constraint::Min(10),
        Constraint::Length(STATUS_LINES + 2),
    ])
    .areas(frame.area());
    draw_header(frame, top, snap);
    let [arm_area, side] =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).areas(body);
    arm::draw_arm(frame, arm_area, snap);
    let [mode_area, speeds_area, alpha_area, sections_area] = Layout::vertical([
        Constraint::Length(MODES.len() as u16 + 2),
        Constraint::Length(4),
        Constraint::Length(3),
        Constraint::Min(3),
    ])
    .areas(side);
    draw_modes(frame, mode_area, snap);
    draw_speeds(frame, speeds_area, snap);
    draw_alpha(frame, alpha_area, snap);
    draw_sections(frame, sections_area, snap);
    draw_status(frame, bottom, snap);
    if snap.show_help {
        draw_help(frame, body, snap);
    }
}

/// Lines inside the status panel.
const STATUS_LINES: u16 = 4;

/// True when the RCS has not been heard from for the telemetry timeout.
fn link_lost(snap: &Snapshot) -> bool {
    snap.link == LinkState::Stale
}

fn age_words(age: Option<Duration>) -> String {
    age.map_or_else(
        || "ever".to_string(),
        |a| format!("{:.1} s", a.as_secs_f64()),
    )
}

fn draw_help(frame: &mut Frame<'_>, body: Rect, snap: &Snapshot) {
    let rows = KEY_HELP.len() as u16 + 4;
    let h = rows.min(body.height);
    let w = 58.min(body.width);
    let area = Rect {
        x: body.x + (body.width - w) / 2,
        y: body.y + (body.height - h) / 2,
        width: w,
        height: h,
    };
    let mut lines: Vec<Line<'_>> = KEY_HELP
        .iter()
        .map(|(k, a)| Line::from(format!("{k:>15}  {a}")))
        .collect();
    lines.push(Line::from(""));
    lines.push(Line::from(match &snap.pad {
        PadStatus::Connected(n) => format!("gamepad: {n} (buttons: config/ocu.toml)"),
        PadStatus::NoPad => "gamepad: none connected (plug one in)".to_string(),
        PadStatus::Unavailable(why) => format!("gamepad unavailable: {why}"),
    }));
    frame.render_widget(Clear, area);
    frame.render_widget(
        Paragraph::new(lines).wrap(Wrap { trim: false }).block(
            Block::default()
                .borders(Borders::ALL)
                .title(" Keys (h: close) "),
        ),
        area,
    );
}

fn draw_header(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let (link_text, link_style) = match snap.link {
        LinkState::Up => ("LINK UP", Style::new().fg(Color::Green)),
        LinkState::Connecting => ("CONNECTING", Style::new().fg(Color::Yellow)),
        LinkState::Stale => ("LINK LOST", Style::new().fg(Color::Red)),
    };
    let s = &snap.link_stats;
    let rtt = s.rtt_smoothed_us.map_or_else(
        || "rtt —".to_string(),
        |r| format!("rtt {:.1} ms", r as f64 / 1000.0),
    );
    let (rcs_text, rcs_style) = match &snap.telemetry {
        None => (
            "RCS: no telemetry".to_string(),
            Style::new().fg(Color::DarkGray),
        ),
        Some(t) if link_lost(snap) => (
            format!(
                "RCS: not heard from for {} (last: {})",
                age_words(snap.telemetry_age),
                rcs_state_short(t.state)
            ),
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
        Some(t) => {
            let style = match t.state {
                RcsState::Fault => Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
                RcsState::Moving => Style::new().fg(Color::Green),
                RcsState::Holding => Style::new().fg(Color::Yellow),
                _ => Style::new(),
            };
            (format!("RCS: {}", rcs_state_words(t.state)), style)
        }
    };
    let pad = match &snap.pad {
        PadStatus::Connected(n) => format!("pad: {n}"),
        PadStatus::NoPad => "pad: none connected".to_string(),
        PadStatus::Unavailable(why) => format!("pad: off ({why})"),
    };
    // The RCS loop's achieved rate (telemetry's `loop_rate_hz`; NaN: not yet known).
    let loop_rate = snap
        .telemetry
        .as_ref()
        .map(|t| t.loop_rate_hz)
        .filter(|r| r.is_finite())
        .map_or_else(String::new, |r| format!(" loop {r:.0} Hz"));
    let line = Line::from(vec![
        Span::styled(link_text, link_style.add_modifier(Modifier::BOLD)),
        Span::raw(format!(
            " {} {rtt} loss {:.1}% rej {}{loop_rate} │ ",
            snap.rcs_addr,
            s.loss_fraction() * 100.0,
            s.rejected
        )),
        Span::styled(rcs_text, rcs_style),
        Span::raw(format!(" │ {pad}")),
    ]);
    frame.render_widget(
        Paragraph::new(line).block(Block::default().borders(Borders::ALL).title(" octarm OCU ")),
        area,
    );
}

fn draw_modes(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let items: Vec<ListItem<'_>> = MODES
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let selected = *m == snap.operator.mode;
            let text = format!(
                "{} {} {}",
                if selected { "▶" } else { " " },
                i + 1,
                mode_title(*m)
            );
            let style = if selected {
                Style::new()
                    .fg(Color::Black)
                    .bg(Color::Cyan)
                    .add_modifier(Modifier::BOLD)
            } else {
                Style::new()
            };
            ListItem::new(text).style(style)
        })
        .collect();
    frame.render_widget(
        List::new(items).block(Block::default().borders(Borders::ALL).title(" Mode ")),
        area,
    );
}

fn draw_speeds(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let sp = snap.operator.mode_speeds();
    let in_force = snap.telemetry.as_ref().map_or_else(String::new, |t| {
        format!(" (RCS {:.2})", t.max_curvature_rate_per_m_s)
    });
    let in_force_l = snap.telemetry.as_ref().map_or_else(String::new, |t| {
        format!(" (RCS {:.3})", t.max_length_rate_m_s)
    });
    let text = vec![
        Line::from(format!(
            "curvature {:.2} 1/(m·s){in_force}",
            sp.curvature_rate_per_m_s
        )),
        Line::from(format!(
            "length    {:.3} m/s{in_force_l}",
            sp.length_rate_m_s
        )),
    ];
    frame.render_widget(
        Paragraph::new(text).block(Block::default().borders(Borders::ALL).title(" Max speeds ")),
        area,
    );
}

fn draw_alpha(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let (lo, hi) = snap.alpha_range;
    let a = snap.operator.alpha;
    let ratio = if hi > lo {
        f64::from((a - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    frame.render_widget(
        Gauge::default()
            .block(
                Block::default()
                    .borders(Borders::ALL)
                    .title(" Alpha (tuned sweep) "),
            )
            .gauge_style(Style::new().fg(Color::Magenta))
            .ratio(ratio)
            .label(format!(
                "α = {a:.2}  [{lo:.1} … {hi:.1}]  right bends {}",
                if snap.operator.sweep_right {
                    "RIGHT"
                } else {
                    "left"
                }
            )),
        area,
    );
}

fn draw_sections(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let op = &snap.operator;
    let n = op.section_count;
    let mut rows = Vec::new();
    for i in (0..n).rev() {
        let bit = 1u32 << i;
        let mark = |m: u32, c: &'static str| if m & bit != 0 { c } else { "·" };
        let (k, l) = snap
            .telemetry
            .as_ref()
            .and_then(|t| t.active_section_slice().get(usize::from(i)))
            .map_or(("—".to_string(), "—".to_string()), |s| {
                (
                    format!("{:+.2}", s.signed_curvature_per_m),
                    format!("{:.3}", s.length_m),
                )
            });
        let name = if i == 0 {
            format!("{i} base")
        } else if i == n - 1 {
            format!("{i} tip")
        } else {
            format!("{i}")
        };
        rows.push(
            Row::new(vec![
                (if op.cursor == i { ">" } else { " " }).to_string(),
                name,
                mark(op.active, "A").to_string(),
                mark(op.tuned, "T").to_string(),
                mark(op.wrapping, "W").to_string(),
                k,
                l,
            ])
            .style(Style::new().fg(SECTION_COLOURS[usize::from(i) % SECTION_COLOURS.len()])),
        );
    }
    let widths = [
        Constraint::Length(1),
        Constraint::Length(6),
        Constraint::Length(1),
        Constraint::Length(1),
        Constraint::Length(1),
        Constraint::Length(7),
        Constraint::Length(6),
    ];
    let header = Row::new(vec!["", "sect", "A", "T", "W", "κ 1/m", "len m"])
        .style(Style::new().add_modifier(Modifier::BOLD));
    frame.render_widget(
        Table::new(rows, widths)
            .header(header)
            .block(Block::default().borders(Borders::ALL).title(" Sections ")),
        area,
    );
}

fn draw_status(frame: &mut Frame<'_>, area: Rect, snap: &Snapshot) {
    let op = &snap.operator;
    let gate = op.gate();
    let gate_style = match gate {
        Gate::Open => Style::new().fg(Color::Green).add_modifier(Modifier::BOLD),
        Gate::EStopLatched => Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        _ => Style::new().fg(Color::Yellow),
    };
    let fault = match &snap.telemetry {
        Some(_) if link_lost(snap) => Span::styled(
            format!(
                "Link lost: nothing from the RCS for {} — is it running? (it holds, then \
                 faults; press re-arm when it is back)",
                age_words(snap.telemetry_age)
            ),
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
        Some(t) if t.link_status.commands_late => Span::styled(
            format!(
                "Commands arrive {:.0} ms late at the RCS: not used — {}",
                f64::from(t.link_status.last_excess_delay_us) / 1000.0,
                if snap.link_stats.last_new_session.is_some() {
                    "starting a new session; re-arm when it is up"
                } else {
                    "waiting for a new session"
                }
            ),
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
        Some(t) if t.state == RcsState::Fault || t.fault != FaultReason::None => Span::styled(
            format!(
                "Fault: {}{} — press re-arm (keyboard: r)",
                fault_words(t.fault),
                estop_action_words(t)
            ),
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
        Some(t) if t.state == RcsState::Armed && snap.intent.enable => Span::styled(
            "RCS waits for an enable release: release enable, then press it again",
            Style::new().fg(Color::Yellow),
        ),
        _ => Span::raw(""),
    };
    let n = op.section_count;
    let lines = vec![
        Line::from(vec![
            Span::styled(gate_words(gate), gate_style),
            Span::raw(format!(
                " │ stick x {:+.2} y {:+.2} │ sent x {:+.2} y {:+.2}",
                op.stick_x, op.stick_y, snap.intent.stick_x, snap.intent.stick_y
            )),
        ]),
        Line::from(fault),
        Line::from(format!(
            "active {} tuned {} wrapping {} │ input: {} │ log: {}",
            mask_str(op.active, n),
            mask_str(op.tuned, n),
            mask_str(op.wrapping, n),
            snap.source,
            snap.log_path
        )),
        Line::from(
            "h: all keys · e: enable · arrows: stick · Tab: mode · x: E-STOP · r: re-arm · q: quit",
        ),
    ];
    // No wrapping: each line keeps its row (a long line is cut at the edge rather than
    // pushing the key hint out of the panel).
    frame.render_widget(
        Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title(" Status ")),
        area,
    );
}
