//! `gripper_grasp` (paper Fig. 4a): open, pre-grasp, grasp pose, close under grip-force or
//! position control, lift, check.
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{HoldKind, Holds, check_gripper_hold};
use crate::stage::{GripWait, KeypointFn, Stage, StageMachine, Status};
use wbhold_control::GripMode;
use wbhold_kin::Pose;
use wbhold_kin::frames::{mat_mul, rot_y, rot_z};
use wbhold_robot::{ArmFrame, Keypoint, Robot};
use wbhold_sim::{Shape, Side};
use wbhold_task::{GripperGrasp, Strategy};

/// Downward pitches of the gripper tried for a grasp, in order (rad).
pub const GRASP_PITCHES: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];

/// Object facts a primitive needs.
#[derive(Debug, Clone)]
pub struct ObjectInfo {
    pub index: usize,
    pub body: usize,
    pub shape: Shape,
    pub mass: f64,
    /// Sliding friction.
    pub friction: f64,
}

/// The object of a primitive, by name.
pub fn object_info(robot: &Robot, name: &str) -> Result<ObjectInfo, Failure> {
    let index = robot
        .index()
        .object_index(name)
        .ok_or_else(|| Failure::unknown(format!("no object named {name:?}")))?;
    let o = &robot.objects()[index];
    Ok(ObjectInfo {
        index,
        body: o.body,
        shape: o.spec.shape.clone(),
        mass: o.spec.mass,
        friction: o.spec.friction[0],
    })
}

/// Grip force (N per pad) for an object: three times what friction needs to carry it.
pub fn default_grip_force(mass: f64, friction: f64) -> f64 {
    (3.0 * mass * 9.81 / (2.0 * friction.max(0.3))).clamp(6.0, 25.0)
}

/// A rotation that points the pinch frame's x axis along `yaw` and tilts it by `pitch`
/// (positive: down).
pub fn pinch_rot(yaw: f64, pitch: f64) -> [f64; 9] {
    mat_mul(&rot_z(yaw), &rot_y(pitch))
}

/// A keypoint of the pinch point at a fixed pose.
pub(crate) fn pinch_keypoint(pose: Pose, duration: f64) -> KeypointFn {
    Box::new(move |_| {
        Ok(Keypoint {
            frame: ArmFrame::Pinch,
            pose,
            orientation_cost: 0.3,
            duration,
        })
    })
}

/// Parameters of a gripper grasp.
#[derive(Debug, Clone)]
pub struct GraspParams {
    pub object: String,
    pub side: Side,
    pub strategy: Strategy,
    pub grip_force: Option<f64>,
    pub pre_pre_grasp: bool,
    /// How far the gripper stands off the object before the final approach (m).
    pub approach: f64,
    /// Lift after closing (m).
    pub lift: f64,
}

impl GraspParams {
    pub fn new(object: &str, side: Side, strategy: Strategy) -> GraspParams {
        GraspParams {
            object: object.to_string(),
            side,
            strategy,
            grip_force: None,
            pre_pre_grasp: false,
            approach: 0.08,
            lift: 0.06,
        }
    }

    /// The parameters a `gripper_grasp` step gives.
    pub fn of_step(g: &GripperGrasp) -> GraspParams {
        let mut p = GraspParams::new(&g.object, g.arm, g.strategy);
        p.grip_force = g.grip_force;
        p.pre_pre_grasp = g.pre_pre_grasp;
        p
    }
}

/// The horizontal approach direction (yaw) from the arm's shoulder to a point.
fn approach_yaw(robot: &Robot, side: Side, p: [f64; 3]) -> f64 {
    let sh = robot.sim().xpos(robot.index().shoulders[side.index()]);
    (p[1] - sh[1]).atan2(p[0] - sh[0])
}

/// The pinch-point height for grasping an object whose centre is at `c`.
fn grasp_height(shape: &Shape, c: [f64; 3]) -> f64 {
    let hh = shape.half_height();
    // A bit above the centre, the pads (±2.5 cm) below the top.
    (c[2] + 0.3 * hh).min(c[2] + hh - 0.03).max(c[2])
}

