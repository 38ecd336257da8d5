//! One task solved by one policy, through the real RCS core: `rcs::core::Core` over the
//! emulated plant, in process, in simulated time (500 Hz ticks, commands at 50 Hz as the
//! OCU sends them). The policy watches the arm itself — the emulator's true shape, as
//! the paper's operator watched the real arm — not the shape computed from the sensors:
//! on the 16-section arm the emulator's 0.2 mm length noise alone moves that computed tip
//! by about 0.1 m from tick to tick, far more than a grasp's tolerance. Success is judged
//! on the true shape after the operator lets go and the arm settles.
//!
//! Counted per episode:
//! - **input time** — command periods with a deflected stick (s);
//! - **input dimensions** — distinct quantities the operator drove: a stick axis in a
//!   synergy mode, or a (section, axis) pair in direct mode, where each axis drives one
//!   shape parameter of the selected section;
//! - **mode switches** — changes of the command's mode after the first command;
//! - **section switches** — changes of the direct-mode section between direct commands.

use std::collections::BTreeSet;

use link::{Command, CommandFlags, Mode};
use octarm_kin::PlanarShape;
use octarm_kin::contact::{DiscContact, SectionContact, disc_contact};
use rcs::config::{BUILTIN_RCS_TOML, PlantConfig, RcsConfig, SpeedCap};
use rcs::core::Core;
use rcs::plant::emulated::EmulatedPlant;
use rcs::timing::Timestamp;

use crate::policy::{Obs, Policy, Stick};
use crate::task::Task;

/// Loop tick (s), as the shipped RCS configuration (500 Hz).
pub const TICK_S: f64 = 0.002;
/// Ticks per command: 50 Hz, the OCU's rate.
pub const TICKS_PER_COMMAND: u64 = 10;
/// Time the arm is left to settle after the operator is done (s).
pub const SETTLE_S: f64 = 1.0;
/// Stick deflection counted as input.
const INPUT_DEFLECTION: f64 = 0.05;

/// What one episode measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// Grasped: on the true shape, wrap toward the disc ≥ the target, no section
    /// penetrating beyond the tolerance.
    pub success: bool,
    /// The policy was still working at the time limit.
    pub timed_out: bool,
    /// Wrap toward the disc on the true shape at the end (rad).
    pub wrap_rad: f64,
    /// Penetration depth on the true shape at the end (m).
    pub penetration_m: f64,
    /// Distinct input dimensions driven.
    pub dimensions: usize,
    /// Time with the stick deflected (s).
    pub input_time_s: f64,
    /// Time until the policy was done (s).
    pub completion_s: f64,
    /// Mode changes.
    pub mode_switches: u32,
    /// Direct-mode section changes.
    pub section_switches: u32,
}

/// Why an episode could not run.
#[derive(Debug)]
pub enum EpisodeError {
    /// The RCS configuration or arm file was refused.
    Config(rcs::config::ConfigError),
    /// The core refused the plant.
    Core(rcs::core::CoreError),
    /// The shipped configuration does not use the emulated plant.
    NotEmulated,
}

impl core::fmt::Display for EpisodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Config(e) => write!(f, "config: {e}"),
            Self::Core(e) => write!(f, "core: {e}"),
            Self::NotEmulated => f.write_str("the shipped RCS config is not on the emulated plant"),
        }
    }
}

impl std::error::Error for EpisodeError {}

/// The command the OCU would send for `stick`: every section active, speeds requested
/// at `stick.speed` × the mode's cap `cap`.
#[must_use]
pub fn command_for(stick: &Stick, sections: usize, enable: bool, cap: SpeedCap) -> Command {
    let speed = stick.speed.clamp(0.01, 1.0);
    let all = if sections >= 32 {
        u32::MAX
    } else {
        (1u32 << sections) - 1
    };
    Command {
        mode: stick.mode,
        stick_x: stick.x.clamp(-1.0, 1.0) as f32,
        stick_y: stick.y.clamp(-1.0, 1.0) as f32,
        active_sections: all,
        tuned_sections: stick.tuned,
        wrapping_sections: stick.wrapping,
        direct_section: stick.direct_section,
        alpha: stick.alpha as f32,
        max_curvature_rate_per_m_s: (speed * cap.curvature_rate_per_m_s) as f32,
        max_length_rate_m_s: (speed * cap.length_rate_m_s) as f32,
        flags: CommandFlags {
            enable,
            estop: false,
            rearm: false,
            sweep_right: stick.sweep_right,
        },
        ..Command::default()
    }
}

