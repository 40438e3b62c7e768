//! An arm's reference generator: each arm has a driver that owns its seven joints' references.
//!
//! A Cartesian move to a keypoint is planned when it starts: the straight line from the frame's
//! current reference pose to the target is sampled every centimetre, each sample solved by IK
//! over the arm's joints only (warm-started from the previous one; waist, other arm, legs and
//! base held where they are measured), and a C¹ joint spline runs through the solutions with
//! minimum-jerk timing — so q, q̇, q̈ are consistent for the feedforward. The arm chain is
//! relative to the torso, so once planned a move (and a hold) is in the torso's frame: it stays
//! put on the body when the base sways or walks.
//!
//! A press ([`ArmDriver::press`]) runs the admittance filter (paper Eq. 2) on an offset x of a
//! body point along a contact normal; the offset is mapped to the joints through the IK's
//! linearisation at the hold pose (Δq = ∂q/∂x · x, found by IK for a 1 cm offset), so the hot
//! path is a few multiply-adds per tick and q̇ = ∂q/∂x · ẋ, q̈ = ∂q/∂x · ẍ stay consistent.
//!
//! A move may instead keep its target still in the world ([`Follow`]): beside something that
//! stays put while the torso sways (a box on a shelf beside a robot stepping in place), a plan
//! fixed in the torso's frame comes down where the box *was*. Such a move adds, each tick, the
//! target's displacement in the torso's frame since the move started, mapped to the joints
//! through the IK's linearisation at the move's end pose (Δq = ∂q/∂p · Δp, three 1 cm IK
//! offsets found at planning) — again a few multiply-adds per tick.
use crate::RobotError;
use crate::frame::{ArmFrame, SensorSum};
use crate::index::Zone;
use wbhold_control::traj::{JointSpline, min_jerk};
use wbhold_control::{Admittance, AdmittanceParams, UpperBodyController};
use wbhold_kin::frames::{distance, mat_t_vec, mat_vec, slerp_rot};
use wbhold_kin::{
    Configuration, ConfigurationLimit, ConvergeOptions, Frame, FrameTask, IkStack, Pose,
    mat_from_quat,
};
use wbhold_sim::{Side, Sim};

/// The seven joints of an arm, as in [`wbhold_sim::g1::G1_UPPER_JOINTS`].
pub fn arm_joints(side: Side) -> [&'static str; 7] {
    let all = &wbhold_sim::g1::G1_UPPER_JOINTS;
    let start = 3 + 7 * side.index();
    std::array::from_fn(|i| all[start + i])
}

/// Time constant of the press-force low-pass used for checks (s).
pub const PRESS_FILTER_S: f64 = 0.2;

/// Smallest outward shoulder roll the arm IK may use (rad; left positive, right negative):
/// with less the upper arm presses into the torso.
pub const SHOULDER_ROLL_CLEARANCE: f64 = -0.02;

/// Why a move could not be planned.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// The IK ended this far from the target (m, rad).
    Unreachable {
        position: f64,
        orientation: f64,
    },
    Ik(String),
}

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlanError::Unreachable {
                position,
                orientation,
            } => write!(
                f,
                "unreachable: the IK ends {:.1} mm and {:.1}° from the keypoint",
                position * 1e3,
                orientation.to_degrees()
            ),
            PlanError::Ik(e) => write!(f, "IK: {e}"),
        }
    }
}

impl std::error::Error for PlanError {}

fn ik_err(e: wbhold_kin::IkError) -> PlanError {
    PlanError::Ik(e.to_string())
}

/// A contact of an arm frame: the frame and the world unit normal pointing away from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub frame: ArmFrame,
    pub normal: [f64; 3],
}

/// A keypoint move: where a frame should go and how fast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    pub frame: ArmFrame,
    /// World-frame target (resolved from a local frame by the caller when needed).
    pub pose: Pose,
    /// Weight of the orientation relative to position (0: position only).
    pub orientation_cost: f64,
    pub duration: f64,
}

/// A move that keeps its target still in the world while the torso sways: the plan is made in
/// the torso's frame, and each tick the target's displacement in that frame since the move
/// started is added (a box on a shelf beside a robot stepping in place stays where it is; a
/// plan fixed on the body would come down where the box *was*). The world, not the object, is
/// followed: an object the arm pushes is not chased.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Follow {
    /// A world direction (unit) along which the torso's sway is not followed (e.g. a push's
    /// direction, whose stop condition decides where it ends).
    pub across: Option<[f64; 3]>,
}

