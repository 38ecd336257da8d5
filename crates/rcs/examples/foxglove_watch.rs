//! A minimal Foxglove WebSocket client for measuring the live view: connects to
//! `rcs --foxglove` (subprotocol `foxglove.sdk.v1`), subscribes to every advertised channel,
//! and after SECONDS prints messages and bytes received per topic.
//!
//! `cargo run -p rcs --example foxglove_watch -- [ADDR] [SECONDS]` (default
//! `127.0.0.1:8765`, 5 s). Used for the period statistics with and without a client.

use std::collections::{BTreeMap, HashMap};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use tungstenite::Message;
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let addr = args.next().unwrap_or_else(|| "127.0.0.1:8765".to_owned());
    let secs: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let mut req = match format!("ws://{addr}").into_client_request() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{addr}: {e}");
            return ExitCode::from(2);
        }
    };
    req.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        tungstenite::http::HeaderValue::from_static("foxglove.sdk.v1"),
    );
    let mut ws = match tungstenite::connect(req) {
        Ok((ws, _)) => ws,
        Err(e) => {
            eprintln!("cannot connect to ws://{addr}: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        let _ = s.set_read_timeout(Some(Duration::from_millis(100)));
    }
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(secs);
    let mut topics: HashMap<u32, String> = HashMap::new();
    let mut got: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    while Instant::now() < end {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let Ok(v) = serde_json::from_str::<serde_json::Value>(t.as_str()) else {
                    continue;
                };
                if v["op"] != "advertise" {
                    continue;
                }
                let mut subs = Vec::new();
                for c in v["channels"].as_array().into_iter().flatten() {
                    let (Some(id), Some(topic)) = (c["id"].as_u64(), c["topic"].as_str()) else {
                        continue;
                    };
                    let sub = u32::try_from(topics.len() + 1).unwrap_or(u32::MAX);
                    topics.insert(sub, topic.to_owned());
                    subs.push(serde_json::json!({"id": sub, "channelId": id}));
                }
                let req = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                if ws.send(Message::text(req.to_string())).is_err() {
                    break;
                }
            }
            Ok(Message::Binary(b)) if b.len() >= 13 && b[0] == 1 => {
                let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
                if let Some(t) = topics.get(&sub) {
                    let e = got.entry(t.clone()).or_default();
                    e.0 += 1;
                    e.1 += (b.len() - 13) as u64;
                }
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => {
                eprintln!("websocket: {e}");
                break;
            }
        }
    }
    let dt = start.elapsed().as_secs_f64();
    println!(
        "ws://{addr}: {dt:.1} s subscribed to {} topics",
        topics.len()
    );
    for (topic, (n, bytes)) in &got {
        println!(
            "{topic:<14} {n:>7} messages ({:>7.1}/s), {bytes:>9} bytes",
            *n as f64 / dt
        );
    }
    ExitCode::SUCCESS
}
