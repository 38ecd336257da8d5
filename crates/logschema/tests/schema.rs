//! The descriptor set describes every record; records round-trip bit for bit; the layout's
//! message paths name fields that exist; a written log reads back typed.

use std::collections::BTreeSet;

use logschema::rcs::{Arm, Timing};
use logschema::{DESCRIPTOR_SET, LogTopic, TOPICS};
use proptest::prelude::*;
use prost::Message as _;
use prost_reflect::{DescriptorPool, Kind, MessageDescriptor};

fn pool() -> DescriptorPool {
    DescriptorPool::decode(DESCRIPTOR_SET).expect("a valid FileDescriptorSet")
}

#[test]
fn every_topic_names_a_message_of_the_descriptor_set() {
    let pool = pool();
    for (topic, name) in TOPICS {
        assert!(topic.starts_with("/rcs/"), "{topic}");
        assert!(pool.get_message_by_name(name).is_some(), "{name}");
    }
    assert_eq!(Arm::FULL_NAME, "octarm.rcs.v1.Arm");
    // Per-tick doubles are doubles (replay compares bit for bit); the readings' whole
    // counts (log format 2) are sint32.
    let arm = pool.get_message_by_name(Arm::FULL_NAME).expect("Arm");
    for f in arm.fields() {
        if f.is_list() {
            let want = if f.name().ends_with("_counts") {
                Kind::Sint32
            } else {
                Kind::Double
            };
            assert_eq!(f.kind(), want, "{}", f.name());
            assert!(f.is_packed(), "{} packed", f.name());
        }
    }
}

fn any_f64() -> impl Strategy<Value = f64> {
    any::<u64>().prop_map(f64::from_bits)
}

proptest! {
    #[test]
    fn arm_round_trips_bit_for_bit(
        tick in any::<u64>(),
        k in proptest::collection::vec(any_f64(), 0..16),
        v in proptest::collection::vec(any_f64(), 0..48),
        wake in any::<u32>(),
    ) {
        let a = Arm {
            tick,
            state: "moving".into(),
            measured_curvature_per_m: k.clone(),
            valve_commands: v.clone(),
            wake_latency_us: wake,
            ..Arm::default()
        };
        let back = Arm::decode(a.encode_to_vec().as_slice()).expect("decodes");
        let bits = |x: &[f64]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back.measured_curvature_per_m), bits(&k));
        prop_assert_eq!(bits(&back.valve_commands), bits(&v));
        prop_assert_eq!((back.tick, back.wake_latency_us), (tick, wake));
    }
}

/// Follows `a.b[0].c` through `desc`; `Err` names the first missing field.
fn resolve(desc: &MessageDescriptor, path: &str) -> Result<(), String> {
    let mut d = desc.clone();
    let mut parts = path.split('.').peekable();
    while let Some(p) = parts.next() {
        let name = p.split(['[', '{']).next().unwrap_or(p);
        let f = d
            .get_field_by_name(name)
            .ok_or_else(|| format!("{} has no field {name}", d.full_name()))?;
        match f.kind() {
            Kind::Message(m) => d = m,
            _ if parts.peek().is_some() => return Err(format!("{name} is not a message")),
            _ => {}
        }
    }
    Ok(())
}

#[test]
fn the_foxglove_layout_plots_fields_that_exist() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/foxglove-layout.json"
    ))
    .expect("layout");
    let layout: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let pool = pool();
    let mut paths = Vec::new();
    for panel in layout["configById"].as_object().expect("panels").values() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            paths.push(p["value"].as_str().expect("value").to_owned());
        }
        if let Some(t) = panel["topicPath"].as_str() {
            paths.push(t.to_owned());
        }
    }
    let mut topics_used = BTreeSet::new();
    for p in &paths {
        // "/rcs/timing{kind==\"window\"}.stats.period_p99_us" → topic, field path.
        let topic_end = p.find(['.', '{']).unwrap_or(p.len());
        let topic = &p[..topic_end];
        let rest = p[topic_end..]
            .trim_start_matches(|c| c != '.')
            .trim_start_matches('.');
        let (_, name) = TOPICS
            .iter()
            .find(|(t, _)| *t == topic)
            .unwrap_or_else(|| panic!("layout path {p}: unknown topic {topic}"));
        topics_used.insert(topic);
        if !rest.is_empty() {
            let desc = pool.get_message_by_name(name).expect("message");
            resolve(&desc, rest).unwrap_or_else(|e| panic!("layout path {p}: {e}"));
        }
    }
    for t in [Arm::TOPIC, Timing::TOPIC, "/rcs/state"] {
        assert!(topics_used.contains(t), "the layout shows {t}");
    }
    let three_d = layout["configById"]["3D!arm"]["topics"]
        .as_object()
        .expect("3D topics");
    assert!(three_d.contains_key("/arm/scene") && three_d.contains_key("/tf"));
}

#[test]
fn a_written_log_reads_back_typed_and_refuses_other_schemas() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut b = runlog::RunLogBuilder::<runlog::NoRecord>::create(dir.path(), "t").expect("log");
    let arm = b
        .register_protobuf(Arm::TOPIC, Arm::FULL_NAME, DESCRIPTOR_SET)
        .expect("arm");
    let timing = b
        .register_json(Timing::TOPIC, "old.Timing", "{}")
        .expect("timing");
    let log = b.start().expect("start");
    let tx = log.sender();
    let sent: Vec<Arm> = (0..50u64)
        .map(|t| Arm {
            tick: t,
            measured_curvature_per_m: vec![0.1 * t as f64, -1.0 / 3.0],
            ..Arm::default()
        })
        .collect();
    for (t, a) in sent.iter().enumerate() {
        assert!(tx.send_bytes(arm, 1_000 + t as u64, a.encode_to_vec()));
    }
    assert!(tx.send_bytes(timing, 2_000, b"{}".to_vec()));
    let path = log.path().to_path_buf();
    log.finish().expect("finish");
    let back = logschema::read_topic::<Arm>(&path).expect("typed read");
    assert_eq!(back.len(), 50);
    for (i, (d, a)) in back.iter().zip(&sent).enumerate() {
        assert_eq!(
            (&d.message, d.log_time_ns, d.sequence),
            (a, 1_000 + i as u64, i as u32 + 1)
        );
    }
    let err = logschema::read_topic::<Timing>(&path).expect_err("JSON is not Timing");
    assert!(err.to_string().contains("old.Timing"), "{err}");
}