/// A running [`Follow`]: the target (world) and where it was in the torso's frame when the move
/// started, and the joints' linearisation at the move's end pose.
#[derive(Debug, Clone, Copy)]
struct Following {
    across: Option<[f64; 3]>,
    /// The target's world position.
    target: [f64; 3],
    /// The target in the torso's frame at the start.
    start: [f64; 3],
    /// The torso's world rotation at the start (row-major).
    rot0: [f64; 9],
    /// ∂q/∂p: joints per metre of the frame's offset along world x, y, z (at the start's
    /// torso pose).
    dqdp: [[f64; 7]; 3],
}

/// A world point `p` in the frame of body `root` (row-major world rotation `r`).
fn in_frame(sim: &Sim, root: usize, r: &[f64; 9], p: [f64; 3]) -> [f64; 3] {
    let o = sim.xpos(root);
    mat_t_vec(r, [p[0] - o[0], p[1] - o[1], p[2] - o[2]])
}

impl Following {
    /// The target's displacement in the torso's frame since the start, as a world offset at
    /// the start's torso pose (the component along `across` removed).
    fn offset(&self, sim: &Sim, torso: usize) -> [f64; 3] {
        let r = mat_from_quat(sim.xquat(torso));
        let p = in_frame(sim, torso, &r, self.target);
        let d: [f64; 3] = std::array::from_fn(|i| p[i] - self.start[i]);
        let mut w = mat_vec(&self.rot0, d);
        if let Some(n) = self.across {
            let a = w[0] * n[0] + w[1] * n[1] + w[2] * n[2];
            for (wk, nk) in w.iter_mut().zip(n) {
                *wk -= a * nk;
            }
        }
        w
    }
}

#[derive(Debug, Clone)]
enum Motion {
    Hold,
    Move {
        spline: JointSpline,
        t0: f64,
        duration: f64,
        follow: Option<Following>,
    },
    Press {
        q0: [f64; 7],
        dqdx: [f64; 7],
        adm: Admittance,
        sensors: SensorSum,
    },
}

/// The references of one arm.
pub struct ArmDriver {
    side: Side,
    /// The torso's body id: the arm chain's root, whose frame a planned move lives in.
    torso: usize,
    /// Controller index of each arm joint.
    map: [usize; 7],
    cfg: Configuration,
    frames: [Frame; 4],
    stack: IkStack,
    limit: ConfigurationLimit,
    motion: Motion,
    q: [f64; 7],
    qd: [f64; 7],
    qdd: [f64; 7],
    /// Last measured contact force of a press (N).
    press_force: f64,
    /// The press force low-passed (time constant [`PRESS_FILTER_S`]): contacts chatter.
    press_force_filtered: f64,
    /// The touch zone (site and sensors) of each [`ArmFrame`].
    zones: [Zone; 4],
    /// The arm's joint positions at start-up (the home pose).
    home: [f64; 7],
    /// The body's orientation weight and tolerance ([`wbhold_sim::variant::BodyDesc`]).
    orientation_weight: f64,
    orientation_tolerance: f64,
}

impl ArmDriver {
    /// A driver holding the arm at its current reference; `zones` are the arm's frames'
    /// touch zones in [`ArmFrame::ALL`] order.
    pub fn new(
        sim: &Sim,
        upper: &UpperBodyController,
        side: Side,
        zones: [Zone; 4],
        torso: usize,
    ) -> Result<ArmDriver, RobotError> {
        let names = arm_joints(side);
        let err = |e| RobotError::ik("arm IK set-up", e);
        let mut cfg = Configuration::with_joints(sim.model(), sim.qpos(), &names).map_err(err)?;
        let frames = [
            cfg.site(&ArmFrame::Pinch.site(side)).map_err(err)?,
            cfg.site(&ArmFrame::Wrist.site(side)).map_err(err)?,
            cfg.site(&ArmFrame::Forearm.site(side)).map_err(err)?,
            cfg.site(&ArmFrame::UpperArm.site(side)).map_err(err)?,
        ];
        let mut map = [0; 7];
        for (m, n) in map.iter_mut().zip(names) {
            *m = upper
                .group
                .index_of(n)
                .ok_or_else(|| RobotError::NotControlled { joint: n.into() })?;
        }
        let home = std::array::from_fn(|i| upper.target()[map[i]]);
        let stack = IkStack::new(&cfg, 1e-3, 1e-4).map_err(err)?;
        let limit = roll_limit(&cfg, side, SHOULDER_ROLL_CLEARANCE).map_err(err)?;
        Ok(ArmDriver {
            side,
            torso,
            map,
            cfg,
            frames,
            stack,
            limit,
            motion: Motion::Hold,
            q: [0.0; 7],
            qd: [0.0; 7],
            qdd: [0.0; 7],
            press_force: 0.0,
            press_force_filtered: 0.0,
            zones,
            home,
            orientation_weight: sim.robot().body.orientation_weight,
            orientation_tolerance: sim.robot().body.orientation_tolerance,
        })
    }

