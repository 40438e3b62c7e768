//! `under_arm_hold` (paper Fig. 4d) and `under_arm_retrieve`: a long object held between the
//! upper arm and the torso's side, its front end sticking out ahead of the chest. The other
//! arm's gripper carries it by that front end: it puts the object under the arm, and takes it
//! back out from there.
//!
//! The hold, measured on the composed G1 + 2F-85: the gap between the torso's side and an
//! abducted upper arm opens downward (the torso widens toward the shoulders, the arm slants
//! out), so an object only squeezed there slides down and out, whatever the force (0.25–1 kg,
//! 20–40 N: all dropped within seconds of the gripper letting go). The arm therefore also
//! cradles it: the forearm, turned inward by the shoulder's yaw, comes up under the object's
//! front part (elbow flexion until the forearm touches), and the upper arm presses it against
//! the torso's side by turning about the shoulder's roll axis.
use super::grasp::object_info;
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{HoldKind, Holds, check_body_hold, check_gripper_hold};
use crate::stage::{Condition, GripWait, JointsFn, KeypointFn, Stage, StageMachine, Status};
use crate::steps::wrist_torso::torso_face;
use wbhold_control::{AdmittanceParams, GripMode};
use wbhold_kin::Pose;
use wbhold_kin::frames::{self, Heading, yaw_of_quat};
use wbhold_robot::{ArmFrame, Contact, Keypoint, Robot};
use wbhold_sim::{Shape, Side};
use wbhold_task::{HoldAt, Strategy, UnderArmHold};

/// Where the gripper holds the object: this far back from its front end (m).
pub const GRIP_BACK: f64 = 0.03;
/// The least distance of the inserting pinch point ahead of the holding shoulder with the
/// gripper straight across (m): nearer, the inserting wrist meets the chest. A gripper turned
/// forward by `grip_yaw` holds its wrist further back, so the pinch point keeps
/// [`WRIST_BACK`]·sin(grip_yaw) more.
pub const MIN_PINCH_AHEAD: f64 = 0.15;
/// How far behind the pinch point the inserting wrist is, along the gripper (m).
pub const WRIST_BACK: f64 = 0.10;
/// Height of the held object's centre below the holding shoulder's pitch link (m): between
/// the forearm and the shoulder's roll link (which would press on its top edge).
pub const BELOW_SHOULDER: f64 = 0.14;
/// Gap between the torso's side and the object while it goes in (m).
pub const CLEARANCE: f64 = 0.005;
/// How far the gripper backs off along its approach before a grasp and after a release (m).
pub const STAND_OFF: f64 = 0.07;
/// Yaws of the gripper from straight across the body (rad, positive: its approach axis turned
/// forward), tried in order until the grasp, the pre-insert and the insertion are all within
/// reach. The jaws close vertically on the box's top and bottom faces, so any of them holds it;
/// straight across (0), the pre-grasp beside a box in front of the chest is out of reach
/// (32–44 mm short), 0.3–0.6 reach everything.
pub const GRIP_YAWS: [f64; 6] = [0.3, 0.45, 0.15, 0.6, 0.0, 0.75];
/// The yaws a retrieval may grasp with (rad; negative: the wrist ahead of the pinch point).
pub const RETRIEVE_YAWS: [f64; 9] = [-0.45, -0.3, -0.15, 0.0, 0.15, 0.3, 0.45, 0.6, 0.75];
/// The 2F-85's pinch point beyond the wrist (m).
pub const PINCH_REACH: f64 = 0.197;
/// How far the inserting gripper lifts the object off its support before carrying it (m): its
/// lower jaw must clear the support on the way.
pub const LIFT: f64 = 0.04;
/// How far the retrieving gripper pulls the object out, forward (m).
pub const PULL: f64 = 0.22;
/// How far the pulled-out object also rises (m).
pub const PULL_UP: f64 = 0.02;

/// The holding arm's pre-hold pose: shoulder roll out by `abduct`, shoulder yaw turning the
/// forearm inward by `forearm_in`, elbow opened to `elbow`, the wrist straight (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreHold {
    pub abduct: f64,
    pub forearm_in: f64,
    pub elbow: f64,
}

impl PreHold {
    pub const DEFAULT: PreHold = PreHold {
        abduct: 0.6,
        forearm_in: 0.3,
        elbow: 0.5,
    };

    /// The arm's joints (shoulder pitch, roll, yaw, elbow, wrist roll, pitch, yaw) for `side`:
    /// the right arm's outward roll and inward yaw are negative and positive, the left's mirrored.
    pub fn joints(&self, side: Side) -> [f64; 7] {
        let s = side.sign();
        [
            0.0,
            s * self.abduct,
            -s * self.forearm_in,
            self.elbow,
            0.0,
            0.0,
            0.0,
        ]
    }
}

