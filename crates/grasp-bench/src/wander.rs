//! Tip wander of a holding arm under sensor noise (issue 19, `docs/sensing.md` §5): the
//! real RCS core over the emulated plant, in simulated time, armed with the deadman
//! released and left holding for 30 s, once with the controller on the raw readings
//! (`estimator.enabled = false`) and once on the state estimate, at the emulator's sensor
//! noise ×1 and ×5 (the estimator's noise settings scaled alike).
//!
//! Measured on the emulator's *true* shape (what the arm does) and on the shape the RCS
//! reports (what telemetry shows):
//! - **arming jump**: how far the true tip moved from its pre-arming position, 2 s after
//!   arming (the resync copies the believed shape into the setpoint);
//! - **true wander**: the largest distance of the true tip from its mean over the 30 s;
//! - **reported jitter**: the RMS distance of the reported tip from its mean.

use link::{Command, CommandFlags, Mode};
use octarm_kin::PlanarShape;
use octarm_kin::forward::tip_pose;
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::plant::emulated::EmulatedPlant;
use rcs::timing::Timestamp;

use crate::episode::{EpisodeError, TICK_S, TICKS_PER_COMMAND, rcs_toml};

/// One row of the wander table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wander {
    /// True tip displacement 2 s after arming (m).
    pub arming_jump_m: f64,
    /// Largest distance of the true tip from its mean (m).
    pub true_wander_m: f64,
    /// RMS distance of the reported tip from its mean (m).
    pub reported_jitter_m: f64,
}

fn tip(shapes: &[PlanarShape]) -> [f64; 3] {
    tip_pose(shapes).map_or([f64::NAN; 3], |p| {
        let v = p.translation.vector;
        [v[0], v[1], v[2]]
    })
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn mean(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    let mut m = [0.0; 3];
    for p in v {
        for k in 0..3 {
            m[k] += p[k] / n;
        }
    }
    m
}

fn true_shape(core: &Core<EmulatedPlant>, out: &mut [PlanarShape]) {
    let lengths: Vec<f64> = core.plant().true_lengths_m().collect();
    for ((o, g), l) in out.iter_mut().zip(core.geometry()).zip(lengths.chunks(3)) {
        if let Ok(s) = g.lengths_to_shape([l[0], l[1], l[2]]) {
            *o = s.to_planar();
        }
    }
}

/// Holds the arm of `arm_toml` for `hold_s` seconds with sensor noise ×`noise` and the
/// controller on the estimate (`estimated`) or the raw readings.
pub fn run(
    arm_toml: &str,
    noise: f64,
    estimated: bool,
    hold_s: f64,
) -> Result<Wander, EpisodeError> {
    let mut cfg = RcsConfig::from_strs(&rcs_toml(), arm_toml).map_err(EpisodeError::Config)?;
    let PlantConfig::Emulated(mut params) = cfg.plant else {
        return Err(EpisodeError::NotEmulated);
    };
    params.pressure_noise_kpa *= noise;
    params.length_noise_m *= noise;
    cfg.estimator.pressure_noise_kpa *= noise;
    cfg.estimator.length_noise_m *= noise;
    cfg.estimator.enabled = estimated;
    let plant = EmulatedPlant::new(&cfg.arm, params);
    let mut core = Core::new(&cfg, plant).map_err(EpisodeError::Core)?;
    let n = cfg.arm.section_count();
    let mut shapes = vec![PlanarShape::straight(0.0); n];
    true_shape(&core, &mut shapes);
    let before = tip(&shapes);
    let still = Command {
        mode: Mode::Direct,
        active_sections: (1u32 << n.min(31)) - 1,
        flags: CommandFlags::default(),
        ..Command::default()
    };
    let (mut k, mut seq) = (0u64, 0u64);
    let ticks = (hold_s / TICK_S).round() as u64;
    let (mut truth, mut reported) = (Vec::new(), Vec::new());
    let mut jump = f64::NAN;
    for i in 0..ticks {
        k += 1;
        let cmd = (i % TICKS_PER_COMMAND == 0).then(|| {
            seq += 1;
            Command {
                sequence: seq,
                ..still
            }
        });
        core.tick(
            Timestamp::from_nanos(k * 2_000_000),
            TICK_S,
            TICK_S,
            cmd.as_ref(),
        );
        true_shape(&core, &mut shapes);
        let t = tip(&shapes);
        if i == (2.0 / TICK_S) as u64 {
            jump = dist(t, before);
        }
        truth.push(t);
        reported.push(tip(core.measured()));
    }
    let mt = mean(&truth);
    let mr = mean(&reported);
    let true_wander_m = truth.iter().map(|p| dist(*p, mt)).fold(0.0, f64::max);
    let reported_jitter_m = (reported.iter().map(|p| dist(*p, mr).powi(2)).sum::<f64>()
        / reported.len().max(1) as f64)
        .sqrt();
    Ok(Wander {
        arming_jump_m: jump,
        true_wander_m,
        reported_jitter_m,
    })
}