    pub fn side(&self) -> Side {
        self.side
    }

    /// The arm's joint positions at start-up.
    pub fn home(&self) -> [f64; 7] {
        self.home
    }

    /// The controller indices of the arm's joints: the references this driver writes.
    pub fn joints(&self) -> &[usize; 7] {
        &self.map
    }

    /// Keep the shoulder rolled out by at least `outward` rad in the IK (default
    /// [`SHOULDER_ROLL_CLEARANCE`]): holds the elbow out while the wrist goes around an object
    /// beside the torso.
    pub fn set_roll_floor(&mut self, outward: f64) -> Result<(), wbhold_kin::IkError> {
        self.limit = roll_limit(&self.cfg, self.side, outward)?;
        Ok(())
    }

    fn frame(&self, f: ArmFrame) -> Frame {
        self.frames[f as usize]
    }

    /// The arm's current reference joint positions.
    pub fn reference(&self, upper: &UpperBodyController) -> [f64; 7] {
        std::array::from_fn(|i| upper.target()[self.map[i]])
    }

    /// World pose of a frame with the arm at its reference and the rest of the body measured.
    pub fn reference_pose(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        f: ArmFrame,
    ) -> Result<Pose, PlanError> {
        let q = self.reference(upper);
        self.cfg.set_held(sim.qpos()).map_err(ik_err)?;
        self.cfg.set_joint_positions(&q).map_err(ik_err)?;
        Ok(self.cfg.pose(self.frame(f)))
    }

    /// Distance (m) between a frame's measured position and where its reference puts it.
    pub fn tracking_error(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        f: ArmFrame,
    ) -> Result<f64, PlanError> {
        let r = self.reference_pose(sim, upper, f)?;
        let m = sim.site_xpos(self.zones[f as usize].site);
        Ok(distance(r.pos, m))
    }

    /// True while a planned move is under way.
    pub fn moving(&self, t: f64) -> bool {
        matches!(&self.motion, Motion::Move { t0, duration, .. } if t < t0 + duration)
    }

    pub fn pressing(&self) -> bool {
        matches!(self.motion, Motion::Press { .. })
    }

    /// The last measured contact force of a press (N).
    pub fn press_force(&self) -> f64 {
        self.press_force
    }

    /// The press force low-passed over [`PRESS_FILTER_S`] (N).
    pub fn press_force_filtered(&self) -> f64 {
        self.press_force_filtered
    }

    /// The force a running press settles at: the command plus the admittance's spring, F_cmd +
    /// K·x (x < 0 pressed in), so K > 0 settles below the command.
    pub fn press_equilibrium(&self) -> Option<f64> {
        match &self.motion {
            Motion::Press { adm, .. } => Some(adm.params.force + adm.params.k * adm.x),
            _ => None,
        }
    }

    /// Solves IK from the configuration's current joints to `target` for frame `f`.
    fn solve(
        &mut self,
        f: ArmFrame,
        target: Pose,
        orientation_cost: f64,
        iterations: usize,
    ) -> Result<(f64, f64), PlanError> {
        let frame = self.frame(f);
        let orientation_cost = orientation_cost.max(0.0) * self.orientation_weight;
        let mut reach = FrameTask::new(&self.cfg, frame)
            .and_then(|t| t.with_costs(1.0, orientation_cost))
            .and_then(|t| t.with_lm_damping(1e-3))
            .map_err(ik_err)?;
        reach.set_target(target).map_err(ik_err)?;
        let opts = ConvergeOptions {
            max_iterations: iterations,
            position_tolerance: 2e-4,
            orientation_tolerance: if orientation_cost > 0.0 { 5e-3 } else { 10.0 },
            ..ConvergeOptions::default()
        };
        let rep = self
            .stack
            .converge(&mut self.cfg, &mut reach, &[&self.limit], &opts)
            .map_err(ik_err)?;
        let ori = if orientation_cost > 0.0 {
            rep.orientation_error
        } else {
            0.0
        };
        Ok((rep.position_error, ori))
    }

