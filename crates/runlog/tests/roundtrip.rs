//! Round trip through a finished file (read back with the mcap crate itself and with
//! `runlog::read_back`), file naming, and the structured errors.

use std::collections::BTreeMap;
use std::time::{Duration, UNIX_EPOCH};

use runlog::{EncodeError, Record, RunLogBuilder, RunLogError};
use serde_json::Value;

/// Plain-data records as a binary would log them: JSON variants, and one protobuf variant
/// encoded by hand here (`message Pulse { uint64 tick = 1; }`: tag 0x08, then the varint).
#[derive(Debug, Clone, Copy)]
enum Rec {
    Tick {
        tick: u64,
        lengths_m: [f64; 9],
    },
    State {
        from: &'static str,
        to: &'static str,
    },
    Pulse {
        tick: u64,
    },
    Broken,
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

impl Record for Rec {
    fn encode(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        match *self {
            Rec::Tick { tick, lengths_m } => serde_json::to_writer(
                out,
                &serde_json::json!({"tick": tick, "lengths_m": lengths_m}),
            )?,
            Rec::State { from, to } => {
                serde_json::to_writer(out, &serde_json::json!({"from": from, "to": to}))?;
            }
            Rec::Pulse { tick } => {
                out.push(0x08);
                varint(tick, out);
            }
            Rec::Broken => return Err(EncodeError { encoding: "test" }),
        }
        Ok(())
    }
}

/// Stand-in for a FileDescriptorSet: runlog stores schema bytes as given.
const PULSE_DESCRIPTOR: &[u8] = b"\x0a\x05pulse";

const TICK_SCHEMA: &str = r#"{"title":"octarm.Tick","type":"object","properties":{"tick":{"type":"integer"},"lengths_m":{"type":"array","items":{"type":"number"}}}}"#;
const STATE_SCHEMA: &str = r#"{"title":"octarm.State","type":"object","properties":{"from":{"type":"string"},"to":{"type":"string"}}}"#;

#[test]
fn round_trip_channels_schemas_counts_and_content() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut b = RunLogBuilder::<Rec>::create(dir.path().join("logs"), "rcs").expect("create");
    let tick = b
        .register_json("/rcs/tick", "octarm.Tick", TICK_SCHEMA)
        .expect("tick");
    let state = b
        .register_json("/rcs/state", "octarm.State", STATE_SCHEMA)
        .expect("state");
    let raw = b
        .register_json("/rcs/raw", "octarm.Raw", r#"{"type":"object"}"#)
        .expect("raw");
    let pulse = b
        .register_protobuf("/pulse", "octarm.test.Pulse", PULSE_DESCRIPTOR)
        .expect("pulse");
    let empty = b
        .register_json("/rcs/empty", "octarm.Empty", "{}")
        .expect("empty");
    let log = b.start().expect("start");
    let path = log.path().to_path_buf();
    assert!(path.starts_with(dir.path().join("logs")));
    let tx = log.sender();

    const N: u64 = 3000;
    for i in 0..N {
        let mut lengths_m = [0.2; 9];
        lengths_m[(i % 9) as usize] = 0.2 + 1e-4 * i as f64;
        assert!(tx.send(tick, 1_000 + i, Rec::Tick { tick: i, lengths_m }));
        if i % 100 == 0 {
            assert!(tx.send(pulse, 1_000 + i, Rec::Pulse { tick: i }));
        }
    }
    assert!(tx.send(
        state,
        5_000,
        Rec::State {
            from: "idle",
            to: "armed"
        }
    ));
    assert!(tx.send_bytes(raw, 6_000, br#"{"hello":"world"}"#.to_vec()));
    assert!(tx.send_payload(raw, 7_000, 6_500, runlog::Payload::Bytes(b"{}".to_vec())));
    // Failures in the writer thread are counted, never fatal.
    assert!(tx.send(state, 8_000, Rec::Broken));
    let stats = log.finish().expect("finish");
    assert_eq!(stats.written, N + 30 + 3);
    assert_eq!(stats.encode_errors, 1);
    assert_eq!(stats.dropped, 0);
    assert_eq!(stats.flushed, stats.written);
    // The queue is closed after finish: sends are dropped and counted, never block or panic.
    assert!(!tx.send(state, 9_000, Rec::State { from: "a", to: "b" }));
    assert_eq!(tx.dropped(), 1);

    // --- read back with the mcap crate itself ---
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary parses")
        .expect("a finished file has a summary");
    let stats_rec = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats_rec.channel_count, 6); // five registered + /runlog/stats
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut ticks = Vec::new();
    let mut raw_msgs = Vec::new();
    let mut last_stats: Option<Value> = None;
    let mut pulses = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
        if m.channel.topic == "/pulse" {
            assert_eq!(schema.encoding, "protobuf");
            assert_eq!(schema.name, "octarm.test.Pulse");
            assert_eq!(&schema.data[..], PULSE_DESCRIPTOR);
            assert_eq!(m.channel.message_encoding, "protobuf");
            pulses.push(m.data.to_vec());
            continue;
        }
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(m.channel.message_encoding, "json");
        let v: Value = serde_json::from_slice(&m.data).expect("JSON payload");
        match m.channel.topic.as_str() {
            "/rcs/tick" => {
                assert_eq!(schema.name, "octarm.Tick");
                assert_eq!(m.sequence as u64, v["tick"].as_u64().expect("tick") + 1);
                ticks.push((m.log_time, v));
            }
            "/rcs/raw" => raw_msgs.push((m.log_time, m.publish_time, v)),
            "/rcs/state" => assert_eq!(v, serde_json::json!({"from": "idle", "to": "armed"})),
            "/runlog/stats" => last_stats = Some(v),
            other => panic!("unexpected topic {other}"),
        }
    }
    assert_eq!(counts["/rcs/tick"], N);
    assert_eq!(counts["/pulse"], 30);
    assert_eq!(pulses[0], [0x08, 0x00]);
    assert_eq!(pulses[29], [0x08, 0xd4, 0x16]); // 2900
    assert_eq!(counts["/rcs/state"], 1);
    assert_eq!(counts["/rcs/raw"], 2);
    assert!(!counts.contains_key("/rcs/empty"));
    for (i, (t, v)) in ticks.iter().enumerate() {
        assert_eq!(*t, 1_000 + i as u64);
        let expect = 0.2 + 1e-4 * i as f64;
        // serde_json's default float parser may be 1 ulp off (the writer's output is exact).
        let got = v["lengths_m"][i % 9].as_f64().expect("number");
        assert!((got - expect).abs() <= 1e-15, "{got} != {expect}");
    }
    assert_eq!(
        raw_msgs[0],
        (6_000, 6_000, serde_json::json!({"hello": "world"}))
    );
    assert_eq!((raw_msgs[1].0, raw_msgs[1].1), (7_000, 6_500));
    let last_stats = last_stats.expect("a final stats record");
    assert_eq!(last_stats["written"], N + 33);
    assert_eq!(last_stats["encode_errors"], 1);

    // --- and with the crate's reader ---
    let rb = runlog::read_back(&path).expect("read_back");
    assert!(rb.complete, "{:?}", rb.stopped_by);
    assert_eq!(rb.stopped_by, None);
    for (topic, n) in [("/rcs/tick", N), ("/pulse", 30), ("/rcs/empty", 0)] {
        assert_eq!(rb.count(topic), n, "{topic}");
    }
    assert_eq!(rb.channels.len(), 6);
    assert_eq!(rb.channels["/rcs/empty"].schema_name, "octarm.Empty");
    assert_eq!(rb.channels["/pulse"].schema_name, "octarm.test.Pulse");
    assert_eq!(rb.channels["/pulse"].message_encoding, "protobuf");
    let states = runlog::read_topic(&path, "/rcs/state").expect("read_topic");
    assert_eq!(states.len(), 1);
    assert_eq!(states[0].log_time_ns, 5_000);
    let _ = empty;
    drop(dir);
}

#[test]
fn unknown_channel_is_counted_not_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut big = RunLogBuilder::<Rec>::create(dir.path(), "big").expect("create");
    let mut last = None;
    for i in 0..5 {
        last = Some(
            big.register_json(&format!("/t{i}"), "s", "{}")
                .expect("register"),
        );
    }
    let foreign = last.expect("channel");
    let mut small = RunLogBuilder::<Rec>::create(dir.path(), "small").expect("create");
    let ok = small.register_json("/only", "s", "{}").expect("register");
    let log = small.start().expect("start");
    let tx = log.sender();
    assert!(tx.send(foreign, 1, Rec::State { from: "a", to: "b" }));
    assert!(tx.send(ok, 2, Rec::State { from: "a", to: "b" }));
    let stats = log.finish().expect("finish");
    assert_eq!((stats.written, stats.encode_errors), (1, 1));
    drop(big);
}

