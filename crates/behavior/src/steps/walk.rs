//! `walk` for a time or a distance: the walking policy follows a velocity command; a straight
//! walk holds the heading it started with (a held object's weight makes the policy curve) and,
//! with `track_velocity`, trims the command so the measured mean velocity is the one asked for.
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_control::{TRACKER_GAINS, VelocityTracker};
use wbhold_kin::frames::{wrap_angle, yaw_of_quat};
use wbhold_robot::Robot;
use wbhold_task::WalkUntil;

/// Heading hold of straight walks: yaw-rate command per radian of heading error (1/s), its
/// bound (rad/s) and how often it is updated (s; the policy runs at 50 Hz).
pub const HEADING_GAIN: f64 = 1.5;
pub const MAX_STEER: f64 = 0.4;
pub const STEER_PERIOD_S: f64 = 0.02;

/// The yaw-rate command that holds a walk's `heading` (rad) at pelvis yaw `yaw`.
pub fn heading_rate(heading: f64, yaw: f64) -> f64 {
    (HEADING_GAIN * wrap_angle(heading - yaw)).clamp(-MAX_STEER, MAX_STEER)
}

/// The velocity tracker of a walk with `policy`: [`TRACKER_GAINS`], commands within the
/// policy's trained vx and vy.
pub fn velocity_tracker(policy: wbhold_task::PolicyName) -> VelocityTracker {
    let limits = policy.command_limits();
    VelocityTracker::new(TRACKER_GAINS, [limits.vx, limits.vy])
}

/// The pelvis's yaw now (rad).
pub(crate) fn pelvis_yaw(robot: &Robot) -> f64 {
    yaw_of_quat(robot.sim().xquat(robot.pelvis()))
}

pub struct Walk {
    walk: wbhold_task::Walk,
    timeout: f64,
    clock: Clock,
    start_xy: [f64; 2],
    /// The heading a straight walk holds (rad), and when the steering was last sent (s).
    heading: f64,
    steered_at: f64,
    /// The outer velocity loop (`track_velocity`).
    tracker: Option<VelocityTracker>,
}

impl Walk {
    /// `expected`: the step's expected duration (the default timeout is twice it plus 5 s).
    pub fn new(expected: f64, walk: wbhold_task::Walk) -> Walk {
        Walk {
            tracker: walk.track_velocity.then(|| velocity_tracker(walk.policy)),
            timeout: walk.timeout.unwrap_or(2.0 * expected + 5.0),
            walk,
            clock: Clock::default(),
            start_xy: [0.0; 2],
            heading: 0.0,
            steered_at: 0.0,
        }
    }
}

impl Behavior for Walk {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        let p = robot.sim().xpos(robot.pelvis());
        self.start_xy = [p[0], p[1]];
        self.steered_at = robot.time();
        robot.walk(&self.walk)?;
        self.heading = pelvis_yaw(robot);
        if let Some(t) = &mut self.tracker {
            t.start(robot.planar_velocity());
        }
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        let w = &self.walk;
        let elapsed = self.clock.elapsed(robot);
        let p = robot.sim().xpos(robot.pelvis());
        let walked = (p[0] - self.start_xy[0]).hypot(p[1] - self.start_xy[1]);
        let period = robot.time() - self.steered_at;
        if (w.yaw_rate == 0.0 || self.tracker.is_some()) && period >= STEER_PERIOD_S {
            self.steered_at = robot.time();
            let rate = if w.yaw_rate == 0.0 {
                heading_rate(self.heading, pelvis_yaw(robot))
            } else {
                w.yaw_rate
            };
            let [vx, vy] = match &mut self.tracker {
                Some(t) => t.command([w.vx, w.vy], robot.planar_velocity(), period),
                None => [w.vx, w.vy],
            };
            if let Err(e) = robot.set_walk_command(w.policy, vx, vy, rate) {
                return Status::Failed(Failure::new(FailureKind::Steering, e.to_string()));
            }
        }
        match w.until {
            WalkUntil::Duration(d) if self.clock.passed(robot, d) => Status::Done,
            WalkUntil::Distance(d) if walked >= d => Status::Done,
            WalkUntil::Distance(d) if elapsed >= self.timeout => Status::Failed(Failure::new(
                FailureKind::Timeout,
                format!("walked {walked:.2} of {d:.2} m in {elapsed:.1} s"),
            )),
            _ => Status::Running,
        }
    }
}
