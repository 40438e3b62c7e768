//! Primitive actions as stage machines over keypoints (paper §II-C).
//!
//! A [`Primitive`] is a list of [`Stage`]s run in order. Each stage starts (planning a move from
//! the *current* object and robot poses, so keypoints are computed, never hand-entered), is
//! checked before every tick, and ends done or failed with a reason — `unreachable` (the IK
//! cannot reach a keypoint), `missed` (the pads never closed on the object), `slipped` (the
//! object left the gripper), `contact lost`, `timeout`. Keypoint frames: every keypoint is
//! resolved to a world pose when its stage starts, from the object's pose (global) or the
//! pelvis's (local); once planned, a move lives in the torso's frame (see [`crate::manip`]).
use crate::manip::{ArmFrame, Keypoint, PlanError, mat_mul, rot_z};
use crate::run::World;
use wbhold_control::{AdmittanceParams, GripMode};
use wbhold_kin::Pose;
use wbhold_task::{HoldAt, Shape};

/// A move whose pinch point ends further than this from its reference (m) is blocked.
pub const BLOCKED_ERROR: f64 = 0.03;

/// How a stage is going.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    Running,
    Done,
    Failed(String),
}

type KeypointFn = Box<dyn FnMut(&World) -> Result<Keypoint, String> + Send>;
type Condition = Box<dyn FnMut(&World) -> bool + Send>;
type CheckFn = Box<dyn FnMut(&World) -> Result<(), String> + Send>;
type NormalFn = Box<dyn FnMut(&World) -> [f64; 3] + Send>;
type ActionFn = Box<dyn FnMut(&mut World) -> Result<(), String> + Send>;

/// One stage of a primitive.
pub enum Stage {
    /// Move an arm frame to a keypoint computed now; done when the move has ended and the
    /// arm has had `settle` s to catch up. With `stop_when`, the move is cut (the arm holds
    /// where its reference is) as soon as the condition holds; if it never does the stage fails
    /// with `miss`.
    Move {
        name: &'static str,
        side: usize,
        keypoint: KeypointFn,
        tolerance: f64,
        settle: f64,
        stop_when: Option<(Condition, &'static str)>,
    },
    /// Command a gripper and wait: until both pads touch (`contact`), or for `time` s.
    Grip {
        side: usize,
        mode: GripMode,
        rate: Option<f64>,
        wait: GripWait,
    },
    /// Move the waist to (yaw, roll, pitch) rad.
    Waist { q: [f64; 3], duration: f64 },
    /// Start an admittance press of `frame` along the normal (world, away from the contact)
    /// and wait until the force has been within ±1 N of the command for 0.3 s.
    Press {
        side: usize,
        frame: ArmFrame,
        normal: NormalFn,
        params: AdmittanceParams,
        timeout: f64,
    },
    /// Move an arm back to its start-up joint pose (joint space).
    Home { side: usize, duration: f64 },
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
    /// Both pads over `newtons` within `timeout` s, then `settle` s more.
    Contact {
        newtons: f64,
        timeout: f64,
        settle: f64,
    },
    Time(f64),
}

/// A running primitive.
pub struct Primitive {
    pub name: String,
    stages: Vec<Stage>,
    index: usize,
    started: Option<f64>,
    /// Per-stage scratch: when a condition first held.
    since: Option<f64>,
}

impl Primitive {
    pub fn new(name: impl Into<String>, stages: Vec<Stage>) -> Primitive {
        Primitive {
            name: name.into(),
            stages,
            index: 0,
            started: None,
            since: None,
        }
    }

    pub fn stage_index(&self) -> usize {
        self.index
    }

