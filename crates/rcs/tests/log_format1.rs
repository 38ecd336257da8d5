//! Old logs stay readable: a log in format 1 (before issue 24's checkpoints and counts:
//! every `/rcs/arm` field on every tick, readings as doubles, `period_us`/`dt_us` written,
//! no `Config.log_format`) is read by this build's replay reader as a log whose every tick
//! is a checkpoint with its readings, the doubles as written.

use logschema::LogTopic as _;
use logschema::rcs as pb;
use prost::Message as _;
use rcs::config::{BUILTIN_ARM_TOML, BUILTIN_RCS_TOML};
use rcs::logrec::LogRecord;
use rcs::replay::Recording;

#[test]
fn a_format_1_log_reads_with_every_tick_a_checkpoint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut b = runlog::RunLogBuilder::<LogRecord>::create(dir.path(), "rcs").expect("create");
    let mut reg = |t: &str, n: &str| {
        b.register_protobuf(t, n, logschema::DESCRIPTOR_SET)
            .expect("register")
    };
    let config_ch = reg(pb::Config::TOPIC, pb::Config::FULL_NAME);
    let arm_ch = reg(pb::Arm::TOPIC, pb::Arm::FULL_NAME);
    let log = b.start().expect("start");
    let path = log.path().to_path_buf();
    let tx = log.sender();
    let nine = |base: f64| {
        (0..9)
            .map(|i| base + f64::from(i) * 0.013_7)
            .collect::<Vec<_>>()
    };
    let config = pb::Config {
        rcs_toml: BUILTIN_RCS_TOML.into(),
        arm_toml: BUILTIN_ARM_TOML.into(),
        initial_lengths_m: nine(0.2),
        initial_pressures_kpa: nine(1.0),
        ..pb::Config::default()
    };
    assert!(tx.send_bytes(config_ch, 1, config.encode_to_vec()));
    for tick in 1..=30u64 {
        let arm = pb::Arm {
            tick,
            state: "idle".into(),
            setpoint_length_m: vec![0.3; 3],
            setpoint_curvature_per_m: vec![0.0; 3],
            measured_length_m: vec![0.31; 3],
            measured_curvature_per_m: vec![0.01; 3],
            length_setpoints_m: nine(0.3),
            lengths_m: nine(0.2 + tick as f64 * 1e-5),
            pressures_kpa: nine(1.0 + tick as f64 * 0.001),
            valve_commands: nine(0.5),
            period_us: 2000,
            dt_us: 2000,
            now_ns: tick * 2_000_000,
            period_ns: 2_000_000,
            dt_ns: 2_000_000,
            ..pb::Arm::default()
        };
        assert!(tx.send_bytes(arm_ch, 1 + tick, arm.encode_to_vec()));
    }
    drop(tx);
    log.finish().expect("finish");

    let rec = Recording::read(&path).expect("a format-1 log reads");
    assert_eq!(rec.checkpoint_every_ticks, 1, "format 1: every tick");
    assert_eq!(rec.ticks.len(), 30);
    for t in &rec.ticks {
        assert!(t.outputs_logged && t.readings_logged, "tick {}", t.tick);
        assert_eq!(t.valve_commands, nine(0.5));
        assert_eq!(t.dt_ns, 2_000_000);
        let lengths: Vec<f64> = t.readings.iter().map(|r| r.length_m).collect();
        assert_eq!(
            lengths,
            nine(0.2 + t.tick as f64 * 1e-5),
            "doubles as written"
        );
    }
    assert_eq!(rec.initial_readings.len(), 9);
}
