//! Observers: what watches a run after every tick, without commanding it.
use crate::error::RunError;
use wbhold_kin::Pose;
use wbhold_log::Event;
use wbhold_robot::{ArmFrame, PlanError, Robot};
use wbhold_sim::Side;

/// What an observer sees of the robot after a tick: everything read-only, and the pose each
/// arm's reference puts a frame at (computed with that arm's IK configuration as scratch).
pub struct Observed<'a> {
    robot: &'a mut Robot,
}

impl Observed<'_> {
    pub(crate) fn new(robot: &mut Robot) -> Observed<'_> {
        Observed { robot }
    }

    pub fn robot(&self) -> &Robot {
        self.robot
    }

    /// World pose of an arm frame with the arm at its reference.
    pub fn reference_pose(&mut self, side: Side, frame: ArmFrame) -> Result<Pose, PlanError> {
        self.robot.reference_pose(side, frame)
    }
}

/// Watches a run: its events and every tick. It cannot command the robot.
pub trait Observer {
    /// An event of the run (in the order they happen).
    fn event(&mut self, _event: &Event) -> Result<(), RunError> {
        Ok(())
    }

    /// After tick number `tick` (1 after the first).
    fn after_tick(&mut self, _view: &mut Observed<'_>, _tick: u64) -> Result<(), RunError> {
        Ok(())
    }
}
