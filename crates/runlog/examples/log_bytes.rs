//! Measures a run log's size: file bytes per tick and per second, and per topic the message
//! count and uncompressed payload bytes (mean per message). Works on any log this crate
//! wrote, JSON or protobuf, so before/after figures come from one tool.
//!
//! `cargo run -p runlog --example log_bytes -- LOG.mcap [TICK_TOPIC]` (default
//! `/rcs/arm`, one message per control tick).

use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: log_bytes LOG.mcap [TICK_TOPIC]");
        return ExitCode::from(2);
    };
    let tick_topic = args.next().unwrap_or_else(|| "/rcs/arm".to_owned());
    let file_bytes = match std::fs::metadata(&path) {
        Ok(m) => m.len(),
        Err(e) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let back = match runlog::read_back(&path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    println!("{path}: {file_bytes} bytes on disk (zstd chunks)");
    println!(
        "{:<16} {:<28} {:>9} {:>12} {:>10}",
        "topic", "schema", "messages", "payload B", "B/message"
    );
    let mut ticks = 0u64;
    let mut span_ns = (u64::MAX, 0u64);
    for (topic, summary) in &back.channels {
        let msgs = runlog::read_topic(&path, topic).unwrap_or_default();
        let bytes: usize = msgs.iter().map(|m| m.data.len()).sum();
        if *topic == tick_topic {
            ticks = msgs.len() as u64;
            if let (Some(a), Some(b)) = (msgs.first(), msgs.last()) {
                span_ns = (a.log_time_ns, b.log_time_ns);
            }
        }
        let mean = if msgs.is_empty() {
            0.0
        } else {
            bytes as f64 / msgs.len() as f64
        };
        println!(
            "{topic:<16} {:<28} {:>9} {bytes:>12} {mean:>10.1}",
            summary.schema_name,
            msgs.len(),
        );
    }
    if ticks > 1 && span_ns.1 > span_ns.0 {
        let secs = (span_ns.1 - span_ns.0) as f64 * 1e-9;
        println!(
            "{ticks} ticks on {tick_topic} over {secs:.2} s ({:.1} Hz): {:.1} file bytes per tick, {:.1} KB/s",
            ticks as f64 / secs,
            file_bytes as f64 / ticks as f64,
            file_bytes as f64 / secs / 1000.0
        );
    }
    ExitCode::SUCCESS
}
