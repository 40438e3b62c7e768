//! A behaviour: what one step of a task does, with its own state.
use crate::failure::Failure;
use crate::holds::{HoldKind, Holds};
use crate::stage::Status;
use wbhold_robot::{Robot, RobotError};
use wbhold_sim::Side;

/// Why a behaviour could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The step cannot run here (an unreachable keypoint, a busy arm, …): it fails.
    #[error("{0}")]
    Failed(Failure),
    /// The robot could not be commanded (e.g. a walking policy's weights are missing): the run
    /// stops with this error.
    #[error(transparent)]
    Robot(#[from] RobotError),
}

impl From<Failure> for StartError {
    fn from(f: Failure) -> StartError {
        StartError::Failed(f)
    }
}

/// What a behaviour's success does to the holds.
#[derive(Debug, Clone, PartialEq)]
pub enum HoldChange {
    /// Nothing.
    Keep,
    /// The robot now holds `object` (a helper holding it lets go).
    Begin {
        object: String,
        side: Side,
        kind: HoldKind,
    },
    /// `object` is no longer held.
    End { object: String },
}

/// One step kind's or primitive's behaviour. The sequencer calls [`Behavior::start`] once,
/// then [`Behavior::update`] before every tick until it is done or failed, then
/// [`Behavior::end`]. A behaviour commands the robot only through [`Robot`]'s methods.
pub trait Behavior: Send {
    /// Plans from the current state and starts commanding the robot.
    fn start(&mut self, robot: &mut Robot, holds: &Holds) -> Result<(), StartError>;

    /// Checks progress (and steers) before a tick.
    fn update(&mut self, robot: &mut Robot) -> Status;

    /// The behaviour has ended (done, failed or aborted): undo what must not outlive it.
    fn end(&mut self, _robot: &mut Robot) -> Result<(), RobotError> {
        Ok(())
    }

    /// What its success does to the holds.
    fn on_success(&self) -> HoldChange {
        HoldChange::Keep
    }
}
