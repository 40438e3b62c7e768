//! `handover`: a helper hands an object to the robot — held still beside it until a body hold
//! takes it, or put into an open gripper that closes on it.
use super::Clock;
use super::grasp::{default_grip_force, object_info};
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{HoldKind, Holds, check_gripper_hold};
use crate::stage::{GripWait, Stage, StageMachine, Status};
use wbhold_control::GripMode;
use wbhold_kin::Pose;
use wbhold_kin::frames::{quat_of_yaw, rot_z, yaw_of_quat};
use wbhold_robot::{ArmFrame, Robot};
use wbhold_sim::Side;
use wbhold_task::TargetFrame;

/// `handover` beside the robot: the object is held still at `pos` (x, y in the pelvis's
/// heading frame at the step's start, z the world height), turned `yaw_deg` from the heading,
/// until a body hold takes it ([`Robot::let_go`]).
pub fn handover_at(
    robot: &mut Robot,
    object: &str,
    pos: [f64; 3],
    yaw_deg: f64,
) -> Result<(), Failure> {
    if robot.object(object).is_none() {
        return Err(Failure::unknown_object(object));
    }
    let p = robot.target_in_world(TargetFrame::Heading, pos);
    let yaw = yaw_of_quat(robot.sim().xquat(robot.pelvis())) + yaw_deg.to_radians();
    robot
        .present(object, p, quat_of_yaw(yaw))
        .map_err(|_| Failure::unknown_object(object))
}

/// Stages of `handover` into a gripper: the gripper opens, the object is held still at the
/// pinch point (plus `offset` in the pinch frame, its z axis along the pinch frame's z, turned
/// `yaw_deg` about it), the gripper closes on it under force control, the helper lets go, and
/// the grasp must hold on its own for half a second.
pub fn handover_into(
    robot: &mut Robot,
    object: &str,
    side: Side,
    offset: [f64; 3],
    yaw_deg: f64,
) -> Result<Vec<Stage>, Failure> {
    let obj = object_info(robot, object)?;
    if robot.grippers().hand(side).actuators.is_empty() {
        return Err(Failure::new(
            FailureKind::NoHand,
            format!(
                "the {} arm has no end-effector to take `{object}` with",
                side.as_str()
            ),
        ));
    }
    let name = object.to_string();
    // The object's pose in the pinch frame.
    let in_pinch = Pose {
        pos: offset,
        rot: rot_z(yaw_deg.to_radians()),
    };
    let present = move |r: &mut Robot| {
        let site = r.zone_site(side, ArmFrame::Pinch);
        let pinch = Pose {
            pos: r.sim().site_xpos(site),
            rot: r.sim().site_xmat(site),
        };
        let at = pinch.compose(&in_pinch);
        r.present(&name, at.pos, at.quat())
            .map_err(|_| Failure::unknown_object(&name))
    };
    let name = object.to_string();
    let body = obj.body;
    Ok(vec![
        Stage::Grip {
            side,
            mode: GripMode::Position(0.0),
            rate: Some(2.0),
            wait: GripWait::Time(0.6),
        },
        Stage::Action("present", Box::new(present)),
        Stage::Grip {
            side,
            mode: GripMode::Force {
                newtons: default_grip_force(obj.mass, obj.friction),
            },
            rate: Some(2.0),
            wait: GripWait::Contact {
                newtons: 1.0,
                timeout: 1.5,
                settle: 0.5,
            },
        },
        Stage::Action(
            "let go",
            Box::new(move |r: &mut Robot| {
                r.let_go(&name);
                Ok(())
            }),
        ),
        Stage::Wait(0.5),
        Stage::Check(
            "grasp check",
            Box::new(move |r: &Robot| check_gripper_hold(r, side, body)),
        ),
    ])
}

/// The `handover` step: into a gripper (a primitive), or beside the robot (held for
/// [`wbhold_task::HANDOVER_S`], until a body hold takes it).
pub struct Handover {
    object: String,
    arm: Option<Side>,
    pos: [f64; 3],
    yaw_deg: f64,
    clock: Clock,
    machine: Option<StageMachine>,
}

impl Handover {
    pub fn new(object: &str, arm: Option<Side>, pos: [f64; 3], yaw_deg: f64) -> Handover {
        Handover {
            object: object.to_string(),
            arm,
            pos,
            yaw_deg,
            clock: Clock::default(),
            machine: None,
        }
    }
}

impl Behavior for Handover {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        match self.arm {
            Some(side) => {
                let stages = handover_into(robot, &self.object, side, self.pos, self.yaw_deg)?;
                self.machine = Some(StageMachine::new(stages));
            }
            None => handover_at(robot, &self.object, self.pos, self.yaw_deg)?,
        }
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        match &mut self.machine {
            Some(m) => m.update(robot),
            None => self.clock.done_after(robot, wbhold_task::HANDOVER_S),
        }
    }

    fn on_success(&self) -> HoldChange {
        match self.arm {
            Some(side) => HoldChange::Begin {
                object: self.object.clone(),
                side,
                kind: HoldKind::Gripper,
            },
            None => HoldChange::Keep,
        }
    }
}
