//! The object-motion matrix on the rod plant (which operator on which task,
//! [`crate::objects`]) and its markdown table: the rod rows of `docs/operator-effort.md`.

use crate::episode::EpisodeError;
use crate::objects::{ObjectKind, ObjectTask};
use crate::policy::Policy;
use crate::policy::curling_reach::CurlOperator;
use crate::policy::direct::DirectOperator;
use crate::policy::object::{EnvelopWrap, Mover, ObjectOperator};
use crate::policy::wrap_and_pull::WrapAndPullOperator;
use crate::rod_episode::{ObjectMetrics, run_object};

/// Simulated time limit per object episode (s).
pub const OBJECT_LIMIT_S: f64 = 60.0;

/// The operators run on an object task of an arm of `sections` sections: the synergies
/// that fit it and direct mode.
#[must_use]
pub fn object_policies(task: &ObjectTask, sections: usize) -> Vec<ObjectOperator> {
    let tip = 1u32 << (sections - 1);
    let distal = ((1u32 << sections) - 1) & !1;
    let g = task.goal_m;
    let b = |p: Box<dyn Policy>| Some(p);
    match task.kind {
        ObjectKind::WrapAndPull => vec![
            ObjectOperator::new(
                "wrap-and-pull",
                b(Box::<WrapAndPullOperator>::default()),
                Mover::Pull { wrapping: tip },
                g,
            ),
            ObjectOperator::new(
                "curling reach",
                b(Box::<CurlOperator>::default()),
                Mover::Curl,
                g,
            ),
            ObjectOperator::new(
                "direct",
                b(Box::<DirectOperator>::default()),
                Mover::DirectShorten,
                g,
            ),
        ],
        ObjectKind::Sweep => vec![
            ObjectOperator::new("corralling sweep", None, Mover::Corral, g),
            ObjectOperator::new("tuned sweep", None, Mover::TunedSweep, g),
            ObjectOperator::new("direct", None, Mover::DirectSweep, g),
        ],
        ObjectKind::EnvelopAndKeep => vec![
            ObjectOperator::new(
                "wrap-and-pull",
                b(Box::new(EnvelopWrap::new(distal))),
                Mover::Pull { wrapping: distal },
                g,
            ),
            ObjectOperator::new(
                "direct",
                b(Box::<DirectOperator>::default()),
                Mover::DirectShorten,
                g,
            ),
        ],
    }
}

/// One row of the rod table.
#[derive(Debug, Clone)]
pub struct ObjectRow {
    /// Arm label.
    pub arm: String,
    /// Task.
    pub task: ObjectKind,
    /// Operator name.
    pub policy: &'static str,
    /// Object radius (m).
    pub radius_m: f64,
    /// Goal toward the base (m).
    pub goal_m: f64,
    /// What was measured.
    pub metrics: ObjectMetrics,
}

/// Runs every operator of [`object_policies`] on `task` (those whose name starts with
/// `only`, if given).
pub fn run_object_task(
    task: &ObjectTask,
    only: Option<&str>,
) -> Result<Vec<ObjectRow>, EpisodeError> {
    object_policies(task, task.arm.section_count())
        .into_iter()
        .filter(|p| only.is_none_or(|o| p.name().starts_with(o)))
        .map(|mut p| {
            let metrics = run_object(task, &mut p, OBJECT_LIMIT_S)?;
            Ok(ObjectRow {
                arm: task.arm_label.clone(),
                task: task.kind,
                policy: p.name(),
                radius_m: task.object.radius_m,
                goal_m: task.goal_m,
                metrics,
            })
        })
        .collect()
}

/// The markdown table of `rows`.
#[must_use]
pub fn object_markdown(rows: &[ObjectRow]) -> String {
    let mut s = String::from(
        "| sections | task | object r (m) | operator | done | moved toward base (mm) | goal (mm) | held at end | peak force (N) | input dims | input time (s) | done at (s) | mode switches | section switches |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let m = &r.metrics;
        let done = match (m.success, m.timed_out) {
            (true, _) => "yes",
            (false, true) => "no (time limit)",
            (false, false) => "no",
        };
        s.push_str(&format!(
            "| {} | {} | {:.3} | {} | {} | {:.0} | {:.0} | {} | {:.1} | {} | {:.1} | {:.1} | {} | {} |\n",
            r.arm,
            r.task.name(),
            r.radius_m,
            r.policy,
            done,
            m.moved_toward_base_m * 1e3,
            r.goal_m * 1e3,
            if m.held { "yes" } else { "no" },
            m.peak_force_n,
            m.dimensions,
            m.input_time_s,
            m.completion_s,
            m.mode_switches,
            m.section_switches,
        ));
    }
    s
}
