//! Stepping never allocates: after construction, advancing a pneumatic arm with a free
//! and a fixed disc, writing commands and reading lengths perform no heap allocation
//! (counted by a global allocator with a per-thread counter).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rod::{Disc, PneumaticArm, RodParams, SectionSpec, ValveParams};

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

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn advancing_the_arm_does_not_allocate() {
    let a = 2.0 * core::f64::consts::PI / 3.0;
    let spec = SectionSpec {
        actuator_radius_m: 0.03,
        actuator_angles_rad: [0.0, a, 2.0 * a],
        length_min_m: 0.3,
        length_max_m: 0.4,
        full_stroke_pressure_kpa: 400.0,
    };
    let valves = ValveParams {
        supply_pressure_kpa: 450.0,
        valve_time_constant_s: 0.05,
        valve_flow_limit_kpa_per_s: 2000.0,
        stroke_gain_error: 0.05,
        initial_stroke_fraction: 0.5,
    };
    let mut p = RodParams::soft_arm();
    p.gravity_m_per_s2 = [0.0, -9.81, -1.0];
    let mut arm = PneumaticArm::new(p, 8, &[spec; 3], valves).expect("arm");
    arm.rod_mut()
        .add_disc(Disc::free(0.15, 0.7, 0.08, Some(0.3), 0.2).expect("disc"))
        .expect("add");
    arm.rod_mut()
        .add_disc(Disc::fixed(-0.2, 0.5, 0.05).expect("disc"))
        .expect("add");
    let mut lengths = [0.0; 9];
    let mut u = [0.5; 9];
    let before = allocations();
    for k in 0..500 {
        u[0] = (k as f64 * 0.01).sin().abs();
        arm.write_commands(&u).expect("write");
        arm.advance(2e-3);
        arm.actuator_lengths_m(&mut lengths).expect("read");
    }
    assert_eq!(allocations() - before, 0, "allocated while stepping");
    assert!(lengths.iter().all(|l| l.is_finite()));
}
