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
    /// The settle window, open since the goal first came within tolerance.
    settle: Option<Settle>,
    /// After a window whose mean missed, the walk steps on until then before it settles again.
    walk_until: f64,
}

/// The goal's error over the settle window. The pelvis sways within every step (±2–3 cm at a
/// stand), so one sample at the window's edge says little: the walk ends when the window's
/// *mean* error is within tolerance, and it only walks on before the window closes if the goal
/// moves clearly away (twice the tolerance). Ending on the sample alone left a robot standing at
/// the tolerance's edge with the goal flickering in and out until the timeout.
#[derive(Debug, Clone, Copy)]
struct Settle {
    since: f64,
    sum: [f64; 2],
    samples: u32,
}

impl Settle {
    fn mean(&self) -> f64 {
        let n = f64::from(self.samples.max(1));
        (self.sum[0] / n).hypot(self.sum[1] / n)
    }
}

impl WalkTo {
    pub fn new(walk: wbhold_task::Walk) -> WalkTo {
        WalkTo {
            walk,
            clock: Clock::default(),
            heading: 0.0,
            steered_at: 0.0,
            settle: None,
            walk_until: 0.0,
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
        if self.settle.is_none() && elapsed >= timeout {
            let what = match &r.goal {
                ReachGoal::Object(o) => format!("`{o}` is"),
                ReachGoal::Point(q) => format!("the pelvis is, from [{:.2}, {:.2}],", q[0], q[1]),
            };
            return Status::Failed(Failure::new(
                FailureKind::Timeout,
                format!(
                    "{what} {:.0} mm from where the walk should bring it after {elapsed:.1} s",
                    dist * 1e3
                ),
            ));
        }
        if self.settle.is_none() && dist <= r.tolerance && time >= self.walk_until {
            self.settle = Some(Settle {
                since: time,
                sum: [0.0; 2],
                samples: 0,
            });
        }
        if let Some(w) = self.settle.as_mut() {
            w.sum = [w.sum[0] + d[0], w.sum[1] + d[1]];
            w.samples += 1;
            if dist > 2.0 * r.tolerance {
                self.settle = None;
            } else if time - w.since >= wbhold_task::REACH_SETTLE_S {
                if w.mean() <= r.tolerance {
                    return match robot.set_walk_command(policy, 0.0, 0.0, 0.0) {
                        Ok(()) => Status::Done,
                        Err(e) => Status::Failed(Failure::new(FailureKind::Policy, e.to_string())),
                    };
                }
                self.settle = None;
                self.walk_until = time + 0.5 * wbhold_task::REACH_SETTLE_S;
            }
        }
        let (cx, cy) = if self.settle.is_some() || dist < 1e-9 {
            (0.0, 0.0)
        } else {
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
