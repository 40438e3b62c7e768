//! Arm and torso motion for the primitives: each arm has a driver that owns its references.
//!
//! An [`ArmDriver`] moves one arm's seven joints. A Cartesian move to a keypoint is planned when
//! it starts: the straight line from the frame's current reference pose to the target is sampled
//! every centimetre, each sample solved by IK over the arm's joints only (warm-started from the
//! previous one; waist, other arm, legs and base held where they are measured), and a C¹ joint
//! spline runs through the solutions with minimum-jerk timing — so q, q̇, q̈ are consistent for
//! the feedforward. The arm chain is relative to the torso, so once planned a move (and a hold)
//! is in the torso's frame: it stays put on the body when the base sways or walks.
//!
//! A press ([`ArmDriver::press`]) runs the admittance filter (paper Eq. 2) on an offset x of a
//! body point along a contact normal; the offset is mapped to the joints through the IK's
//! linearisation at the hold pose (Δq = ∂q/∂x · x, found by IK for a 1 cm offset), so the hot
//! path is a few multiply-adds per tick and q̇ = ∂q/∂x · ẋ, q̈ = ∂q/∂x · ẍ stay consistent.
//! The waist has a [`WaistDriver`] (minimum-jerk moves between torso poses).
use crate::run::RunError;
use wbhold_control::traj::{JointSpline, MinJerk, min_jerk};
use wbhold_control::{Admittance, AdmittanceParams, UpperBodyController};
use wbhold_kin::{
    Configuration, ConfigurationLimit, ConvergeOptions, DampingTask, Frame, FrameTask, IkSolver,
    Pose, PostureTask,
};
use wbhold_sim::Sim;
use wbhold_sim::variant::{Robot, touch_sensor};

/// The seven joints of each arm (left, right), as in [`wbhold_sim::g1::G1_UPPER_JOINTS`].
pub fn arm_joints(side: usize) -> [&'static str; 7] {
    let all = &wbhold_sim::g1::G1_UPPER_JOINTS;
    let start = 3 + 7 * side.min(1);
    std::array::from_fn(|i| all[start + i])
}

/// Time constant of the press-force low-pass used for checks (s).
pub const PRESS_FILTER_S: f64 = 0.2;

/// Smallest outward shoulder roll the arm IK may use (rad; left positive, right negative):
/// with less the upper arm presses into the torso.
pub const SHOULDER_ROLL_CLEARANCE: f64 = -0.02;

pub const WAIST_JOINTS: [&str; 3] = ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"];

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

fn ik_err(e: wbhold_kin::IkError) -> PlanError {
    PlanError::Ik(e.to_string())
}

/// Which frame of the arm a keypoint is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmFrame {
    /// The pinch point between the gripper pads.
    Pinch,
    /// The wrist's touch zone (wrist–torso holds).
    Wrist,
    /// The forearm's touch zone (under-arm holds).
    Forearm,
}

impl ArmFrame {
    pub fn site(self, side: usize) -> String {
        let s = wbhold_control::SIDES[side.min(1)];
        match self {
            ArmFrame::Pinch => format!("{s}_pinch"),
            ArmFrame::Wrist => format!("touch_{}_wrist_site", s),
            ArmFrame::Forearm => format!("touch_{}_forearm_site", s),
        }
    }
    /// The touch sensors whose sum is this frame's contact force (the links a contact on it
    /// can land on), for the robot the model was composed as.
    pub fn sensors(self, robot: &Robot, side: usize) -> Vec<String> {
        let s = wbhold_control::SIDES[side.min(1)];
        let hand = robot.hands[side.min(1)];
        let wrist = robot.body.wrist_zones.iter().map(|z| z.zone);
        let zones: Vec<&str> = match self {
            ArmFrame::Pinch => hand
                .grasp_sides
                .iter()
                .flat_map(|g| g.iter().copied())
                .collect(),
            ArmFrame::Wrist => wrist.chain(hand.mount_zone).collect(),
            ArmFrame::Forearm => std::iter::once("forearm").chain(wrist.take(1)).collect(),
        };
        zones.iter().map(|z| touch_sensor(s, z)).collect()
    }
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

#[derive(Debug, Clone)]
enum Motion {
    Hold,
    Move {
        spline: JointSpline,
        t0: f64,
        duration: f64,
    },
    Press {
        q0: [f64; 7],
        dqdx: [f64; 7],
        adm: Admittance,
        sensors: SensorSum,
    },
}

/// A sum of scalar sensors (e.g. the touch zones of one arm frame), resolved once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSum {
    adr: [usize; 4],
    n: usize,
}