    /// Plans a straight-line move of a frame to a keypoint, starting at time `t`. Fails (and
    /// leaves the arm where it is) if the keypoint is out of reach within `tolerance` (m). With
    /// `follow`, the target stays still in the world while the torso sways (see [`Follow`]).
    pub fn move_to(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        kp: &Keypoint,
        tolerance: f64,
        t: f64,
        follow: Option<Follow>,
    ) -> Result<(), PlanError> {
        let start = self.reference_pose(sim, upper, kp.frame)?;
        let q0 = self.reference(upper);
        self.stack.posture.set_target(&q0).map_err(ik_err)?;
        let d = distance(kp.pose.pos, start.pos);
        let n = ((d / 0.01).ceil() as usize).clamp(2, 60);
        let mut points = Vec::with_capacity(n + 1);
        points.push(q0.to_vec());
        let mut last = (0.0, 0.0);
        for i in 1..=n {
            let s = i as f64 / n as f64;
            let pos = std::array::from_fn(|k| start.pos[k] + (kp.pose.pos[k] - start.pos[k]) * s);
            let rot = slerp_rot(&start.rot, &kp.pose.rot, s);
            let iters = if i == n { 200 } else { 40 };
            last = self.solve(kp.frame, Pose { pos, rot }, kp.orientation_cost, iters)?;
            points.push(self.cfg.joint_positions_vec());
        }
        if last.0 > tolerance || last.1 > self.orientation_tolerance {
            return Err(PlanError::Unreachable {
                position: last.0,
                orientation: last.1,
            });
        }
        let follow = match follow {
            Some(spec) => Some(self.following(sim, kp, spec)?),
            None => None,
        };
        self.motion = Motion::Move {
            spline: JointSpline::new(points, 1.0 / n as f64, true),
            t0: t,
            duration: kp.duration.max(0.05),
            follow,
        };
        Ok(())
    }

    /// Linearises the joints at the end pose just solved (the configuration holds it) for a
    /// following move: IK for a 1 cm offset of the frame along each world axis.
    fn following(
        &mut self,
        sim: &Sim,
        kp: &Keypoint,
        spec: Follow,
    ) -> Result<Following, PlanError> {
        let end = self.cfg.pose(self.frame(kp.frame));
        let mut q_end = [0.0; 7];
        self.cfg.joint_positions(&mut q_end);
        let mut dqdp = [[0.0; 7]; 3];
        for (k, col) in dqdp.iter_mut().enumerate() {
            let mut axis = [0.0; 3];
            axis[k] = 1.0;
            // At the edge of reach the offset is reached in part: the part that is, is followed.
            (*col, _) = self.offset_dq(kp.frame, q_end, end, axis, kp.orientation_cost, 100)?;
        }
        self.cfg.set_joint_positions(&q_end).map_err(ik_err)?;
        let rot0 = mat_from_quat(sim.xquat(self.torso));
        Ok(Following {
            across: spec.across,
            target: kp.pose.pos,
            start: in_frame(sim, self.torso, &rot0, kp.pose.pos),
            rot0,
            dqdp,
        })
    }

    /// Whether a keypoint can be reached from the arm's current reference (a dry run of the
    /// final IK solve; nothing moves).
    pub fn check_reach(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        kp: &Keypoint,
        tolerance: f64,
    ) -> Result<(), PlanError> {
        self.reference_pose(sim, upper, kp.frame)?;
        let q0 = self.reference(upper);
        self.stack.posture.set_target(&q0).map_err(ik_err)?;
        let (p, o) = self.solve(kp.frame, kp.pose, kp.orientation_cost, 200)?;
        if p > tolerance || o > self.orientation_tolerance {
            return Err(PlanError::Unreachable {
                position: p,
                orientation: o,
            });
        }
        Ok(())
    }

    /// Moves the arm's joints to `q` (joint space, minimum jerk) starting at `t`.
    pub fn move_joints(
        &mut self,
        upper: &UpperBodyController,
        q: &[f64; 7],
        duration: f64,
        t: f64,
    ) {
        let q0 = self.reference(upper);
        self.motion = Motion::Move {
            spline: JointSpline::new(vec![q0.to_vec(), q.to_vec()], 1.0, true),
            t0: t,
            duration: duration.max(0.05),
            follow: None,
        };
    }

