//! One object task ([`crate::objects`]) solved by one policy through the real RCS core on
//! the Cosserat-rod plant, in simulated time (500 Hz ticks, commands at 50 Hz), counted as
//! [`crate::episode`] counts the emulator's episodes. The operator watches the arm (its
//! constant-curvature fit from the actuators' noise-free path lengths: the RCS's measured
//! shape with the sensor noise off) and the object where the RCS sees it (it moves).
//! Success is judged on the object after the operator lets go and the arm settles.

use std::collections::BTreeSet;

use link::Mode;
use octarm_kin::contact::{Disc, SectionContact, disc_contact};
use rcs::config::{PlantConfig, RcsConfig};
use rcs::core::Core;
use rcs::plant::Plant as _;
use rcs::plant::physics::PhysicsSnapshot;
use rcs::plant::rod::RodPlant;
use rcs::timing::Timestamp;

use crate::episode::{EpisodeError, SETTLE_S, TICK_S, TICKS_PER_COMMAND, command_for};
use crate::objects::{ObjectKind, ObjectTask, ROD_RCS_TOML};
use crate::policy::{Obs, Policy, Stick};
use crate::task::GRASP_WRAP_RAD;

/// Stick deflection counted as input (as the emulator's episodes).
const INPUT_DEFLECTION: f64 = 0.05;

/// What one object episode measured.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectMetrics {
    /// The object came the task's goal toward the base (and, for envelop and keep, the
    /// arm still holds it).
    pub success: bool,
    /// The policy was still working at the time limit.
    pub timed_out: bool,
    /// How far the object's centre came toward the base (m; negative: pushed away).
    pub moved_toward_base_m: f64,
    /// The arm holds the object at the end: its backbone within the contact tolerance of
    /// the object's reach over a wrap of at least half [`GRASP_WRAP_RAD`].
    pub held: bool,
    /// Peak total normal force on the object (N).
    pub peak_force_n: f64,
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

fn tick(core: &mut Core<RodPlant>, k: &mut u64, seq: &mut u64, cmd: Option<link::Command>) {
    *k += 1;
    let cmd = cmd.map(|mut c| {
        *seq += 1;
        c.sequence = *seq;
        c
    });
    core.tick(
        Timestamp::from_nanos(*k * 2_000_000),
        TICK_S,
        TICK_S,
        cmd.as_ref(),
    );
}

/// The total normal force on the object (N), from the plant's physics.
fn object_force_n(core: &Core<RodPlant>) -> f64 {
    let mut s = PhysicsSnapshot::default();
    core.plant().physics(&mut s);
    s.discs().first().map_or(0.0, |d| d.normal_magnitude_n)
}

/// Runs `policy` on `task` for at most `limit_s` simulated seconds.
pub fn run_object(
    task: &ObjectTask,
    policy: &mut dyn Policy,
    limit_s: f64,
) -> Result<ObjectMetrics, EpisodeError> {
    let cfg = RcsConfig::from_strs(ROD_RCS_TOML, &task.arm_toml).map_err(EpisodeError::Config)?;
    let PlantConfig::Rod(mut params) = cfg.plant else {
        return Err(EpisodeError::NotEmulated);
    };
    params.emulated.pressure_noise_kpa = 0.0;
    params.emulated.length_noise_m = 0.0;
    let plant = RodPlant::new(&cfg.arm, &params).map_err(|_| EpisodeError::NotEmulated)?;
    let mut core = Core::new(&cfg, plant).map_err(EpisodeError::Core)?;
    let caps = cfg.synergy.speed_caps;
    let cap = |m: Mode| caps[usize::from(m.code())];
    let n = cfg.arm.section_count();
    let (mut k, mut seq) = (0u64, 0u64);
    let mut period = |core: &mut Core<RodPlant>, c: link::Command| {
        tick(core, &mut k, &mut seq, Some(c));
        for _ in 1..TICKS_PER_COMMAND {
            tick(core, &mut k, &mut seq, None);
        }
    };
    let idle = Stick::still(Mode::Direct);
    for _ in 0..5 {
        period(&mut core, command_for(&idle, n, false, cap(idle.mode)));
    }
    let reach = task.reach_radius_m();
    let tolerance_m = (0.03 * reach).max(0.005);
    let start = core.discs()[0];
    let mut per = vec![SectionContact::default(); n];
    let mut dims: BTreeSet<(u8, u8, u8)> = BTreeSet::new();
    let (mut input_s, mut modes, mut sections, mut peak) = (0.0, 0u32, 0u32, 0.0_f64);
    let (mut last, mut last_direct): (Option<Stick>, Option<u8>) = (None, None);
    let (mut t_s, mut timed_out) = (0.0, true);
    let trace = std::env::var_os("GRASP_TRACE").is_some();
    while t_s < limit_s {
        let shapes = core.measured().to_vec();
        let d = core.discs()[0];
        let disc = Disc::new(d.centre_x_m, d.centre_z_m, reach).unwrap_or(d);
        let contact = disc_contact(&shapes, &disc, tolerance_m, &mut per).unwrap_or_default();
        let obs = Obs {
            t_s,
            shapes: &shapes,
            contact,
            sections: &per,
            disc,
            side: task.side,
            tolerance_m,
            target_wrap_rad: GRASP_WRAP_RAD,
        };
        let act = policy.act(&obs);
        let f = object_force_n(&core);
        peak = peak.max(f);
        if trace && ((t_s * 50.0).round() as u64).is_multiple_of(10) {
            eprintln!(
                "t {t_s:5.2} obj ({:.3},{:.3}) wrap {:6.3} clr {:7.4} force {f:6.1} act {:?}",
                d.centre_x_m,
                d.centre_z_m,
                obs.contact.wrap_rad,
                obs.contact.min_clearance_m,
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
        let sec = if stick.mode == Mode::Direct {
            if last_direct.is_some_and(|s| s != stick.direct_section) {
                sections += 1;
            }
            last_direct = Some(stick.direct_section);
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
        period(&mut core, command_for(&stick, n, true, cap(stick.mode)));
        t_s += TICK_S * TICKS_PER_COMMAND as f64;
    }
    let still = Stick {
        x: 0.0,
        y: 0.0,
        ..last.unwrap_or(idle)
    };
    for _ in 0..(SETTLE_S / (TICK_S * TICKS_PER_COMMAND as f64)) as usize {
        period(&mut core, command_for(&still, n, true, cap(still.mode)));
    }
    let end = core.discs()[0];
    let moved = start.centre_x_m.hypot(start.centre_z_m) - end.centre_x_m.hypot(end.centre_z_m);
    let end_reach = Disc::new(end.centre_x_m, end.centre_z_m, reach).unwrap_or(end);
    let c = disc_contact(core.measured(), &end_reach, tolerance_m, &mut per).unwrap_or_default();
    let held = c.touching != 0 && task.side.sign() * c.wrap_rad >= 0.5 * GRASP_WRAP_RAD;
    let goal = moved >= task.goal_m;
    Ok(ObjectMetrics {
        success: goal && (task.kind != ObjectKind::EnvelopAndKeep || held),
        timed_out,
        moved_toward_base_m: moved,
        held,
        peak_force_n: peak,
        dimensions: dims.len(),
        input_time_s: input_s,
        completion_s: t_s,
        mode_switches: modes,
        section_switches: sections,
    })
}
