//! The benchmark matrix (which policy on which task) and its markdown table.

use crate::episode::{self, EpisodeError, Metrics};
use crate::policy::Policy;
use crate::policy::curling_reach::CurlOperator;
use crate::policy::direct::DirectOperator;
use crate::policy::tuned_sweep::TunedSweepOperator;
use crate::policy::wrap_and_pull::WrapAndPullOperator;
use crate::task::{Task, TaskKind};

/// Simulated time limit per episode (s).
pub const LIMIT_S: f64 = 120.0;

/// The policies run on a kind of task: the synergies that fit it, the curling reach
/// where it does not fit (to show it fail), and direct mode.
#[must_use]
pub fn policies_for(kind: TaskKind) -> Vec<Box<dyn Policy>> {
    let mut v: Vec<Box<dyn Policy>> = Vec::new();
    match kind {
        TaskKind::TipWrapInReach => {
            v.push(Box::new(WrapAndPullOperator::default()));
            v.push(Box::new(CurlOperator::default()));
        }
        TaskKind::TipWrapBeyondReach => {
            v.push(Box::new(WrapAndPullOperator::default()));
            v.push(Box::new(CurlOperator::default()));
        }
        TaskKind::Envelop => {
            v.push(Box::new(TunedSweepOperator::default()));
            v.push(Box::new(CurlOperator::default()));
        }
    }
    v.push(Box::new(DirectOperator::default()));
    v
}

/// One row of the table.
#[derive(Debug, Clone)]
pub struct Row {
    /// Arm label.
    pub arm: String,
    /// Task.
    pub task: TaskKind,
    /// Policy name.
    pub policy: &'static str,
    /// Disc radius (m).
    pub radius_m: f64,
    /// What was measured.
    pub metrics: Metrics,
}

/// Runs every policy of [`policies_for`] on `task` (only those whose name starts with
/// `only`, if given), with or without the emulator's sensor noise.
pub fn run_task(
    task: &Task,
    only: Option<&str>,
    sensor_noise: bool,
) -> Result<Vec<Row>, EpisodeError> {
    policies_for(task.kind)
        .into_iter()
        .filter(|p| only.is_none_or(|o| p.name().starts_with(o)))
        .map(|mut p| {
            let metrics = episode::run(task, p.as_mut(), LIMIT_S, sensor_noise)?;
            Ok(Row {
                arm: task.arm_label.clone(),
                task: task.kind,
                policy: p.name(),
                radius_m: task.disc.radius_m,
                metrics,
            })
        })
        .collect()
}

/// The markdown table of `rows`.
#[must_use]
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| sections | task | disc r (m) | operator | grasp | wrap (°) | penetration (mm) | input dims | input time (s) | done at (s) | mode switches | section switches |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let m = &r.metrics;
        let grasp = match (m.success, m.timed_out) {
            (true, _) => "yes",
            (false, true) => "no (time limit)",
            (false, false) => "no",
        };
        s.push_str(&format!(
            "| {} | {} | {:.3} | {} | {} | {:.0} | {:.1} | {} | {:.1} | {:.1} | {} | {} |\n",
            r.arm,
            r.task.name(),
            r.radius_m,
            r.policy,
            grasp,
            m.wrap_rad.to_degrees(),
            m.penetration_m * 1e3,
            m.dimensions,
            m.input_time_s,
            m.completion_s,
            m.mode_switches,
            m.section_switches,
        ));
    }
    s
}
