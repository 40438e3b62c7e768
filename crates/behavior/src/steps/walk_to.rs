//! `walk` to an object or a point: the walking policy is steered until the goal sits at a given
//! place in the robot's heading frame, then stops.
use super::Clock;
use super::walk::{STEER_PERIOD_S, heading_rate, pelvis_yaw};
use crate::behavior::{Behavior, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_robot::Robot;
use wbhold_task::{ReachGoal, WalkTarget, WalkUntil};

/// Gain of a walk to an object (m/s per m of error).
pub const REACH_GAIN: f64 = 1.5;
/// The slowest command of a walk to an object (m/s): HOMIE does not step below about 0.15.
pub const REACH_MIN_SPEED: f64 = 0.2;
/// Default timeout of a walk to an object (s).
pub const REACH_TIMEOUT_S: f64 = 20.0;

pub struct WalkTo {
    walk: wbhold_task::Walk,
    clock: Clock,
    heading: f64,
    steered_at: f64,
    /// Since when the goal has been within tolerance.
    still_since: Option<f64>,
}

impl WalkTo {
    pub fn new(walk: wbhold_task::Walk) -> WalkTo {
        WalkTo {
            walk,
            clock: Clock::default(),
            heading: 0.0,
            steered_at: 0.0,
            still_since: None,
        }
    }

    fn target(&self) -> Option<&WalkTarget> {
        match &self.walk.until {
            WalkUntil::Reach(r) => Some(r),
            _ => None,
        }
    }
}

/// How far the robot still has to go (m, in its heading frame) for a walk to a goal, and its
/// heading (rad).
fn reach_error(robot: &Robot, r: &WalkTarget) -> Option<([f64; 2], f64)> {
    let goal = match &r.goal {
        ReachGoal::Object(o) => robot.sim().xpos(robot.object(o)?.body),
        ReachGoal::Point(q) => [q[0], q[1], robot.sim().xpos(robot.pelvis())[2]],
    };
    let rel = robot.world_to_pelvis(goal);
    let yaw = pelvis_yaw(robot);
    Some(([rel[0] - r.at[0], rel[1] - r.at[1]], yaw))
}

impl Behavior for WalkTo {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        self.steered_at = robot.time();
        robot.walk(&self.walk)?;
        // It steers itself from the first update.
        robot.set_walk_command(self.walk.policy, 0.0, 0.0, 0.0)?;
        if let Some(o) = self.target().and_then(|r| r.object())
            && robot.object(o).is_none()
        {
            return Err(Failure::unknown_object(o).into());
        }
        self.heading = pelvis_yaw(robot);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        let elapsed = self.clock.elapsed(robot);
        if robot.time() - self.steered_at < STEER_PERIOD_S {
            return Status::Running;
        }
        self.steered_at = robot.time();
        let time = robot.time();
        let WalkUntil::Reach(r) = &self.walk.until else {
            return Status::Running;
        };
        let Some((d, yaw)) = reach_error(robot, r) else {
            return Status::Running;
        };
        let (policy, vx) = (self.walk.policy, self.walk.vx);
        let dist = d[0].hypot(d[1]);
        let timeout = self.walk.timeout.unwrap_or(REACH_TIMEOUT_S);
        let steer = heading_rate(self.heading, yaw);
        let (cx, cy) = if dist <= r.tolerance {
            let since = *self.still_since.get_or_insert(time);
            if time - since >= wbhold_task::REACH_SETTLE_S {
                return match robot.set_walk_command(policy, 0.0, 0.0, 0.0) {
                    Ok(()) => Status::Done,
                    Err(e) => Status::Failed(Failure::new(FailureKind::Policy, e.to_string())),
                };
            }
            (0.0, 0.0)
        } else {
            self.still_since = None;
            if elapsed >= timeout {
                let what = match &r.goal {
                    ReachGoal::Object(o) => format!("`{o}` is"),
                    ReachGoal::Point(q) => {
                        format!("the pelvis is, from [{:.2}, {:.2}],", q[0], q[1])
                    }
                };
                return Status::Failed(Failure::new(
                    FailureKind::Timeout,
                    format!(
                        "{what} {:.0} mm from where the walk should bring it after {elapsed:.1} s",
                        dist * 1e3
                    ),
                ));
            }
            // Slow down near the goal, but not below what the policy walks at.
            let v = (REACH_GAIN * dist).clamp(REACH_MIN_SPEED, vx.max(REACH_MIN_SPEED));
            (d[0] / dist * v, d[1] / dist * v)
        };
        if let Err(e) = robot.set_walk_command(policy, cx, cy, steer) {
            return Status::Failed(Failure::new(FailureKind::Steering, e.to_string()));
        }
        Status::Running
    }
}
