//! The stage engine of the primitives (paper §II-C): a [`StageMachine`] runs a list of
//! [`Stage`]s in order. Each stage starts (planning a move from the *current* object and robot
//! poses, so keypoints are computed, never hand-entered), is checked before every tick, and
//! ends done or failed with a reason. Keypoint frames: every keypoint is resolved to a world
//! pose when its stage starts, from the object's pose (global) or the pelvis's (local); once
//! planned, a move lives in the torso's frame (see [`wbhold_robot::ArmDriver`]).
use crate::failure::{Failure, FailureKind};
use wbhold_control::{AdmittanceParams, GripMode};
use wbhold_robot::{ArmFrame, Follow, Keypoint, Robot};
use wbhold_sim::Side;

/// A move whose pinch point ends further than this from its reference (m) is blocked.
pub const BLOCKED_ERROR: f64 = 0.03;

/// How a stage, a primitive or a step is going.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    Running,
    Done,
    Failed(Failure),
}

pub type KeypointFn = Box<dyn FnMut(&Robot) -> Result<Keypoint, Failure> + Send>;
pub type Condition = Box<dyn FnMut(&Robot) -> bool + Send>;
pub type CheckFn = Box<dyn FnMut(&Robot) -> Result<(), Failure> + Send>;
pub type NormalFn = Box<dyn FnMut(&Robot) -> [f64; 3] + Send>;
pub type ActionFn = Box<dyn FnMut(&mut Robot) -> Result<(), Failure> + Send>;
pub type JointsFn = Box<dyn FnMut(&Robot) -> [f64; 7] + Send>;

/// One stage of a primitive.
pub enum Stage {
    /// Move an arm frame to a keypoint computed now; done when the move has ended and the
    /// arm has had `settle` s to catch up. With `stop_when`, the move is cut (the arm holds
    /// where its reference is) as soon as the condition holds; if it never does the stage fails
    /// with the given failure. With `follow`, the target stays still in the world while the
    /// torso sways (see [`Follow`]).
    Move {
        name: &'static str,
        side: Side,
        keypoint: KeypointFn,
        tolerance: f64,
        settle: f64,
        stop_when: Option<(Condition, Failure)>,
        follow: Option<Follow>,
    },
    /// Move an arm's joints to a pose computed now (joint space, minimum jerk) over
    /// `duration` s. With `stop_when`, the move is cut (the arm holds where its reference is)
    /// as soon as the condition holds; if it never does, the stage fails with the given failure
    /// or, without one, is done when the move ends.
    Joints {
        name: &'static str,
        side: Side,
        q: JointsFn,
        duration: f64,
        stop_when: Option<(Condition, Option<Failure>)>,
    },
    /// Command a hand and wait: until both sides touch (`contact`), or for `time` s.
    Grip {
        side: Side,
        mode: GripMode,
        rate: Option<f64>,
        wait: GripWait,
    },
    /// Move the waist to (yaw, roll, pitch) rad.
    Waist { q: [f64; 3], duration: f64 },
    /// Start an admittance press of `frame` along the normal (world, away from the contact)
    /// and wait until the force has been within ±1 N of the command for 0.3 s.
    Press {
        side: Side,
        frame: ArmFrame,
        normal: NormalFn,
        params: AdmittanceParams,
        timeout: f64,
    },
    /// Move an arm back to its start-up joint pose (joint space).
    Home { side: Side, duration: f64 },
    /// Run an action once (e.g. start a position-mode press).
    Action(&'static str, ActionFn),
    /// Wait a fixed time.
    Wait(f64),
    /// A check that must hold now.
    Check(&'static str, CheckFn),
}

/// What a [`Stage::Grip`] waits for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripWait {
    /// Both sides over `newtons` within `timeout` s, then `settle` s more.
    Contact {
        newtons: f64,
        timeout: f64,
        settle: f64,
    },
    Time(f64),
}

/// A running list of stages.
pub struct StageMachine {
    stages: Vec<Stage>,
    index: usize,
    started: Option<f64>,
    /// Per-stage scratch: when a condition first held.
    since: Option<f64>,
}

impl StageMachine {
    pub fn new(stages: Vec<Stage>) -> StageMachine {
        StageMachine {
            stages,
            index: 0,
            started: None,
            since: None,
        }
    }

    /// The index of the running stage.
    pub fn stage_index(&self) -> usize {
        self.index
    }

    /// Checks the running stage, starts the next ones; call before every tick. A failure
    /// carries the index of the stage it failed in.
    pub fn update(&mut self, robot: &mut Robot) -> Status {
        match self.advance(robot) {
            Status::Failed(f) => Status::Failed(f.at_stage_index(self.index)),
            s => s,
        }
    }

