//! Tests of the whole RCS file: the shipped defaults, and that a bad value in any table is
//! refused with its dotted key and line.

use super::*;
use crate::timing::WaitMode;

#[test]
fn builtin_config_is_valid() {
    let c = RcsConfig::builtin().expect("shipped config must be valid");
    assert_eq!(c.arm.section_count(), 3);
    assert_eq!(c.link.bind.to_string(), "127.0.0.1:47800");
    assert_eq!(c.watchdog.stale_ms, 100.0);
    assert_eq!(c.watchdog.lost_ms, 500.0);
    assert_eq!(c.watchdog, WatchdogConfig::DEFAULT);
    let PlantConfig::Emulated(e) = c.plant else {
        panic!("emulated")
    };
    assert_eq!(e.initial_stroke_fraction, 0.5);
    assert!(matches!(c.plant, PlantConfig::Emulated(_)));
}

/// The code's defaults (used for keys left out) are exactly the shipped file's values.
#[test]
fn defaults_equal_the_shipped_file() {
    let mut minimal =
        RcsConfig::from_strs("arm = \"octarm-v.toml\"\n", BUILTIN_ARM_TOML).expect("valid");
    let shipped = RcsConfig::builtin().expect("valid");
    // Only the text (kept for the run log) differs.
    minimal.source_text.clone_from(&shipped.source_text);
    assert_eq!(minimal, shipped);
}

#[test]
fn delay_bound_defaults_to_the_stale_timeout() {
    let c = RcsConfig::from_strs(
        "arm = \"x.toml\"\n[watchdog]\nstale_ms = 60\n",
        BUILTIN_ARM_TOML,
    )
    .expect("valid");
    assert_eq!(c.watchdog.max_command_delay_ms, 60.0);
    assert_eq!(c.watchdog.max_command_delay_us(), 60_000);
    let c = RcsConfig::from_strs(
        "arm = \"x.toml\"\n[watchdog]\nmax_command_delay_ms = 40\nclock_drift_ppm = 50\n",
        BUILTIN_ARM_TOML,
    )
    .expect("valid");
    assert_eq!(
        (
            c.watchdog.stale_ms,
            c.watchdog.max_command_delay_ms,
            c.watchdog.clock_drift_ppm
        ),
        (100.0, 40.0, 50)
    );
}

fn rcs_err(extra: &str) -> ConfigError {
    let src = format!("arm = \"x.toml\"\n{extra}");
    RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect_err("must be refused")
}

#[test]
fn wait_mode_is_parsed_and_checked_with_positions() {
    let ok = |extra: &str| {
        let src = format!("arm = \"x.toml\"\n{extra}");
        RcsConfig::from_strs(&src, BUILTIN_ARM_TOML).expect("valid")
    };
    assert_eq!(ok("").loop_.wait, WaitMode::Sleep);
    assert_eq!(
        ok("[loop]\nrate_hz = 1000\nwait = \"hybrid\"\nspin_us = 150\n")
            .loop_
            .wait,
        WaitMode::Hybrid { spin_ns: 150_000 }
    );
    // The default spin is capped at half a period.
    assert_eq!(
        ok("[loop]\nrate_hz = 10000\nwait = \"hybrid\"\n")
            .loop_
            .wait,
        WaitMode::Hybrid { spin_ns: 50_000 }
    );
    let e = rcs_err("[loop]\nwait = \"yield\"\n");
    assert_eq!((e.key(), e.line()), (Some("loop.wait"), Some(3)));
    assert!(
        e.to_string().starts_with("<built-in>:3:8: `loop.wait`"),
        "{e}"
    );
    let e = rcs_err("[loop]\nrate_hz = 1000\nwait = \"hybrid\"\nspin_us = 2000\n");
    assert_eq!((e.key(), e.line()), (Some("loop.spin_us"), Some(5)));
    let e = rcs_err("[loop]\nspin_us = 100\n");
    assert_eq!((e.key(), e.line()), (Some("loop.spin_us"), Some(3)));
    assert!(e.to_string().contains("only used with"), "{e}");
}

