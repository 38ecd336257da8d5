//! `cargo run --release -p grasp-bench --bin tip-wander`: the tip-wander table of
//! `docs/sensing.md` §5 (a holding 3-, 6- and 16-section arm, 30 s, sensor noise ×1 and
//! ×5, raw readings against the state estimate), printed as markdown.

use grasp_bench::{task, wander};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let hold_s = std::env::args()
        .skip_while(|a| a != "--hold-s")
        .nth(1)
        .map_or(Ok(30.0), |s| s.parse::<f64>())?;
    println!(
        "| sections | noise | control on | arming jump (mm) | true tip wander (mm) | reported tip jitter, RMS (mm) |"
    );
    println!("|---|---|---|---|---|---|");
    for (label, toml) in task::arms() {
        for noise in [1.0, 5.0] {
            for (name, est) in [("raw readings", false), ("estimate", true)] {
                let w = wander::run(&toml, noise, est, hold_s)?;
                println!(
                    "| {label} | {noise}× | {name} | {:.1} | {:.1} | {:.1} |",
                    w.arming_jump_m * 1e3,
                    w.true_wander_m * 1e3,
                    w.reported_jitter_m * 1e3
                );
            }
        }
    }
    Ok(())
}