/// Elbow angle the cradle flexes toward (rad): the forearm rises under the object. Measured on
/// `wbhold experiment hold-walk --hold under_arm`: at −0.4 a 1 kg box dropped after 1.7 m, at
/// −0.7 (with a 40 N press) every weight to 1 kg reached the 50 m cap on every trial.
pub const CRADLE_ELBOW: f64 = -0.7;
/// Elbow angle the holding arm's forearm lowers to before a retrieval (rad): the cradle's hand
/// sits where the retrieving gripper reaches for the front end; the upper arm still pinches.
pub const UNCRADLE_ELBOW: f64 = -0.3;
/// How far ahead of the pelvis the inserting forearm's touch site must stay at the insertion
/// (m). Measured: at 31 mm the arm clears the chest; at 3 mm (another gripper yaw, the box
/// moved 2 cm) the elbow meets it and the insertion is blocked.
pub const FOREARM_AHEAD: f64 = 0.02;
/// How far ahead of the retrieval's pre-grasp its approach passes (m).
pub const APPROACH_AHEAD: f64 = 0.12;
/// How far above the retrieval's pre-grasp its approach passes (m): at its height the gripper
/// ran into the cradling hand's coupler, which sits in front of the chest (measured on
/// `tasks/three.toml`, seeds 1, 18 and 20 of 1..20: 53–54 mm off its reference).
pub const APPROACH_UP: f64 = 0.06;
/// The torso turns for the grasp of an object lying turned from the heading by these multiples
/// of its yaw (tried in order, after not turning) when the grasp cannot be planned with the
/// torso straight. Turning by the yaw itself lays the object across the arm as a straight one
/// lies, but also moves it sideways toward the inserting arm (it is ≈ 0.3 m ahead of the waist's
/// axis); turned further, the gripper meets it turned forward, which the arm reaches more
/// easily. Measured on `tasks/three.toml`'s seeds 1..20: every box turned 5–10° away from the
/// inserting arm planned, 4 of them only at 1.5 or 2 times its yaw.
pub const WAIST_TURNS: [f64; 3] = [1.0, 1.5, 2.0];
/// The least yaw of the object from the heading (rad) for which the torso turns.
pub const MIN_WAIST_TURN: f64 = 0.02;
/// How long the waist takes to turn toward the object and back (s).
pub const WAIST_TURN_S: f64 = 1.0;
/// Shoulder roll the closing arm turns toward (rad, inward past the torso's side; it stops on
/// contact).
pub const CLOSE_ROLL: f64 = -0.05;

/// Parameters of an under-arm hold.
#[derive(Debug, Clone)]
pub struct UnderArmParams {
    pub object: String,
    /// The holding arm.
    pub side: Side,
    pub strategy: Strategy,
    pub admittance: AdmittanceParams,
    pub squeeze: f64,
    pub insert: f64,
    pub grip_force: f64,
    pub pre_hold: PreHold,
}

impl UnderArmParams {
    pub fn new(object: &str, side: Side, strategy: Strategy) -> UnderArmParams {
        UnderArmParams {
            object: object.to_string(),
            side,
            strategy,
            admittance: AdmittanceParams {
                force: UnderArmHold::DEFAULT_FORCE,
                m: UnderArmHold::DEFAULT_ADMITTANCE[0],
                b: UnderArmHold::DEFAULT_ADMITTANCE[1],
                k: UnderArmHold::DEFAULT_ADMITTANCE[2],
                // The upper arm's press reads the raw touch force. It alternates tick by tick
                // too (a 1 kHz log of tasks/under_arm_walk.toml: the box's normal forces change
                // by a median 300 N from one tick to the next), but with the 5 ms filter the
                // force strategy's box dropped after 21-29 m in Table IV's trials (250 and
                // 500 g), against 50+ m on all 12 raw: the cradle's squeeze was tuned on the
                // alternating press and needs tuning again before it can use the filter.
                input_filter_s: 0.0,
                ..AdmittanceParams::default()
            },
            squeeze: UnderArmHold::DEFAULT_SQUEEZE,
            insert: UnderArmHold::DEFAULT_INSERT,
            grip_force: UnderArmHold::DEFAULT_GRIP_FORCE,
            pre_hold: PreHold::DEFAULT,
        }
    }

    /// The parameters an `under_arm_hold` step gives.
    pub fn of_step(h: &UnderArmHold) -> UnderArmParams {
        let mut p = UnderArmParams::new(&h.object, h.arm, h.strategy);
        p.admittance.force = h.force;
        [p.admittance.m, p.admittance.b, p.admittance.k] = h.admittance;
        p.squeeze = h.squeeze;
        p.insert = h.insert;
        p.grip_force = h.grip_force;
        p
    }
}

/// The pinch orientation of the inserting (or retrieving) gripper on `side`: approach axis
/// (pinch x) across the body toward the other side, jaws closing vertically (pinch y up), for
/// an object lying along `yaw`.
pub fn pinch_across(yaw: f64, side: Side) -> [f64; 9] {
    let s = side.sign();
    let (sy, cy) = yaw.sin_cos();
    // Columns: x = −s·left, y = up, z = x × y = −s·forward.
    [s * sy, 0.0, -s * cy, -s * cy, 0.0, -s * sy, 0.0, 1.0, 0.0]
}