    /// Checks the running stage, starts the next ones; call before every tick.
    pub fn update(&mut self, world: &mut World) -> Progress {
        loop {
            let Some(stage) = self.stages.get_mut(self.index) else {
                return Progress::Done;
            };
            let t = world.sim.time();
            let start = match self.started {
                Some(s) => s,
                None => {
                    if let Err(why) = start_stage(stage, world, t) {
                        return Progress::Failed(why);
                    }
                    self.started = Some(t);
                    self.since = None;
                    t
                }
            };
            match check_stage(stage, world, t - start, &mut self.since) {
                Progress::Running => return Progress::Running,
                Progress::Done => {
                    self.index += 1;
                    self.started = None;
                }
                Progress::Failed(why) => return Progress::Failed(why),
            }
        }
    }
}

fn plan_failure(what: &str, e: PlanError) -> String {
    format!("{what}: {e}")
}

fn start_stage(stage: &mut Stage, world: &mut World, t: f64) -> Result<(), String> {
    match stage {
        Stage::Move {
            name,
            side,
            keypoint,
            tolerance,
            ..
        } => {
            let kp = keypoint(world)?;
            let World {
                sim, control, arms, ..
            } = world;
            arms[*side]
                .move_to(sim, &control.upper, &kp, *tolerance, t)
                .map_err(|e| plan_failure(name, e))
        }
        Stage::Grip {
            side, mode, rate, ..
        } => {
            world.control.grippers.mode[*side] = *mode;
            if let Some(r) = rate {
                world.control.grippers.rate = *r;
            }
            Ok(())
        }
        Stage::Waist { q, duration } => {
            world.waist.move_to(&world.control.upper, *q, *duration, t);
            Ok(())
        }
        Stage::Press {
            side,
            frame,
            normal,
            params,
            ..
        } => {
            let n = normal(world);
            let World {
                sim, control, arms, ..
            } = world;
            arms[*side]
                .press(sim, &control.upper, *frame, n, *params)
                .map_err(|e| plan_failure("press", e))
        }
        Stage::Home { side, duration } => {
            let World { control, arms, .. } = world;
            let home = arms[*side].home;
            arms[*side].move_joints(&control.upper, &home, *duration, t);
            Ok(())
        }
        Stage::Action(name, f) => f(world).map_err(|e| format!("{name}: {e}")),
        Stage::Wait(_) => Ok(()),
        Stage::Check(..) => Ok(()),
    }
}

fn check_stage(
    stage: &mut Stage,
    world: &mut World,
    elapsed: f64,
    since: &mut Option<f64>,
) -> Progress {
    let t = world.sim.time();
    match stage {
        Stage::Move {
            name,
            side,
            settle,
            stop_when,
            ..
        } => {
            let moving = world.arms[*side].moving(t);
            if let Some((cond, miss)) = stop_when {
                if cond(world) {
                    let World { control, arms, .. } = world;
                    arms[*side].hold(&mut control.upper);
                    return Progress::Done;
                }
                if !moving {
                    return Progress::Failed(format!("{name}: {miss}"));
                }
                return Progress::Running;
            }
            if moving {
                return Progress::Running;
            }
            let end = since.get_or_insert(t);
            if t - *end + 1e-9 < *settle {
                return Progress::Running;
            }
            let World {
                sim, control, arms, ..
            } = &mut *world;
            match arms[*side].tracking_error(sim, &control.upper, ArmFrame::Pinch) {
                Ok(e) if e > BLOCKED_ERROR => Progress::Failed(format!(
                    "{name}: blocked: the gripper is {:.0} mm from its reference (a collision?)",
                    e * 1e3
                )),
                Ok(_) => Progress::Done,
                Err(e) => Progress::Failed(plan_failure(name, e)),
            }
        }
        Stage::Grip { side, wait, .. } => match *wait {
            GripWait::Time(d) => done_after(elapsed, d),
            GripWait::Contact {
                newtons,
                timeout,
                settle,
            } => {
                let f = world.control.grippers.min_pad_force(&world.sim, *side);
                if since.is_none() && f >= newtons {
                    *since = Some(t);
                }
                match since {
                    Some(s) if t - *s + 1e-9 >= settle => Progress::Done,
                    Some(_) => Progress::Running,
                    None if elapsed > timeout => Progress::Failed(format!(
                        "missed: the {} gripper closed without both pads on the object \
                         (weakest pad {f:.1} N)",
                        wbhold_control::SIDES[*side]
                    )),
                    None => Progress::Running,
                }
            }
        },
        Stage::Waist { .. } => {
            if world.waist.moving(t) {
                Progress::Running
            } else {
                Progress::Done
            }
        }
        Stage::Press {
            side,
            params,
            timeout,
            ..
        } => {
            let f = world.arms[*side].press_force_filtered;
            // Settled: at the admittance's equilibrium (the command for K = 0), pressing with
            // at least half the command.
            let target = world.arms[*side]
                .press_equilibrium()
                .unwrap_or(params.force);
            if (f - target).abs() <= (0.15 * params.force).max(1.0) && f >= 0.5 * params.force {
                let s = since.get_or_insert(t);
                if t - *s >= 0.3 {
                    return Progress::Done;
                }
            } else {
                *since = None;
            }
            if elapsed > *timeout {
                Progress::Failed(format!(
                    "contact lost: the press did not settle at {:.1} N within {timeout:.1} s \
                     (reads {f:.1} N, low-passed)",
                    params.force
                ))
            } else {
                Progress::Running
            }
        }
        Stage::Home { side, .. } => {
            if world.arms[*side].moving(t) {
                Progress::Running
            } else {
                Progress::Done
            }
        }
        Stage::Action(..) => Progress::Done,
        Stage::Wait(d) => done_after(elapsed, *d),
        Stage::Check(name, f) => match f(world) {
            Ok(()) => Progress::Done,
            Err(why) => Progress::Failed(format!("{name}: {why}")),
        },
    }
}

fn done_after(elapsed: f64, d: f64) -> Progress {
    if elapsed + 5e-4 >= d {
        Progress::Done
    } else {
        Progress::Running
    }
}

/// Control strategy of grasps, places and holds (the paper's comparison).
pub use wbhold_task::Strategy;

/// Object facts a primitive needs.
#[derive(Debug, Clone)]
pub struct ObjectInfo {
    pub index: usize,
    pub body: usize,
    pub shape: Shape,
    pub mass: f64,
}

pub fn object_info(world: &World, name: &str) -> Result<ObjectInfo, String> {
    let index = world
        .object_index(name)
        .ok_or_else(|| format!("no object named {name:?}"))?;
    let spec = &world.object_specs[index];
    Ok(ObjectInfo {
        index,
        body: world.objects[index].1,
        shape: spec.shape.clone(),
        mass: spec.mass,
    })
}

/// Grip force (N per pad) for an object: three times what friction needs to carry it.
pub fn default_grip_force(mass: f64, friction: f64) -> f64 {
    (3.0 * mass * 9.81 / (2.0 * friction.max(0.3))).clamp(6.0, 25.0)
}

/// Parameters of a gripper grasp.
#[derive(Debug, Clone)]
pub struct GraspParams {
    pub object: String,
    pub side: usize,
    pub strategy: Strategy,
    pub grip_force: Option<f64>,
    pub pre_pre_grasp: bool,
    /// How far the gripper stands off the object before the final approach (m).
    pub approach: f64,
    /// Lift after closing (m).
    pub lift: f64,
}

impl GraspParams {
    pub fn new(object: &str, side: usize, strategy: Strategy) -> GraspParams {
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
}

/// The horizontal approach direction (yaw) from the arm's shoulder to a point.
fn approach_yaw(world: &World, side: usize, p: [f64; 3]) -> f64 {
    let s = world.shoulders[side.min(1)];
    let sh = world.sim.xpos(s);
    (p[1] - sh[1]).atan2(p[0] - sh[0])
}

/// Downward pitches of the gripper tried for a grasp, in order (rad).
pub const GRASP_PITCHES: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];

/// The pinch-point height for grasping an object whose centre is at `c`.
fn grasp_height(shape: &Shape, c: [f64; 3]) -> f64 {
    let hh = shape.half_height();
    // A bit above the centre, the pads (±2.5 cm) below the top.
    (c[2] + 0.3 * hh).min(c[2] + hh - 0.03).max(c[2])
}

/// Stages of `gripper_grasp`: optional pre-pre-grasp, pre-grasp, grasp pose, close, lift,
/// check.
pub fn gripper_grasp(world: &mut World, p: &GraspParams) -> Result<Vec<Stage>, String> {
    let obj = object_info(world, &p.object)?;
    let friction = world.object_specs[obj.index].friction[0];
    let side = p.side;
    let c0 = world.sim.xpos(obj.body);
    let yaw = approach_yaw(world, side, c0);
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
            let World {
                sim, control, arms, ..
            } = &mut *world;
            arms[side].check_reach(sim, &control.upper, &kp, 0.004)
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
        (None, Some(e)) => return Err(plan_failure("grasp", e)),
        (None, None) => return Err("grasp: no grasp orientation to try".into()),
    };
    let at = move |back: f64, up: f64| pose_at(rot, back, up);
    let kp = move |pose: Pose, duration: f64| -> KeypointFn {
        Box::new(move |_| {
            Ok(Keypoint {
                frame: ArmFrame::Pinch,
                pose,
                orientation_cost: 0.3,
                duration,
            })
        })
    };
    let mut stages = vec![Stage::Grip {
        side,
        mode: GripMode::Position(0.0),
        rate: Some(2.0),
        wait: GripWait::Time(0.0),
    }];
    if p.pre_pre_grasp {
        stages.push(Stage::Move {
            name: "pre-pre-grasp",
            side,
            keypoint: kp(at(p.approach + 0.08, 0.06), 1.5),
            tolerance: 0.01,
            settle: 0.0,
            stop_when: None,
        });
    }
    stages.push(Stage::Move {
        name: "pre-grasp",
        side,
        keypoint: kp(at(p.approach, 0.0), 1.5),
        tolerance: 0.005,
        settle: 0.2,
        stop_when: None,
    });
    stages.push(Stage::Move {
        name: "grasp",
        side,
        keypoint: kp(at(0.0, 0.0), 1.0),
        tolerance: 0.004,
        settle: 0.3,
        stop_when: None,
    });
    let mode = match p.strategy {
        Strategy::Force => GripMode::Force {
            newtons: p
                .grip_force
                .unwrap_or_else(|| default_grip_force(obj.mass, friction)),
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
        side,
        keypoint: kp(at(0.0, lift), 1.0),
        tolerance: 0.01,
        settle: 0.3,
        stop_when: None,
    });
    let body = obj.body;
    let need = 0.5 * lift;
    stages.push(Stage::Check(
        "grasp check",
        Box::new(move |w: &World| {
            let c = w.sim.xpos(body);
            if c[2] < c0[2] - 0.05 {
                return Err(format!(
                    "dropped: the object fell {:.0} cm (knocked off or slipped out)",
                    (c0[2] - c[2]) * 100.0
                ));
            }
            if c[2] - c0[2] < need {
                return Err(format!(
                    "slipped: the object rose {:.1} cm of {:.1}",
                    (c[2] - c0[2]) * 100.0,
                    lift * 100.0
                ));
            }
            held_check(w, side, body)
        }),
    ));
    Ok(stages)
}

