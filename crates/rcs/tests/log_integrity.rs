//! A recorded RCS log with a byte flipped anywhere never reads as intact: `Recording::read`
//! refuses it (nothing is replayed, so nothing can be "identical"), `rcs replay` exits 3
//! naming the chunk, its byte offset and the last tick before it, and PyPI `mcap` (with the
//! footer checks of tests/tools/check_mcap_flips.py) never reads it as intact and identical
//! either. A log cut short replays to its last intact chunk, exit 0.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use proptest::prelude::*;
use rcs::replay::{ReadError, Recording};

#[path = "tools/idle_run.rs"]
mod idle_run;
#[path = "tools/pyvenv.rs"]
mod pyvenv;

/// A finished log of a short idle run (several chunks), recorded once: (its folder, path).
fn recorded() -> &'static (tempfile::TempDir, PathBuf) {
    static LOG: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    LOG.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tempdir");
        let log = idle_run::record_idle_run(dir.path());
        (dir, log)
    })
}

fn bytes() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| std::fs::read(&recorded().1).expect("read"))
}

fn write(dir: &Path, name: &str, data: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).expect("write");
    p
}

fn flipped(i: usize, xor: u8) -> Vec<u8> {
    let mut b = bytes().to_vec();
    b[i] ^= xor;
    b
}

fn replay(path: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rcs"))
        .arg("replay")
        .arg(path)
        .output()
        .expect("rcs replay");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), text)
}

#[test]
fn the_intact_log_replays_identical() {
    let (code, text) = replay(&recorded().1);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("intact") && text.contains("identical"),
        "{text}"
    );
}

#[test]
fn a_flipped_chunk_is_named_with_its_offset_and_the_tick_before_it_exit_3() {
    let b = bytes();
    let summary = mcap::Summary::read(b).expect("ok").expect("summary");
    assert!(summary.chunk_indexes.len() >= 3, "several chunks");
    let c = &summary.chunk_indexes[2];
    let dir = tempfile::tempdir().expect("tempdir");
    let at = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    let path = write(dir.path(), "flip.mcap", &flipped(at, 0x04));
    let (code, text) = replay(&path);
    assert_eq!(code, 3, "{text}");
    assert!(!text.contains("identical"), "{text}");
    assert!(text.contains("chunk 2"), "{text}");
    assert!(
        text.contains(&format!("byte offset {}", c.chunk_start_offset)),
        "{text}"
    );
    let Err(ReadError::Corrupted { last_tick, .. }) = Recording::read(&path) else {
        panic!("not refused")
    };
    let ticks_before = Recording::read(&write(
        dir.path(),
        "cut.mcap",
        &b[..c.chunk_start_offset as usize],
    ))
    .expect("a prefix of whole chunks reads")
    .ticks;
    assert_eq!(last_tick, ticks_before.last().map(|t| t.tick));
    assert!(text.contains(&format!(
        "last tick before it is {}",
        last_tick.expect("ticks")
    )));
}

#[test]
fn a_log_cut_short_replays_to_its_last_intact_chunk_exit_0() {
    let b = bytes();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write(dir.path(), "cut.mcap", &b[..b.len() * 2 / 3]);
    let (code, text) = replay(&path);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("cut short") && text.contains("identical"),
        "{text}"
    );
}

#[test]
fn a_config_file_is_not_an_mcap_file() {
    let (code, text) = replay(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/rcs.toml"));
    assert_eq!(code, 2, "{text}");
    assert!(text.contains("not an MCAP file"), "{text}");
}

/// Python `mcap` on flipped copies: none reads as intact and identical, and Rust agrees
/// that each is corrupted.
#[test]
fn python_mcap_never_reads_a_flipped_log_as_identical() {
    let Some(py) = pyvenv::venv_python(
        "pyvenv-mcap",
        "mcap, mcap_protobuf",
        &["mcap==1.6.0", "mcap-protobuf-support==0.6.0"],
        "flipped logs (PyPI mcap)",
    ) else {
        return;
    };
    let b = bytes();
    let dir = tempfile::tempdir().expect("tempdir");
    // A seeded spread of positions (every region: header, chunks, indexes, summary, footer).
    let mut files = Vec::new();
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for k in 0..48 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let i = if k < 8 {
            b.len() - 1 - k * 5
        } else {
            (x % b.len() as u64) as usize
        };
        let xor = (x >> 32) as u8 | 1;
        let data = flipped(i, xor);
        assert!(
            runlog::read_back_bytes(&data).corruption().is_some(),
            "Rust: byte {i} ^ {xor:#x} not corrupted"
        );
        files.push(write(dir.path(), &format!("flip-{i}-{xor}.mcap"), &data));
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tools/check_mcap_flips.py");
    let out = Command::new(&py)
        .arg(script)
        .arg(&recorded().1)
        .args(&files)
        .output()
        .expect("run the checker");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(lines.len(), files.len());
    for l in &lines {
        println!("{}: {}", l["file"], l["error"]);
        assert_eq!(
            l["identical"], false,
            "Python read a flipped log as identical: {l}"
        );
        assert_eq!(
            l["intact"], false,
            "Python read a flipped log as intact: {l}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The Done-when property (Rust side, through the replay's reader).
    #[test]
    fn a_flipped_byte_is_never_replayed(at in 0.0f64..1.0, xor in 1u8..=255) {
        let b = bytes();
        let i = ((b.len() - 1) as f64 * at) as usize;
        let dir = tempfile::tempdir().expect("tempdir");
        let path = write(dir.path(), "flip.mcap", &flipped(i, xor));
        match Recording::read(&path) {
            Err(ReadError::Corrupted { .. } | ReadError::NotMcap { .. }) => {}
            other => {
                return Err(TestCaseError::fail(format!(
                    "byte {i} ^ {xor:#x}: {:?}",
                    other.map(|r| (r.complete, r.ticks.len()))
                )));
            }
        }
    }
}