struct Sim {
    core: Core<EmulatedPlant>,
    k: u64,
    seq: u64,
}

impl Sim {
    fn tick(&mut self, cmd: Option<Command>) {
        self.k += 1;
        let cmd = cmd.map(|mut c| {
            self.seq += 1;
            c.sequence = self.seq;
            c
        });
        let now = Timestamp::from_nanos(self.k * 2_000_000);
        self.core.tick(now, TICK_S, TICK_S, cmd.as_ref());
    }

    fn command_period(&mut self, cmd: Command) {
        self.tick(Some(cmd));
        for _ in 1..TICKS_PER_COMMAND {
            self.tick(None);
        }
    }

    fn true_shape(&self, out: &mut [PlanarShape]) {
        let lengths: Vec<f64> = self.core.plant().true_lengths_m().collect();
        for ((o, g), l) in out
            .iter_mut()
            .zip(self.core.geometry())
            .zip(lengths.chunks(3))
        {
            if let Ok(s) = g.lengths_to_shape([l[0], l[1], l[2]]) {
                *o = s.to_planar();
            }
        }
    }
}

/// The RCS configuration the benchmark runs on: the shipped `config/rcs.toml`, or the
/// file named by the environment variable `GRASP_RCS_TOML` (to try other settings, e.g.
/// of `[estimator]`, without rebuilding).
#[must_use]
pub fn rcs_toml() -> String {
    std::env::var_os("GRASP_RCS_TOML")
        .and_then(|p| std::fs::read_to_string(p).ok())
        .unwrap_or_else(|| BUILTIN_RCS_TOML.to_owned())
}

