//! End to end: a script run headless against a real RCS (library loop, emulated plant) on
//! loopback, with a temporary key file and log folders and an ephemeral port. Checks that the
//! emulated arm moved as wrap-and-pull says (reach: the pulling sections lengthen; wrap: the
//! tip curves right), that the link stats are sane, and that the OCU's MCAP log holds every
//! topic.

use std::os::unix::fs::PermissionsExt;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use ocu::app::{RunOptions, run};
use ocu::config::OcuConfig;
use ocu::time::SystemClock;

fn json_f64(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut cur = v;
    for p in path {
        cur = match p.parse::<usize>() {
            Ok(i) => &cur[i],
            Err(_) => &cur[*p],
        };
    }
    cur.as_f64().unwrap_or(f64::NAN)
}

#[test]
fn script_moves_the_emulated_arm_through_a_real_rcs() {
    let dir = tempfile::tempdir().unwrap();
    let key_path = dir.path().join("link.key");
    let mut rcs_cfg = rcs::config::RcsConfig::builtin().expect("builtin rcs config");
    rcs_cfg.link.bind = "127.0.0.1:0".parse().unwrap();
    rcs_cfg.link.key_file = Some(key_path.clone());
    rcs_cfg.link.create_key_if_missing = true;
    rcs_cfg.log.dir = dir.path().join("rcs-logs");
    let plant = rcs::run::plant_from_config(&rcs_cfg).expect("plant");
    let prepared = rcs::run::prepare(rcs_cfg, plant).expect("rcs prepare");
    let rcs_addr = prepared.local_addr();
    let mode = std::fs::metadata(&key_path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode & 0o077, 0, "RCS made an owner-only key");
    let rcs_stop = Arc::new(AtomicBool::new(false));
    let handle = prepared
        .spawn(
            Arc::clone(&rcs_stop),
            rcs::run::RunOptions {
                duration: Some(Duration::from_secs(60)),
            },
        )
        .expect("rcs spawn");

    // A shortened Fig. 3: reach, then wrap.
    let script_path = dir.path().join("reach-wrap.txt");
    std::fs::write(
        &script_path,
        // The emulated arm rests at its minimum lengths, where a section cannot bend (one
        // actuator would have to get shorter still): lengthen everything first (no wrapping
        // sections: all pull), then make the tip the wrapping section and wrap.
        "0.0 mode wrap_and_pull\n0.0 active all\n0.0 wrapping none\n0.2 enable down\n0.2 stick 0 1\n1.7 stick 0 0\n1.7 wrapping 2\n1.8 stick 1 0\n3.3 stick 0 0\n3.5 enable up\n3.8 end\n",
    )
    .unwrap();
    let config = OcuConfig {
        rcs_address: rcs_addr,
        bind_address: "127.0.0.1:0".parse().unwrap(),
        key_file: Some(key_path.clone()),
        log_folder: dir.path().join("ocu-logs"),
        ..OcuConfig::default()
    };
    let opts = RunOptions {
        config_path: "<test>".to_string(),
        config,
        script: Some(script_path),
        headless: true,
        no_gamepad: true,
        no_log: false,
        duration: None,
        connect_timeout: Some(Duration::from_secs(10)),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let summary = run(&opts, &SystemClock::new(), &stop).expect("ocu run");
    let rcs_summary = handle.stop_and_join().expect("rcs join");

    // The link worked: commands at ~50 Hz for ~3.8 s (loose bounds: a noisy shared VM).
    assert!(summary.commands_sent > 60, "{summary}");
    assert!(summary.telemetry_received > 20, "{summary}");
    assert!(
        rcs_summary.accepted > 60,
        "rcs accepted {}",
        rcs_summary.accepted
    );
    // A clean start rejects nothing, on either side (Hellos retried during the RCS's
    // start-up baseline draw one Welcome, for the newest).
    assert_eq!(summary.rejected, 0, "{summary}");
    assert_eq!(rcs_summary.rejected_total, 0, "{:?}", rcs_summary.rejects);
    assert!(summary.rtt_smoothed_us.is_some(), "{summary}");
    assert!(!summary.final_state.enable_held);

    // The arm moved as wrap-and-pull says, seen in the telemetry the OCU logged.
    let log_path = summary.log_path.clone().expect("ocu log");
    let back = runlog::read_back(&log_path).expect("read back");
    for topic in ocu::log::TOPICS {
        assert!(
            back.channels.contains_key(topic),
            "topic {topic} missing: {back:?}"
        );
    }
    assert!(back.count(ocu::log::TOPIC_COMMAND) >= summary.commands_sent.min(1));
    let tel = runlog::read_topic(&log_path, ocu::log::TOPIC_TELEMETRY).unwrap();
    let parse =
        |m: &runlog::ReadMessage| -> serde_json::Value { serde_json::from_slice(&m.data).unwrap() };
    if std::env::var_os("OCU_E2E_DUMP").is_some() {
        for m in tel.iter().step_by(5) {
            let v = parse(m);
            eprintln!(
                "{} {} k2={} l0={} crate={} wrap={}",
                v["state"],
                v["fault"],
                v["sections"][2]["signed_curvature_per_m"],
                v["sections"][0]["length_m"],
                v["max_curvature_rate_per_m_s"],
                v["wrapping_sections"]
            );
        }
        for m in runlog::read_topic(&log_path, ocu::log::TOPIC_COMMAND)
            .unwrap()
            .iter()
            .step_by(10)
        {
            eprintln!("CMD {}", String::from_utf8_lossy(&m.data));
        }
    }
    let first = parse(tel.first().unwrap());
    let last = parse(tel.last().unwrap());
    assert_eq!(last["sections"].as_array().map(Vec::len), Some(3), "{last}");
    for i in 0..3 {
        let l0 = json_f64(&first, &["sections", &i.to_string(), "length_m"]);
        let l1 = json_f64(&last, &["sections", &i.to_string(), "length_m"]);
        assert!(
            l1 > l0 + 0.005,
            "section {i} did not lengthen: {l0} -> {l1}"
        );
    }
    let k0 = json_f64(&first, &["sections", "2", "signed_curvature_per_m"]);
    let k1 = json_f64(&last, &["sections", "2", "signed_curvature_per_m"]);
    assert!(k1 > k0 + 0.3, "tip did not wrap right: {k0} -> {k1}");
    // Some telemetry during the run said the RCS was moving.
    assert!(
        tel.iter().any(|m| parse(m)["state"] == "Moving"),
        "never saw the RCS moving"
    );
}