/// The object's long axis, horizontal, pointing ahead of the heading.
fn forward_axis(robot: &Robot, body: usize) -> (f64, [f64; 3]) {
    let yaw = yaw_of_quat(robot.sim().xquat(body));
    let h = robot.heading().yaw;
    let yaw = if (yaw - h).cos() < 0.0 {
        yaw + std::f64::consts::PI
    } else {
        yaw
    };
    (yaw, [yaw.cos(), yaw.sin(), 0.0])
}

/// The half length and half width of a long box (its x and y half extents).
fn half_length(shape: &Shape) -> Result<(f64, f64), Failure> {
    match shape {
        Shape::Box { half_size } => Ok((half_size[0], half_size[1])),
        _ => Err(Failure::new(
            FailureKind::Unreachable,
            "the under-arm hold holds a long box",
        )),
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The box's axes as it lies now: its long axis pointing ahead of the heading, its height
/// axis up-ish, and its width axis to the left (a right-handed frame, tilted with the box).
fn box_axes(robot: &Robot, body: usize) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let q = robot.sim().xquat(body);
    let x = wbhold_kin::frames::quat_x_axis(q);
    // The z axis: the x axis of the quaternion turned by −90° about y.
    let [w, qx, qy, qz] = q;
    let z = [
        2.0 * (qx * qz + w * qy),
        2.0 * (qy * qz - w * qx),
        1.0 - 2.0 * (qx * qx + qy * qy),
    ];
    let yaw = robot.heading().yaw;
    let fwd = [yaw.cos(), yaw.sin(), 0.0];
    let x = if dot(x, fwd) < 0.0 { x.map(|v| -v) } else { x };
    let z = if z[2] < 0.0 { z.map(|v| -v) } else { z };
    (x, cross(z, x), z)
}

/// The grasp pose on the object's front end, where it is now: the jaws closing along its
/// height, the approach across it from `side`, turned `grip_yaw` about its height axis (toward
/// its front for either gripper).
fn front_grasp(robot: &Robot, body: usize, hl: f64, side: Side, grip_yaw: f64) -> Pose {
    let c = robot.sim().xpos(body);
    let (bx, by, bz) = box_axes(robot, body);
    let along = hl - GRIP_BACK;
    let s = side.sign();
    let x0 = by.map(|v| -s * v);
    let (sn, cs) = (s * grip_yaw).sin_cos();
    let t = cross(bz, x0);
    let x = [
        cs * x0[0] + sn * t[0],
        cs * x0[1] + sn * t[1],
        cs * x0[2] + sn * t[2],
    ];
    let z = cross(x, bz);
    Pose {
        pos: [
            c[0] + bx[0] * along,
            c[1] + bx[1] * along,
            c[2] + bx[2] * along,
        ],
        rot: [x[0], bz[0], z[0], x[1], bz[1], z[1], x[2], bz[2], z[2]],
    }
}

/// The gripper's yaw from straight across an object it holds (as [`front_grasp`] measures it).
fn held_grip_yaw(robot: &Robot, body: usize, side: Side) -> f64 {
    let m = robot
        .sim()
        .site_xmat(robot.zone_site(side, ArmFrame::Pinch));
    // pinch z = −s·(cos, sin)(object yaw + s·grip yaw)
    let s = side.sign();
    let yaw = (-s * m[5]).atan2(-s * m[2]);
    let (obj, _) = forward_axis(robot, body);
    s * wbhold_kin::frames::wrap_angle(yaw - obj)
}

/// A pose moved `d` back along its own approach axis (pinch x).
fn backed_off(p: Pose, d: f64) -> Pose {
    let x = [p.rot[0], p.rot[3], p.rot[6]];
    Pose {
        pos: [
            p.pos[0] - x[0] * d,
            p.pos[1] - x[1] * d,
            p.pos[2] - x[2] * d,
        ],
        rot: p.rot,
    }
}

/// A pose turned by `angle` about the vertical through the pelvis: where a target is, seen from
/// the arm, when the torso turns by −`angle` at the waist (whose yaw axis passes through the
/// pelvis' origin).
fn turned_about_pelvis(robot: &Robot, p: Pose, angle: f64) -> Pose {
    let c = robot.sim().xpos(robot.index().pelvis);
    let d = frames::rotate_yaw(angle, [p.pos[0] - c[0], p.pos[1] - c[1], 0.0]);
    Pose {
        pos: [c[0] + d[0], c[1] + d[1], p.pos[2]],
        rot: frames::mat_mul(&frames::rot_z(angle), &p.rot),
    }
}

fn pinch_at(pose: Pose, duration: f64) -> Keypoint {
    Keypoint {
        frame: ArmFrame::Pinch,
        pose,
        orientation_cost: 0.3,
        duration,
    }
}

/// Where the object's centre is held, in the heading frame: beside the torso's side at the
/// holding shoulder, its centre at the shoulder's x unless the object is too short to reach
/// ahead of the chest from there.
fn hold_pinch(robot: &Robot, side: Side, g: &Geometry) -> (Heading, [f64; 3]) {
    let (hl, hw) = (g.hl, g.hw);
    let h = robot.heading();
    let s = h.from_world(robot.sim().xpos(robot.index().shoulders[side.index()]));
    let (face, _) = torso_face(robot, side, HoldAt::Side);
    let f = h.from_world(face);
    let ahead = MIN_PINCH_AHEAD + WRIST_BACK * g.grip_yaw.sin().max(0.0);
    let pinch = [
        (s[0] + hl - GRIP_BACK).max(s[0] + ahead),
        f[1] + side.sign() * (hw + CLEARANCE),
        s[2] - BELOW_SHOULDER,
    ];
    (h, pinch)
}

/// The inserting pinch pose at the hold position `ahead` m further forward and `up` m higher.
fn insert_pose(r: &Robot, side: Side, g: &Geometry, ahead: f64, up: f64) -> Pose {
    let (h, p) = hold_pinch(r, side, g);
    let inserter = side.other();
    Pose {
        pos: h.to_world([p[0] + ahead, p[1], p[2] + up]),
        rot: pinch_across(h.yaw + inserter.sign() * g.grip_yaw, inserter),
    }
}

/// Moves the inserting pinch point to the hold position `ahead` m further forward and `up` m
/// higher.
fn insert_keypoint(side: Side, g: Geometry, ahead: f64, up: f64, duration: f64) -> KeypointFn {
    Box::new(move |r: &Robot| Ok(pinch_at(insert_pose(r, side, &g, ahead, up), duration)))
}

/// The object's size and how the gripper holds it.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    hl: f64,
    hw: f64,
    grip_yaw: f64,
}

