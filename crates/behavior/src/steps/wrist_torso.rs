//! `wrist_torso_hold` (paper Fig. 4c): the wrist presses an object against the torso's front or
//! side, under admittance control of the wrist's touch force or to a fixed pose.
use super::grasp::object_info;
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{HoldKind, Holds, check_body_hold};
use crate::stage::{KeypointFn, Stage, StageMachine, Status};
use wbhold_control::AdmittanceParams;
use wbhold_kin::Pose;
use wbhold_kin::frames::{rot_z, yaw_of_quat};
use wbhold_robot::{
    ArmFrame, Contact, Follow, Keypoint, Robot, RobotError, SHOULDER_ROLL_CLEARANCE,
};
use wbhold_sim::Side;
use wbhold_task::{Approach, BodyHold, HoldAt, Strategy};

/// Largest gap between an object and the torso's front (m, measured to the front face of the
/// torso's touch zone, which bounds the chest) that a wrist–torso hold accepts.
pub const MAX_HOLD_GAP: f64 = 0.08;

/// Half thickness of the wrist's touch zone across the forearm (m).
pub const WRIST_HALF_WIDTH: f64 = 0.036;

/// Least outward shoulder roll (rad) while the wrist goes around an object beside the torso.
pub const SIDE_HOLD_ROLL: f64 = 0.5;

/// How far (m) ahead of the middle of the torso's side a side hold leaves an object (see
/// [`side_draw_back`]).
pub const SIDE_AHEAD_MAX: f64 = 0.05;

/// Farthest (m) a side hold draws an object back (see [`side_draw_back`]).
pub const MAX_DRAW_BACK: f64 = 0.04;

/// Extra outward shoulder roll (rad) of the other arm during a wrist–torso hold.
pub const OTHER_ARM_ASIDE: f64 = 0.35;

/// Parameters of a body hold.
#[derive(Debug, Clone)]
pub struct HoldParams {
    pub object: String,
    /// The holding arm.
    pub side: Side,
    pub strategy: Strategy,
    /// Admittance parameters (force target, M, B, K) of the force strategy.
    pub admittance: AdmittanceParams,
    /// Position strategy: how far past first contact the point is driven (m).
    pub squeeze: f64,
    /// Waist incline toward the object before pressing (rad, magnitude).
    pub incline: f64,
    /// Clearance of the pre-hold pose from the object (m).
    pub clearance: f64,
    /// Press this fraction of the object's half height above its centre (keeps the forearm off
    /// a support the object stands on).
    pub press_above: f64,
    /// Against the torso's front or its side.
    pub at: HoldAt,
    /// Least outward shoulder roll (rad) in the IK while the arm approaches the object (keeps
    /// the elbow, and so the upper arm, out).
    pub elbow_out: f64,
    /// Straight to the pre-hold pose (the arm is posed outside the object already), not over
    /// the object first.
    pub direct: bool,
    /// The object waits on a support beside a torso that sways (HOMIE steps in place): the
    /// wrist's moves toward it keep their targets still in the world (see
    /// [`wbhold_robot::Follow`]), and the push draws it back if it stands too far ahead
    /// ([`side_draw_back`]). On for a side hold that comes over the object; a direct one's
    /// object is handed in beside an arm posed for it.
    pub follow: bool,
}

impl HoldParams {
    pub fn new(object: &str, side: Side, strategy: Strategy) -> HoldParams {
        HoldParams {
            object: object.to_string(),
            side,
            strategy,
            admittance: AdmittanceParams::default(),
            squeeze: 0.005,
            incline: 0.12,
            clearance: 0.015,
            press_above: 0.0,
            at: HoldAt::Front,
            elbow_out: 0.0,
            direct: false,
            follow: false,
        }
    }

    /// The parameters a `wrist_torso_hold` step gives.
    pub fn of_step(h: &BodyHold) -> HoldParams {
        let mut p = HoldParams::new(&h.object, h.arm, h.strategy);
        p.admittance.force = h.force;
        [p.admittance.m, p.admittance.b, p.admittance.k] = h.admittance;
        p.incline = h.incline;
        p.press_above = h.press_above;
        p.at = h.at;
        p.direct = h.approach == Approach::Direct;
        p.follow = h.at == HoldAt::Side && !p.direct;
        if let Some(e) = h.elbow_out {
            p.elbow_out = e;
        } else if h.at == HoldAt::Side {
            p.elbow_out = SIDE_HOLD_ROLL;
        }
        p
    }
}