    /// Starts pressing frame `f` along `-normal` (a world unit vector pointing away from the
    /// contact) under admittance control, from the arm's current reference.
    pub fn press(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        f: ArmFrame,
        normal: [f64; 3],
        params: AdmittanceParams,
    ) -> Result<(), PlanError> {
        let dqdx = self.linearize(sim, upper, f, normal)?;
        self.motion = Motion::Press {
            q0: self.reference(upper),
            dqdx,
            adm: Admittance::new(params),
            sensors: self.zones[f as usize].sensors,
        };
        Ok(())
    }

    /// Holds frame `f` at a fixed offset `x` along `normal` from the current reference (the
    /// position strategy of a hold), reached in `duration` seconds.
    pub fn press_position(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        contact: Contact,
        x: f64,
        duration: f64,
        t: f64,
    ) -> Result<(), PlanError> {
        let dqdx = self.linearize(sim, upper, contact.frame, contact.normal)?;
        let q0 = self.reference(upper);
        let q1: [f64; 7] = std::array::from_fn(|i| q0[i] + dqdx[i] * x);
        self.move_joints(upper, &q1, duration, t);
        Ok(())
    }

    /// ∂q/∂x for an offset of frame `f` along `normal`, by IK for a 1 cm offset.
    fn linearize(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        f: ArmFrame,
        normal: [f64; 3],
    ) -> Result<[f64; 7], PlanError> {
        let start = self.reference_pose(sim, upper, f)?;
        let q0 = self.reference(upper);
        if f == ArmFrame::UpperArm {
            return self.linearize_roll(f, start.pos, q0, normal);
        }
        let (dqdx, e) = self.offset_dq(f, q0, start, normal, 0.3, 200)?;
        if e > 2e-3 {
            return Err(PlanError::Unreachable {
                position: e,
                orientation: 0.0,
            });
        }
        Ok(dqdx)
    }

    /// ∂q/∂x of frame `f` at joints `q0` (where it is at pose `from`) for an offset along
    /// `dir`: IK from `q0` (and toward it) for a [`LINEARIZE_STEP`] offset, orientation kept.
    /// Also the IK's remaining position error (m). Leaves the configuration at the solution.
    fn offset_dq(
        &mut self,
        f: ArmFrame,
        q0: [f64; 7],
        from: Pose,
        dir: [f64; 3],
        orientation_cost: f64,
        iterations: usize,
    ) -> Result<([f64; 7], f64), PlanError> {
        const H: f64 = LINEARIZE_STEP;
        self.cfg.set_joint_positions(&q0).map_err(ik_err)?;
        self.stack.posture.set_target(&q0).map_err(ik_err)?;
        let target = Pose {
            pos: std::array::from_fn(|k| from.pos[k] + H * dir[k]),
            rot: from.rot,
        };
        let (e, _) = self.solve(f, target, orientation_cost, iterations)?;
        let mut q1 = [0.0; 7];
        self.cfg.joint_positions(&mut q1);
        Ok((std::array::from_fn(|i| (q1[i] - q0[i]) / H), e))
    }

    /// ∂q/∂x for the upper arm: it presses by turning about the shoulder's roll axis (an arm
    /// hugging an object to the torso's side), the other joints kept. The lever is measured by
    /// turning the roll joint a little in the model.
    fn linearize_roll(
        &mut self,
        f: ArmFrame,
        p0: [f64; 3],
        q0: [f64; 7],
        normal: [f64; 3],
    ) -> Result<[f64; 7], PlanError> {
        const DQ: f64 = 0.01;
        let mut q = q0;
        q[1] += DQ;
        self.cfg.set_joint_positions(&q).map_err(ik_err)?;
        let p1 = self.cfg.pose(self.frame(f)).pos;
        self.cfg.set_joint_positions(&q0).map_err(ik_err)?;
        // Metres along the normal per radian of roll.
        let dxdq: f64 = (0..3).map(|k| (p1[k] - p0[k]) * normal[k]).sum::<f64>() / DQ;
        if dxdq.abs() < MIN_ROLL_LEVER {
            return Err(PlanError::Unreachable {
                position: dxdq.abs() * DQ,
                orientation: 0.0,
            });
        }
        let mut dqdx = [0.0; 7];
        dqdx[1] = 1.0 / dxdq;
        Ok(dqdx)
    }