/// Moves the pinch point from where it is now by `d` (world), its orientation kept.
fn pinch_shift(
    side: Side,
    d: impl Fn(&Robot, [f64; 9]) -> [f64; 3] + Send + 'static,
) -> KeypointFn {
    Box::new(move |r: &Robot| {
        let site = r.zone_site(side, ArmFrame::Pinch);
        let p = r.sim().site_xpos(site);
        let rot = r.sim().site_xmat(site);
        let d = d(r, rot);
        Ok(pinch_at(
            Pose {
                pos: [p[0] + d[0], p[1] + d[1], p[2] + d[2]],
                rot,
            },
            1.0,
        ))
    })
}

/// The holding arm's joints now with some changed.
fn joints_with(side: Side, changes: &'static [(usize, Target)]) -> JointsFn {
    Box::new(move |r: &Robot| {
        let mut q = r.arm_reference(side);
        for &(i, t) in changes {
            q[i] = match t {
                Target::Signed(v) => side.sign() * v,
                Target::Plain(v) => v,
            };
        }
        q
    })
}

/// A joint target: `Signed` values flip with the side (roll, yaw), `Plain` ones do not.
#[derive(Debug, Clone, Copy)]
enum Target {
    Signed(f64),
    Plain(f64),
}

/// A zone's contact force over `newtons`.
fn touches(side: Side, frame: ArmFrame, newtons: f64) -> Condition {
    Box::new(move |r: &Robot| r.zone_force(side, frame) > newtons)
}

fn grasp_stages(
    body: usize,
    hl: f64,
    side: Side,
    grip_yaw: f64,
    grip_force: f64,
    stages: &mut Vec<Stage>,
) {
    stages.push(Stage::Grip {
        side,
        mode: GripMode::Position(0.0),
        rate: Some(2.0),
        wait: GripWait::Time(0.0),
    });
    stages.push(Stage::Move {
        name: "pre-grasp",
        follow: None,
        side,
        keypoint: Box::new(move |r: &Robot| {
            let g = front_grasp(r, body, hl, side, grip_yaw);
            Ok(pinch_at(backed_off(g, STAND_OFF), 1.5))
        }),
        tolerance: 0.006,
        settle: 0.2,
        stop_when: None,
    });
    stages.push(Stage::Move {
        name: "grasp",
        follow: None,
        side,
        keypoint: Box::new(move |r: &Robot| {
            Ok(pinch_at(front_grasp(r, body, hl, side, grip_yaw), 1.0))
        }),
        tolerance: 0.004,
        settle: 0.3,
        stop_when: None,
    });
    stages.push(Stage::Grip {
        side,
        mode: GripMode::Force {
            newtons: grip_force,
        },
        rate: Some(2.0),
        wait: GripWait::Contact {
            newtons: 1.0,
            timeout: 1.5,
            settle: 0.5,
        },
    });
}

