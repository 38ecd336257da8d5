//! The object-motion tasks on the rod plant, 3-section arm: every fitting synergy and
//! direct mode bring the free cylinder toward the base (docs/operator-effort.md, the rod
//! table), and the wrap-and-pull grasp of the free cylinder really moves it (the RCS sees
//! it where the plant pushed it).

use grasp_bench::objects::{KEEP_M, ObjectKind, PULL_M, object_task};
use grasp_bench::rod_table::run_object_task;

const ARM: &str = include_str!("../../../config/octarm-v.toml");

#[test]
fn every_operator_moves_the_object_on_three_sections() {
    for kind in ObjectKind::ALL {
        let task = object_task("3", ARM, kind).expect("task");
        let rows = run_object_task(&task, None).expect("runs");
        assert!(rows.len() >= 2, "{kind:?}: synergies and direct");
        for r in &rows {
            let m = &r.metrics;
            assert!(m.success, "{kind:?} / {}: {m:?}", r.policy);
            let goal = if kind == ObjectKind::EnvelopAndKeep {
                KEEP_M
            } else {
                PULL_M
            };
            assert!(m.moved_toward_base_m >= goal, "{m:?}");
            assert!(m.peak_force_n > 0.0, "the arm pushed it: {m:?}");
            if r.policy != "direct" {
                assert!(m.dimensions <= 2, "a synergy: {m:?}");
                assert_eq!(m.section_switches, 0);
            }
        }
    }
}
