//! Writes a short run log of an animated three-section planar arm, for opening in Foxglove
//! (3D panel: add `/arm/tf` and `/arm/backbone`; fixed frame `base`).
//!
//! ```text
//! cargo run -p runlog --example arm_demo -- [OUT_DIR] [--abort]
//! ```
//! `--abort` ends the process with `abort()` after the first flush instead of finishing,
//! leaving an unfinished file as a crash would (readable up to its last flush).
//!
//! The tick builds fixed-size plain-data records (no allocation); the writer thread turns them
//! into `foxglove.FrameTransforms` and `foxglove.SceneUpdate` JSON. The constant-curvature
//! geometry here is a local stand-in: the RCS uses octarm-kin's forward kinematics.

use std::time::Duration;

use runlog::foxglove::{BASE_FRAME, FrameTransforms, Pose, SceneUpdate, WellKnown};
use runlog::{Record, RunLogBuilder};

const SECTIONS: usize = 3;
const POINTS_PER_SECTION: usize = 9;

// Deliberately unboxed: boxing would allocate in the tick.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy)]
enum ArmRecord {
    Tick {
        tick: u64,
        curvature_per_m: [f64; SECTIONS],
    },
    Frames {
        time_ns: u64,
        ends: [Pose; SECTIONS],
    },
    Backbone {
        time_ns: u64,
        points: [[[f64; 3]; POINTS_PER_SECTION]; SECTIONS],
    },
}

impl Record for ArmRecord {
    fn encode_json(&self, out: &mut Vec<u8>) -> Result<(), serde_json::Error> {
        match self {
            Self::Tick {
                tick,
                curvature_per_m,
            } => serde_json::to_writer(
                out,
                &serde_json::json!({"tick": tick, "curvature_per_m": curvature_per_m}),
            ),
            Self::Frames { time_ns, ends } => {
                FrameTransforms::section_ends_from_base(*time_ns, BASE_FRAME, ends).write_json(out)
            }
            Self::Backbone { time_ns, points } => {
                SceneUpdate::backbone(*time_ns, BASE_FRAME, "backbone", points, 0.015)
                    .write_json(out)
            }
        }
    }
}

const TICK_SCHEMA: &str = r#"{"title":"octarm.DemoTick","type":"object","properties":{"tick":{"type":"integer"},"curvature_per_m":{"type":"array","items":{"type":"number"}}}}"#;

/// Planar constant-curvature sections in the x-z plane, base along +z; signed curvature > 0
/// bends toward +x. Returns section end poses and backbone points (base frame).
fn arm(
    curvature_per_m: &[f64; SECTIONS],
    length_m: f64,
) -> ([Pose; SECTIONS], [[[f64; 3]; POINTS_PER_SECTION]; SECTIONS]) {
    let mut ends = [Pose::IDENTITY; SECTIONS];
    let mut points = [[[0.0; 3]; POINTS_PER_SECTION]; SECTIONS];
    let (mut x, mut z, mut heading) = (0.0f64, 0.0f64, 0.0f64);
    for (i, &k) in curvature_per_m.iter().enumerate() {
        let at = |s: f64| -> (f64, f64, f64) {
            if k.abs() < 1e-9 {
                (x + s * heading.sin(), z + s * heading.cos(), heading)
            } else {
                let h = heading + k * s;
                (
                    x + (heading.cos() - h.cos()) / k,
                    z + (h.sin() - heading.sin()) / k,
                    h,
                )
            }
        };
        for (j, p) in points[i].iter_mut().enumerate() {
            let s = length_m * j as f64 / (POINTS_PER_SECTION - 1) as f64;
            let (px, pz, _) = at(s);
            *p = [px, 0.0, pz];
        }
        let (ex, ez, eh) = at(length_m);
        ends[i] = Pose {
            translation_m: [ex, 0.0, ez],
            // Rotation about +y by the heading maps +z onto the backbone tangent.
            rotation_xyzw: [0.0, (eh / 2.0).sin(), 0.0, (eh / 2.0).cos()],
        };
        (x, z, heading) = (ex, ez, eh);
    }
    (ends, points)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut dir = "logs".to_owned();
    let mut abort = false;
    for a in args.by_ref() {
        if a == "--abort" {
            abort = true;
        } else {
            dir = a;
        }
    }
    let mut b = RunLogBuilder::<ArmRecord>::create(&dir, "demo")?
        .flush_interval(Duration::from_millis(200));
    let tick_ch = b.register_json("/arm/tick", "octarm.DemoTick", TICK_SCHEMA)?;
    let tf_ch = b.register_foxglove("/arm/tf", WellKnown::FrameTransforms)?;
    let scene_ch = b.register_foxglove("/arm/backbone", WellKnown::SceneUpdate)?;
    let log = b.start()?;
    eprintln!("writing {}", log.path().display());
    let tx = log.sender();
    let t0 = runlog::unix_time_ns();
    // 5 s of a 1 kHz tick (simulated time, written as fast as possible), Foxglove at 50 Hz.
    for tick in 0..5000u64 {
        let t_s = tick as f64 * 1e-3;
        let time_ns = t0 + tick * 1_000_000;
        let curvature_per_m = [
            3.0 * (t_s * 1.3).sin(),
            4.0 * (t_s * 1.7 + 1.0).sin(),
            5.0 * (t_s * 2.3 + 2.0).sin(),
        ];
        tx.send(
            tick_ch,
            time_ns,
            ArmRecord::Tick {
                tick,
                curvature_per_m,
            },
        );
        if tick % 20 == 0 {
            let (ends, points) = arm(&curvature_per_m, 0.25);
            tx.send(tf_ch, time_ns, ArmRecord::Frames { time_ns, ends });
            tx.send(scene_ch, time_ns, ArmRecord::Backbone { time_ns, points });
        }
        if tick % 200 == 0 {
            // Pace the demo a little so the writer keeps up (1000 ticks per 0.2 s).
            std::thread::sleep(Duration::from_millis(40));
        }
        if abort && tick == 2000 {
            while log.stats().flushed < 2000 {
                std::thread::sleep(Duration::from_millis(10));
            }
            eprintln!("aborting after {} flushed messages", log.stats().flushed);
            std::process::abort();
        }
    }
    let stats = log.finish()?;
    eprintln!(
        "done: {} written, {} dropped, {} flushes",
        stats.written, stats.dropped, stats.flushes
    );
    Ok(())
}
