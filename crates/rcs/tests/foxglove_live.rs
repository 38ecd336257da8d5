//! The live view (`rcs --foxglove`) with a real client: a WebSocket client speaking the
//! subprotocol the Foxglove SDK's server negotiates (`foxglove.sdk.v1`) connects to a
//! running RCS, reads the advertised channels, subscribes, and decodes `/arm/scene`
//! (`foxglove.SceneUpdate`) and `/rcs/arm` (`octarm.rcs.v1.Arm`) with prost-reflect from
//! the descriptor sets the server advertised — no octarm types on the client side. The
//! numbers must match the RCS's state as its run log recorded it (same log time, bit for
//! bit) and the arm's kinematics.

use std::collections::HashMap;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use prost_reflect::{DescriptorPool, DynamicMessage, ReflectMessage, Value};
use rcs::config::RcsConfig;
use rcs::run::{RunOptions, plant_from_config, prepare_with_live_view};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

const WAIT: Duration = Duration::from_secs(20);

/// Standard base64 (the protocol's encoding of advertised schemas).
fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').map(val).collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for c in bytes.chunks(4) {
        let n = c
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &v)| n | (u32::from(v) << (18 - 6 * i)));
        out.extend_from_slice(&n.to_be_bytes()[1..c.len()]);
    }
    out
}

struct Channel {
    topic: String,
    schema_name: String,
    pool: DescriptorPool,
}

fn connect(addr: std::net::SocketAddr) -> WebSocket<MaybeTlsStream<TcpStream>> {
    let mut req = format!("ws://{addr}")
        .into_client_request()
        .expect("request");
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.sdk.v1".parse().expect("header"),
    );
    let (mut ws, resp) = tungstenite::connect(req).expect("the SDK's server accepts the client");
    assert_eq!(
        resp.headers()
            .get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1")
    );
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .expect("timeout");
    }
    ws
}

fn doubles(m: &DynamicMessage, field: &str) -> Vec<f64> {
    match m.get_field_by_name(field).as_deref() {
        Some(Value::List(v)) => v.iter().filter_map(Value::as_f64).collect(),
        other => panic!("{field}: {other:?}"),
    }
}