/// Stages of `gripper_grasp`: optional pre-pre-grasp, pre-grasp, grasp pose, close, lift,
/// check.
pub fn gripper_grasp(robot: &mut Robot, p: &GraspParams) -> Result<Vec<Stage>, Failure> {
    let obj = object_info(robot, &p.object)?;
    let side = p.side;
    let c0 = robot.sim().xpos(obj.body);
    let yaw = approach_yaw(robot, side, c0);
    let dir = [yaw.cos(), yaw.sin(), 0.0];
    let zg = grasp_height(&obj.shape, c0);
    let pose_at = move |rot: [f64; 9], back: f64, up: f64| Pose {
        pos: [c0[0] - back * dir[0], c0[1] - back * dir[1], zg + up],
        rot,
    };
    // The gripper horizontal if the arm reaches so, else pitched down as little as needed
    // (the jaws keep closing horizontally).
    let mut chosen = None;
    let mut last_err = None;
    for pitch in GRASP_PITCHES {
        let rot = pinch_rot(yaw, pitch);
        let ok = [p.approach, 0.0].iter().try_for_each(|&back| {
            let kp = Keypoint {
                frame: ArmFrame::Pinch,
                pose: pose_at(rot, back, 0.0),
                orientation_cost: 0.3,
                duration: 1.0,
            };
            robot.check_reach(side, &kp, 0.004)
        });
        match ok {
            Ok(()) => {
                chosen = Some(rot);
                break;
            }
            Err(e) => last_err = Some(e),
        }
    }
    let rot = match (chosen, last_err) {
        (Some(r), _) => r,
        (None, Some(e)) => return Err(Failure::from(e).in_stage("grasp")),
        (None, None) => {
            return Err(
                Failure::new(FailureKind::Unreachable, "no grasp orientation to try")
                    .in_stage("grasp"),
            );
        }
    };
    let at = move |back: f64, up: f64| pose_at(rot, back, up);
    let mut stages = vec![Stage::Grip {
        side,
        mode: GripMode::Position(0.0),
        rate: Some(2.0),
        wait: GripWait::Time(0.0),
    }];
    if p.pre_pre_grasp {
        stages.push(Stage::Move {
            name: "pre-pre-grasp",
            follow: None,
            side,
            keypoint: pinch_keypoint(at(p.approach + 0.08, 0.06), 1.5),
            tolerance: 0.01,
            settle: 0.0,
            stop_when: None,
        });
    }
    stages.push(Stage::Move {
        name: "pre-grasp",
        follow: None,
        side,
        keypoint: pinch_keypoint(at(p.approach, 0.0), 1.5),
        tolerance: 0.005,
        settle: 0.2,
        stop_when: None,
    });
    stages.push(Stage::Move {
        name: "grasp",
        follow: None,
        side,
        keypoint: pinch_keypoint(at(0.0, 0.0), 1.0),
        tolerance: 0.004,
        settle: 0.3,
        stop_when: None,
    });
    let mode = match p.strategy {
        Strategy::Force => GripMode::Force {
            newtons: p
                .grip_force
                .unwrap_or_else(|| default_grip_force(obj.mass, obj.friction)),
        },
        Strategy::Position => GripMode::Position(1.0),
    };
    stages.push(Stage::Grip {
        side,
        mode,
        rate: Some(2.0),
        wait: GripWait::Contact {
            newtons: 1.0,
            timeout: 1.5,
            settle: 0.5,
        },
    });
    let lift = p.lift;
    stages.push(Stage::Move {
        name: "lift",
        follow: None,
        side,
        keypoint: pinch_keypoint(at(0.0, lift), 1.0),
        tolerance: 0.01,
        settle: 0.3,
        stop_when: None,
    });
    let body = obj.body;
    let need = 0.5 * lift;
    stages.push(Stage::Check(
        "grasp check",
        Box::new(move |r: &Robot| {
            let c = r.sim().xpos(body);
            if c[2] < c0[2] - 0.05 {
                return Err(Failure::new(
                    FailureKind::Dropped,
                    format!(
                        "the object fell {:.0} cm (knocked off or slipped out)",
                        (c0[2] - c[2]) * 100.0
                    ),
                ));
            }
            if c[2] - c0[2] < need {
                return Err(Failure::new(
                    FailureKind::Slipped,
                    format!(
                        "the object rose {:.1} cm of {:.1}",
                        (c[2] - c0[2]) * 100.0,
                        lift * 100.0
                    ),
                ));
            }
            check_gripper_hold(r, side, body)
        }),
    ));
    Ok(stages)
}

/// The `gripper_grasp` step.
pub struct Grasp {
    params: GraspParams,
    machine: StageMachine,
}

impl Grasp {
    pub fn new(params: GraspParams) -> Grasp {
        Grasp {
            params,
            machine: StageMachine::new(Vec::new()),
        }
    }
}

impl Behavior for Grasp {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.machine = StageMachine::new(gripper_grasp(robot, &self.params)?);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.machine.update(robot)
    }

    fn on_success(&self) -> HoldChange {
        HoldChange::Begin {
            object: self.params.object.clone(),
            side: self.params.side,
            kind: HoldKind::Gripper,
        }
    }
}
