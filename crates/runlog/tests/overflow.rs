//! A full queue drops and counts, and the sender never blocks — shown with a writer that is
//! stuck (not merely slow), so the test needs no timing assumptions.

use std::time::Duration;

use crossbeam_channel::{Receiver, Sender};
use runlog::{Record, RunLogBuilder};

enum Rec {
    /// Blocks the writer thread inside `encode_json` until released.
    Gate {
        entered: Sender<()>,
        release: Receiver<()>,
    },
    Plain(u64),
    /// Takes the writer about a millisecond to encode.
    Slow(u64),
}

impl Record for Rec {
    fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        match self {
            Rec::Gate { entered, release } => {
                let _ = entered.send(());
                let _ = release.recv();
                out.extend_from_slice(b"{\"gate\":true}");
                Ok(())
            }
            Rec::Plain(i) => serde_json::to_writer(out, &serde_json::json!({ "i": i })),
            Rec::Slow(i) => {
                std::thread::sleep(Duration::from_millis(1));
                serde_json::to_writer(out, &serde_json::json!({ "i": i }))
            }
        }
    }
}

#[test]
fn overflow_is_counted_and_never_blocks() {
    const CAPACITY: usize = 4;
    const BURST: u64 = 100;
    let dir = tempfile::tempdir().expect("tempdir");
    let mut b = RunLogBuilder::<Rec>::create(dir.path(), "ovf")
        .expect("create")
        .capacity(CAPACITY);
    let ch = b.register_json("/t", "octarm.T", "{}").expect("register");
    let log = b.start().expect("start");
    let path = log.path().to_path_buf();

    let (entered_tx, entered_rx) = crossbeam_channel::bounded(1);
    let (release_tx, release_rx) = crossbeam_channel::bounded(1);
    let tx = log.sender();
    assert!(tx.send(
        ch,
        0,
        Rec::Gate {
            entered: entered_tx,
            release: release_rx
        }
    ));
    entered_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("writer thread took the gate record");

    // The writer is now stuck. A blocking sender would hang here; the burst runs on another
    // thread so a hang shows as a clear failure instead of a hung test.
    let burst_tx = log.sender();
    let (done_tx, done_rx) = crossbeam_channel::bounded(1);
    std::thread::spawn(move || {
        let accepted = (1..=BURST)
            .filter(|&i| burst_tx.send(ch, i, Rec::Plain(i)))
            .count();
        let _ = done_tx.send(accepted);
    });
    let accepted = done_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("the burst finished while the writer was stuck: try_send never blocks");
    assert_eq!(accepted, CAPACITY);
    assert_eq!(log.dropped(), BURST - CAPACITY as u64);
    assert_eq!(tx.dropped(), BURST - CAPACITY as u64);

    release_tx.send(()).expect("release");
    let stats = log.finish().expect("finish");
    assert_eq!(stats.written, 1 + CAPACITY as u64);
    assert_eq!(stats.dropped, BURST - CAPACITY as u64);

    let rb = runlog::read_back(&path).expect("read");
    assert!(rb.complete);
    assert_eq!(rb.count("/t"), 1 + CAPACITY as u64);
    // The drop count is in the file too.
    let stats_msgs = runlog::read_topic(&path, runlog::STATS_TOPIC).expect("stats");
    let last: serde_json::Value =
        serde_json::from_slice(&stats_msgs.last().expect("a stats record").data).expect("JSON");
    assert_eq!(last["dropped"], BURST - CAPACITY as u64);
    // The accepted ones are the first four of the burst, in order.
    let got: Vec<u64> = runlog::read_topic(&path, "/t")
        .expect("read")
        .iter()
        .skip(1)
        .map(|m| {
            let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
            v["i"].as_u64().expect("i")
        })
        .collect();
    assert_eq!(got, vec![1, 2, 3, 4]);
}

#[test]
fn drops_are_logged_periodically_while_running() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut b = RunLogBuilder::<Rec>::create(dir.path(), "ovf")
        .expect("create")
        .capacity(1)
        .flush_interval(Duration::from_millis(20));
    let ch = b.register_json("/t", "octarm.T", "{}").expect("register");
    let log = b.start().expect("start");
    let path = log.path().to_path_buf();
    let (entered_tx, entered_rx) = crossbeam_channel::bounded(1);
    let (release_tx, release_rx) = crossbeam_channel::bounded(1);
    let tx = log.sender();
    tx.send(
        ch,
        0,
        Rec::Gate {
            entered: entered_tx,
            release: release_rx,
        },
    );
    entered_rx
        .recv_timeout(Duration::from_secs(30))
        .expect("gate");
    tx.send(ch, 1, Rec::Plain(1)); // fills the queue
    for i in 2..12 {
        assert!(!tx.send(ch, i, Rec::Plain(i)));
    }
    release_tx.send(()).expect("release");
    // Wait (bounded) until a periodic flush has put the drop count on disk, before finishing.
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while log.stats().flushed < 2 {
        assert!(
            std::time::Instant::now() < deadline,
            "no flush: {:?}",
            log.stats()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    std::mem::forget(log); // read the file as a crash would leave it: never finished
    let msgs = runlog::read_topic(&path, runlog::STATS_TOPIC).expect("read");
    let dropped: Vec<u64> = msgs
        .iter()
        .map(|m| {
            let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON");
            v["dropped"].as_u64().expect("dropped")
        })
        .collect();
    assert!(dropped.contains(&10), "{dropped:?}");
}

#[test]
fn flushes_on_time_while_the_queue_never_goes_idle() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 512 queued records take the writer about half a second, far longer than the sender's
    // scheduling stalls on a busy machine, so the queue stays non-empty throughout.
    let mut b = RunLogBuilder::<Rec>::create(dir.path(), "busy")
        .expect("create")
        .capacity(512)
        .flush_interval(Duration::from_millis(20));
    let ch = b.register_json("/t", "octarm.T", "{}").expect("register");
    let log = b.start().expect("start");
    let tx = log.sender();
    // Keep the queue full, so `recv_timeout` never times out; the flushes must come from the
    // deadline check after each message.
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    let mut i = 0u64;
    while log.stats().flushes < 3 {
        assert!(
            std::time::Instant::now() < deadline,
            "no flushes: {:?}",
            log.stats()
        );
        for _ in 0..64 {
            tx.send(ch, i, Rec::Slow(i));
            i += 1;
        }
        std::thread::yield_now();
    }
    assert!(log.dropped() > 0, "the queue was full");
    let stats = log.finish().expect("finish");
    assert!(stats.written > 0);
}