/// Whether the inserting arm, at the insertion pose with this geometry, would put its forearm
/// into the chest (the IK has no collision model): its forearm's touch site must stay
/// [`FOREARM_AHEAD`] ahead of the pelvis.
fn elbow_in_chest(robot: &mut Robot, side: Side, g: &Geometry) -> Option<Failure> {
    let inserter = side.other();
    let kp = pinch_at(insert_pose(robot, side, g, 0.0, 0.0), 1.0);
    let forearm = robot
        .reach_frame_pose(inserter, &kp, 0.004, ArmFrame::Forearm)
        .ok()?;
    let ahead = robot.heading().from_world(forearm.pos)[0];
    (ahead < FOREARM_AHEAD).then(|| {
        Failure::new(
            FailureKind::Blocked,
            format!(
                "the inserting forearm would be {:.0} mm ahead of the pelvis, in the chest \
                 (at least {:.0} mm)",
                ahead * 1e3,
                FOREARM_AHEAD * 1e3
            ),
        )
        .in_stage("insert")
    })
}

/// The first of [`GRIP_YAWS`] with which the inserting gripper reaches the pre-grasp, the grasp,
/// the pre-insert and the insertion poses; else the stage that is out of reach, with the
/// distance. The grasp poses are checked with the torso turned `waist` rad at the waist (the
/// insertion ones with it straight again).
fn choose_grip_yaw(
    robot: &mut Robot,
    body: usize,
    side: Side,
    size: (f64, f64),
    insert: f64,
    waist: f64,
) -> Result<f64, (&'static str, Failure)> {
    let (hl, hw) = size;
    let inserter = side.other();
    let mut worst: Option<(&'static str, Failure)> = None;
    for grip_yaw in GRIP_YAWS {
        let g = Geometry { hl, hw, grip_yaw };
        let grasp = front_grasp(robot, body, hl, inserter, grip_yaw);
        let grasp = turned_about_pelvis(robot, grasp, -waist);
        let poses = [
            ("pre-grasp", backed_off(grasp, STAND_OFF)),
            ("grasp", grasp),
            ("pre-insert", insert_pose(robot, side, &g, insert, 0.0)),
            ("carry", insert_pose(robot, side, &g, insert, LIFT)),
            ("insert", insert_pose(robot, side, &g, 0.0, 0.0)),
        ];
        let miss = poses
            .into_iter()
            .find_map(|(name, pose)| {
                robot
                    .check_reach(inserter, &pinch_at(pose, 1.0), 0.004)
                    .err()
                    .map(|e| (name, Failure::from(e).in_stage(name)))
            })
            .or_else(|| elbow_in_chest(robot, side, &g).map(|f| ("insert", f)));
        match miss {
            None => return Ok(grip_yaw),
            Some(m) => worst = Some(further(worst, m)),
        }
    }
    Err(worst.unwrap_or_else(|| {
        (
            "pre-grasp",
            Failure::new(FailureKind::Unreachable, "no gripper yaw to try"),
        )
    }))
}

/// Of two plan-time misses, the one at the later stage (the earlier-found if they tie).
fn further(
    a: Option<(&'static str, Failure)>,
    b: (&'static str, Failure),
) -> (&'static str, Failure) {
    let rank = |n: &str| {
        ["pre-grasp", "grasp", "pre-insert", "carry", "insert"]
            .iter()
            .position(|s| *s == n)
    };
    match a {
        Some(a) if rank(a.0) >= rank(b.0) => a,
        _ => b,
    }
}

/// The gripper yaw of the grasp and how far the torso turns at the waist for it (rad): straight
/// if some yaw plans so; else, for an object lying turned from the heading, turned toward it by
/// [`WAIST_TURNS`] times its yaw for the grasp, and back, the object in the gripper, before the
/// carry. Measured on `tasks/three.toml`'s seeds: with the torso straight a box turned 5–10°
/// away from the inserting arm had no yaw that both reaches its pre-grasp (30–90 mm short:
/// the arm stretched out) and keeps the inserting forearm out of the chest. If none plans, the
/// miss at the latest stage.
fn plan_grasp(
    robot: &mut Robot,
    body: usize,
    side: Side,
    size: (f64, f64),
    insert: f64,
) -> Result<(f64, f64), Failure> {
    let (yaw, _) = forward_axis(robot, body);
    let turn = wbhold_kin::frames::wrap_angle(yaw - robot.heading().yaw);
    let mut worst = None;
    let turns = std::iter::once(0.0).chain(
        WAIST_TURNS
            .iter()
            .map(|k| k * turn)
            .filter(|_| turn.abs() >= MIN_WAIST_TURN),
    );
    for waist in turns {
        match choose_grip_yaw(robot, body, side, size, insert, waist) {
            Ok(grip_yaw) => return Ok((grip_yaw, waist)),
            Err(m) => worst = Some(further(worst, m)),
        }
    }
    Err(worst.map_or_else(
        || Failure::new(FailureKind::Unreachable, "no gripper yaw to try"),
        |(_, f)| f,
    ))
}

/// Stages of `under_arm_hold` (paper Fig. 4d; right arm holding, left gripper inserting):
/// (3, first here) the right arm goes to its pre-hold pose, abducted with the forearm turned in
/// and lowered — the left gripper would meet its forearm otherwise; (1) the left gripper grasps
/// the object's front end from the left, jaws vertical (unless it holds the object already) and
/// lifts it; (2) it carries it to the pre-insert pose, `insert` m ahead of the hold; (4) it
/// inserts it, back along the heading; (5) the right arm closes until the upper arm touches it,
/// the forearm rises under it (the cradle), and the upper arm presses it against the torso's
/// side under admittance control of the upper arm's touch force (force strategy) or to a fixed
/// pose `squeeze` m past contact (position strategy); (6) the left gripper opens and backs off,
/// and its arm goes home. The press persists after the step ends.
pub fn under_arm_hold(
    robot: &mut Robot,
    p: &UnderArmParams,
    holds: &Holds,
) -> Result<Vec<Stage>, Failure> {
    let obj = object_info(robot, &p.object)?;
    let (hl, hw) = half_length(&obj.shape)?;
    let side = p.side;
    let inserter = side.other();
    let body = obj.body;
    let held_by_inserter = match holds.get(&p.object) {
        None => false,
        Some(h) if h.kind == HoldKind::Gripper && h.side == inserter => true,
        Some(h) => {
            return Err(Failure::new(
                FailureKind::Busy,
                format!(
                    "{} already; the under-arm hold takes it from the free {} gripper",
                    h.describe(),
                    inserter.as_str()
                ),
            ));
        }
    };
    if let Some(h) = holds
        .list()
        .iter()
        .find(|h| h.side == inserter && h.object != p.object)
    {
        return Err(Failure::new(
            FailureKind::Busy,
            format!(
                "the {} arm inserts the object, but it holds {} already",
                inserter.as_str(),
                h.describe()
            ),
        ));
    }
    let (grip_yaw, waist_turn) = if held_by_inserter {
        (held_grip_yaw(robot, body, inserter), 0.0)
    } else {
        plan_grasp(robot, body, side, (hl, hw), p.insert)?
    };
    let waist = robot.waist_reference();
    let g = Geometry { hl, hw, grip_yaw };
    let pre = p.pre_hold.joints(side);
    let mut stages = vec![
        Stage::Joints {
            name: "pre-hold",
            side,
            q: Box::new(move |_| pre),
            duration: 1.5,
            stop_when: None,
        },
        Stage::Wait(0.3),
    ];
    if waist_turn != 0.0 {
        stages.push(Stage::Waist {
            q: [waist[0] + waist_turn, waist[1], waist[2]],
            duration: WAIST_TURN_S,
        });
        stages.push(Stage::Wait(0.3));
    }
    if !held_by_inserter {
        grasp_stages(body, hl, inserter, grip_yaw, p.grip_force, &mut stages);
        stages.push(Stage::Move {
            name: "lift",
            follow: None,
            side: inserter,
            keypoint: pinch_shift(inserter, |_, _| [0.0, 0.0, LIFT]),
            tolerance: 0.01,
            settle: 0.2,
            stop_when: None,
        });
        stages.push(Stage::Check(
            "grasp check",
            Box::new(move |r: &Robot| check_gripper_hold(r, inserter, body)),
        ));
    }
    if waist_turn != 0.0 {
        // Straight again, the object in the gripper: it now lies along the heading.
        stages.push(Stage::Waist {
            q: waist,
            duration: WAIST_TURN_S,
        });
        stages.push(Stage::Wait(0.3));
    }
    if !held_by_inserter {
        // Over to the pre-insert pose at the lifted height: the lower jaw clears the support.
        stages.push(Stage::Move {
            name: "carry",
            follow: None,
            side: inserter,
            keypoint: insert_keypoint(side, g, p.insert, LIFT, 1.5),
            tolerance: 0.01,
            settle: 0.0,
            stop_when: None,
        });
    }
    stages.push(Stage::Move {
        name: "pre-insert",
        follow: None,
        side: inserter,
        keypoint: insert_keypoint(side, g, p.insert, 0.0, 1.0),
        tolerance: 0.006,
        settle: 0.2,
        stop_when: None,
    });
    stages.push(Stage::Move {
        name: "insert",
        follow: None,
        side: inserter,
        keypoint: insert_keypoint(side, g, 0.0, 0.0, (p.insert / 0.075).max(1.0)),
        tolerance: 0.006,
        settle: 0.3,
        stop_when: None,
    });
    let (torso_sensor, _) = robot.index().torso_zone(side);
    stages.push(Stage::Joints {
        name: "close the arm",
        side,
        q: joints_with(side, &[(1, Target::Signed(CLOSE_ROLL))]),
        duration: 2.5,
        // The upper arm touches it, or it touches the torso (pushed there by the arm).
        stop_when: Some((
            Box::new(move |r: &Robot| {
                r.zone_force(side, ArmFrame::UpperArm) > 0.5
                    || r.sim().sensordata()[torso_sensor] > 2.0
            }),
            Some(Failure::new(
                FailureKind::ContactLost,
                "the upper arm closed without touching the object",
            )),
        )),
    });
    stages.push(Stage::Joints {
        name: "cradle",
        side,
        q: joints_with(side, &[(3, Target::Plain(CRADLE_ELBOW))]),
        duration: 2.0,
        stop_when: Some((touches(side, ArmFrame::Forearm, 1.0), None)),
    });
    let (_, n) = torso_face(robot, side, HoldAt::Side);
    match p.strategy {
        Strategy::Force => {
            let params = p.admittance;
            stages.push(Stage::Action(
                "press",
                Box::new(move |r: &mut Robot| {
                    r.press(side, ArmFrame::UpperArm, n, params)
                        .map_err(Failure::from)
                }),
            ));
        }
        Strategy::Position => {
            let x = -p.squeeze;
            stages.push(Stage::Action(
                "press (position)",
                Box::new(move |r: &mut Robot| {
                    let contact = Contact {
                        frame: ArmFrame::UpperArm,
                        normal: n,
                    };
                    r.press_position(side, contact, x, 0.5)
                        .map_err(Failure::from)
                }),
            ));
        }
    }
    stages.push(Stage::Wait(1.0));
    stages.push(Stage::Grip {
        side: inserter,
        mode: GripMode::Position(0.0),
        rate: Some(2.0),
        wait: GripWait::Time(0.8),
    });
    stages.push(Stage::Move {
        name: "retract",
        follow: None,
        side: inserter,
        keypoint: pinch_shift(inserter, |_, rot| {
            [
                -rot[0] * STAND_OFF,
                -rot[3] * STAND_OFF,
                -rot[6] * STAND_OFF,
            ]
        }),
        tolerance: 0.03,
        settle: 0.0,
        stop_when: None,
    });
    stages.push(Stage::Home {
        side: inserter,
        duration: 1.2,
    });
    stages.push(Stage::Wait(0.5));
    stages.push(Stage::Check(
        "hold check",
        Box::new(move |r: &Robot| check_body_hold(r, side, body, ArmFrame::UpperArm)),
    ));
    Ok(stages)
}

/// The retrieval's approach: the pre-grasp pose of `grasp`, [`APPROACH_AHEAD`] further forward
/// and [`APPROACH_UP`] higher.
fn approach_pose(r: &Robot, grasp: Pose) -> Pose {
    let g = backed_off(grasp, STAND_OFF);
    let yaw = r.heading().yaw;
    Pose {
        pos: [
            g.pos[0] + APPROACH_AHEAD * yaw.cos(),
            g.pos[1] + APPROACH_AHEAD * yaw.sin(),
            g.pos[2] + APPROACH_UP,
        ],
        rot: g.rot,
    }
}

/// The first of [`RETRIEVE_YAWS`] (the wrist furthest forward first) with which the retrieving gripper reaches the pre-grasp and the
/// grasp on the object's front end.
fn retrieve_grip_yaw(robot: &mut Robot, body: usize, hl: f64, side: Side) -> Result<f64, Failure> {
    // The gripper lies across the chest, its wrist `PINCH_REACH` behind the pinch point along
    // the approach: try first the yaws that keep the wrist furthest ahead of the chest (after a
    // walk the box may have slid back and pitched, bringing its front end near the chest).
    let h = robot.heading();
    let ahead = |grip_yaw: f64| {
        let g = front_grasp(robot, body, hl, side, grip_yaw);
        let wrist = backed_off(g, PINCH_REACH).pos;
        h.from_world(wrist)[0]
    };
    let mut yaws = RETRIEVE_YAWS;
    yaws.sort_by(|a, b| ahead(*b).total_cmp(&ahead(*a)));
    let mut last = None;
    for grip_yaw in yaws {
        let grasp = front_grasp(robot, body, hl, side, grip_yaw);
        let (a, _, _) = box_axes(robot, body);
        let pulled = Pose {
            pos: [
                grasp.pos[0] + a[0] * PULL,
                grasp.pos[1] + a[1] * PULL,
                grasp.pos[2] + a[2] * PULL + PULL_UP,
            ],
            rot: grasp.rot,
        };
        let miss = [
            ("approach", approach_pose(robot, grasp)),
            ("pre-grasp", backed_off(grasp, STAND_OFF)),
            ("grasp", grasp),
            ("pull out", pulled),
        ]
        .into_iter()
        .find_map(|(name, pose)| {
            robot
                .check_reach(side, &pinch_at(pose, 1.0), 0.004)
                .err()
                .map(|e| Failure::from(e).in_stage(name))
        });
        match miss {
            None => return Ok(grip_yaw),
            Some(f) => last = Some(f),
        }
    }
    Err(last.unwrap_or_else(|| Failure::new(FailureKind::Unreachable, "no gripper yaw to try")))
}

/// Stages of `under_arm_retrieve` (gripper `side` takes the object from under the other arm):
/// the gripper grasps the protruding front end as the insertion held it; the holding arm opens
/// (abducts, the forearm drops away); the gripper pulls the object out forward; the holding
/// arm goes home unless it still holds something else.
pub fn under_arm_retrieve(
    robot: &mut Robot,
    object: &str,
    side: Side,
    grip_force: f64,
    holds: &Holds,
) -> Result<Vec<Stage>, Failure> {
    let obj = object_info(robot, object)?;
    let (hl, _) = half_length(&obj.shape)?;
    let holder = side.other();
    match holds.get(object) {
        Some(h) if h.kind == HoldKind::UnderArm && h.side == holder => {}
        Some(h) => {
            return Err(Failure::new(
                FailureKind::NotHeld,
                format!(
                    "{}: the {} gripper retrieves from under the {} arm only",
                    h.describe(),
                    side.as_str(),
                    holder.as_str()
                ),
            ));
        }
        None => {
            return Err(Failure::new(
                FailureKind::NotHeld,
                format!("`{object}` is in no under-arm hold (hold it first)"),
            ));
        }
    }
    if let Some(h) = holds.list().iter().find(|h| h.side == side) {
        return Err(Failure::new(
            FailureKind::Busy,
            format!(
                "the {} gripper retrieves, but it holds {} already",
                side.as_str(),
                h.describe()
            ),
        ));
    }
    let keeps_holding = holds
        .list()
        .iter()
        .any(|h| h.side == holder && h.object != object);
    let body = obj.body;
    let grip_yaw = retrieve_grip_yaw(robot, body, hl, side)?;
    let mut stages = vec![Stage::Joints {
        name: "lower the forearm",
        side: holder,
        q: joints_with(holder, &[(3, Target::Plain(UNCRADLE_ELBOW))]),
        duration: 0.8,
        stop_when: None,
    }];
    // From wherever the arm is, the gripper first goes to the pre-grasp pose moved forward:
    // a straight sweep to the front end would cross the chest.
    stages.push(Stage::Move {
        name: "approach",
        follow: None,
        side,
        keypoint: Box::new(move |r: &Robot| {
            Ok(pinch_at(
                approach_pose(r, front_grasp(r, body, hl, side, grip_yaw)),
                1.2,
            ))
        }),
        tolerance: 0.02,
        settle: 0.0,
        stop_when: None,
    });
    grasp_stages(body, hl, side, grip_yaw, grip_force, &mut stages);
    let open = PreHold::DEFAULT;
    // The arm opens by its shoulder's roll alone: the forearm swings out from under the
    // object with the upper arm (opening the elbow would swing the hand, and whatever it
    // holds, down).
    stages.push(Stage::Joints {
        name: "open the arm",
        side: holder,
        q: Box::new(move |r: &Robot| {
            let mut q = r.arm_reference(holder);
            q[1] = open.joints(holder)[1];
            q
        }),
        duration: 1.2,
        stop_when: None,
    });
    stages.push(Stage::Wait(0.3));
    stages.push(Stage::Move {
        name: "pull out",
        follow: None,
        side,
        keypoint: pinch_shift(side, move |r, _| {
            // Along the object's own axis, as it lies: it slides out of the gap.
            let (a, _, _) = box_axes(r, body);
            [a[0] * PULL, a[1] * PULL, a[2] * PULL + PULL_UP]
        }),
        tolerance: 0.02,
        settle: 0.3,
        stop_when: None,
    });
    stages.push(Stage::Check(
        "grasp check",
        Box::new(move |r: &Robot| check_gripper_hold(r, side, body)),
    ));
    if !keeps_holding {
        stages.push(Stage::Home {
            side: holder,
            duration: 1.2,
        });
    }
    Ok(stages)
}

/// The `under_arm_hold` step.
pub struct UnderArm {
    params: UnderArmParams,
    machine: StageMachine,
}

impl UnderArm {
    pub fn new(params: UnderArmParams) -> UnderArm {
        UnderArm {
            params,
            machine: StageMachine::new(Vec::new()),
        }
    }
}

impl Behavior for UnderArm {
    fn start(&mut self, robot: &mut Robot, holds: &Holds) -> Result<(), StartError> {
        self.machine = StageMachine::new(under_arm_hold(robot, &self.params, holds)?);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.machine.update(robot)
    }

    fn on_success(&self) -> HoldChange {
        HoldChange::Begin {
            object: self.params.object.clone(),
            side: self.params.side,
            kind: HoldKind::UnderArm,
        }
    }
}

/// The `under_arm_retrieve` step.
pub struct Retrieve {
    object: String,
    side: Side,
    grip_force: f64,
    machine: StageMachine,
}

impl Retrieve {
    pub fn new(object: &str, side: Side, grip_force: Option<f64>) -> Retrieve {
        Retrieve {
            object: object.to_string(),
            side,
            grip_force: grip_force.unwrap_or(UnderArmHold::DEFAULT_GRIP_FORCE),
            machine: StageMachine::new(Vec::new()),
        }
    }
}

impl Behavior for Retrieve {
    fn start(&mut self, robot: &mut Robot, holds: &Holds) -> Result<(), StartError> {
        self.machine = StageMachine::new(under_arm_retrieve(
            robot,
            &self.object,
            self.side,
            self.grip_force,
            holds,
        )?);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.machine.update(robot)
    }

    fn on_success(&self) -> HoldChange {
        // The gripper's hold replaces the under-arm one.
        HoldChange::Begin {
            object: self.object.clone(),
            side: self.side,
            kind: HoldKind::Gripper,
        }
    }
}