#[test]
fn rcs_semantic_errors() {
    let e = rcs_err("[controller]\nhold_engage_m = 0.001\nhold_release_m = 0.0005\n");
    assert_eq!(
        (e.key(), e.line()),
        (Some("controller.hold_release_m"), Some(4))
    );
    let e = rcs_err("[controller]\nhold_after_s = -1.0\n");
    assert_eq!(
        (e.key(), e.line()),
        (Some("controller.hold_after_s"), Some(3))
    );
    let e = rcs_err("[watchdog]\nstale_ms = 600\nlost_ms = 500\n");
    assert_eq!((e.key(), e.line()), (Some("watchdog.lost_ms"), Some(4)));
    let e = rcs_err("[link]\nbind = \"nowhere\"\n");
    assert_eq!((e.key(), e.line()), (Some("link.bind"), Some(3)));
    let e = rcs_err("[safety]\nestop_action = \"explode\"\n");
    assert_eq!((e.key(), e.line()), (Some("safety.estop_action"), Some(3)));
    let e = rcs_err("[loop]\nrate_hz = -5\n");
    assert_eq!((e.key(), e.line()), (Some("loop.rate_hz"), Some(3)));
    let e = rcs_err("[plant]\nkind = \"warp\"\n");
    assert_eq!((e.key(), e.line()), (Some("plant.kind"), Some(3)));
    let e = rcs_err("[synergy.speed_caps.wrap_and_pull]\nlength_rate_m_s = -1\n");
    assert_eq!(
        e.key(),
        Some("synergy.speed_caps.wrap_and_pull.length_rate_m_s")
    );
    let e = rcs_err("[watchdog]\nmax_command_delay_ms = 0\n");
    assert_eq!(
        (e.key(), e.line()),
        (Some("watchdog.max_command_delay_ms"), Some(3))
    );
    let e = rcs_err("[watchdog]\nclock_drift_ppm = -1\n");
    assert_eq!(
        (e.key(), e.line()),
        (Some("watchdog.clock_drift_ppm"), Some(3))
    );
    let e = rcs_err("[plant.emulated]\ninitial_stroke_fraction = 1.5\n");
    assert_eq!(
        (e.key(), e.line()),
        (Some("plant.emulated.initial_stroke_fraction"), Some(3))
    );
    let e = rcs_err("[realtime]\nsched_fifo_priority = 120\n");
    assert_eq!(
        (e.key(), e.line()),
        (Some("realtime.sched_fifo_priority"), Some(3))
    );
}

#[test]
fn static_map_round_trip() {
    let c = RcsConfig::builtin().expect("valid");
    for s in &c.arm.sections {
        for l in [0.2, 0.25, 0.31, 0.35] {
            assert!((s.static_length_m(s.static_pressure_kpa(l)) - l).abs() < 1e-12);
        }
    }
}

/// `[log]` checkpoints and readings: defaults per plant, the range, and readings left to
/// checkpoints refused for the CAN plant (its readings are the replay's input).
#[test]
fn log_checkpoints_and_readings_are_validated() {
    let c = RcsConfig::builtin().expect("valid");
    assert_eq!(c.log.checkpoint_every_ticks, 25);
    assert!(
        !c.log.readings_every_tick,
        "emulated: the replay re-runs the plant"
    );
    let est = crate::config::sensing::tests::CAN_ESTIMATOR;
    let can = RcsConfig::from_strs(
        &format!("arm = \"x.toml\"\n[plant]\nkind = \"socketcan\"\n{est}"),
        BUILTIN_ARM_TOML,
    )
    .expect("valid");
    assert!(
        can.log.readings_every_tick,
        "CAN: readings are replay input"
    );
    let e = rcs_err(&format!(
        "[plant]\nkind = \"socketcan\"\n[log]\nreadings_every_tick = false\n{est}"
    ));
    assert_eq!(
        (e.key(), e.line()),
        (Some("log.readings_every_tick"), Some(5))
    );
    for bad in ["0", "1001", "-3"] {
        let e = rcs_err(&format!("[log]\ncheckpoint_every_ticks = {bad}\n"));
        assert_eq!(
            (e.key(), e.line()),
            (Some("log.checkpoint_every_ticks"), Some(3)),
            "{bad}"
        );
    }
    let c = RcsConfig::from_strs(
        "arm = \"x.toml\"\n[log]\ncheckpoint_every_ticks = 1\nreadings_every_tick = true\n",
        BUILTIN_ARM_TOML,
    )
    .expect("valid");
    assert_eq!(
        (c.log.checkpoint_every_ticks, c.log.readings_every_tick),
        (1, true)
    );
}