/// Runs `policy` on `task` for at most `limit_s` simulated seconds, on the shipped RCS
/// configuration's emulated plant (with its sensor noise, or none if `sensor_noise` is
/// false).
pub fn run(
    task: &Task,
    policy: &mut dyn Policy,
    limit_s: f64,
    sensor_noise: bool,
) -> Result<Metrics, EpisodeError> {
    let rcs_toml = rcs_toml();
    let cfg = RcsConfig::from_strs(&rcs_toml, &task.arm_toml).map_err(EpisodeError::Config)?;
    let PlantConfig::Emulated(mut params) = cfg.plant else {
        return Err(EpisodeError::NotEmulated);
    };
    if !sensor_noise {
        params.pressure_noise_kpa = 0.0;
        params.length_noise_m = 0.0;
    }
    let caps = cfg.synergy.speed_caps;
    let cap = |m: Mode| caps[usize::from(m.code())];
    let plant = EmulatedPlant::new(&cfg.arm, params);
    let core = Core::new(&cfg, plant).map_err(EpisodeError::Core)?;
    let n = cfg.arm.section_count();
    let mut sim = Sim { core, k: 0, seq: 0 };
    // Arm with the deadman released (the RCS's deadman is edge-triggered).
    let idle = Stick::still(Mode::Direct);
    for _ in 0..5 {
        sim.command_period(command_for(&idle, n, false, cap(idle.mode)));
    }
    let mut per = vec![SectionContact::default(); n];
    let mut dims: BTreeSet<(u8, u8, u8)> = BTreeSet::new();
    let (mut input_s, mut modes, mut sections) = (0.0, 0u32, 0u32);
    let mut last: Option<Stick> = None;
    let mut last_direct: Option<u8> = None;
    let mut t_s = 0.0;
    let mut timed_out = true;
    let trace = std::env::var_os("GRASP_TRACE").is_some();
    let mut shapes = sim.core.measured().to_vec();
    while t_s < limit_s {
        sim.true_shape(&mut shapes);
        let contact =
            disc_contact(&shapes, &task.disc, task.tolerance_m, &mut per).unwrap_or_default();
        let obs = Obs {
            t_s,
            shapes: &shapes,
            contact,
            sections: &per,
            disc: task.disc,
            side: task.side,
            tolerance_m: task.tolerance_m,
            target_wrap_rad: task.target_wrap_rad,
        };
        let act = policy.act(&obs);
        if trace && ((t_s * 50.0).round() as u64).is_multiple_of(2) {
            // Estimate against truth: the largest actuator length error, and the
            // believed minus the true bend of each section (mrad).
            let est_err_mm = sim
                .core
                .estimates()
                .iter()
                .zip(sim.core.plant().true_lengths_m())
                .map(|(e, t)| (e.length_m - t).abs() * 1e3)
                .fold(0.0, f64::max);
            let bend_err: Vec<i64> = sim
                .core
                .measured()
                .iter()
                .zip(&shapes)
                .map(|(m, t)| {
                    ((m.signed_curvature_per_m * m.length_m
                        - t.signed_curvature_per_m * t.length_m)
                        * 1e3)
                        .round() as i64
                })
                .collect();
            let base_x = |sh: &[PlanarShape]| {
                let arc: f64 = sh[..n - 1].iter().map(|s| s.length_m).sum();
                octarm_kin::contact::planar_point(sh, arc).map_or(f64::NAN, |p| p.0)
            };
            eprintln!(
                "  est err {est_err_mm:.3} mm, bend err (mrad) {bend_err:?}; tipbase x: setpoint {:.4} believed {:.4} true {:.4} state {:?}",
                base_x(sim.core.setpoint()),
                base_x(sim.core.measured()),
                base_x(&shapes),
                sim.core.state()
            );
            let tip = obs.section_base(n);
            let tb = obs.section_base(n - 1);
            eprintln!(
                "t {t_s:5.2} {} tip ({:.3},{:.3}) tipbase ({:.3},{:.3}) wrap {:6.3} minclr {:7.4} touch {:b} pen {:b} act {:?}",
                sim.core.fault(),
                tip.0,
                tip.1,
                tb.0,
                tb.1,
                obs.contact.wrap_rad,
                obs.contact.min_clearance_m,
                obs.contact.touching,
                obs.contact.penetrating,
                act.map(|a| (a.mode, a.x, a.y, a.direct_section))
            );
        }
        let Some(stick) = act else {
            timed_out = false;
            break;
        };
        if last.is_some_and(|l| l.mode != stick.mode) {
            modes += 1;
        }
        if stick.mode == Mode::Direct {
            if last_direct.is_some_and(|s| s != stick.direct_section) {
                sections += 1;
            }
            last_direct = Some(stick.direct_section);
        }
        let sec = if stick.mode == Mode::Direct {
            stick.direct_section
        } else {
            u8::MAX
        };
        for (axis, v) in [(0u8, stick.x), (1, stick.y)] {
            if v.abs() > INPUT_DEFLECTION {
                dims.insert((stick.mode.code(), sec, axis));
            }
        }
        if stick.x.abs() > INPUT_DEFLECTION || stick.y.abs() > INPUT_DEFLECTION {
            input_s += TICK_S * TICKS_PER_COMMAND as f64;
        }
        last = Some(stick);
        sim.command_period(command_for(&stick, n, true, cap(stick.mode)));
        t_s += TICK_S * TICKS_PER_COMMAND as f64;
    }
    let completion_s = t_s;
    let still = Stick {
        x: 0.0,
        y: 0.0,
        ..last.unwrap_or(idle)
    };
    for _ in 0..(SETTLE_S / (TICK_S * TICKS_PER_COMMAND as f64)) as usize {
        sim.command_period(command_for(&still, n, true, cap(still.mode)));
    }
    let mut truth = sim.core.measured().to_vec();
    sim.true_shape(&mut truth);
    let end: DiscContact =
        disc_contact(&truth, &task.disc, task.tolerance_m, &mut per).unwrap_or_default();
    let wrap_rad = task.side.sign() * end.wrap_rad;
    Ok(Metrics {
        success: wrap_rad >= task.target_wrap_rad && end.penetrating == 0,
        timed_out,
        wrap_rad,
        penetration_m: end.penetration_m(),
        dimensions: dims.len(),
        input_time_s: input_s,
        completion_s,
        mode_switches: modes,
        section_switches: sections,
    })
}