/// A face of the torso's touch zone on a side, at the zone's centre height: a point on it and
/// its outward normal (horizontal, world). `at` picks the front face (the zone's x axis) or the
/// outer lateral face (its y axis, toward that side).
pub fn torso_face(r: &Robot, side: Side, at: HoldAt) -> ([f64; 3], [f64; 3]) {
    let (_, site) = r.index().torso_zone(side);
    let c = r.sim().site_xpos(site);
    let m = r.sim().site_xmat(site);
    let h = r.sim().site_size(site);
    let (axis, sign) = match at {
        HoldAt::Front => (0, 1.0),
        HoldAt::Side => (1, side.sign()),
    };
    let a = [sign * m[axis], sign * m[3 + axis]];
    let len = (a[0] * a[0] + a[1] * a[1]).sqrt().max(1e-9);
    let n = [a[0] / len, a[1] / len, 0.0];
    ([c[0] + n[0] * h[axis], c[1] + n[1] * h[axis], c[2]], n)
}

/// How far (m) a side hold draws its object back while the wrist pushes it in (the wrist drags
/// it along its support), and the torso's forward direction (world): the torso's side is flat
/// only around its middle, so an object more than [`SIDE_AHEAD_MAX`] ahead of the middle (the
/// touch zone's centre) is drawn back, by at most [`MAX_DRAW_BACK`].
pub fn side_draw_back(r: &Robot, side: Side, body: usize) -> (f64, [f64; 3]) {
    let (_, front) = torso_face(r, side, HoldAt::Front);
    let (mid, _) = torso_face(r, side, HoldAt::Side);
    let c = r.sim().xpos(body);
    let ahead = (c[0] - mid[0]) * front[0] + (c[1] - mid[1]) * front[1];
    ((ahead - SIDE_AHEAD_MAX).clamp(0.0, MAX_DRAW_BACK), front)
}

/// Keeps an arm's shoulder rolled out by at least `outward` in its IK, as a stage's result.
fn roll_floor(r: &mut Robot, side: Side, outward: f64) -> Result<(), Failure> {
    r.set_roll_floor(side, outward)
        .map_err(|e| Failure::new(FailureKind::Ik, e.to_string()))
}

