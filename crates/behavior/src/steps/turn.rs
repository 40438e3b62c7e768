//! `turn`: turn in place by an angle with the walking policy, then stop.
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_kin::frames::{wrap_angle, yaw_of_quat};
use wbhold_robot::Robot;
use wbhold_task::PolicyName;

/// A turn ends this close to its angle (rad; the policy keeps turning a little).
pub const TURN_TOLERANCE: f64 = 0.03;

pub struct Turn {
    angle_deg: f64,
    yaw_rate: f64,
    policy: PolicyName,
    timeout: f64,
    clock: Clock,
    /// How far it has turned (rad), and the last yaw seen.
    turned: f64,
    last_yaw: f64,
}

impl Turn {
    pub fn new(angle_deg: f64, yaw_rate: f64, policy: PolicyName, timeout: f64) -> Turn {
        Turn {
            angle_deg,
            yaw_rate,
            policy,
            timeout,
            clock: Clock::default(),
            turned: 0.0,
            last_yaw: 0.0,
        }
    }
}

fn pelvis_yaw(robot: &Robot) -> f64 {
    yaw_of_quat(robot.sim().xquat(robot.pelvis()))
}

impl Behavior for Turn {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        let rate = self.yaw_rate.abs() * self.angle_deg.signum();
        robot.set_walk_command(self.policy, 0.0, 0.0, rate)?;
        self.last_yaw = pelvis_yaw(robot);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        let elapsed = self.clock.elapsed(robot);
        let yaw = pelvis_yaw(robot);
        self.turned += wrap_angle(yaw - self.last_yaw);
        self.last_yaw = yaw;
        let goal = self.angle_deg.to_radians();
        if self.turned.abs() >= goal.abs() - TURN_TOLERANCE {
            match robot.set_walk_command(self.policy, 0.0, 0.0, 0.0) {
                Ok(()) => Status::Done,
                Err(e) => Status::Failed(Failure::new(FailureKind::Policy, e.to_string())),
            }
        } else if elapsed >= self.timeout {
            Status::Failed(Failure::new(
                FailureKind::Timeout,
                format!(
                    "turned {:.0}° of {:.0}° in {elapsed:.1} s",
                    self.turned.to_degrees(),
                    self.angle_deg
                ),
            ))
        } else {
            Status::Running
        }
    }
}