impl SensorSum {
    pub fn new(sim: &Sim, names: &[String]) -> Result<SensorSum, wbhold_sim::SimError> {
        let mut adr = [0; 4];
        let n = names.len().min(4);
        for (a, name) in adr.iter_mut().zip(names) {
            *a = sim.sensor(name)?.adr;
        }
        Ok(SensorSum { adr, n })
    }

    pub fn read(&self, sim: &Sim) -> f64 {
        let s = sim.sensordata();
        self.adr[..self.n].iter().map(|&a| s[a]).sum()
    }
}

/// The references of one arm.
pub struct ArmDriver {
    pub side: usize,
    /// Controller index of each arm joint.
    map: [usize; 7],
    cfg: Configuration,
    frames: [Frame; 3],
    ik: IkSolver,
    posture: PostureTask,
    damping: DampingTask,
    limit: ConfigurationLimit,
    motion: Motion,
    q: [f64; 7],
    qd: [f64; 7],
    qdd: [f64; 7],
    /// Last measured contact force of a press (N), for logging and checks.
    pub press_force: f64,
    /// [`ArmDriver::press_force`] low-passed (time constant [`PRESS_FILTER_S`]): contacts chatter.
    pub press_force_filtered: f64,
    /// Model site of each [`ArmFrame`].
    sites: [usize; 3],
    /// The arm's joint positions at start-up (the home pose).
    pub home: [f64; 7],
    /// The body's orientation weight and tolerance ([`wbhold_sim::variant::BodyDesc`]).
    orientation_weight: f64,
    orientation_tolerance: f64,
}

impl ArmDriver {
    pub fn new(sim: &Sim, upper: &UpperBodyController, side: usize) -> Result<ArmDriver, RunError> {
        let names = arm_joints(side);
        let err = |e: wbhold_kin::IkError| RunError::Io(format!("arm IK set-up: {e}"));
        let mut cfg = Configuration::with_joints(sim.model(), sim.qpos(), &names).map_err(err)?;
        let frames = [ArmFrame::Pinch, ArmFrame::Wrist, ArmFrame::Forearm]
            .map(|f| cfg.site(&f.site(side)).map_err(err));
        let [a, b, c] = frames;
        let frames = [a?, b?, c?];
        let mut map = [0; 7];
        for (m, n) in map.iter_mut().zip(names) {
            *m = upper.group.index_of(n).ok_or_else(|| {
                RunError::Io(format!("{n} is not an upper-body controller joint"))
            })?;
        }
        let mut sites = [0; 3];
        for (s, f) in sites
            .iter_mut()
            .zip([ArmFrame::Pinch, ArmFrame::Wrist, ArmFrame::Forearm])
        {
            *s = sim.site_id(&f.site(side))?;
        }
        let home = std::array::from_fn(|i| upper.target[map[i]]);
        let posture = PostureTask::new(&cfg).with_cost(1e-3).map_err(err)?;
        let damping = DampingTask::new(&cfg, 1e-4).map_err(err)?;
        let limit = roll_limit(&cfg, side, SHOULDER_ROLL_CLEARANCE).map_err(err)?;
        let ik = IkSolver::new(&cfg);
        Ok(ArmDriver {
            side,
            map,
            cfg,
            frames,
            ik,
            posture,
            damping,
            limit,
            motion: Motion::Hold,
            q: [0.0; 7],
            qd: [0.0; 7],
            qdd: [0.0; 7],
            press_force: 0.0,
            press_force_filtered: 0.0,
            sites,
            home,
            orientation_weight: sim.robot().body.orientation_weight,
            orientation_tolerance: sim.robot().body.orientation_tolerance,
        })
    }

    /// Keep the shoulder rolled out by at least `outward` rad in the IK (default
    /// [`SHOULDER_ROLL_CLEARANCE`]): holds the elbow out while the wrist goes around an object
    /// beside the torso.
    pub fn set_roll_floor(&mut self, outward: f64) -> Result<(), PlanError> {
        self.limit = roll_limit(&self.cfg, self.side, outward).map_err(ik_err)?;
        Ok(())
    }

    fn frame(&self, f: ArmFrame) -> Frame {
        self.frames[f as usize]
    }