/// Stages of `wrist_torso_hold` (paper Fig. 4c). The object stands on a support close in
/// front of the torso's half on the holding side (placed there by `gripper_place` or by the
/// scene). The wrist goes to a pre-hold pose in front of it (forearm across the body, the
/// gripper pointing inward), the upper body inclines forward, the wrist closes the sandwich
/// (pushes the object until the torso's touch zone feels it), then presses it against the
/// torso — under admittance control of the wrist's touch force (force strategy) or to a fixed
/// pose a few millimetres further (position strategy) — and the torso straightens, lifting
/// the object off its support. The press persists after the step ends.
pub fn wrist_torso_hold(robot: &mut Robot, p: &HoldParams) -> Result<Vec<Stage>, Failure> {
    let obj = object_info(robot, &p.object)?;
    let side = p.side;
    let sign = side.sign();
    let c = robot.sim().xpos(obj.body);
    let oyaw = yaw_of_quat(robot.sim().xquat(obj.body));
    let (face, n) = torso_face(robot, side, p.at);
    let half = obj.shape.half_extent_along(oyaw, [n[0], n[1]]);
    // Gap between the object's back face and the torso's face, along the normal.
    let gap = (c[0] - face[0]) * n[0] + (c[1] - face[1]) * n[1] - half;
    if !(-0.01..=MAX_HOLD_GAP).contains(&gap) {
        return Err(Failure::new(
            FailureKind::Unreachable,
            format!(
                "the object is {:.0} mm from the torso's {} (a wrist–torso hold needs it \
                 within {:.0} mm; place it there first)",
                gap * 1e3,
                p.at.as_str(),
                MAX_HOLD_GAP * 1e3
            ),
        ));
    }
    let rot = match p.at {
        // Forearm across the body: the gripper points inward.
        HoldAt::Front => rot_z(n[1].atan2(n[0]) - sign * std::f64::consts::FRAC_PI_2),
        // Forearm along the torso's side: the gripper points forward.
        HoldAt::Side => {
            let (_, front) = torso_face(robot, side, HoldAt::Front);
            rot_z(front[1].atan2(front[0]))
        }
    };
    let wrist_off = half + WRIST_HALF_WIDTH;
    // Press a little above the object's centre, keeping the forearm clear of its support.
    let zp = c[2] + p.press_above * obj.shape.half_height();
    let wrist_at = move |along: f64, up: f64| Pose {
        pos: [c[0] + n[0] * along, c[1] + n[1] * along, zp + up],
        rot,
    };
    let kp = move |pose: Pose, duration: f64| -> KeypointFn {
        Box::new(move |_| {
            Ok(Keypoint {
                frame: ArmFrame::Wrist,
                pose,
                orientation_cost: 0.3,
                duration,
            })
        })
    };
    // Over the object first: a straight line from the arm's rest pose to the object's side
    // would sweep the forearm through it.
    let over = c[2] + obj.shape.half_height() + 0.05 - zp;
    let elbow_out = p.elbow_out;
    let at = p.at;
    let following = p.follow;
    let follow = move |across: Option<[f64; 3]>| following.then_some(Follow { across });
    let free = move || -> Stage {
        Stage::Action(
            "elbow free",
            Box::new(move |r: &mut Robot| roll_floor(r, side, SHOULDER_ROLL_CLEARANCE)),
        )
    };
    // The elbow stays out (shoulder roll ≥ `elbow_out`) while the arm approaches:
    // the IK has no collision model, and an upper arm swinging in sweeps what is beside or in
    // front of the torso.
    let mut stages = vec![Stage::Action(
        "elbow out",
        Box::new(move |r: &mut Robot| {
            // Beside the torso the arm comes from out there: it stays out at least as far.
            let roll = sign * r.arm_reference(side)[1];
            let floor = match at {
                HoldAt::Side => roll.max(elbow_out),
                HoldAt::Front if elbow_out > 0.0 => elbow_out,
                // The IK's default bound.
                HoldAt::Front => SHOULDER_ROLL_CLEARANCE,
            };
            roll_floor(r, side, floor)
        }),
    )];
    stages.extend(match p.at {
        _ if p.direct => vec![free()],
        HoldAt::Front => vec![
            // The forearm comes across the body: the other arm's gripper makes room, unless
            // it holds something.
            Stage::Action(
                "other arm aside",
                Box::new(move |r: &mut Robot| {
                    let other = side.other();
                    if r.arm(other).pressing() || r.min_pad_force(other) > 0.3 {
                        return Ok(());
                    }
                    let mut q = r.arm_reference(other);
                    q[1] += -sign * OTHER_ARM_ASIDE;
                    r.move_arm_joints(other, &q, 0.8);
                    Ok(())
                }),
            ),
            Stage::Move {
                name: "over the object",
                follow: None,
                side,
                keypoint: kp(wrist_at(wrist_off + p.clearance + 0.06, over), 1.2),
                tolerance: 0.015,
                settle: 0.0,
                stop_when: None,
            },
            Stage::Move {
                name: "clear of the object",
                follow: None,
                side,
                keypoint: kp(wrist_at(wrist_off + p.clearance + 0.06, 0.05), 0.8),
                tolerance: 0.01,
                settle: 0.0,
                stop_when: None,
            },
        ],
        HoldAt::Side => {
            let z_over = zp + over;
            vec![
                // Straight up first, wherever the wrist is: the arm may hang between the
                // object and the torso.
                Stage::Move {
                    name: "raise the wrist",
                    follow: None,
                    side,
                    keypoint: Box::new(move |r: &Robot| {
                        let s = r.sim().site_xpos(r.zone_site(side, ArmFrame::Wrist));
                        Ok(Keypoint {
                            frame: ArmFrame::Wrist,
                            pose: Pose {
                                pos: [s[0], s[1], s[2].max(z_over)],
                                rot,
                            },
                            orientation_cost: 0.3,
                            duration: 1.0,
                        })
                    }),
                    tolerance: 0.015,
                    settle: 0.0,
                    stop_when: None,
                },
                Stage::Move {
                    name: "outside the object",
                    follow: follow(None),
                    side,
                    keypoint: kp(wrist_at(wrist_off + p.clearance + 0.02, over), 1.0),
                    tolerance: 0.01,
                    settle: 0.0,
                    stop_when: None,
                },
                free(),
            ]
        }
    });
    stages.push(Stage::Move {
        name: "pre-hold",
        follow: follow(None),
        side,
        keypoint: kp(wrist_at(wrist_off + p.clearance, 0.0), 1.0),
        tolerance: 0.006,
        settle: 0.2,
        stop_when: None,
    });
    if p.at == HoldAt::Front {
        stages.push(free());
    }
    // The incline: forward (pitch) toward a front hold, sideways (roll) toward a side hold.
    let waist0 = robot.waist_reference();
    let mut inclined = waist0;
    match p.at {
        HoldAt::Front => inclined[2] += p.incline,
        // A positive roll tilts the torso to the right.
        HoldAt::Side => inclined[1] -= sign * p.incline,
    }
    if p.incline > 0.0 {
        stages.push(Stage::Action(
            "incline",
            Box::new(move |r: &mut Robot| {
                r.move_waist(inclined, 0.8);
                Ok(())
            }),
        ));
        stages.push(Stage::Wait(0.8));
    }
    let (torso_sensor, _) = robot.index().torso_zone(side);
    // The zone box bounds the whole torso; its surface at the object's height may lie deeper.
    let travel = p.clearance + gap.max(0.0) + 0.05;
    let body = obj.body;
    stages.push(Stage::Move {
        name: "close the sandwich",
        // Not along the push: it moves the object that way.
        follow: follow(Some(n)),
        side,
        keypoint: Box::new(move |r: &Robot| {
            // From where the wrist's reference is now, along −n.
            let s = r.sim().site_xpos(r.zone_site(side, ArmFrame::Wrist));
            // Beside the torso, an object too far ahead is also drawn back.
            let (back, front) = match at {
                HoldAt::Side if following => side_draw_back(r, side, body),
                _ => (0.0, [0.0; 3]),
            };
            let d: [f64; 2] = std::array::from_fn(|k| -n[k] * travel - front[k] * back);
            Ok(Keypoint {
                frame: ArmFrame::Wrist,
                pose: Pose {
                    pos: [s[0] + d[0], s[1] + d[1], s[2]],
                    rot,
                },
                orientation_cost: 0.3,
                duration: (travel.hypot(back) / 0.03).max(0.5),
            })
        }),
        tolerance: 0.01,
        settle: 0.0,
        stop_when: Some((
            Box::new(move |r: &Robot| r.sim().sensordata()[torso_sensor] > 0.5),
            Failure::new(
                FailureKind::ContactLost,
                "the object never reached the torso",
            ),
        )),
    });
    let normal = n;
    match p.strategy {
        Strategy::Force => stages.push(Stage::Press {
            side,
            frame: ArmFrame::Wrist,
            normal: Box::new(move |_| normal),
            params: p.admittance,
            timeout: 6.0,
        }),
        Strategy::Position => {
            let x = -p.squeeze;
            stages.push(Stage::Action(
                "press (position)",
                Box::new(move |r: &mut Robot| {
                    let contact = Contact {
                        frame: ArmFrame::Wrist,
                        normal,
                    };
                    r.press_position(side, contact, x, 0.5)
                        .map_err(Failure::from)
                }),
            ));
            stages.push(Stage::Wait(0.6));
        }
    }
    if p.incline > 0.0 {
        stages.push(Stage::Action(
            "straighten",
            Box::new(move |r: &mut Robot| {
                r.move_waist(waist0, 1.0);
                Ok(())
            }),
        ));
        stages.push(Stage::Wait(1.2));
    }
    stages.push(Stage::Check(
        "hold check",
        Box::new(move |r: &Robot| check_body_hold(r, side, body, ArmFrame::Wrist)),
    ));
    Ok(stages)
}

/// The `wrist_torso_hold` step. While it runs the arm's IK may keep the elbow out; when it
/// ends, every arm's IK has its default bound again.
pub struct WristTorso {
    params: HoldParams,
    machine: StageMachine,
}

impl WristTorso {
    pub fn new(params: HoldParams) -> WristTorso {
        WristTorso {
            params,
            machine: StageMachine::new(Vec::new()),
        }
    }
}

impl Behavior for WristTorso {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.machine = StageMachine::new(wrist_torso_hold(robot, &self.params)?);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.machine.update(robot)
    }

    fn end(&mut self, robot: &mut Robot) -> Result<(), RobotError> {
        // One that failed half-way must not bound the next step's IK.
        robot.reset_roll_floors()
    }

    fn on_success(&self) -> HoldChange {
        HoldChange::Begin {
            object: self.params.object.clone(),
            side: self.params.side,
            kind: HoldKind::WristTorso,
        }
    }
}
