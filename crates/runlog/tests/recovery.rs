//! The recovery reader on damaged files: any truncation or byte corruption of a real log is
//! read without panicking, and what it returns is a gap-free prefix of what was written.

use std::sync::OnceLock;

use proptest::prelude::*;
use runlog::{NoRecord, RunLogBuilder};

const TOPIC: &str = "/tick";
const N: u64 = 4000;

/// One finished log of several chunks, built once.
fn log_bytes() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut b = RunLogBuilder::<NoRecord>::create(dir.path(), "rec").expect("create");
        let ch = b
            .register_json(TOPIC, "octarm.Tick", "{}")
            .expect("register");
        let log = b
            .capacity(usize::try_from(N).expect("fits") + 10)
            .start()
            .expect("start");
        let tx = log.sender();
        for i in 0..N {
            // Varied content so compressed chunks are not trivially small.
            let json = format!(
                r#"{{"i":{i},"x":[{},{},{}]}}"#,
                (i * 7919) % 1000,
                (i * 104_729) % 997,
                i.wrapping_mul(2_654_435_761) % 65_521
            );
            assert!(tx.send_bytes(ch, i, json.into_bytes()));
        }
        let path = log.path().to_path_buf();
        log.finish().expect("finish");
        std::fs::read(path).expect("read")
    })
}

fn assert_prefix(msgs: &[runlog::ReadMessage]) {
    for (k, m) in msgs.iter().enumerate() {
        assert_eq!(m.sequence as usize, k + 1);
        assert_eq!(m.log_time_ns, k as u64);
    }
}

#[test]
fn the_intact_file_is_complete_and_spans_several_chunks() {
    let bytes = log_bytes();
    let rb = runlog::read_back_bytes(bytes);
    assert!(rb.complete);
    assert_eq!(rb.count(TOPIC), N);
    let summary = mcap::Summary::read(bytes)
        .expect("summary")
        .expect("present");
    assert!(
        summary.chunk_indexes.len() >= 3,
        "{} chunks",
        summary.chunk_indexes.len()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn truncation_yields_a_growing_prefix(a in 0.0f64..1.0, b in 0.0f64..1.0) {
        let bytes = log_bytes();
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let cut = |f: f64| ((bytes.len() - 1) as f64 * f) as usize;
        let (lo, hi) = (cut(lo), cut(hi));
        let short = runlog::read_back_bytes(&bytes[..lo]);
        let long = runlog::read_back_bytes(&bytes[..hi]);
        prop_assert!(!short.complete && !long.complete);
        prop_assert!(short.stopped_by.is_some());
        prop_assert!(short.count(TOPIC) <= long.count(TOPIC));
        let msgs = runlog::read_topic_bytes(&bytes[..hi], TOPIC);
        prop_assert_eq!(msgs.len() as u64, long.count(TOPIC));
        assert_prefix(&msgs);
    }

    #[test]
    fn corruption_never_panics(at in 0.0f64..1.0, xor in 1u8..=255) {
        let mut bytes = log_bytes().to_vec();
        let i = ((bytes.len() - 1) as f64 * at) as usize;
        bytes[i] ^= xor;
        let rb = runlog::read_back_bytes(&bytes);
        prop_assert!(rb.count(TOPIC) <= N);
    }
}
