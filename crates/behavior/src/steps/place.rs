//! `gripper_place` (paper Fig. 4b): grasp (unless the gripper holds the object), move above the
//! placement, lower (position: to the planned height; force: until the wrist feels the support),
//! release, retract, go home, check.
use super::grasp::{GraspParams, gripper_grasp, object_info};
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{Holds, check_gripper_hold};
use crate::stage::{GripWait, Stage, StageMachine, Status};
use std::sync::{Arc, Mutex};
use wbhold_control::GripMode;
use wbhold_kin::Pose;
use wbhold_kin::frames::{mat_mul, mat_vec, quat_z_axis, rotation_between, tilt_deg, yaw_of_mat};
use wbhold_robot::{ArmFrame, Keypoint, Robot};
use wbhold_sim::Side;
use wbhold_task::{GripperPlace, Strategy};

/// Parameters of a gripper place.
#[derive(Debug, Clone)]
pub struct PlaceParams {
    pub grasp: GraspParams,
    /// World position of the object's centre when placed.
    pub target: [f64; 3],
    /// Place tolerance (m, horizontal).
    pub tolerance: f64,
    /// Turn the gripper so that the object's z axis stands vertical before setting it down.
    pub level: bool,
    /// Send the arm home after the retract.
    pub home: bool,
    /// `[back, up]` of the retract (m); `None`: the end effector's own.
    pub retract: Option<[f64; 2]>,
}

impl PlaceParams {
    /// The parameters a `gripper_place` step gives, its target resolved in the world.
    pub fn of_step(pl: &GripperPlace, target: [f64; 3]) -> PlaceParams {
        PlaceParams {
            grasp: GraspParams::of_step(&pl.grasp),
            target,
            tolerance: pl.tolerance,
            level: pl.level,
            home: pl.home,
            retract: pl.retract,
        }
    }
}

/// The pinch site's world pose now.
fn pinch_pose(r: &Robot, side: Side) -> ([f64; 3], [f64; 9]) {
    let site = r.zone_site(side, ArmFrame::Pinch);
    (r.sim().site_xpos(site), r.sim().site_xmat(site))
}

/// Stages of `gripper_place`: grasp (unless the gripper already holds the object), move above
/// the placement, lower (position: to the planned height; force: until the wrist's load drops
/// by half the object's weight), release (force: slowly), retract, check.
pub fn gripper_place(robot: &mut Robot, p: &PlaceParams) -> Result<Vec<Stage>, Failure> {
    let obj = object_info(robot, &p.grasp.object)?;
    let side = p.grasp.side;
    let mut stages = if check_gripper_hold(robot, side, obj.body).is_ok() {
        Vec::new()
    } else {
        gripper_grasp(robot, &p.grasp)?
    };
    let target = p.target;
    let body = obj.body;
    let strategy = p.grasp.strategy;
    let weight = obj.mass * 9.81;
    let level = p.level;
    // Offset pinch − object centre, measured when the move above starts.
    let offset = Arc::new(Mutex::new([0.0f64; 3]));
    let off = offset.clone();
    stages.push(Stage::Move {
        name: "above placement",
        follow: None,
        side,
        keypoint: Box::new(move |r: &Robot| {
            let (pinch, rot) = pinch_pose(r, side);
            let c = r.sim().xpos(body);
            let o = [pinch[0] - c[0], pinch[1] - c[1], pinch[2] - c[2]];
            // Levelled: the gripper and the offset turn by the rotation that stands the
            // object's z axis up.
            let (o, rot) = if level {
                let up = quat_z_axis(r.sim().xquat(body));
                let fix = rotation_between(up, [0.0, 0.0, 1.0]);
                (mat_vec(&fix, o), mat_mul(&fix, &rot))
            } else {
                (o, rot)
            };
            if let Ok(mut g) = off.lock() {
                *g = o;
            }
            Ok(Keypoint {
                frame: ArmFrame::Pinch,
                pose: Pose {
                    pos: [target[0] + o[0], target[1] + o[1], target[2] + o[2] + 0.05],
                    rot,
                },
                orientation_cost: 0.3,
                duration: 2.0,
            })
        }),
        tolerance: 0.01,
        settle: 0.3,
        stop_when: None,
    });
    let off = offset.clone();
    let lower_to = move |r: &Robot, extra: f64| -> Result<Keypoint, Failure> {
        let o = off.lock().map(|g| *g).unwrap_or([0.0; 3]);
        let (_, rot) = pinch_pose(r, side);
        Ok(Keypoint {
            frame: ArmFrame::Pinch,
            pose: Pose {
                pos: [target[0] + o[0], target[1] + o[1], target[2] + o[2] + extra],
                rot,
            },
            orientation_cost: 0.3,
            duration: if extra < 0.0 { 2.5 } else { 1.0 },
        })
    };
    match strategy {
        Strategy::Position => {
            stages.push(Stage::Move {
                name: "lower",
                follow: None,
                side,
                keypoint: Box::new(move |r: &Robot| lower_to(r, 0.003)),
                tolerance: 0.01,
                settle: 0.2,
                stop_when: None,
            });
            stages.push(Stage::Grip {
                side,
                mode: GripMode::Position(0.0),
                rate: Some(2.0),
                wait: GripWait::Time(0.6),
            });
        }
        Strategy::Force => {
            let baseline = Arc::new(Mutex::new(None::<f64>));
            let b2 = baseline.clone();
            stages.push(Stage::Move {
                name: "lower until supported",
                follow: None,
                side,
                keypoint: Box::new(move |r: &Robot| {
                    if let Ok(mut g) = b2.lock() {
                        *g = Some(r.wrist_load(side));
                    }
                    lower_to(r, -0.04)
                }),
                // The move stops at contact, long before its end: the overshoot only needs to
                // be reached approximately (the arm may not reach 4 cm below every placement).
                tolerance: 0.045,
                settle: 0.0,
                stop_when: Some((
                    Box::new(move |r: &Robot| {
                        let b = baseline.lock().ok().and_then(|g| *g);
                        b.is_some_and(|b| b - r.wrist_load(side) > 0.5 * weight)
                    }),
                    Failure::worded(
                        FailureKind::NoSupport,
                        "no support felt below the placement",
                    ),
                )),
            });
            stages.push(Stage::Wait(0.2));
            stages.push(Stage::Grip {
                side,
                mode: GripMode::Position(0.0),
                rate: Some(0.6),
                wait: GripWait::Time(robot.grippers().hand(side).release_time),
            });
        }
    }
    let [back, up] = p.retract.unwrap_or(robot.grippers().hand(side).retract);
    stages.push(Stage::Move {
        name: "retract",
        follow: None,
        side,
        keypoint: Box::new(move |r: &Robot| {
            let (pinch, rot) = pinch_pose(r, side);
            let yaw = yaw_of_mat(&rot);
            Ok(Keypoint {
                frame: ArmFrame::Pinch,
                pose: Pose {
                    pos: [
                        pinch[0] - back * yaw.cos(),
                        pinch[1] - back * yaw.sin(),
                        pinch[2] + up,
                    ],
                    rot,
                },
                orientation_cost: 0.3,
                duration: 1.0,
            })
        }),
        // Not a precision move: half way back and up, the open jaws are already off the
        // object (the check below tells if they are not), so an arm that reaches only that
        // far does not fail the place.
        tolerance: (0.5 * back.hypot(up)).max(0.02),
        settle: 0.1,
        stop_when: None,
    });
    if p.home {
        stages.push(Stage::Home {
            side,
            duration: 1.5,
        });
    }
    stages.push(Stage::Wait(0.3));
    let tol = p.tolerance;
    stages.push(Stage::Check(
        "place check",
        Box::new(move |r: &Robot| place_check(r, body, target, tol)),
    ));
    Ok(stages)
}

