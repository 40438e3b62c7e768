//! One behaviour per step kind, one file each; [`behavior`] picks a step's.
use crate::behavior::Behavior;
use crate::stage::Status;
use wbhold_robot::Robot;
use wbhold_task::{Step, WalkUntil};

pub mod arm_pose;
pub mod grasp;
pub mod handover;
pub mod place;
pub mod release;
pub mod stand;
pub mod still;
pub mod torso;
pub mod turn;
pub mod under_arm;
pub mod wait;
pub mod walk;
pub mod walk_to;
pub mod wrist_torso;

/// The behaviour of a task step.
pub fn behavior(step: &Step) -> Box<dyn Behavior> {
    match step {
        Step::Hold { duration, height } => Box::new(still::Still::new(*duration, *height)),
        Step::Stand { duration } => Box::new(stand::Stand::new(*duration)),
        Step::Walk(w) => match &w.until {
            WalkUntil::Reach(_) => Box::new(walk_to::WalkTo::new(w.clone())),
            _ => Box::new(walk::Walk::new(step.expected_duration(), w.clone())),
        },
        Step::Torso {
            yaw,
            roll,
            pitch,
            duration,
        } => Box::new(torso::Torso::new([*yaw, *roll, *pitch], *duration)),
        Step::Arm {
            arm,
            joints,
            duration,
        } => Box::new(arm_pose::ArmPose::new(*arm, *joints, *duration)),
        Step::Turn {
            angle_deg,
            yaw_rate,
            policy,
            timeout,
        } => Box::new(turn::Turn::new(
            *angle_deg,
            *yaw_rate,
            *policy,
            timeout.unwrap_or(2.0 * step.expected_duration() + 5.0),
        )),
        Step::Release { object } => Box::new(release::Release::new(object)),
        Step::Wait { duration, until } => Box::new(wait::Wait::new(*duration, until.clone())),
        Step::Handover {
            object,
            arm,
            pos,
            yaw_deg,
        } => Box::new(handover::Handover::new(object, *arm, *pos, *yaw_deg)),
        Step::GripperGrasp(g) => Box::new(grasp::Grasp::new(grasp::GraspParams::of_step(g))),
        Step::GripperPlace(p) => Box::new(place::Place::new(p.clone())),
        Step::WristTorsoHold(h) => Box::new(wrist_torso::WristTorso::new(
            wrist_torso::HoldParams::of_step(h),
        )),
        Step::UnderArmHold(h) => Box::new(under_arm::UnderArm::new(
            under_arm::UnderArmParams::of_step(h),
        )),
        Step::UnderArmRetrieve {
            object,
            arm,
            grip_force,
        } => Box::new(under_arm::Retrieve::new(object, *arm, *grip_force)),
    }
}

/// When a behaviour started, and whether a duration has passed.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Clock {
    start: f64,
}

impl Clock {
    pub(crate) fn start(robot: &Robot) -> Clock {
        Clock {
            start: robot.time(),
        }
    }

    /// Time since the start (s).
    pub(crate) fn elapsed(&self, robot: &Robot) -> f64 {
        robot.time() - self.start
    }

    /// Whether `duration` has passed, with half a tick of slack so float time reaches exact
    /// durations.
    pub(crate) fn passed(&self, robot: &Robot, duration: f64) -> bool {
        let half_tick = robot.sim().timestep() * 0.5;
        self.elapsed(robot) + half_tick >= duration
    }

    /// A timed behaviour's status: done once `duration` has passed.
    pub(crate) fn done_after(&self, robot: &Robot, duration: f64) -> Status {
        if self.passed(robot, duration) {
            Status::Done
        } else {
            Status::Running
        }
    }
}
