//! The hot path does not allocate: sending a plain-data record, whether queued or dropped on
//! a full queue, performs no heap allocation on the sending thread (counted by a global
//! allocator with a per-thread counter).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

use runlog::{Record, RunLogBuilder};

struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator; only adds a thread-local counter update, which
// does not allocate (const-initialised `Cell<u64>` needs no destructor registration).
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as ours.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocations_here() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// A per-tick record of about the size the RCS logs.
#[derive(Clone, Copy, serde::Serialize)]
struct TickRecord {
    tick: u64,
    lengths_m: [f64; 9],
    pressures_kpa: [f64; 9],
    valve_commands: [f64; 9],
    setpoints_m: [f64; 9],
}

impl Record for TickRecord {
    fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        serde_json::to_writer(out, self)
    }
}

fn rec(tick: u64) -> TickRecord {
    TickRecord {
        tick,
        lengths_m: [0.2; 9],
        pressures_kpa: [150.0; 9],
        valve_commands: [0.5; 9],
        setpoints_m: [0.21; 9],
    }
}

#[test]
fn sending_records_does_not_allocate() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A small queue, so that both paths run: queued and dropped-when-full.
    let mut b = RunLogBuilder::<TickRecord>::create(dir.path(), "alloc")
        .expect("create")
        .capacity(64)
        .flush_interval(Duration::from_millis(10));
    let ch = b
        .register_json("/tick", "octarm.Tick", "{}")
        .expect("register");
    let log = b.start().expect("start");
    let tx = log.sender();
    tx.send(ch, 0, rec(0)); // warm-up

    let before = allocations_here();
    let mut queued = 0u64;
    for i in 1..=20_000u64 {
        if tx.send(ch, i, rec(i)) {
            queued += 1;
        }
        if i % 1000 == 0 {
            std::thread::yield_now(); // let the writer drain, so sends also succeed
        }
    }
    let during = allocations_here() - before;
    assert_eq!(during, 0, "{during} heap allocations on the sending thread");

    let stats = log.finish().expect("finish");
    assert_eq!(stats.written, queued + 1);
    assert_eq!(stats.written + stats.dropped, 20_001);
    assert!(queued > 0);
}

#[test]
fn the_counter_sees_allocations() {
    let before = allocations_here();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations_here() > before);
    drop(v);
}
