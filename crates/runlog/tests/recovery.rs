//! The reader on damaged files, integrity first: any truncation of a finished log reads as
//! cut short with a gap-free prefix of what was written; any flipped byte reads as corrupted
//! (never as intact), with only messages of chunks that passed their CRC, each exactly as
//! written.

use std::sync::OnceLock;

use proptest::prelude::*;
use runlog::{Integrity, NoRecord, RunLogBuilder};

const TOPIC: &str = "/tick";
const N: u64 = 4000;

fn json(i: u64) -> String {
    // Varied content so compressed chunks are not trivially small.
    format!(
        r#"{{"i":{i},"x":[{},{},{}]}}"#,
        (i * 7919) % 1000,
        (i * 104_729) % 997,
        i.wrapping_mul(2_654_435_761) % 65_521
    )
}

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
            assert!(tx.send_bytes(ch, i, json(i).into_bytes()));
        }
        let path = log.path().to_path_buf();
        log.finish().expect("finish");
        std::fs::read(path).expect("read")
    })
}

/// The messages are the first ones written, unchanged.
fn assert_prefix(msgs: &[runlog::ReadMessage]) {
    for (k, m) in msgs.iter().enumerate() {
        assert_eq!(m.sequence as usize, k + 1);
        assert_eq!(m.log_time_ns, k as u64);
        assert_eq!(m.data, json(k as u64).into_bytes());
    }
}

#[test]
fn the_intact_file_is_complete_and_spans_several_chunks() {
    let bytes = log_bytes();
    let rb = runlog::read_back_bytes(bytes);
    assert!(rb.complete);
    assert_eq!(rb.integrity, Integrity::Intact);
    assert_eq!(rb.count(TOPIC), N);
    let summary = mcap::Summary::read(bytes)
        .expect("summary")
        .expect("present");
    assert!(
        summary.chunk_indexes.len() >= 3,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    assert_eq!(rb.intact_chunks, summary.chunk_indexes.len() as u64);
}

#[test]
fn a_flip_in_a_chunk_names_the_chunk_and_uses_nothing_of_it() {
    let bytes = log_bytes();
    let summary = mcap::Summary::read(bytes).expect("ok").expect("present");
    let c = &summary.chunk_indexes[1];
    let mut bad = bytes.to_vec();
    // Inside the compressed data, past the chunk header.
    bad[(c.chunk_start_offset + c.chunk_length / 2) as usize] ^= 0x10;
    let rb = runlog::read_back_bytes(&bad);
    let Integrity::Corrupted(k) = &rb.integrity else {
        panic!("{:?}", rb.integrity)
    };
    assert_eq!(k.place, "chunk 1");
    assert_eq!(k.offset, c.chunk_start_offset);
    let msgs = runlog::read_topic_bytes(&bad, TOPIC);
    assert_prefix(&msgs);
    assert_eq!(k.messages_before, msgs.len() as u64);
    assert_eq!(
        k.last_log_time_ns,
        msgs.last().map(|m| m.log_time_ns),
        "the last message before the damage"
    );
    assert!(msgs.last().map(|m| m.log_time_ns) < Some(c.message_start_time));
}

#[test]
fn a_flip_in_the_summary_is_corruption_not_a_cut() {
    let bytes = log_bytes();
    let footer_at = bytes.len() - 8 - 29;
    let summary_start =
        u64::from_le_bytes(bytes[footer_at + 9..footer_at + 17].try_into().expect("8")) as usize;
    let mut bad = bytes.to_vec();
    bad[(summary_start + footer_at) / 2] ^= 1;
    let rb = runlog::read_back_bytes(&bad);
    assert!(
        matches!(&rb.integrity, Integrity::Corrupted(c) if c.place.starts_with("summary")),
        "{:?}",
        rb.integrity
    );
    assert_eq!(
        rb.count(TOPIC),
        N,
        "every message was read before the summary"
    );
}

#[test]
fn strict_readers_refuse_a_corrupted_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bad.mcap");
    let mut bad = log_bytes().to_vec();
    let n = bad.len();
    bad[n / 2] ^= 0x55;
    std::fs::write(&path, &bad).expect("write");
    let err = runlog::read_topic(&path, TOPIC).expect_err("corrupted");
    assert!(
        matches!(err, runlog::RunLogError::Corrupted { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("byte offset"), "{err}");
    let (back, msgs) = runlog::read_checked(&path, &[TOPIC]).expect("lenient");
    assert!(back.corruption().is_some());
    assert_prefix(&msgs);
}

#[test]
fn text_is_not_an_mcap_file() {
    let rb = runlog::read_back_bytes(b"[log]\nenabled = true\n");
    let Integrity::Corrupted(c) = rb.integrity else {
        panic!()
    };
    assert!(c.reason.contains("not an MCAP file"), "{}", c.reason);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn truncation_is_a_cut_with_a_growing_prefix(a in 0.0f64..1.0, b in 0.0f64..1.0) {
        let bytes = log_bytes();
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let cut = |f: f64| ((bytes.len() - 1) as f64 * f) as usize;
        let (lo, hi) = (cut(lo), cut(hi));
        let short = runlog::read_back_bytes(&bytes[..lo]);
        let long = runlog::read_back_bytes(&bytes[..hi]);
        for rb in [&short, &long] {
            prop_assert!(matches!(rb.integrity, Integrity::CutShort { .. }), "{:?}", rb.integrity);
            prop_assert!(!rb.complete && rb.stopped_by.is_some());
        }
        prop_assert!(short.count(TOPIC) <= long.count(TOPIC));
        let msgs = runlog::read_topic_bytes(&bytes[..hi], TOPIC);
        prop_assert_eq!(msgs.len() as u64, long.count(TOPIC));
        assert_prefix(&msgs);
    }

    /// The Done-when property (Rust side): a flipped byte anywhere never reads as intact.
    #[test]
    fn a_flipped_byte_is_always_corruption(at in 0.0f64..1.0, xor in 1u8..=255) {
        let mut bytes = log_bytes().to_vec();
        let i = ((bytes.len() - 1) as f64 * at) as usize;
        bytes[i] ^= xor;
        let rb = runlog::read_back_bytes(&bytes);
        let Integrity::Corrupted(c) = &rb.integrity else {
            return Err(TestCaseError::fail(format!("byte {i} ^ {xor:#x}: {:?}", rb.integrity)));
        };
        prop_assert!(c.offset <= i as u64, "reported at {} after the flip at {i}", c.offset);
        let msgs = runlog::read_topic_bytes(&bytes, TOPIC);
        assert_prefix(&msgs);
    }
}