#[test]
fn file_names_carry_prefix_and_utc_time_and_never_clobber() {
    let dir = tempfile::tempdir().expect("tempdir");
    let when = UNIX_EPOCH + Duration::from_secs(1_800_000_000);
    let a = RunLogBuilder::<runlog::NoRecord>::create_at(dir.path(), "ocu", when).expect("a");
    let b = RunLogBuilder::<runlog::NoRecord>::create_at(dir.path(), "ocu", when).expect("b");
    assert_eq!(a.path(), dir.path().join("ocu-20270115T080000Z.mcap"));
    assert_eq!(b.path(), dir.path().join("ocu-20270115T080000Z-1.mcap"));
    let a = a.start().expect("start").finish().expect("finish");
    assert_eq!(a.written, 0);
    drop(b); // dropping a builder still leaves a valid (finished) file
    let rb = runlog::read_back(dir.path().join("ocu-20270115T080000Z-1.mcap")).expect("read");
    assert!(rb.complete);
    assert!(rb.channels.contains_key(runlog::STATS_TOPIC));
}

#[test]
fn dropping_the_log_finishes_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut b = RunLogBuilder::<Rec>::create(dir.path(), "rcs").expect("create");
    let ch = b
        .register_json("/s", "octarm.State", STATE_SCHEMA)
        .expect("register");
    let log = b.start().expect("start");
    let path = log.path().to_path_buf();
    for i in 0..10 {
        log.sender().send(ch, i, Rec::State { from: "x", to: "y" });
    }
    drop(log);
    let rb = runlog::read_back(&path).expect("read");
    assert!(rb.complete);
    assert_eq!(rb.count("/s"), 10);
}

