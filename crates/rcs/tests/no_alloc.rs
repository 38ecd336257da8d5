//! The control loop does not allocate: after a warm-up, thousands of ticks of the real loop
//! path — sleep until the absolute deadline, the scheduler, the socket drained from a real
//! loopback UDP socket (commands, junk, a re-handshake), [`LoopTick::step`] (core tick,
//! telemetry signed and sent, log records enqueued to a running MCAP writer, status
//! windows), the events to the printing thread — perform no heap allocation on the loop
//! thread, counted by a global allocator with a per-thread counter. The synergy,
//! kinematics and link calls are also checked on their own, and so are the rod plant's
//! object and physics readings.
//!
//! No timing is asserted: the OCU thread's pace only changes which paths are covered, and
//! the test checks that each was covered at least once.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use link::{
    Command, CommandAcceptor, Key, MAX_DATAGRAM_LEN, Telemetry, TelemetryReceiver, keyfile,
};
use octarm_kin::{LengthRange, PlanarShape, SectionGeometry, SectionShape, forward};
use rcs::config::{PlantConfig, RcsConfig};
use rcs::loopback::{LoopbackOcu, moving_command};
use rcs::plant::emulated::EmulatedPlant;
use rcs::run::{Event, prepare};
use rcs::tick::LoopTick;
use rcs::timing::{Clock, MonotonicClock, Scheduler};
use synergy::{Engine, Input, ModeId, SectionSet};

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

const WARM_UP_TICKS: u64 = 300;
const MEASURED_TICKS: u64 = 4_000;

#[test]
fn the_loop_path_does_not_allocate_after_warm_up() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RcsConfig::builtin().expect("config");
    cfg.link.bind = "127.0.0.1:0".parse().expect("addr");
    cfg.link.key_file = Some(dir.path().join("link.key"));
    cfg.log.dir = dir.path().join("logs");
    // Faster than the default so the test is short; several status windows close.
    cfg.loop_.rate_hz = 2_000.0;
    cfg.loop_.status_interval_s = 0.25;
    // Contact with two discs is computed (and logged) every tick.
    cfg.arm.discs = vec![
        octarm_kin::contact::Disc::new(0.2, 0.6, 0.15).expect("disc"),
        octarm_kin::contact::Disc::new(-0.3, 0.9, 0.2).expect("disc"),
    ];
    let PlantConfig::Emulated(e) = cfg.plant else {
        panic!("emulated")
    };
    let plant = EmulatedPlant::new(&cfg.arm, e);
    let key_path = cfg.link.key_file.clone().expect("key");
    let period_ns = cfg.loop_.period_ns();
    let max_dt = cfg.loop_.max_dt_periods;
    let p = prepare(cfg, plant).expect("prepare");
    let addr = p.local_addr();
    let key = keyfile::load(&key_path).expect("key");
    assert!(p.log_path().is_some(), "logging on");

    // The scripted OCU, on its own thread (its allocations are not the loop's).
    let stop = Arc::new(AtomicBool::new(false));
    let ocu = {
        let stop = Arc::clone(&stop);
        let key = key.clone();
        std::thread::spawn(move || scripted_ocu(&key, addr, &stop))
    };

    // The loop thread: exactly run_loop's loop around LoopTick::step.
    let looped = std::thread::spawn(move || {
        let clock = MonotonicClock;
        let (mut body, log) = LoopTick::from_prepared(p, clock.now());
        let (tx, rx) = std::sync::mpsc::sync_channel::<Event>(64);
        let mut events = |e: Event| {
            let _ = tx.try_send(e);
        };
        let mut sched = Scheduler::new(clock.now(), period_ns, max_dt);
        let mut covered = Coverage::default();
        let mut before = 0;
        for k in 0..WARM_UP_TICKS + MEASURED_TICKS {
            if k == WARM_UP_TICKS {
                before = allocations_here();
            }
            clock.sleep_until(sched.deadline());
            let now = clock.now();
            let t = sched.on_wake(now);
            let out = body.step(&clock, now, &t, &mut events);
            if k >= WARM_UP_TICKS {
                covered.commands += u64::from(out.command);
                covered.telemetry += u64::from(out.telemetry_sent);
                covered.scenes += u64::from(out.scene);
                covered.status += u64::from(out.status);
                covered.state_changes += u64::from(out.tick.decision.changed_from.is_some());
            }
        }
        let allocated = allocations_here() - before;
        covered.rejected = body.net().rejected_total();
        drop(body);
        drop(rx);
        let stats = log.map(|l| l.finish().expect("log finishes"));
        (allocated, covered, stats)
    });
    let (allocated, covered, stats) = looped.join().expect("loop thread");
    stop.store(true, Ordering::SeqCst);
    ocu.join().expect("ocu thread");

    eprintln!("coverage of the measured ticks: {covered:?}; log: {stats:?}");
    assert!(covered.commands > 0, "no command accepted: {covered:?}");
    assert!(covered.telemetry > 0, "no telemetry sent: {covered:?}");
    assert!(covered.scenes > 0 && covered.status > 0, "{covered:?}");
    assert!(covered.rejected > 0, "no reject path: {covered:?}");
    assert_eq!(
        allocated, 0,
        "the loop thread allocated {allocated} times in {MEASURED_TICKS} ticks"
    );
    assert!(stats.expect("log").written > 0);
}

#[derive(Debug, Default)]
struct Coverage {
    commands: u64,
    telemetry: u64,
    scenes: u64,
    status: u64,
    state_changes: u64,
    rejected: u32,
}

