//! Properties of the pure mapping and operator core, over random event sequences.

use std::time::Duration;

use ocu::input::{Action, InputEvent, PadAxis, PadButton, Setting};
use ocu::mapping::{Deadzone, PadMapping};
use ocu::operator::{MODES, OperatorConfig, OperatorState, all_sections};
use ocu::time::MonoTime;
use proptest::prelude::*;

fn cfg() -> OperatorConfig {
    OperatorConfig::default()
}

fn arb_action() -> impl Strategy<Value = Action> {
    (0..Action::ALL.len()).prop_map(|i| Action::ALL[i])
}

fn arb_event() -> impl Strategy<Value = InputEvent> {
    prop_oneof![
        (0..PadAxis::ALL.len(), -1.5f32..1.5).prop_map(|(i, value)| InputEvent::PadAxis {
            axis: PadAxis::ALL[i],
            value
        }),
        (0..PadButton::ALL.len(), any::<bool>()).prop_map(|(i, pressed)| InputEvent::PadButton {
            button: PadButton::ALL[i],
            pressed
        }),
        (-1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y)| InputEvent::Stick { x, y }),
        (arb_action(), any::<bool>())
            .prop_map(|(action, pressed)| InputEvent::Action { action, pressed }),
        any::<f32>().prop_map(|a| InputEvent::Set {
            setting: Setting::Alpha(a)
        }),
        any::<u32>().prop_map(|m| InputEvent::Set {
            setting: Setting::Active(m)
        }),
        (0..MODES.len()).prop_map(|i| InputEvent::Set {
            setting: Setting::Mode(MODES[i])
        }),
        Just(InputEvent::PadDisconnected),
        Just(InputEvent::PadConnected { name: "pad".into() }),
    ]
}

