//! `arm`: one arm's joints move to given angles (the others stay), e.g. out of the way before a
//! body hold.
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{HoldKind, Holds};
use crate::stage::Status;
use wbhold_robot::{Robot, arm_joints};
use wbhold_sim::Side;

pub struct ArmPose {
    side: Side,
    joints: [Option<f64>; 7],
    duration: f64,
    clock: Clock,
}

impl ArmPose {
    pub fn new(side: Side, joints: [Option<f64>; 7], duration: f64) -> ArmPose {
        ArmPose {
            side,
            joints,
            duration,
            clock: Clock::default(),
        }
    }
}

/// The joint target of an `arm` step: the arm's reference with the given joints replaced,
/// each checked against the model's range.
fn arm_target(robot: &Robot, side: Side, joints: &[Option<f64>; 7]) -> Result<[f64; 7], Failure> {
    let mut q = robot.arm_reference(side);
    let names = arm_joints(side);
    for ((qi, v), (name, key)) in q
        .iter_mut()
        .zip(joints)
        .zip(names.iter().zip(wbhold_task::ARM_JOINT_KEYS))
    {
        let Some(v) = *v else { continue };
        let joint = robot
            .sim()
            .model()
            .joint(name)
            .map_err(|e| Failure::unknown(e.to_string()))?;
        if let Some([lo, hi]) = joint.range
            && !(lo..=hi).contains(&v)
        {
            return Err(Failure::new(
                FailureKind::Unreachable,
                format!("{key} = {v} rad is outside {name}'s range [{lo:.3}, {hi:.3}]"),
            ));
        }
        *qi = v;
    }
    Ok(q)
}

impl Behavior for ArmPose {
    fn start(&mut self, robot: &mut Robot, holds: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        let side = self.side;
        if let Some(h) = holds
            .list()
            .iter()
            .find(|h| h.side == side && h.kind != HoldKind::Gripper)
        {
            return Err(Failure::new(
                FailureKind::Busy,
                format!(
                    "the {} arm holds `{}` against the body (release it first)",
                    side.as_str(),
                    h.object
                ),
            )
            .into());
        }
        let q = arm_target(robot, side, &self.joints)?;
        robot.move_arm_joints(side, &q, self.duration);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.clock.done_after(robot, self.duration)
    }
}
