//! A fast subset of the operator-effort benchmark (3-section arm, debug build): the
//! policies succeed where their synergy fits the task and fail where it does not, and
//! the counted effort is what the modes imply (1 or 2 stick axes for a synergy, one
//! section switch per further section in direct mode).

use grasp_bench::episode::run;
use grasp_bench::policy::Policy;
use grasp_bench::policy::curling_reach::CurlOperator;
use grasp_bench::policy::direct::DirectOperator;
use grasp_bench::policy::tuned_sweep::TunedSweepOperator;
use grasp_bench::policy::wrap_and_pull::WrapAndPullOperator;
use grasp_bench::table::LIMIT_S;
use grasp_bench::task::{Task, TaskKind, arms, task};

fn three(kind: TaskKind) -> Task {
    let (label, toml) = arms().into_iter().next().expect("arms");
    task(&label, &toml, kind).expect("task")
}

fn episode(t: &Task, p: &mut dyn Policy) -> grasp_bench::episode::Metrics {
    run(t, p, LIMIT_S, false).expect("episode")
}

#[test]
fn wrap_and_pull_reaches_and_wraps_where_the_curl_cannot() {
    let t = three(TaskKind::TipWrapBeyondReach);
    let w = episode(&t, &mut WrapAndPullOperator::default());
    assert!(w.success, "{w:?}");
    assert_eq!(w.dimensions, 2, "x wraps, y reaches: {w:?}");
    assert_eq!((w.mode_switches, w.section_switches), (0, 0));
    let c = episode(&t, &mut CurlOperator::default());
    assert!(!c.success, "the curl cannot lengthen the arm: {c:?}");
}

#[test]
fn tuned_sweep_envelops_where_the_curl_penetrates_and_direct_needs_switches() {
    let t = three(TaskKind::Envelop);
    let s = episode(&t, &mut TunedSweepOperator::default());
    assert!(s.success, "{s:?}");
    assert_eq!(s.dimensions, 1);
    let c = episode(&t, &mut CurlOperator::default());
    assert!(
        !c.success,
        "the tip curls too tight for a large disc: {c:?}"
    );
    let d = episode(&t, &mut DirectOperator::default());
    assert!(d.success, "{d:?}");
    assert!(d.section_switches >= 1 && d.dimensions >= 2, "{d:?}");
}

#[test]
fn success_is_judged_on_the_arm_not_on_the_policy_saying_so() {
    // A policy that declares itself done at once leaves the straight arm: no grasp.
    struct Quit;
    impl Policy for Quit {
        fn name(&self) -> &'static str {
            "quit"
        }
        fn act(&mut self, _: &grasp_bench::policy::Obs<'_>) -> Option<grasp_bench::policy::Stick> {
            None
        }
    }
    let m = episode(&three(TaskKind::TipWrapInReach), &mut Quit);
    assert!(
        !m.success && m.dimensions == 0 && m.input_time_s == 0.0,
        "{m:?}"
    );
}
