//! Minimum wall time of one position-Verlet step of PyElastica's 40-element soft arm
//! (gravity, damping, dt = 1e-4 s): the minimum over 2000 samples of 100 steps, which a
//! loaded machine disturbs less than a mean. `cargo run --release -p rod --example min_step`.
use rod::{Rod, RodParams};
fn main() {
    let mut p = RodParams::soft_arm();
    p.gravity_m_per_s2 = [-9.80665, 0.0, 0.0];
    let mut rod = Rod::uniform(p, 40, 1.0).unwrap();
    let mut best = f64::INFINITY;
    for _ in 0..2000 {
        let t = std::time::Instant::now();
        rod.advance_steps(std::hint::black_box(1e-4), 100);
        best = best.min(t.elapsed().as_secs_f64() / 100.0);
    }
    println!("min per step {:.3} us, tip {:?}", best * 1e6, rod.tip());
}