fn run(events: &[(u64, InputEvent)], n: u8) -> (OperatorState, MonoTime) {
    let c = cfg();
    let mut t = MonoTime::ZERO;
    let mut s = OperatorState::new(&c, n, t);
    for (dt_ms, e) in events {
        t = t.saturating_add(Duration::from_millis(*dt_ms));
        s = s.apply(&c, e, t).tick(&c, t);
    }
    (s, t)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// The deadzone output is continuous: close inputs give close outputs, including across
    /// the deadzone edge (Lipschitz bound 1/(1-r) with a small allowance for the radial
    /// rescaling).
    #[test]
    fn deadzone_is_continuous(r in 0.0f32..0.5, x in -1.0f32..1.0, y in -1.0f32..1.0, dx in -1e-3f32..1e-3, dy in -1e-3f32..1e-3) {
        let dz = Deadzone::new(r).unwrap();
        let (a, b) = dz.apply(x, y);
        let (c, d) = dz.apply(x + dx, y + dy);
        let out = (a - c).hypot(b - d);
        let inp = dx.hypot(dy);
        prop_assert!(out <= inp * 3.0 / (1.0 - r) + 1e-5, "out {out} in {inp}");
    }

    /// At the deadzone edge the output is (close to) zero; inside it is exactly zero;
    /// magnitude never exceeds 1; direction is kept.
    #[test]
    fn deadzone_edge_zero_inside_zero_bounded(r in 0.01f32..0.5, theta in 0.0f32..std::f32::consts::TAU, m in 0.0f32..1.5) {
        let dz = Deadzone::new(r).unwrap();
        let (ex, ey) = dz.apply(r * 1.0001 * theta.cos(), r * 1.0001 * theta.sin());
        prop_assert!(ex.hypot(ey) < 1e-3);
        let (x, y) = dz.apply(m * theta.cos(), m * theta.sin());
        if m <= r { prop_assert_eq!((x, y), (0.0, 0.0)); }
        prop_assert!(x.hypot(y) <= 1.0 + 1e-5);
        if m > r + 0.01 {
            let dot = x * theta.cos() + y * theta.sin();
            prop_assert!(dot > 0.0);
        }
    }

    /// Inversion negates the shaped axis exactly.
    #[test]
    fn inversion_negates(x in -1.0f32..1.0, y in -1.0f32..1.0) {
        let m = PadMapping::default();
        let inv = PadMapping { invert_x: true, invert_y: true, ..m };
        let (a, b) = m.shape_stick(x, y);
        let (c, d) = inv.shape_stick(x, y);
        prop_assert_eq!((a, b), (-c, -d));
    }

    /// Enable gating: whatever the events, a command carries motion only if enable is
    /// held and nothing is latched; otherwise the stick is exactly zero and enable false.
    #[test]
    fn enable_gating(events in prop::collection::vec((0u64..300, arb_event()), 0..60)) {
        let (s, t) = run(&events, 3);
        let i = s.intent(t);
        let open = s.enable_held && !s.estop_latched && !s.inactive_tripped && !s.pad_lost;
        prop_assert_eq!(i.enable, open);
        if !open {
            prop_assert_eq!((i.stick_x, i.stick_y), (0.0, 0.0));
        }
        prop_assert!(i.stick_x.is_finite() && i.stick_x.abs() <= 1.0);
        prop_assert!(i.stick_y.is_finite() && i.stick_y.abs() <= 1.0);
        prop_assert!(!(i.estop && i.enable));
    }

    /// Alpha always stays in the configured range, whatever is pressed or set.
    #[test]
    fn alpha_clamped(events in prop::collection::vec((0u64..50, arb_event()), 0..80)) {
        let c = cfg();
        let (s, _) = run(&events, 3);
        prop_assert!(f64::from(s.alpha) >= c.alpha.range.min() - 1e-6);
        prop_assert!(f64::from(s.alpha) <= c.alpha.range.max() + 1e-6);
    }

    /// Section sets never name sections the arm does not have; the cursor stays on the arm.
    #[test]
    fn masks_within_arm(n in 1u8..=16, events in prop::collection::vec((0u64..50, arb_event()), 0..80)) {
        let (s, t) = run(&events, n);
        let i = s.intent(t);
        let all = all_sections(n);
        prop_assert_eq!(i.active_sections & !all, 0);
        prop_assert_eq!(i.tuned_sections & !all, 0);
        prop_assert_eq!(i.wrapping_sections & !all, 0);
        prop_assert!(i.direct_section < n);
        prop_assert!(i.max_curvature_rate_per_m_s >= 0.0 && i.max_length_rate_m_s >= 0.0);
    }

    /// Disconnect → zero and enable dropped, and stale pad axes are never reused: after a
    /// disconnect and reconnect the stick reads zero until the pad reports new values.
    #[test]
    fn disconnect_zeroes(events in prop::collection::vec((0u64..50, arb_event()), 0..40), x in -1.0f32..1.0, y in -1.0f32..1.0) {
        let c = cfg();
        let (mut s, t) = run(&events, 3);
        s = s.apply(&c, &InputEvent::PadAxis { axis: PadAxis::LeftStickX, value: x }, t);
        s = s.apply(&c, &InputEvent::PadAxis { axis: PadAxis::LeftStickY, value: y }, t);
        s = s.apply(&c, &InputEvent::PadDisconnected, t);
        let i = s.intent(t);
        prop_assert_eq!((i.stick_x, i.stick_y, i.enable), (0.0, 0.0, false));
        s = s.apply(&c, &InputEvent::PadConnected { name: "pad".into() }, t);
        s = s.apply(&c, &InputEvent::PadButton { button: PadButton::LeftShoulder, pressed: true }, t);
        // A new axis event for y only: x must not come back from the cache.
        s = s.apply(&c, &InputEvent::PadAxis { axis: PadAxis::LeftStickY, value: 0.0 }, t);
        prop_assert_eq!(s.stick_x, 0.0);
    }

    /// Inactivity: with the stick off-centre and no event for the timeout, the command goes
    /// to zero and enable drops; before the timeout nothing changes.
    #[test]
    fn inactivity_zeroes(x in 0.3f32..1.0, quiet_ms in 0u64..5000) {
        let c = cfg();
        let timeout = c.inactivity_timeout.unwrap();
        let t0 = MonoTime::from_micros(1_000_000);
        let mut s = OperatorState::new(&c, 3, t0);
        s = s.apply(&c, &InputEvent::Action { action: Action::Enable, pressed: true }, t0);
        s = s.apply(&c, &InputEvent::Stick { x, y: 0.0 }, t0);
        let t1 = t0.saturating_add(Duration::from_millis(quiet_ms));
        let s1 = s.tick(&c, t1);
        let i = s1.intent(t1);
        if Duration::from_millis(quiet_ms) >= timeout {
            prop_assert_eq!((i.stick_x, i.enable), (0.0, false));
            prop_assert!(s1.inactive_tripped);
        } else {
            prop_assert_eq!((i.stick_x, i.enable), (x, true));
        }
    }

    /// The core is deterministic: the same events give the same state.
    #[test]
    fn deterministic(events in prop::collection::vec((0u64..100, arb_event()), 0..40)) {
        prop_assert_eq!(run(&events, 3), run(&events, 3));
    }
}

#[test]
fn hat_as_axis_steps_alpha_once_per_push() {
    let c = cfg();
    let t = MonoTime::ZERO;
    let mut s = OperatorState::new(&c, 3, t);
    let a0 = s.alpha;
    for v in [0.2, 0.8, 1.0, 0.9, 0.0] {
        s = s.apply(
            &c,
            &InputEvent::PadAxis {
                axis: PadAxis::DPadY,
                value: v,
            },
            t,
        );
    }
    assert_eq!(f64::from(s.alpha), c.alpha.range.step_up(f64::from(a0)));
}

#[test]
fn pad_buttons_go_through_the_mapping() {
    let c = cfg();
    let t = MonoTime::ZERO;
    let mut s = OperatorState::new(&c, 3, t);
    s = s.apply(
        &c,
        &InputEvent::PadButton {
            button: PadButton::LeftShoulder,
            pressed: true,
        },
        t,
    );
    s = s.apply(
        &c,
        &InputEvent::PadAxis {
            axis: PadAxis::LeftStickX,
            value: 1.0,
        },
        t,
    );
    let i = s.intent(t);
    assert!(i.enable);
    assert!((i.stick_x - 1.0).abs() < 1e-6);
    s = s.apply(
        &c,
        &InputEvent::PadButton {
            button: PadButton::LeftShoulder,
            pressed: false,
        },
        t,
    );
    let i = s.intent(t);
    assert!(
        !i.enable && i.stick_x == 0.0,
        "releasing the deadman stops motion even with the stick held"
    );
}