/// Handshake, then a command every ~1 ms (deadman toggled now and then, so the state
/// machine changes state), junk every 100 commands, and a fresh handshake every 1000.
fn scripted_ocu(key: &Key, rcs: std::net::SocketAddr, stop: &AtomicBool) {
    let mut ocu = LoopbackOcu::new(key, rcs).expect("ocu socket");
    let clock = MonotonicClock;
    let mut nonce = 1u8;
    ocu.send_hello([nonce; 16], 0).expect("hello");
    let mut cmd = moving_command(3, false);
    let mut k = 0u64;
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(1));
        if !ocu.poll() {
            continue;
        }
        k += 1;
        cmd.flags.enable = !(k / 300).is_multiple_of(4);
        cmd.sent_at_us = clock.now().as_nanos() / 1000;
        let _ = ocu.send(&mut cmd);
        if k.is_multiple_of(100) {
            let _ = ocu.send_bytes(b"not a datagram of the link");
        }
        if k.is_multiple_of(1000) {
            nonce = nonce.wrapping_add(1);
            let _ = ocu.send_hello([nonce; 16], cmd.sent_at_us);
        }
    }
}

fn geometry() -> SectionGeometry {
    SectionGeometry::new(0.02, LengthRange::new(0.2, 0.4).expect("range")).expect("geometry")
}

#[test]
fn synergy_steps_do_not_allocate() {
    for n in [1usize, 3, 6, 16] {
        let g = vec![geometry(); n];
        let mut shapes = vec![PlanarShape::straight(0.3); n];
        let mut engine = Engine::new();
        let before = allocations_here();
        for (k, mode) in ModeId::ALL.iter().cycle().take(500).enumerate() {
            let input = Input {
                stick_x: if k % 2 == 0 { -1.0 } else { 0.7 },
                stick_y: 0.5,
                dt_s: 0.001,
                active: SectionSet::all(n),
                tuned: SectionSet::tip(n),
                alpha: 0.5,
                ..Input::new(*mode, n)
            };
            let _ = std::hint::black_box(engine.step(&g, &mut shapes, &input));
        }
        assert_eq!(allocations_here() - before, 0, "{n} sections");
    }
}

#[test]
fn kinematics_does_not_allocate() {
    let g = geometry();
    let shapes: Vec<SectionShape> = (0..16)
        .map(|i| SectionShape::new(0.3, 1.0 + 0.3 * f64::from(i), 0.2 * f64::from(i)).expect("s"))
        .collect();
    let mut poses = [forward::Pose::identity(); 16];
    let mut points = [nalgebra::Point3::origin(); 64];
    let before = allocations_here();
    for k in 0..200 {
        let l = 0.25 + 1e-4 * f64::from(k);
        let s = g.lengths_to_shape([l, 0.3, 0.31]).expect("shape");
        let _ = std::hint::black_box(g.shape_to_lengths(&s));
        let _ = std::hint::black_box(forward::tip_pose(&shapes));
        let _ = forward::section_end_poses(&shapes, &mut poses);
        let _ = forward::sample_backbone(&shapes, &mut points);
    }
    assert_eq!(allocations_here() - before, 0);
}

#[test]
fn link_calls_do_not_allocate() {
    let key = Key::from_bytes([5; 32]);
    let mut acc = CommandAcceptor::new(&key, 3).expect("acceptor");
    let mut ocu = TelemetryReceiver::new(&key);
    let mut b = [0u8; MAX_DATAGRAM_LEN];
    let before = allocations_here();
    let n = ocu.hello([1; 16], 0, &mut b).expect("hello");
    let w = acc.on_hello(&b[..n], [2; 16]).expect("welcome");
    ocu.on_welcome(w.as_bytes()).expect("welcome");
    let mut t = Telemetry {
        section_count: 3,
        ..Telemetry::default()
    };
    for _ in 0..500 {
        let mut c = Command::default();
        let n = ocu.emit_command(&mut c, &mut b).expect("emit");
        acc.handle(&b[..n], || [0; 16]).expect("accepted");
        let _ = acc.handle(b"junk", || [0; 16]);
        let n = acc.emit_telemetry(&mut t, &mut b).expect("telemetry");
        ocu.handle(&b[..n]).expect("telemetry accepted");
    }
    assert_eq!(allocations_here() - before, 0);
}

/// The rod plant's extra readings on the loop thread allocate nothing either: the core's
/// tick with a free disc (the plant's disc positions taken every tick), the per-tick
/// objects record and the scene-rate physics record (`rcs::physics_rec`).
#[test]
fn the_rod_plants_object_and_physics_readings_do_not_allocate() {
    let cfg = RcsConfig::from_strs(
        include_str!("../../../config/rod.toml"),
        include_str!("../../../config/octarm-v-objects.toml"),
    )
    .expect("rod config");
    let PlantConfig::Rod(r) = cfg.plant else {
        panic!("rod plant")
    };
    let plant = rcs::plant::rod::RodPlant::new(&cfg.arm, &r).expect("rod plant");
    let mut core = rcs::core::Core::new(&cfg, plant).expect("core");
    let mut k = 0u64;
    let mut tick = |core: &mut rcs::core::Core<rcs::plant::rod::RodPlant>| {
        k += 1;
        core.tick(
            rcs::timing::Timestamp::from_nanos(k * 2_000_000),
            0.002,
            0.002,
            None,
        );
        let o = rcs::physics_rec::objects_record(k, core.discs());
        let p = rcs::physics_rec::physics_record(core, k, k);
        std::hint::black_box((o, p));
    };
    for _ in 0..50 {
        tick(&mut core);
    }
    let before = allocations_here();
    for _ in 0..300 {
        tick(&mut core);
    }
    assert_eq!(allocations_here() - before, 0, "allocations in rod ticks");
    assert!(core.objects_moved(), "the free disc's position was taken");
}