#[test]
fn a_websocket_client_decodes_scene_and_curvature_matching_the_rcs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.dir = dir.path().join("logs");
    // Every tick a checkpoint: the scene check below needs the measured shape of its tick.
    cfg.log.checkpoint_every_ticks = 1;
    cfg.loop_.baseline_s = 0.0;
    let plant = plant_from_config(&cfg).expect("plant");
    let (prepared, live) =
        prepare_with_live_view(cfg, plant, Some("127.0.0.1:0".parse().expect("addr")))
            .expect("prepare with the live view");
    let live = live.expect("live view started");
    let addr = live.addr();
    assert_ne!(addr.port(), 0);
    let handle = prepared
        .spawn(Arc::new(AtomicBool::new(false)), RunOptions::default())
        .expect("spawn");

    let mut ws = connect(addr);
    let deadline = Instant::now() + WAIT;
    let mut channels: HashMap<u64, Channel> = HashMap::new();
    let mut subscribed: HashMap<u32, u64> = HashMap::new();
    // (log time, decoded) of the first messages seen on each topic.
    let mut arm: Option<(u64, DynamicMessage, Vec<u8>)> = None;
    let mut scene: Option<(u64, DynamicMessage)> = None;
    while arm.is_none() || scene.is_none() {
        assert!(
            Instant::now() < deadline,
            "no scene and arm messages in time"
        );
        let msg = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => panic!("websocket: {e}"),
        };
        match msg {
            Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).expect("json");
                if v["op"] != "advertise" {
                    continue;
                }
                let mut subs = Vec::new();
                for c in v["channels"].as_array().expect("channels") {
                    let id = c["id"].as_u64().expect("id");
                    let topic = c["topic"].as_str().expect("topic").to_owned();
                    assert_eq!(c["encoding"], "protobuf", "{topic}");
                    assert_eq!(c["schemaEncoding"], "protobuf", "{topic}");
                    let fds = base64_decode(c["schema"].as_str().expect("schema"));
                    let pool = DescriptorPool::decode(fds.as_slice()).expect("descriptor set");
                    let schema_name = c["schemaName"].as_str().expect("name").to_owned();
                    assert!(
                        pool.get_message_by_name(&schema_name).is_some(),
                        "{schema_name} in its descriptor set"
                    );
                    if topic == "/arm/scene" || topic == "/rcs/arm" {
                        let sub = u32::try_from(subscribed.len() + 1).expect("small");
                        subscribed.insert(sub, id);
                        subs.push(serde_json::json!({"id": sub, "channelId": id}));
                    }
                    channels.insert(
                        id,
                        Channel {
                            topic,
                            schema_name,
                            pool,
                        },
                    );
                }
                if !subs.is_empty() {
                    let req = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(Message::text(req.to_string())).expect("subscribe");
                }
            }
            Message::Binary(b) => {
                assert_eq!(b[0], 0x01, "message data opcode");
                let sub = u32::from_le_bytes(b[1..5].try_into().expect("4"));
                let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8"));
                let ch = &channels[&subscribed[&sub]];
                let desc = ch
                    .pool
                    .get_message_by_name(&ch.schema_name)
                    .expect("message");
                let m = DynamicMessage::decode(desc, &b[13..]).expect("decodes");
                match ch.topic.as_str() {
                    "/rcs/arm" if arm.is_none() => arm = Some((log_time, m, b[13..].to_vec())),
                    "/arm/scene" if scene.is_none() => scene = Some((log_time, m)),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    let topics: Vec<&str> = channels.values().map(|c| c.topic.as_str()).collect();
    for t in ["/rcs/arm", "/rcs/timing", "/rcs/state", "/tf", "/arm/scene"] {
        assert!(topics.contains(&t), "{t} advertised: {topics:?}");
    }
    drop(ws);
    let log_path = handle.log_path.clone().expect("logging");
    handle.stop_and_join().expect("clean stop");
    live.stop();

    // The curvature message is the log's record of that tick, bit for bit.
    let (arm_time, arm, arm_bytes) = arm.expect("arm");
    assert_eq!(arm.descriptor().full_name(), "octarm.rcs.v1.Arm");
    let logged = logschema::read_topic::<logschema::rcs::Arm>(&log_path).expect("log");
    let same = logged
        .iter()
        .find(|m| m.log_time_ns == arm_time)
        .expect("the live arm record is in the log");
    assert_eq!(
        prost::Message::encode_to_vec(&same.message),
        arm_bytes,
        "same bytes live and in the log"
    );
    let k = doubles(&arm, "measured_curvature_per_m");
    let l = doubles(&arm, "measured_length_m");
    assert_eq!(k, same.message.measured_curvature_per_m);
    assert_eq!(l, same.message.measured_length_m);
    assert_eq!(k.len(), 3);
    assert!(l.iter().all(|x| *x > 0.05 && *x < 1.0), "lengths {l:?}");

    // The scene: one line strip per section, drawn from the measured shape of its tick.
    let (scene_time, scene) = scene.expect("scene");
    let shape = logged
        .iter()
        .find(|m| m.log_time_ns == scene_time)
        .map(|m| &m.message)
        .expect("an arm record at the scene's tick");
    let Some(Value::List(entities)) = scene.get_field_by_name("entities").as_deref().cloned()
    else {
        panic!("entities");
    };
    assert_eq!(entities.len(), 1);
    let entity = entities[0].as_message().expect("entity");
    assert_eq!(
        entity.get_field_by_name("frame_id").as_deref(),
        Some(&Value::String("base".into()))
    );
    let Some(Value::List(lines)) = entity.get_field_by_name("lines").as_deref().cloned() else {
        panic!("lines");
    };
    assert_eq!(lines.len(), 3);
    let shapes: Vec<octarm_kin::PlanarShape> = shape
        .measured_length_m
        .iter()
        .zip(&shape.measured_curvature_per_m)
        .map(
            |(&length_m, &signed_curvature_per_m)| octarm_kin::PlanarShape {
                length_m,
                signed_curvature_per_m,
            },
        )
        .collect();
    let mut ends = vec![octarm_kin::forward::Pose::identity(); 3];
    octarm_kin::forward::section_end_poses(&shapes, &mut ends).expect("poses");
    for (line, end) in lines.iter().zip(&ends) {
        let line = line.as_message().expect("line");
        let Some(Value::List(points)) = line.get_field_by_name("points").as_deref().cloned() else {
            panic!("points");
        };
        assert_eq!(points.len(), 9);
        let tip = points[8].as_message().expect("point");
        let xyz: Vec<f64> = ["x", "y", "z"]
            .iter()
            .map(|f| {
                tip.get_field_by_name(f)
                    .and_then(|v| v.as_f64())
                    .expect("coordinate")
            })
            .collect();
        let t = end.translation.vector;
        for (a, b) in xyz.iter().zip([t[0], t[1], t[2]]) {
            assert!(
                (a - b).abs() < 1e-9,
                "strip tip {xyz:?} vs section end {t:?}"
            );
        }
    }
}

/// A client that connects a while after the start still receives `/rcs/config` (written
/// once, at the start): the live view sends it to each new subscriber, the log's bytes.
#[test]
fn a_late_joiner_receives_the_configuration() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.dir = dir.path().join("logs");
    cfg.loop_.baseline_s = 0.0;
    let plant = plant_from_config(&cfg).expect("plant");
    let (prepared, live) =
        prepare_with_live_view(cfg, plant, Some("127.0.0.1:0".parse().expect("addr")))
            .expect("prepare with the live view");
    let live = live.expect("live view started");
    let handle = prepared
        .spawn(Arc::new(AtomicBool::new(false)), RunOptions::default())
        .expect("spawn");
    // Late: the configuration record has long been served (to nobody).
    std::thread::sleep(Duration::from_millis(1500));
    let mut ws = connect(live.addr());
    let deadline = Instant::now() + WAIT;
    let mut config_id = None;
    let got = loop {
        assert!(
            Instant::now() < deadline,
            "no /rcs/config for the late joiner"
        );
        let msg = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) => panic!("websocket: {e}"),
        };
        match msg {
            Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).expect("json");
                if v["op"] != "advertise" || config_id.is_some() {
                    continue;
                }
                let c = v["channels"]
                    .as_array()
                    .expect("channels")
                    .iter()
                    .find(|c| c["topic"] == "/rcs/config")
                    .expect("/rcs/config advertised");
                let id = c["id"].as_u64().expect("id");
                config_id = Some(id);
                let req = serde_json::json!({"op": "subscribe",
                    "subscriptions": [{"id": 1, "channelId": id}]});
                ws.send(Message::text(req.to_string())).expect("subscribe");
            }
            Message::Binary(b) if b[0] == 0x01 => break b[13..].to_vec(),
            _ => {}
        }
    };
    drop(ws);
    let log_path = handle.log_path.clone().expect("logging");
    handle.stop_and_join().expect("clean stop");
    live.stop();
    let logged = logschema::read_topic::<logschema::rcs::Config>(&log_path).expect("log");
    assert_eq!(logged.len(), 1, "written once");
    assert_eq!(prost::Message::encode_to_vec(&logged[0].message), got);
}

