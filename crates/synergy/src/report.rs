//! What one step did: which sections moved, which sat at a limit, and which phase of its
//! algorithm the mode ran.

use octarm_kin::Side;

use crate::set::SectionSet;

/// The phase a mode ran in this tick (for the operator's display and the run log).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Activity {
    /// No input (or nothing to move).
    #[default]
    Idle,
    /// Wrap-and-pull, tuned sweep or direct mode moved (or tried to move) sections.
    Moving,
    /// The curl algorithm ran toward this side.
    Curl(Side),
    /// The uncurl algorithm straightened an arm curled toward this side.
    Uncurl(Side),
    /// The corral algorithm ran toward this side.
    Corral(Side),
    /// The uncorral algorithm straightened an arm corralled toward this side.
    Uncorral(Side),
}

/// The outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Sections whose shape changed.
    pub moved: SectionSet,
    /// Sections the mode drove against a feasibility limit (reached this tick or already
    /// there). Reaching zero curvature while straightening is not a limit.
    pub at_limit: SectionSet,
    /// The phase the mode ran (the last one, if it changed within the tick).
    pub activity: Activity,
    /// Part of the tick (s) at its end during which nothing moved because everything the
    /// mode drives had reached its limit.
    pub unused_s: f64,
}

impl StepReport {
    /// A report of a step that changed nothing.
    pub const IDLE: Self = Self {
        moved: SectionSet::EMPTY,
        at_limit: SectionSet::EMPTY,
        activity: Activity::Idle,
        unused_s: 0.0,
    };
}