    fn advance(&mut self, robot: &mut Robot) -> Status {
        loop {
            let Some(stage) = self.stages.get_mut(self.index) else {
                return Status::Done;
            };
            let t = robot.time();
            let start = match self.started {
                Some(s) => s,
                None => {
                    if let Err(why) = start_stage(stage, robot) {
                        return Status::Failed(why);
                    }
                    self.started = Some(t);
                    self.since = None;
                    t
                }
            };
            match check_stage(stage, robot, t - start, &mut self.since) {
                Status::Running => return Status::Running,
                Status::Done => {
                    self.index += 1;
                    self.started = None;
                }
                failed => return failed,
            }
        }
    }
}

fn start_stage(stage: &mut Stage, robot: &mut Robot) -> Result<(), Failure> {
    match stage {
        Stage::Move {
            name,
            side,
            keypoint,
            tolerance,
            follow,
            ..
        } => {
            let kp = keypoint(robot)?;
            robot
                .move_arm_with(*side, &kp, *tolerance, *follow)
                .map_err(|e| Failure::from(e).in_stage(name))
        }
        Stage::Joints {
            side, q, duration, ..
        } => {
            let q = q(robot);
            robot.move_arm_joints(*side, &q, *duration);
            Ok(())
        }
        Stage::Grip {
            side, mode, rate, ..
        } => {
            robot.grip(*side, *mode, *rate);
            Ok(())
        }
        Stage::Waist { q, duration } => {
            robot.move_waist(*q, *duration);
            Ok(())
        }
        Stage::Press {
            side,
            frame,
            normal,
            params,
            ..
        } => {
            let n = normal(robot);
            robot
                .press(*side, *frame, n, *params)
                .map_err(|e| Failure::from(e).in_stage("press"))
        }
        Stage::Home { side, duration } => {
            robot.arm_home(*side, *duration);
            Ok(())
        }
        Stage::Action(name, f) => f(robot).map_err(|e| e.in_stage(name)),
        Stage::Wait(_) => Ok(()),
        Stage::Check(..) => Ok(()),
    }
}

fn check_stage(
    stage: &mut Stage,
    robot: &mut Robot,
    elapsed: f64,
    since: &mut Option<f64>,
) -> Status {
    let t = robot.time();
    match stage {
        Stage::Move {
            name,
            side,
            settle,
            stop_when,
            ..
        } => {
            let moving = robot.arm(*side).moving(t);
            if let Some((cond, miss)) = stop_when {
                if cond(robot) {
                    robot.stop_arm(*side);
                    return Status::Done;
                }
                if !moving {
                    return Status::Failed(miss.clone().in_stage(name));
                }
                return Status::Running;
            }
            if moving {
                return Status::Running;
            }
            let end = since.get_or_insert(t);
            if t - *end + 1e-9 < *settle {
                return Status::Running;
            }
            match robot.tracking_error(*side, ArmFrame::Pinch) {
                Ok(e) if e > BLOCKED_ERROR => Status::Failed(
                    Failure::new(
                        FailureKind::Blocked,
                        format!(
                            "the gripper is {:.0} mm from its reference (a collision?)",
                            e * 1e3
                        ),
                    )
                    .in_stage(name),
                ),
                Ok(_) => Status::Done,
                Err(e) => Status::Failed(Failure::from(e).in_stage(name)),
            }
        }
        Stage::Joints {
            name,
            side,
            stop_when,
            ..
        } => {
            let moving = robot.arm(*side).moving(t);
            let met = stop_when.as_mut().is_some_and(|(cond, _)| cond(robot));
            if met {
                robot.stop_arm(*side);
                return Status::Done;
            }
            match stop_when {
                _ if moving => Status::Running,
                Some((_, Some(miss))) => Status::Failed(miss.clone().in_stage(name)),
                _ => Status::Done,
            }
        }
        Stage::Grip { side, wait, .. } => match *wait {
            GripWait::Time(d) => done_after(elapsed, d),
            GripWait::Contact {
                newtons,
                timeout,
                settle,
            } => {
                let f = robot.min_pad_force(*side);
                if since.is_none() && f >= newtons {
                    *since = Some(t);
                }
                match since {
                    Some(s) if t - *s + 1e-9 >= settle => Status::Done,
                    Some(_) => Status::Running,
                    None if elapsed > timeout => Status::Failed(Failure::new(
                        FailureKind::Missed,
                        format!(
                            "the {} gripper closed without both pads on the object \
                             (weakest pad {f:.1} N)",
                            side.as_str()
                        ),
                    )),
                    None => Status::Running,
                }
            }
        },
        Stage::Waist { .. } => {
            if robot.waist_moving() {
                Status::Running
            } else {
                Status::Done
            }
        }
        Stage::Press {
            side,
            params,
            timeout,
            ..
        } => {
            let arm = robot.arm(*side);
            let f = arm.press_force_filtered();
            // Settled: at the admittance's equilibrium (the command for K = 0), pressing with
            // at least half the command.
            let target = arm.press_equilibrium().unwrap_or(params.force);
            if (f - target).abs() <= (0.15 * params.force).max(1.0) && f >= 0.5 * params.force {
                let s = since.get_or_insert(t);
                if t - *s >= 0.3 {
                    return Status::Done;
                }
            } else {
                *since = None;
            }
            if elapsed > *timeout {
                Status::Failed(Failure::new(
                    FailureKind::ContactLost,
                    format!(
                        "the press did not settle at {:.1} N within {timeout:.1} s \
                         (reads {f:.1} N, low-passed)",
                        params.force
                    ),
                ))
            } else {
                Status::Running
            }
        }
        Stage::Home { side, .. } => {
            if robot.arm(*side).moving(t) {
                Status::Running
            } else {
                Status::Done
            }
        }
        Stage::Action(..) => Status::Done,
        Stage::Wait(d) => done_after(elapsed, *d),
        Stage::Check(name, f) => match f(robot) {
            Ok(()) => Status::Done,
            Err(why) => Status::Failed(why.in_stage(name)),
        },
    }
}

fn done_after(elapsed: f64, d: f64) -> Status {
    if elapsed + 5e-4 >= d {
        Status::Done
    } else {
        Status::Running
    }
}