#[test]
fn bad_folder_gives_an_error_naming_the_path() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("not-a-folder");
    std::fs::write(&file, b"x").expect("write");
    let bad = file.join("logs");
    let err = RunLogBuilder::<Rec>::create(&bad, "rcs").expect_err("must fail");
    assert!(
        matches!(err, RunLogError::CreateDir { ref path, .. } if *path == bad),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("cannot create log folder"), "{msg}");
    assert!(msg.contains(&bad.display().to_string()), "{msg}");

    let missing = dir.path().join("missing").join("x.mcap");
    let err = RunLogBuilder::<Rec>::create_file(&missing).expect_err("must fail");
    assert!(matches!(err, RunLogError::CreateFile { ref path, .. } if *path == missing));
    assert!(err.to_string().contains(&missing.display().to_string()));

    let existing = dir.path().join("exists.mcap");
    std::fs::write(&existing, b"precious").expect("write");
    let err = RunLogBuilder::<Rec>::create_file(&existing).expect_err("never overwrites");
    assert!(matches!(err, RunLogError::CreateFile { .. }));
    assert_eq!(std::fs::read(&existing).expect("read"), b"precious");
}

#[test]
fn bad_registrations_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    for prefix in ["", "a/b", "a\\b"] {
        let err = RunLogBuilder::<Rec>::create(dir.path(), prefix).expect_err("bad prefix");
        assert!(matches!(err, RunLogError::InvalidPrefix { .. }), "{err:?}");
    }
    let mut b = RunLogBuilder::<Rec>::create(dir.path(), "rcs").expect("create");
    b.register_json("/a", "s", "{}").expect("first");
    let err = b.register_json("/a", "s", "{}").expect_err("duplicate");
    assert!(matches!(err, RunLogError::DuplicateTopic { ref topic, .. } if topic == "/a"));
    let err = b
        .register_json("/b", "s", "{not json")
        .expect_err("bad schema");
    assert!(err.to_string().contains("\"/b\""), "{err}");
    let err = b
        .register_json(runlog::STATS_TOPIC, "s", "{}")
        .expect_err("reserved");
    assert!(matches!(err, RunLogError::DuplicateTopic { .. }));
}

/// A tap sees exactly the messages written to the file, as written, in order.
#[test]
fn tap_sees_every_written_message_as_in_the_file() {
    use std::sync::{Arc, Mutex};
    type Seen = Arc<Mutex<Vec<(u16, u64, Vec<u8>)>>>;
    struct Collect(Seen);
    impl runlog::Tap for Collect {
        fn message(&mut self, channel: runlog::ChannelId, log_time_ns: u64, data: &[u8]) {
            if let Ok(mut v) = self.0.lock() {
                v.push((channel.raw(), log_time_ns, data.to_vec()));
            }
        }
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let seen: Seen = Arc::default();
    let mut b = RunLogBuilder::<Rec>::create(dir.path(), "tap").expect("create");
    let pulse = b
        .register_protobuf("/pulse", "octarm.test.Pulse", PULSE_DESCRIPTOR)
        .expect("pulse");
    let state = b
        .register_json("/state", "octarm.State", STATE_SCHEMA)
        .expect("state");
    let log = b
        .tap(Box::new(Collect(Arc::clone(&seen))))
        .start()
        .expect("start");
    let path = log.path().to_path_buf();
    let tx = log.sender();
    for i in 0..200u64 {
        assert!(tx.send(pulse, 10 + i, Rec::Pulse { tick: i }));
    }
    assert!(tx.send(state, 500, Rec::State { from: "a", to: "b" }));
    assert!(tx.send(state, 501, Rec::Broken)); // not written, so not tapped
    log.finish().expect("finish");
    let seen = seen.lock().expect("lock").clone();
    let mut in_file = runlog::read_topic(&path, "/pulse").expect("read");
    in_file.extend(runlog::read_topic(&path, "/state").expect("read"));
    assert_eq!(seen.len(), 201);
    for (s, f) in seen.iter().zip(&in_file) {
        assert_eq!((s.1, &s.2), (f.log_time_ns, &f.data));
    }
    assert!(seen[..200].iter().all(|s| s.0 == pulse.raw()));
    assert_eq!(seen[200].0, state.raw());
}