    /// The arm's current reference joint positions.
    pub fn reference(&self, upper: &UpperBodyController) -> [f64; 7] {
        std::array::from_fn(|i| upper.target[self.map[i]])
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
        let m = sim.site_xpos(self.sites[f as usize]);
        Ok((0..3)
            .map(|k| (r.pos[k] - m[k]).powi(2))
            .sum::<f64>()
            .sqrt())
    }

    /// True while a planned move is under way.
    pub fn moving(&self, t: f64) -> bool {
        matches!(&self.motion, Motion::Move { t0, duration, .. } if t < t0 + duration)
    }

    pub fn pressing(&self) -> bool {
        matches!(self.motion, Motion::Press { .. })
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
            .ik
            .converge(
                &mut self.cfg,
                &mut [&mut reach, &mut self.posture, &mut self.damping],
                &[&self.limit],
                &opts,
            )
            .map_err(ik_err)?;
        let ori = if orientation_cost > 0.0 {
            rep.orientation_error
        } else {
            0.0
        };
        Ok((rep.position_error, ori))
    }

    /// Plans a straight-line move of a frame to a keypoint, starting at time `t`. Fails (and
    /// leaves the arm where it is) if the keypoint is out of reach within `tolerance` (m).
    pub fn move_to(
        &mut self,
        sim: &Sim,
        upper: &UpperBodyController,
        kp: &Keypoint,
        tolerance: f64,
        t: f64,
    ) -> Result<(), PlanError> {
        let start = self.reference_pose(sim, upper, kp.frame)?;
        let q0 = self.reference(upper);
        self.posture.set_target(&q0).map_err(ik_err)?;
        let d = (0..3)
            .map(|k| (kp.pose.pos[k] - start.pos[k]).powi(2))
            .sum::<f64>()
            .sqrt();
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
        self.motion = Motion::Move {
            spline: JointSpline::new(points, 1.0 / n as f64, true),
            t0: t,
            duration: kp.duration.max(0.05),
        };
        Ok(())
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
        self.posture.set_target(&q0).map_err(ik_err)?;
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
        let sensors = SensorSum::new(sim, &f.sensors(sim.robot(), self.side))
            .map_err(|e| PlanError::Ik(e.to_string()))?;
        let dqdx = self.linearize(sim, upper, f, normal)?;
        self.motion = Motion::Press {
            q0: self.reference(upper),
            dqdx,
            adm: Admittance::new(params),
            sensors,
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
        const H: f64 = 0.01;
        let start = self.reference_pose(sim, upper, f)?;
        let q0 = self.reference(upper);
        self.posture.set_target(&q0).map_err(ik_err)?;
        let target = Pose {
            pos: std::array::from_fn(|k| start.pos[k] + H * normal[k]),
            rot: start.rot,
        };
        let (e, _) = self.solve(f, target, 0.3, 200)?;
        if e > 2e-3 {
            return Err(PlanError::Unreachable {
                position: e,
                orientation: 0.0,
            });
        }
        let q1 = self.cfg.joint_positions_vec();
        Ok(std::array::from_fn(|i| (q1[i] - q0[i]) / H))
    }

    /// Leaves whatever the arm does and holds the current reference.
    pub fn hold(&mut self, upper: &mut UpperBodyController) {
        self.motion = Motion::Hold;
        for &c in &self.map {
            upper.target_vel[c] = 0.0;
            upper.target_acc[c] = 0.0;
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

    /// Writes this tick's references into the upper-body controller. Allocation-free.
    pub fn apply(&mut self, sim: &Sim, upper: &mut UpperBodyController) {
        let t = sim.time();
        match &mut self.motion {
            Motion::Hold => return,
            Motion::Move {
                spline,
                t0,
                duration,
            } => {
                let s = min_jerk(t - *t0, *duration);
                spline.eval(s.s, &mut self.q, &mut self.qd, &mut self.qdd);
                for i in 0..7 {
                    let (v, a) = (self.qd[i], self.qdd[i]);
                    self.qd[i] = v * s.ds;
                    self.qdd[i] = a * s.ds * s.ds + v * s.dds;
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
            upper.target[c] = self.q[i];
            upper.target_vel[c] = self.qd[i];
            upper.target_acc[c] = self.qdd[i];
        }
    }
}

/// The IK's joint limits of an arm with its shoulder roll kept `outward` rad or more away
/// from the torso. No collision model in the IK: this keeps the upper arm from rolling into
/// the torso.
fn roll_limit(
    cfg: &Configuration,
    side: usize,
    outward: f64,
) -> Result<ConfigurationLimit, wbhold_kin::IkError> {
    let roll = arm_joints(side)[1];
    let (lo, hi) = if side == 0 {
        (outward, f64::INFINITY)
    } else {
        (f64::NEG_INFINITY, -outward)
    };
    ConfigurationLimit::new(cfg).with_range(roll, lo, hi)
}

/// The waist's references: minimum-jerk moves between torso poses (yaw, roll, pitch).
pub struct WaistDriver {
    map: [usize; 3],
    segment: Option<(MinJerk, f64)>,
    q: [f64; 3],
    qd: [f64; 3],
    qdd: [f64; 3],
}

impl WaistDriver {
    pub fn new(upper: &UpperBodyController) -> Result<WaistDriver, RunError> {
        let mut map = [0; 3];
        for (m, n) in map.iter_mut().zip(WAIST_JOINTS) {
            *m = upper
                .group
                .index_of(n)
                .ok_or_else(|| RunError::Io(format!("{n} is not an upper-body joint")))?;
        }
        Ok(WaistDriver {
            map,
            segment: None,
            q: [0.0; 3],
            qd: [0.0; 3],
            qdd: [0.0; 3],
        })
    }

    /// Waist (yaw, roll, pitch) reference now.
    pub fn reference(&self, upper: &UpperBodyController) -> [f64; 3] {
        std::array::from_fn(|i| upper.target[self.map[i]])
    }

    /// Moves to (yaw, roll, pitch) in radians over `duration` from time `t`.
    pub fn move_to(&mut self, upper: &UpperBodyController, q: [f64; 3], duration: f64, t: f64) {
        let from = self.reference(upper);
        self.segment = Some((MinJerk::new(&from, &q, duration.max(0.05)), t));
    }

    pub fn moving(&self, t: f64) -> bool {
        self.segment
            .as_ref()
            .is_some_and(|(m, t0)| t < t0 + m.duration)
    }

    pub fn apply(&mut self, sim: &Sim, upper: &mut UpperBodyController) {
        let Some((m, t0)) = &self.segment else {
            return;
        };
        let t = sim.time() - t0;
        m.eval(t, &mut self.q, &mut self.qd, &mut self.qdd);
        if t >= m.duration {
            self.segment = None;
        }
        for (i, &c) in self.map.iter().enumerate() {
            upper.target[c] = self.q[i];
            upper.target_vel[c] = self.qd[i];
            upper.target_acc[c] = self.qdd[i];
        }
    }
}

/// Rotation interpolation between two row-major matrices (s in [0, 1]), through quaternions.
pub fn slerp_rot(a: &[f64; 9], b: &[f64; 9], s: f64) -> [f64; 9] {
    let qa = wbhold_kin::quat_from_mat(a);
    let mut qb = wbhold_kin::quat_from_mat(b);
    let mut dot: f64 = (0..4).map(|k| qa[k] * qb[k]).sum();
    if dot < 0.0 {
        qb = qb.map(|v| -v);
        dot = -dot;
    }
    let q = if dot > 0.9995 {
        std::array::from_fn(|k| qa[k] + s * (qb[k] - qa[k]))
    } else {
        let th = dot.clamp(-1.0, 1.0).acos();
        let (wa, wb) = (((1.0 - s) * th).sin() / th.sin(), (s * th).sin() / th.sin());
        std::array::from_fn(|k| wa * qa[k] + wb * qb[k])
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    wbhold_kin::mat_from_quat(q.map(|v| v / n))
}

/// Row-major rotation about +z by `yaw` radians.
pub fn rot_z(yaw: f64) -> [f64; 9] {
    let (s, c) = yaw.sin_cos();
    [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]
}

/// Row-major product a·b.
pub fn mat_mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    std::array::from_fn(|i| {
        let (r, c) = (i / 3, i % 3);
        (0..3).map(|k| a[3 * r + k] * b[3 * k + c]).sum()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slerp_ends_and_middle() {
        let a = rot_z(0.0);
        let b = rot_z(1.0);
        let m = slerp_rot(&a, &b, 0.5);
        let e = rot_z(0.5);
        for k in 0..9 {
            assert!((m[k] - e[k]).abs() < 1e-9);
            assert!((slerp_rot(&a, &b, 1.0)[k] - b[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn arm_joint_lists() {
        assert_eq!(arm_joints(0)[0], "left_shoulder_pitch_joint");
        assert_eq!(arm_joints(1)[6], "right_wrist_yaw_joint");
    }
}