/// The object is between the pads of `side`: both pads touch and it is near the pinch point.
pub fn held_check(w: &World, side: usize, body: usize) -> Result<(), String> {
    let f = w.control.grippers.min_pad_force(&w.sim, side);
    if f < 0.3 {
        return Err(format!("slipped: a pad reads {f:.2} N"));
    }
    let pinch = w.sim.site_xpos(w.zone_site(side, ArmFrame::Pinch));
    let c = w.sim.xpos(body);
    let d = (0..3)
        .map(|k| (pinch[k] - c[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    if d > 0.15 {
        return Err(format!(
            "slipped: the object is {:.0} mm from the pinch point",
            d * 1e3
        ));
    }
    Ok(())
}

/// Parameters of a gripper place.
#[derive(Debug, Clone)]
pub struct PlaceParams {
    pub grasp: GraspParams,
    /// World position of the object's centre when placed.
    pub target: [f64; 3],
    /// Place tolerance (m, horizontal).
    pub tolerance: f64,
}

/// Stages of `gripper_place`: grasp (unless the gripper already holds the object), move above
/// the placement, lower (position: to the planned height; force: until the wrist's load drops
/// by half the object's weight), release (force: slowly), retract, check.
pub fn gripper_place(world: &mut World, p: &PlaceParams) -> Result<Vec<Stage>, String> {
    let obj = object_info(world, &p.grasp.object)?;
    let side = p.grasp.side;
    let mut stages = if held_check(world, side, obj.body).is_ok() {
        Vec::new()
    } else {
        gripper_grasp(world, &p.grasp)?
    };
    let target = p.target;
    let body = obj.body;
    let strategy = p.grasp.strategy;
    let weight = obj.mass * 9.81;
    // Offset pinch − object centre, measured when the move above starts.
    let offset = std::sync::Arc::new(std::sync::Mutex::new([0.0f64; 3]));
    let off = offset.clone();
    stages.push(Stage::Move {
        name: "above placement",
        side,
        keypoint: Box::new(move |w: &World| {
            let pinch = w.sim.site_xpos(w.zone_site(side, ArmFrame::Pinch));
            let c = w.sim.xpos(body);
            let o = [pinch[0] - c[0], pinch[1] - c[1], pinch[2] - c[2]];
            if let Ok(mut g) = off.lock() {
                *g = o;
            }
            let rot = w.sim.site_xmat(w.zone_site(side, ArmFrame::Pinch));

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
    let lower_to = move |w: &World, extra: f64| -> Result<Keypoint, String> {
        let o = off.lock().map(|g| *g).unwrap_or([0.0; 3]);
        let rot = w.sim.site_xmat(w.zone_site(side, ArmFrame::Pinch));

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
                side,
                keypoint: Box::new(move |w: &World| lower_to(w, 0.003)),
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
            let baseline = std::sync::Arc::new(std::sync::Mutex::new(None::<f64>));
            let b2 = baseline.clone();
            stages.push(Stage::Move {
                name: "lower until supported",
                side,
                keypoint: Box::new(move |w: &World| {
                    if let Ok(mut g) = b2.lock() {
                        *g = Some(w.wrist_load(side));
                    }
                    lower_to(w, -0.04)
                }),
                // The move stops at contact, long before its end: the overshoot only needs to
                // be reached approximately (the arm may not reach 4 cm below every placement).
                tolerance: 0.045,
                settle: 0.0,
                stop_when: Some((
                    Box::new(move |w: &World| {
                        let b = baseline.lock().ok().and_then(|g| *g);
                        b.is_some_and(|b| b - w.wrist_load(side) > 0.5 * weight)
                    }),
                    "no support felt below the placement",
                )),
            });
            stages.push(Stage::Wait(0.2));
            stages.push(Stage::Grip {
                side,
                mode: GripMode::Position(0.0),
                rate: Some(0.6),
                wait: GripWait::Time(world.control.grippers.hand(side).release_time),
            });
        }
    }
    let [back, up] = world.control.grippers.hand(side).retract;
    stages.push(Stage::Move {
        name: "retract",
        side,
        keypoint: Box::new(move |w: &World| {
            let pinch = w.sim.site_xpos(w.zone_site(side, ArmFrame::Pinch));
            let rot = w.sim.site_xmat(w.zone_site(side, ArmFrame::Pinch));
            let yaw = rot[3].atan2(rot[0]);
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
        tolerance: 0.02,
        settle: 0.1,
        stop_when: None,
    });
    stages.push(Stage::Home {
        side,
        duration: 1.5,
    });
    stages.push(Stage::Wait(0.3));
    let tol = p.tolerance;
    stages.push(Stage::Check(
        "place check",
        Box::new(move |w: &World| place_check(w, body, target, tol)),
    ));
    Ok(stages)
}

/// Released, upright (≤ 10°), at rest and within `tol` (horizontal) of the target.
pub fn place_check(w: &World, body: usize, target: [f64; 3], tol: f64) -> Result<(), String> {
    let c = w.sim.xpos(body);
    let q = w.sim.xquat(body);
    let zz = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    let tilt = zz.clamp(-1.0, 1.0).acos().to_degrees();
    if tilt > 10.0 {
        return Err(format!("not upright: tilted {tilt:.0}°"));
    }
    let d = (c[0] - target[0]).hypot(c[1] - target[1]);
    if d > tol {
        return Err(format!(
            "off target: {:.0} mm from the placement (tolerance {:.0} mm)",
            d * 1e3,
            tol * 1e3
        ));
    }
    if (c[2] - target[2]).abs() > 0.02 {
        return Err(format!(
            "not on the surface: {:.0} mm from the placement height",
            (c[2] - target[2]) * 1e3
        ));
    }
    for side in 0..2 {
        if w.control.grippers.min_pad_force(&w.sim, side) > 0.3
            && (w.sim.site_xpos(w.zone_site(side, ArmFrame::Pinch))[0] - c[0]).abs() < 0.05
        {
            return Err("not released: the gripper still touches it".into());
        }
    }
    Ok(())
}

/// A rotation that points the pinch frame's x axis along `yaw` and tilts it by `pitch`
/// (positive: down).
pub fn pinch_rot(yaw: f64, pitch: f64) -> [f64; 9] {
    let (s, c) = pitch.sin_cos();
    let ry = [c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c];
    mat_mul(&rot_z(yaw), &ry)
}

/// Parameters of a body hold (wrist–torso or under-arm).
#[derive(Debug, Clone)]
pub struct HoldParams {
    pub object: String,
    /// The holding arm.
    pub side: usize,
    pub strategy: Strategy,
    /// Admittance parameters (force target, M, B, K) of the force strategy.
    pub admittance: AdmittanceParams,
    /// Position strategy: how far past first contact the point is driven (m).
    pub squeeze: f64,
    /// Waist roll toward the object before pressing (rad, magnitude).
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
}

impl HoldParams {
    pub fn new(object: &str, side: usize, strategy: Strategy) -> HoldParams {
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
        }
    }
}

/// Half extent of an object along a horizontal world direction `d` (unit, yaw only).
fn half_extent_along(shape: &Shape, yaw: f64, d: [f64; 2]) -> f64 {
    match shape {
        Shape::Box { half_size } => {
            let (s, c) = yaw.sin_cos();
            // Object axes in the world.
            let ax = [c, s];
            let ay = [-s, c];
            half_size[0] * (ax[0] * d[0] + ax[1] * d[1]).abs()
                + half_size[1] * (ay[0] * d[0] + ay[1] * d[1]).abs()
        }
        Shape::Cylinder { radius, .. } => *radius,
        Shape::Sphere { radius } => *radius,
    }
}

/// Yaw of a body's orientation.
pub fn body_yaw(q: [f64; 4]) -> f64 {
    (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
}

/// Largest gap between an object and the torso's front (m, measured to the front face of the
/// torso's touch zone, which bounds the chest) that a wrist–torso hold accepts.
pub const MAX_HOLD_GAP: f64 = 0.08;

/// Half thickness of the wrist's touch zone across the forearm (m).
pub const WRIST_HALF_WIDTH: f64 = 0.036;

/// A face of the torso's touch zone on a side, at the zone's centre height: a point on it and
/// its outward normal (horizontal, world). `at` picks the front face (the zone's x axis) or the
/// outer lateral face (its y axis, toward that side).
pub fn torso_face(w: &World, side: usize, at: HoldAt) -> ([f64; 3], [f64; 3]) {
    let site = w.torso_zones[side.min(1)].1;
    let c = w.sim.site_xpos(site);
    let r = w.sim.site_xmat(site);
    let h = w.sim.site_size(site);
    let (axis, sign) = match at {
        HoldAt::Front => (0, 1.0),
        HoldAt::Side => (1, if side == 0 { 1.0 } else { -1.0 }),
    };
    let a = [sign * r[axis], sign * r[3 + axis]];
    let len = (a[0] * a[0] + a[1] * a[1]).sqrt().max(1e-9);
    let n = [a[0] / len, a[1] / len, 0.0];
    ([c[0] + n[0] * h[axis], c[1] + n[1] * h[axis], c[2]], n)
}

/// Least outward shoulder roll (rad) while the wrist goes around an object beside the torso.
pub const SIDE_HOLD_ROLL: f64 = 0.5;

/// Extra outward shoulder roll (rad) of the other arm during a wrist–torso hold.
pub const OTHER_ARM_ASIDE: f64 = 0.35;

/// Stages of `wrist_torso_hold` (paper Fig. 4c). The object stands on a support close in
/// front of the torso's half on the holding side (placed there by `gripper_place` or by the
/// scene). The wrist goes to a pre-hold pose in front of it (forearm across the body, the
/// gripper pointing inward), the upper body inclines forward, the wrist closes the sandwich
/// (pushes the object until the torso's touch zone feels it), then presses it against the
/// torso — under admittance control of the wrist's touch force (force strategy) or to a fixed
/// pose a few millimetres further (position strategy) — and the torso straightens, lifting
/// the object off its support. The press persists after the step ends.
pub fn wrist_torso_hold(world: &mut World, p: &HoldParams) -> Result<Vec<Stage>, String> {
    let obj = object_info(world, &p.object)?;
    let side = p.side.min(1);
    let sign = if side == 0 { 1.0 } else { -1.0 };
    let c = world.sim.xpos(obj.body);
    let oyaw = body_yaw(world.sim.xquat(obj.body));
    let (face, n) = torso_face(world, side, p.at);
    let half = half_extent_along(&obj.shape, oyaw, [n[0], n[1]]);
    // Gap between the object's back face and the torso's face, along the normal.
    let gap = (c[0] - face[0]) * n[0] + (c[1] - face[1]) * n[1] - half;
    if !(-0.01..=MAX_HOLD_GAP).contains(&gap) {
        return Err(format!(
            "unreachable: the object is {:.0} mm from the torso's {} (a wrist–torso hold \
             needs it within {:.0} mm; place it there first)",
            gap * 1e3,
            p.at.as_str(),
            MAX_HOLD_GAP * 1e3
        ));
    }
    let rot = match p.at {
        // Forearm across the body: the gripper points inward.
        HoldAt::Front => rot_z(n[1].atan2(n[0]) - sign * std::f64::consts::FRAC_PI_2),
        // Forearm along the torso's side: the gripper points forward.
        HoldAt::Side => {
            let (_, front) = torso_face(world, side, HoldAt::Front);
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
    let floor = move |w: &mut World, outward: f64| {
        w.arms[side]
            .set_roll_floor(outward)
            .map_err(|e| e.to_string())
    };
    let elbow_out = p.elbow_out;
    let at = p.at;
    let free = move || -> Stage {
        Stage::Action(
            "elbow free",
            Box::new(move |w: &mut World| floor(w, crate::manip::SHOULDER_ROLL_CLEARANCE)),
        )
    };
    // The elbow stays out (shoulder roll ≥ `elbow_out`) while the arm approaches:
    // the IK has no collision model, and an upper arm swinging in sweeps what is beside or in
    // front of the torso.
    let mut stages = vec![Stage::Action(
        "elbow out",
        Box::new(move |w: &mut World| {
            // Beside the torso the arm comes from out there: it stays out at least as far.
            let roll = sign * w.arms[side].reference(&w.control.upper)[1];
            let clear = crate::manip::SHOULDER_ROLL_CLEARANCE;
            floor(
                w,
                match at {
                    HoldAt::Side => roll.max(elbow_out),
                    HoldAt::Front if elbow_out > 0.0 => elbow_out,
                    // The IK's default bound.
                    HoldAt::Front => clear,
                },
            )
        }),
    )];
    stages.extend(match p.at {
        _ if p.direct => vec![free()],
        HoldAt::Front => vec![
            // The forearm comes across the body: the other arm's gripper makes room, unless
            // it holds something.
            Stage::Action(
                "other arm aside",
                Box::new(move |w: &mut World| {
                    let other = 1 - side;
                    if w.arms[other].pressing()
                        || w.control.grippers.min_pad_force(&w.sim, other) > 0.3
                    {
                        return Ok(());
                    }
                    let mut q = w.arms[other].reference(&w.control.upper);
                    q[1] += -sign * OTHER_ARM_ASIDE;
                    let t = w.sim.time();
                    w.arms[other].move_joints(&w.control.upper, &q, 0.8, t);
                    Ok(())
                }),
            ),
            Stage::Move {
                name: "over the object",
                side,
                keypoint: kp(wrist_at(wrist_off + p.clearance + 0.06, over), 1.2),
                tolerance: 0.015,
                settle: 0.0,
                stop_when: None,
            },
            Stage::Move {
                name: "clear of the object",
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
                    side,
                    keypoint: Box::new(move |w: &World| {
                        let s = w.sim.site_xpos(w.zone_site(side, ArmFrame::Wrist));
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
    let waist0 = world.waist.reference(&world.control.upper);
    let mut inclined = waist0;
    match p.at {
        HoldAt::Front => inclined[2] += p.incline,
        // A positive roll tilts the torso to the right.
        HoldAt::Side => inclined[1] -= sign * p.incline,
    }
    let waist_to = move |w: &mut World, q: [f64; 3], d: f64| {
        let t = w.sim.time();
        w.waist.move_to(&w.control.upper, q, d, t);
        Ok(())
    };
    if p.incline > 0.0 {
        stages.push(Stage::Action(
            "incline",
            Box::new(move |w: &mut World| waist_to(w, inclined, 0.8)),
        ));
        stages.push(Stage::Wait(0.8));
    }
    let torso_sensor = world.torso_zones[side].0;
    // The zone box bounds the whole torso; its surface at the object's height may lie deeper.
    let travel = p.clearance + gap.max(0.0) + 0.05;
    stages.push(Stage::Move {
        name: "close the sandwich",
        side,
        keypoint: Box::new(move |w: &World| {
            // From where the wrist's reference is now, along −n.
            let pose = Pose {
                pos: {
                    let s = w.sim.site_xpos(w.zone_site(side, ArmFrame::Wrist));
                    [s[0] - n[0] * travel, s[1] - n[1] * travel, s[2]]
                },
                rot,
            };
            Ok(Keypoint {
                frame: ArmFrame::Wrist,
                pose,
                orientation_cost: 0.3,
                duration: (travel / 0.03).max(0.5),
            })
        }),
        tolerance: 0.01,
        settle: 0.0,
        stop_when: Some((
            Box::new(move |w: &World| w.sim.sensordata()[torso_sensor] > 0.5),
            "contact lost: the object never reached the torso",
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
                Box::new(move |w: &mut World| {
                    let t = w.sim.time();
                    let World {
                        sim, control, arms, ..
                    } = w;
                    arms[side]
                        .press_position(
                            sim,
                            &control.upper,
                            crate::manip::Contact {
                                frame: ArmFrame::Wrist,
                                normal,
                            },
                            x,
                            0.5,
                            t,
                        )
                        .map_err(|e| e.to_string())
                }),
            ));
            stages.push(Stage::Wait(0.6));
        }
    }
    if p.incline > 0.0 {
        stages.push(Stage::Action(
            "straighten",
            Box::new(move |w: &mut World| waist_to(w, waist0, 1.0)),
        ));
        stages.push(Stage::Wait(1.2));
    }
    let body = obj.body;
    stages.push(Stage::Check(
        "hold check",
        Box::new(move |w: &World| body_hold_check(w, side, body, ArmFrame::Wrist)),
    ));
    Ok(stages)
}

/// `handover` beside the robot: the object is held still at `pos` (x, y in the pelvis's
/// heading frame at the step's start, z the world height), turned `yaw_deg` from the heading,
/// until a body hold takes it ([`World::let_go`]).
pub fn handover_at(
    world: &mut World,
    object: &str,
    pos: [f64; 3],
    yaw_deg: f64,
) -> Result<(), String> {
    let p = world.target_in_world(wbhold_task::TargetFrame::Heading, pos);
    let h = 0.5 * (body_yaw(world.sim.xquat(world.pelvis)) + yaw_deg.to_radians());
    world.present(object, p, [h.cos(), 0.0, 0.0, h.sin()])
}

/// Stages of `handover` into a gripper: the gripper opens, the object is held still at the
/// pinch point (plus `offset` in the pinch frame, its z axis along the pinch frame's z, turned
/// `yaw_deg` about it), the gripper closes on it under force control, the helper lets go, and
/// the grasp must hold on its own for half a second.
pub fn handover_into(
    world: &mut World,
    object: &str,
    side: usize,
    offset: [f64; 3],
    yaw_deg: f64,
) -> Result<Vec<Stage>, String> {
    let obj = object_info(world, object)?;
    let side = side.min(1);
    if world.control.grippers.hand(side).actuators.is_empty() {
        return Err(format!(
            "no hand: the {} arm has no end-effector to take `{object}` with",
            wbhold_control::SIDES[side]
        ));
    }
    let friction = world.object_specs[obj.index].friction[0];
    let name = object.to_string();
    // The object's pose in the pinch frame.
    let in_pinch = Pose {
        pos: offset,
        rot: rot_z(yaw_deg.to_radians()),
    };
    let present = move |w: &mut World| {
        let site = w.zone_site(side, ArmFrame::Pinch);
        let pinch = Pose {
            pos: w.sim.site_xpos(site),
            rot: w.sim.site_xmat(site),
        };
        let at = pinch.compose(&in_pinch);
        w.present(&name, at.pos, at.quat())
    };
    let name = object.to_string();
    let body = obj.body;
    Ok(vec![
        Stage::Grip {
            side,
            mode: GripMode::Position(0.0),
            rate: Some(2.0),
            wait: GripWait::Time(0.6),
        },
        Stage::Action("present", Box::new(present)),
        Stage::Grip {
            side,
            mode: GripMode::Force {
                newtons: default_grip_force(obj.mass, friction),
            },
            rate: Some(2.0),
            wait: GripWait::Contact {
                newtons: 1.0,
                timeout: 1.5,
                settle: 0.5,
            },
        },
        Stage::Action(
            "let go",
            Box::new(move |w: &mut World| {
                w.let_go(&name);
                Ok(())
            }),
        ),
        Stage::Wait(0.5),
        Stage::Check(
            "grasp check",
            Box::new(move |w: &World| held_check(w, side, body)),
        ),
    ])
}

/// A body hold holds: the pressing zone touches and the object is still next to it.
pub fn body_hold_check(w: &World, side: usize, body: usize, frame: ArmFrame) -> Result<(), String> {
    // A pressing arm's low-passed force: contacts chatter tick to tick.
    let f = if w.arms[side.min(1)].pressing() {
        w.arms[side.min(1)].press_force_filtered
    } else {
        w.zone_force(side, frame)
    };
    if f < 0.2 {
        return Err(format!("contact lost: the {frame:?} zone reads {f:.2} N"));
    }
    let c = w.sim.xpos(body);
    let z = w.sim.site_xpos(w.zone_site(side, frame));
    let d = (0..3).map(|k| (c[k] - z[k]).powi(2)).sum::<f64>().sqrt();
    if d > 0.15 {
        return Err(format!(
            "slipped: the object is {:.0} mm from the {frame:?}",
            d * 1e3
        ));
    }
    Ok(())
}

/// How far a body hold's wrist backs away from the torso when it releases (m).
pub const RELEASE_OPEN: f64 = 0.04;

/// Stages of `release`: a gripper opens (then the arm goes home); a body hold's wrist backs
/// off the torso, then the arm goes home. An arm that still holds something else — a gripper
/// that opens on an arm pressing a box, a body hold let go by an arm whose gripper still holds
/// an object — stays where it is: home would swing the other object round. Fails if the
/// object is not held.
pub fn release(
    world: &mut World,
    object: &str,
    holds: &crate::holds::Holds,
) -> Result<Vec<Stage>, String> {
    object_info(world, object)?;
    let h = holds.get(object).ok_or_else(|| {
        format!("not held: `{object}` is in no grasp or hold (grasp or hold it first)")
    })?;
    let side = h.side;
    // The same arm still holds something else (a box it presses, a bottle in its gripper): it
    // stays where it is, since home would swing that object round.
    let keeps_holding = holds
        .list()
        .iter()
        .any(|o| o.side == side && o.object != object);
    let mut stages = Vec::new();
    if h.kind == crate::holds::HoldKind::Gripper {
        stages.push(Stage::Grip {
            side,
            mode: GripMode::Position(0.0),
            rate: Some(2.0),
            wait: GripWait::Time(0.8),
        });
    } else {
        // A body hold opens first: the wrist backs away from the torso (horizontally), so the
        // object drops free instead of being swept along by the arm on its way home (with the
        // torso turned, home lies across the object).
        stages.push(Stage::Move {
            name: "open the hold",
            side,
            keypoint: Box::new(move |w: &World| {
                let site = w.zone_site(side, ArmFrame::Wrist);
                let s = w.sim.site_xpos(site);
                let c = w.sim.site_xpos(w.torso_zones[side].1);
                let d = [s[0] - c[0], s[1] - c[1]];
                let len = d[0].hypot(d[1]).max(1e-9);
                Ok(Keypoint {
                    frame: ArmFrame::Wrist,
                    pose: Pose {
                        pos: [
                            s[0] + RELEASE_OPEN * d[0] / len,
                            s[1] + RELEASE_OPEN * d[1] / len,
                            s[2],
                        ],
                        rot: w.sim.site_xmat(site),
                    },
                    orientation_cost: 0.3,
                    duration: 0.6,
                })
            }),
            tolerance: 0.03,
            settle: 0.3,
            stop_when: None,
        });
    }
    if !keeps_holding {
        stages.push(Stage::Home {
            side,
            duration: 1.2,
        });
    }
    Ok(stages)
}