    /// Where frame `f` would be (world pose) with the arm at the IK solution of a keypoint, if
    /// the keypoint can be reached (a dry run of [`Self::check_reach`]; nothing moves).
    pub fn reach_frame_pose(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        kp: &Keypoint,
        tolerance: f64,
        f: ArmFrame,
    ) -> Result<Pose, PlanError> {
        self.check_reach(sim, upper, kp, tolerance)?;
        Ok(self.cfg.pose(self.frame(f)))
    }

    /// Leaves whatever the arm does and stops where its reference is.
    pub fn stop(&mut self, upper: &mut UpperBodyController) {
        self.motion = Motion::Hold;
        for &c in &self.map {
            upper.freeze(c);
        }
    }

    /// The admittance offset of a running press (m), if any.
    pub fn press_offset(&self) -> Option<f64> {
        match &self.motion {
            Motion::Press { adm, .. } => Some(adm.x),
            _ => None,
        }
    }

    /// The commanded contact force of a running admittance press (N), if any.
    pub fn press_target(&self) -> Option<f64> {
        match &self.motion {
            Motion::Press { adm, .. } => Some(adm.params.force),
            _ => None,
        }
    }

    /// Writes this tick's references of the arm's joints into the upper-body controller (and
    /// no others). Allocation-free.
    pub fn apply(&mut self, sim: &Sim, upper: &mut UpperBodyController) {
        let t = sim.time();
        match &mut self.motion {
            Motion::Hold => return,
            Motion::Move {
                spline,
                t0,
                duration,
                follow,
            } => {
                let s = min_jerk(t - *t0, *duration);
                spline.eval(s.s, &mut self.q, &mut self.qd, &mut self.qdd);
                for i in 0..7 {
                    let (v, a) = (self.qd[i], self.qdd[i]);
                    self.qd[i] = v * s.ds;
                    self.qdd[i] = a * s.ds * s.ds + v * s.dds;
                }
                if let Some(f) = follow {
                    let w = f.offset(sim, self.torso);
                    for i in 0..7 {
                        self.q[i] +=
                            f.dqdp[0][i] * w[0] + f.dqdp[1][i] * w[1] + f.dqdp[2][i] * w[2];
                    }
                }
                if t >= *t0 + *duration {
                    self.motion = Motion::Hold;
                }
            }
            Motion::Press {
                q0,
                dqdx,
                adm,
                sensors,
            } => {
                let f = sensors.read(sim);
                self.press_force = f;
                let a = (sim.timestep() / PRESS_FILTER_S).min(1.0);
                self.press_force_filtered += a * (f - self.press_force_filtered);
                adm.update(f, sim.timestep());
                for i in 0..7 {
                    self.q[i] = q0[i] + dqdx[i] * adm.x;
                    self.qd[i] = dqdx[i] * adm.v;
                    self.qdd[i] = dqdx[i] * adm.a;
                }
            }
        }
        for (i, &c) in self.map.iter().enumerate() {
            upper.set_reference(c, self.q[i], self.qd[i], self.qdd[i]);
        }
    }
}

/// The offset (m) by which the IK linearises a frame's motion (presses, following moves).
const LINEARIZE_STEP: f64 = 0.01;

/// Least lever (m per rad of shoulder roll) for an upper-arm press: below it the frame hardly
/// moves along the press's normal when the shoulder rolls.
const MIN_ROLL_LEVER: f64 = 0.02;

/// The IK's joint limits of an arm with its shoulder roll kept `outward` rad or more away
/// from the torso. No collision model in the IK: this keeps the upper arm from rolling into
/// the torso.
fn roll_limit(
    cfg: &Configuration,
    side: Side,
    outward: f64,
) -> Result<ConfigurationLimit, wbhold_kin::IkError> {
    let roll = arm_joints(side)[1];
    let (lo, hi) = match side {
        Side::Left => (outward, f64::INFINITY),
        Side::Right => (f64::NEG_INFINITY, -outward),
    };
    ConfigurationLimit::new(cfg).with_range(roll, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_joint_lists() {
        assert_eq!(arm_joints(Side::Left)[0], "left_shoulder_pitch_joint");
        assert_eq!(arm_joints(Side::Right)[6], "right_wrist_yaw_joint");
    }

    #[test]
    fn plan_errors_name_the_distance() {
        let e = PlanError::Unreachable {
            position: 0.0123,
            orientation: 0.1,
        };
        assert_eq!(
            e.to_string(),
            "unreachable: the IK ends 12.3 mm and 5.7° from the keypoint"
        );
    }
}