/// Released, upright (≤ 10°), at rest and within `tol` (horizontal) of the target.
pub fn place_check(r: &Robot, body: usize, target: [f64; 3], tol: f64) -> Result<(), Failure> {
    let c = r.sim().xpos(body);
    let tilt = tilt_deg(r.sim().xquat(body));
    if tilt > 10.0 {
        return Err(Failure::new(
            FailureKind::NotUpright,
            format!("tilted {tilt:.0}°"),
        ));
    }
    let d = (c[0] - target[0]).hypot(c[1] - target[1]);
    if d > tol {
        return Err(Failure::new(
            FailureKind::OffTarget,
            format!(
                "{:.0} mm from the placement (tolerance {:.0} mm)",
                d * 1e3,
                tol * 1e3
            ),
        ));
    }
    if (c[2] - target[2]).abs() > 0.02 {
        return Err(Failure::new(
            FailureKind::NotOnSurface,
            format!(
                "{:.0} mm from the placement height",
                (c[2] - target[2]) * 1e3
            ),
        ));
    }
    for side in Side::BOTH {
        if r.min_pad_force(side) > 0.3
            && (r.sim().site_xpos(r.zone_site(side, ArmFrame::Pinch))[0] - c[0]).abs() < 0.05
        {
            return Err(Failure::new(
                FailureKind::NotReleased,
                "the gripper still touches it",
            ));
        }
    }
    Ok(())
}

/// The `gripper_place` step: its target resolved in the world when it starts.
pub struct Place {
    step: GripperPlace,
    machine: StageMachine,
}

impl Place {
    pub fn new(step: GripperPlace) -> Place {
        Place {
            step,
            machine: StageMachine::new(Vec::new()),
        }
    }
}

impl Behavior for Place {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        let pl = &self.step;
        let params = PlaceParams::of_step(pl, robot.target_in_world(pl.frame, pl.target));
        self.machine = StageMachine::new(gripper_place(robot, &params)?);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.machine.update(robot)
    }

    fn on_success(&self) -> HoldChange {
        HoldChange::End {
            object: self.step.grasp.object.clone(),
        }
    }
}
