//! [`Engine`]: the one entry point the robot control loop calls each tick. It validates
//! the arm, sanitises the input, owns every mode's state and dispatches to the selected
//! mode.

use octarm_kin::{PlanarShape, SectionGeometry};

use crate::arm::Arm;
use crate::error::SynergyError;
use crate::input::{Command, Input, ModeId};
use crate::modes::Synergy;
use crate::modes::corralling_sweep::CorrallingSweep;
use crate::modes::curling_reach::CurlingReach;
use crate::modes::direct::Direct;
use crate::modes::tuned_sweep::TunedSweep;
use crate::modes::wrap_and_pull::WrapAndPull;
use crate::report::StepReport;

/// Every built-in mode with its state, and the mode that ran last.
///
/// **Mode switching** is allowed at any tick, from any shape. The shape is never reset:
/// the new mode continues from wherever the arm is. On the first tick of a mode its
/// state is reset, so the curl and corral modes read their side from the shape (see
/// [`crate::SideLatch`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Engine {
    direct: Direct,
    wrap_and_pull: WrapAndPull,
    curling_reach: CurlingReach,
    corralling_sweep: CorrallingSweep,
    tuned_sweep: TunedSweep,
    last_mode: Option<ModeId>,
}

impl Engine {
    /// A fresh engine (no mode has run).
    #[must_use]
    pub const fn new() -> Self {
        Self {
            direct: Direct,
            wrap_and_pull: WrapAndPull,
            curling_reach: CurlingReach::new(),
            corralling_sweep: CorrallingSweep::new(),
            tuned_sweep: TunedSweep,
            last_mode: None,
        }
    }

    /// Forgets every mode's state, as if no mode had run. Call it when the shapes were
    /// replaced from outside (re-homing, a measured shape).
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// The mode that ran last, if any.
    #[must_use]
    pub fn last_mode(&self) -> Option<ModeId> {
        self.last_mode
    }

    /// Advances `shapes` (one per section, base first) by one tick of `input`, within the
    /// limits of `geometry`. On error nothing is changed.
    ///
    /// Errors: slices of different lengths, no sections, more than
    /// [`crate::MAX_SECTIONS`], a non-finite shape, a non-positive length. Every field of
    /// `input` is sanitised (see [`Command`]); none causes an error.
    pub fn step(
        &mut self,
        geometry: &[SectionGeometry],
        shapes: &mut [PlanarShape],
        input: &Input,
    ) -> Result<StepReport, SynergyError> {
        let mut arm = Arm::new(geometry, shapes)?;
        let cmd = Command::new(input, arm.section_count());
        let mode = cmd.mode();
        let entered = self.last_mode != Some(mode);
        self.last_mode = Some(mode);
        Ok(match mode {
            ModeId::Direct => run(&mut self.direct, entered, &mut arm, &cmd),
            ModeId::WrapAndPull => run(&mut self.wrap_and_pull, entered, &mut arm, &cmd),
            ModeId::CurlingReach => run(&mut self.curling_reach, entered, &mut arm, &cmd),
            ModeId::CorrallingSweep => run(&mut self.corralling_sweep, entered, &mut arm, &cmd),
            ModeId::TunedSweep => run(&mut self.tuned_sweep, entered, &mut arm, &cmd),
        })
    }
}

/// One tick of `mode`, reset first if it was just entered (statically dispatched).
fn run<S: Synergy>(mode: &mut S, entered: bool, arm: &mut Arm<'_>, cmd: &Command) -> StepReport {
    if entered {
        mode.reset();
    }
    mode.step(arm, cmd)
}