/// A client that subscribes to everything and then stops reading loses messages, and the
/// live view counts them for that client: in its counters, in `/rcs/timing`
/// (`live_client_dropped`, `live_clients`) and so in the end summary. Behaviour only: the test
/// waits until drops appear (no timed assertion).
#[test]
fn a_stalled_client_loses_messages_and_they_are_counted_for_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RcsConfig::builtin().expect("valid");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.dir = dir.path().join("logs");
    cfg.loop_.baseline_s = 0.0;
    cfg.loop_.status_interval_s = 0.5;
    let plant = plant_from_config(&cfg).expect("plant");
    let (prepared, live) =
        prepare_with_live_view(cfg, plant, Some("127.0.0.1:0".parse().expect("addr")))
            .expect("prepare with the live view");
    let live = live.expect("live view started");
    let handle = prepared
        .spawn(Arc::new(AtomicBool::new(false)), RunOptions::default())
        .expect("spawn");
    let mut ws = connect(live.addr());
    let me = match ws.get_ref() {
        MaybeTlsStream::Plain(s) => s.local_addr().expect("addr"),
        _ => unreachable!("plain"),
    };
    // Subscribe to every advertised channel, then stop reading.
    let deadline = Instant::now() + WAIT;
    let mut subscribed = 0;
    while subscribed == 0 {
        assert!(Instant::now() < deadline, "no advertise");
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: serde_json::Value = serde_json::from_str(t.as_str()).expect("json");
                if v["op"] != "advertise" {
                    continue;
                }
                let subs: Vec<_> = v["channels"]
                    .as_array()
                    .expect("channels")
                    .iter()
                    .enumerate()
                    .map(|(i, c)| serde_json::json!({"id": i + 1, "channelId": c["id"]}))
                    .collect();
                subscribed = subs.len();
                let req = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                ws.send(Message::text(req.to_string())).expect("subscribe");
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => panic!("websocket: {e}"),
        }
    }
    let stats = live.client_drops().expect("the relay's counters");
    let deadline = Instant::now() + Duration::from_secs(60);
    while stats.dropped_total() == 0 {
        assert!(
            Instant::now() < deadline,
            "a stalled client lost nothing in 60 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Let a status interval pass with the drops in it.
    std::thread::sleep(Duration::from_millis(1200));
    let log_path = handle.log_path.clone().expect("logging");
    handle.stop_and_join().expect("clean stop");
    let clients = stats.clients();
    let mine = clients
        .iter()
        .flatten()
        .find(|c| c.addr == me)
        .expect("the stalled client has a slot");
    assert!(mine.dropped > 0, "{mine:?}");
    assert_eq!(
        clients.iter().flatten().map(|c| c.dropped).sum::<u64>(),
        stats.dropped_total()
    );
    let summary = rcs::live_view::client_summary(&stats);
    assert!(summary.contains(&format!("{me}: ")), "{summary}");
    drop(ws);
    live.stop();
    let timing = logschema::read_topic::<logschema::rcs::Timing>(&log_path).expect("log");
    let last = &timing.last().expect("timing records").message;
    assert_eq!(last.kind, "run");
    assert!(last.live_client_dropped > 0, "{last:?}");
    let logged = last
        .live_clients
        .iter()
        .find(|c| c.addr == me.to_string())
        .expect("the stalled client in /rcs/timing");
    assert!(logged.dropped > 0 && logged.dropped <= last.live_client_dropped);
}
