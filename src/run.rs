//! Running a task: the simulation thread's loop, the MCAP log, the summary.
use crate::manip::{ArmDriver, ArmFrame, SensorSum, WaistDriver};
use crate::sequencer::{SeqState, Sequencer};
use crate::summary::StepResult;
use crate::summary::{ObjectPose, Summary};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use wbhold_control::Variant;
use wbhold_control::{ControlError, StandConfig, WholeBody, place_robot};
use wbhold_log::{
    ContactForce, Event, GeomShape, GeomVisual, Level, LogError, LogSetup, LogStats, McapLogger,
    PoseW, Tap,
};
use wbhold_policy::{Manifest, OnnxPolicy, Policy, PolicyDir, PolicyError, PolicyLegs};
use wbhold_sim::scene::SceneOptions;
use wbhold_sim::{Assets, GeomKind, Sim, SimError};
use wbhold_task::{PolicyName, TargetFrame, TaskFile, UpperController, Walk};

/// Pelvis height under which the robot counts as fallen (m).
pub const FALL_HEIGHT: f64 = 0.5;
/// Pelvis tilt over which the robot counts as fallen (degrees).
pub const FALL_TILT_DEG: f64 = 45.0;

/// Errors of a run (the CLI wraps them with anyhow).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("MCAP log: {0}")]
    Log(#[from] LogError),
    #[error(transparent)]
    Policy(#[from] PolicyError),
    #[error("{0}")]
    Io(String),
    #[error("{0}")]
    Unsupported(String),
}

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub task_path: PathBuf,
    /// MCAP output; `None` picks `runs/<task>-<time>.mcap`.
    pub mcap: Option<PathBuf>,
    /// Seed override (the task's `[sim] seed` otherwise).
    pub seed: Option<u64>,
    /// Run length override (s). Steps that do not fit are cut; if the steps end earlier the
    /// robot keeps standing until then.
    pub duration: Option<f64>,
    /// Show a progress bar (only on a terminal).
    pub progress: bool,
    /// Set asynchronously (Ctrl-C, SIGTERM) to stop the run cleanly.
    pub stop: Arc<AtomicBool>,
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    Completed,
    /// A step failed; its result says why.
    StepFailed,
    Fell,
    Interrupted,
    Unstable(String),
}

impl StopReason {
    pub fn label(&self) -> String {
        match self {
            StopReason::Completed => "completed".into(),
            StopReason::StepFailed => "step failed".into(),
            StopReason::Fell => "fell".into(),
            StopReason::Interrupted => "interrupted".into(),
            StopReason::Unstable(why) => format!("unstable: {why}"),
        }
    }
}

/// Stiffness of a helper's hand holding a `handover` object (N/m; critically damped for the
/// object's mass): soft enough for the robot to push the object into place.
pub const HELPER_STIFFNESS: f64 = 40.0;
/// Its rotational stiffness (N·m/rad) and damping (N·m·s/rad).
pub const HELPER_ROT_STIFFNESS: f64 = 0.1;
pub const HELPER_ROT_DAMPING: f64 = 0.01;

fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// An object a helper's hand holds (`handover`), and the world pose it holds it at.
#[derive(Debug, Clone, Copy)]
struct Presented {
    /// Index in `World::objects`.
    index: usize,
    pos: [f64; 3],
    /// Orientation `[w, x, y, z]`.
    quat: [f64; 4],
}

/// The robot and its controllers, set up for a task.
pub struct World {
    pub sim: Sim,
    pub control: WholeBody,
    pub pelvis: usize,
    /// Task objects: (name, body id).
    pub objects: Vec<(String, usize)>,
    /// Locomotion policies loaded so far (each once per run).
    policies: Vec<(PolicyName, PolicyLegs)>,
    /// The policy driving the legs; `None`: the standing controller does.
    walking: Option<PolicyName>,
    /// Reference generators of the arms (left, right) and the waist.
    pub arms: [ArmDriver; 2],
    pub waist: WaistDriver,
    /// The task's object specifications, in the order of `objects`.
    pub object_specs: Vec<wbhold_task::ObjectSpec>,
    /// Shoulder (pitch link) body of each arm.
    pub shoulders: [usize; 2],
    /// Wrist force sensor (sensordata address) and its site, per side.
    wrist_force: [(usize, usize); 2],
    /// Touch zones of each arm frame (sensordata address, site), per side, in
    /// [`ArmFrame`] order (pinch: the mean of the two pads is not here; see the grippers).
    zones: [[(SensorSum, usize); 3]; 2],
    /// Torso touch zones (sensordata address, site), per side.
    pub torso_zones: [(usize, usize); 2],
    /// Base-height command for the policies (m); `None`: the policy's default.
    height: Option<f64>,
    /// The velocity command sent last (vx, vy, yaw rate).
    velocity: [f64; 3],
    /// Free-joint addresses (qpos, dof) of the task objects, in the order of `objects`.
    object_joints: Vec<(usize, usize)>,
    /// Objects a helper holds (`handover`), until the robot holds them.
    presented: Vec<Presented>,
}

impl World {
    /// Composes the scene, places the robot in its standing pose and starts the controllers.
    pub fn new(assets: &Assets, task: &TaskFile) -> Result<World, RunError> {
        World::with_options(assets, task, SceneOptions::default())
    }

    /// [`World::new`] with composition options (e.g. a welded pelvis for controller tests).
    /// A welded pelvis is welded where the robot stands after placement.
    pub fn with_options(
        assets: &Assets,
        task: &TaskFile,
        opts: SceneOptions,
    ) -> Result<World, RunError> {
        if opts.weld_pelvis.is_some() {
            let free = World::new(assets, task)?;
            let at = free.sim.xpos(free.pelvis);
            let mut w = World::build(
                assets,
                task,
                SceneOptions {
                    weld_pelvis: Some(at),
                    ..opts
                },
            )?;
            let base = w.sim.free_joint_qpos("floating_base_joint")?;
            w.sim.qpos_mut()[base..base + 7]
                .copy_from_slice(&[at[0], at[1], at[2], 1.0, 0.0, 0.0, 0.0]);
            w.sim.forward();
            return Ok(w);
        }
        World::build(assets, task, opts)
    }

    fn build(assets: &Assets, task: &TaskFile, opts: SceneOptions) -> Result<World, RunError> {
        let mut sim = wbhold_sim::build_with(assets, task, opts)?;
        let mut control = WholeBody::new(&sim, StandConfig::default())?;
        let pose = control.legs.pose_by_name();
        place_robot(
            &mut sim,
            &pose,
            [task.robot.base_pos[0], task.robot.base_pos[1]],
            task.robot.base_yaw_deg.to_radians(),
        )?;
        control
            .upper
            .group
            .read_positions(&sim, &mut control.upper.target);
        control.upper.variant = match task.robot.upper_controller {
            UpperController::Full => Variant::Full,
            UpperController::NoVelPid => Variant::NoVelPid,
            UpperController::Pd => Variant::Pd,
        };
        let pelvis = sim.body_id("pelvis")?;
        let objects = task
            .objects
            .iter()
            .map(|o| Ok((o.name.clone(), sim.body_id(&o.name)?)))
            .collect::<Result<Vec<_>, SimError>>()?;
        let object_joints = task
            .objects
            .iter()
            .map(|o| {
                let j = sim.joint(&format!("{}_free", o.name))?;
                Ok((j.qpos, j.dof))
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        let presented = Vec::with_capacity(task.objects.len());
        let arms = [
            ArmDriver::new(&sim, &control.upper, 0)?,
            ArmDriver::new(&sim, &control.upper, 1)?,
        ];
        let waist = WaistDriver::new(&control.upper)?;
        let shoulders = [
            sim.body_id("left_shoulder_pitch_link")?,
            sim.body_id("right_shoulder_pitch_link")?,
        ];
        let wrist_force = [
            (
                sim.sensor("left_wrist_force")?.adr,
                sim.site_id("left_wrist_ft_site")?,
            ),
            (
                sim.sensor("right_wrist_force")?.adr,
                sim.site_id("right_wrist_ft_site")?,
            ),
        ];
        let mut zones = Vec::with_capacity(2);
        for side in 0..2 {
            let mut z = Vec::with_capacity(3);
            for f in [ArmFrame::Pinch, ArmFrame::Wrist, ArmFrame::Forearm] {
                z.push((
                    SensorSum::new(&sim, &f.sensors(sim.robot(), side))?,
                    sim.site_id(&f.site(side))?,
                ));
            }
            zones.push([z[0], z[1], z[2]]);
        }
        let zones = [zones[0], zones[1]];
        let mut torso_zones = [(0, 0); 2];
        for (side, z) in torso_zones.iter_mut().enumerate() {
            let name = format!("touch_torso_{}", wbhold_control::SIDES[side]);
            *z = (
                sim.sensor(&name)?.adr,
                sim.site_id(&format!("{name}_site"))?,
            );
        }
        Ok(World {
            object_joints,
            presented,
            height: None,
            velocity: [0.0; 3],
            torso_zones,
            zones,
            object_specs: task.objects.clone(),
            shoulders,
            wrist_force,
            sim,
            control,
            pelvis,
            objects,
            policies: Vec::new(),
            walking: None,
            arms,
            waist,
        })
    }

    /// Vertical load on a wrist's force sensor (N): what the gripper and its contents weigh on
    /// the arm.
    /// Body id of a task object.
    /// The index of a task object in `objects` (and `object_specs`), by name.
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|(n, _)| n == name)
    }

    pub fn object_body(&self, name: &str) -> Option<usize> {
        self.object_index(name).map(|i| self.objects[i].1)
    }

    pub fn wrist_load(&self, side: usize) -> f64 {
        let (adr, site) = self.wrist_force[side.min(1)];
        let f = &self.sim.sensordata()[adr..adr + 3];
        let r = self.sim.site_xmat(site);
        (r[6] * f[0] + r[7] * f[1] + r[8] * f[2]).abs()
    }

    /// A point given in the pelvis's heading frame (x forward, y left, z up from the pelvis
    /// origin, yaw only) in world coordinates.
    pub fn pelvis_to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let o = self.sim.xpos(self.pelvis);
        let yaw = crate::primitive::body_yaw(self.sim.xquat(self.pelvis));
        let (s, c) = yaw.sin_cos();
        [
            o[0] + c * p[0] - s * p[1],
            o[1] + s * p[0] + c * p[1],
            o[2] + p[2],
        ]
    }

    /// A step's target in world coordinates (see [`TargetFrame`]), resolved at the step's start.
    pub fn target_in_world(&self, frame: TargetFrame, p: [f64; 3]) -> [f64; 3] {
        match frame {
            TargetFrame::World => p,
            TargetFrame::Pelvis => self.pelvis_to_world(p),
            TargetFrame::Heading => {
                let w = self.pelvis_to_world([p[0], p[1], 0.0]);
                [w[0], w[1], p[2]]
            }
        }
    }

    /// A world point in the pelvis's heading frame (the inverse of [`World::pelvis_to_world`]).
    pub fn world_to_pelvis(&self, p: [f64; 3]) -> [f64; 3] {
        let o = self.sim.xpos(self.pelvis);
        let yaw = crate::primitive::body_yaw(self.sim.xquat(self.pelvis));
        let (s, c) = yaw.sin_cos();
        let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]
    }

    /// Touch force on an arm frame's zone (N).
    pub fn zone_force(&self, side: usize, frame: ArmFrame) -> f64 {
        self.zones[side.min(1)][frame as usize].0.read(&self.sim)
    }

    /// The site of an arm frame.
    pub fn zone_site(&self, side: usize, frame: ArmFrame) -> usize {
        self.zones[side.min(1)][frame as usize].1
    }

    /// The policy walking now, if any.
    pub fn walking(&self) -> Option<PolicyName> {
        self.walking
    }

    /// The walking velocity command (vx, vy, yaw rate); zero while the standing controller
    /// has the legs.
    pub fn walk_command(&self) -> [f64; 3] {
        match self.walking {
            Some(_) => self.velocity,
            None => [0.0; 3],
        }
    }

    fn policy_legs(&mut self, name: PolicyName) -> Result<&mut PolicyLegs, RunError> {
        if let Some(i) = self.policies.iter().position(|(n, _)| *n == name) {
            return Ok(&mut self.policies[i].1);
        }
        let manifest = match name {
            PolicyName::Homie => Manifest::homie(),
            PolicyName::Amo => Manifest::amo(),
        }
        .map_err(PolicyError::from)?;
        let policy = OnnxPolicy::load(&manifest, &PolicyDir::locate())?;
        let legs = PolicyLegs::new(&self.sim, policy)?;
        self.policies.push((name, legs));
        let last = self.policies.len() - 1;
        Ok(&mut self.policies[last].1)
    }

    /// Sets the walking policy's velocity command (heading frame), switching to the policy
    /// (with a fresh history) if the standing controller had the legs.
    pub fn set_walk_command(
        &mut self,
        name: PolicyName,
        vx: f64,
        vy: f64,
        yaw_rate: f64,
    ) -> Result<(), RunError> {
        let switching = self.walking != Some(name);
        let height = self.height;
        self.velocity = [vx, vy, yaw_rate];
        let legs = self.policy_legs(name)?;
        let mut cmd = legs.policy().manifest().default_command();
        cmd.vx = vx;
        cmd.vy = vy;
        cmd.yaw_rate = yaw_rate;
        if let Some(h) = height {
            cmd.height = h;
        }
        legs.set_command(cmd)?;
        if switching {
            legs.reset();
        }
        self.walking = Some(name);
        Ok(())
    }

    /// A helper's hand takes the object to a world pose (position, quaternion `[w, x, y, z]`)
    /// and holds it there as a person would, until [`World::let_go`]: the object is put there at
    /// rest now, then a spring–damper wrench on it (its weight carried) keeps it there every
    /// tick. The spring is soft ([`HELPER_STIFFNESS`]), so the robot can push the object a few
    /// centimetres, e.g. against its torso. (A helper that followed the robot's sway instead
    /// moved the object away from the arm's world-frame keypoints.)
    pub fn present(&mut self, object: &str, pos: [f64; 3], quat: [f64; 4]) -> Result<(), String> {
        let index = self
            .object_index(object)
            .ok_or_else(|| format!("unknown object `{object}`"))?;
        self.presented.retain(|h| h.index != index);
        self.presented.push(Presented { index, pos, quat });
        let (qa, da) = self.object_joints[index];
        self.sim.qpos_mut()[qa..qa + 3].copy_from_slice(&pos);
        self.sim.qpos_mut()[qa + 3..qa + 7].copy_from_slice(&quat);
        self.sim.qvel_mut()[da..da + 6].fill(0.0);
        self.sim.forward();
        Ok(())
    }

    /// The helper lets go of the object (if it held it): physics alone takes it from here.
    pub fn let_go(&mut self, object: &str) {
        if let Some(index) = self.object_index(object) {
            if self.presented.iter().any(|h| h.index == index) {
                self.sim
                    .set_external_wrench(self.objects[index].1, [0.0; 3], [0.0; 3]);
            }
            self.presented.retain(|h| h.index != index);
        }
    }

    /// Whether a helper holds the object.
    pub fn is_presented(&self, object: &str) -> bool {
        self.object_index(object)
            .is_some_and(|i| self.presented.iter().any(|h| h.index == i))
    }

    /// The helper's wrench on each presented object: a spring–damper to its pose plus its weight.
    fn helper_wrenches(&mut self) {
        for k in 0..self.presented.len() {
            let Presented {
                index,
                pos: target,
                quat: tq,
            } = self.presented[k];
            let body = self.objects[index].1;
            let (_, da) = self.object_joints[index];
            let m = self.object_specs[index].mass;
            let x = self.sim.xpos(body);
            let q = self.sim.xquat(body);
            let v = &self.sim.qvel()[da..da + 6];
            let k = HELPER_STIFFNESS;
            let c = 2.0 * (k * m).sqrt();
            let g = self.sim.gravity();
            let mut f = [0.0; 3];
            for a in 0..3 {
                // The spring–damper, and the object's weight carried.
                f[a] = k * (target[a] - x[a]) - c * v[a] - m * g[a];
            }
            // Orientation: the rotation vector of target · q⁻¹ (world frame), and the angular
            // velocity (the free joint's is in the body frame).
            let e = quat_mul(tq, [q[0], -q[1], -q[2], -q[3]]);
            let s = if e[0] < 0.0 { -2.0 } else { 2.0 };
            let r = wbhold_kin::mat_from_quat(q);
            let mut t = [0.0; 3];
            for a in 0..3 {
                let w = r[3 * a] * v[3] + r[3 * a + 1] * v[4] + r[3 * a + 2] * v[5];
                t[a] = HELPER_ROT_STIFFNESS * s * e[a + 1] - HELPER_ROT_DAMPING * w;
            }
            self.sim.set_external_wrench(body, f, t);
        }
    }

    /// One 1 kHz tick: controllers on the current state, then physics. `cmd` has length nu.
    pub fn tick(&mut self, cmd: &mut [f64]) -> Result<(), RunError> {
        self.sim.step1();
        if !self.presented.is_empty() {
            self.helper_wrenches();
        }
        for arm in &mut self.arms {
            arm.apply(&self.sim, &mut self.control.upper);
        }
        self.waist.apply(&self.sim, &mut self.control.upper);
        let walker = match self.walking {
            Some(name) => self
                .policies
                .iter_mut()
                .find(|(n, _)| *n == name)
                .map(|(_, l)| l),
            None => None,
        };
        match walker {
            Some(legs) => {
                self.control.upper.compute(&self.sim, cmd);
                // After the upper body: a policy that owns waist joints (AMO) overrides them.
                legs.compute(&self.sim, cmd)?;
                self.control.grippers.compute(&self.sim, cmd);
            }
            None => self.control.compute(&self.sim, cmd),
        }
        self.sim.ctrl_mut().copy_from_slice(cmd);
        self.sim.step2()?;
        Ok(())
    }

    /// Sets the policies' base-height command (m; `None`: their default) and applies it now
    /// if a policy is walking.
    pub fn set_height(&mut self, height: Option<f64>) -> Result<(), RunError> {
        self.height = height;
        if let Some(name) = self.walking {
            let [vx, vy, w] = self.velocity;
            self.set_walk_command(name, vx, vy, w)?;
        }
        Ok(())
    }

    /// Keep still and keep the grasps: a walking policy gets a zero command (it balances in
    /// place), otherwise the standing controller keeps the legs.
    pub fn hold_still(&mut self) -> Result<(), RunError> {
        match self.walking {
            Some(name) => self.set_walk_command(name, 0.0, 0.0, 0.0),
            None => Ok(()),
        }
    }

    /// The standing controller takes the legs (bumpless: its balance filter restarts from the
    /// current state).
    pub fn stand(&mut self) {
        if self.walking.take().is_some() {
            self.control.legs.reset();
        }
    }

    /// Start (or change) walking with a velocity command.
    /// HOMIE is not trained to walk squatting, so a walk restores the default base height.
    pub fn walk(&mut self, walk: &Walk) -> Result<(), RunError> {
        self.height = None;
        self.set_walk_command(walk.policy, walk.vx, walk.vy, walk.yaw_rate)
    }

    /// Pelvis height (m) and tilt from upright (degrees).
    pub fn pelvis_height_tilt(&self) -> (f64, f64) {
        let p = self.sim.xpos(self.pelvis);
        let q = self.sim.xquat(self.pelvis);
        // z component of the body's z axis.
        let zz = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
        (p[2], zz.clamp(-1.0, 1.0).acos().to_degrees())
    }

    pub fn fallen(&self) -> bool {
        let (h, tilt) = self.pelvis_height_tilt();
        h < FALL_HEIGHT || tilt > FALL_TILT_DEG
    }
}

/// What the logger needs to know about the model.
fn log_setup(world: &World, task: &TaskFile, seed: u64) -> LogSetup {
    let sim = &world.sim;
    let geoms = sim
        .geometry()
        .into_iter()
        .map(|g| GeomVisual {
            body: g.body,
            pos: g.pos,
            quat: g.quat,
            rgba: g.rgba,
            name: g.name,
            shape: match g.kind {
                GeomKind::Plane { half_size } => GeomShape::Plane { half_size },
                GeomKind::Sphere { radius } => GeomShape::Sphere { radius },
                GeomKind::Capsule {
                    radius,
                    half_length,
                } => GeomShape::Capsule {
                    radius,
                    half_length,
                },
                GeomKind::Cylinder {
                    radius,
                    half_length,
                } => GeomShape::Cylinder {
                    radius,
                    half_length,
                },
                GeomKind::Ellipsoid { radii } => GeomShape::Ellipsoid { radii },
                GeomKind::Box { half_size } => GeomShape::Box { half_size },
                GeomKind::Mesh { vertices, faces } => GeomShape::Mesh { vertices, faces },
            },
        })
        .collect();
    let mut bodies = sim.body_names();
    if let Some(w) = bodies.first_mut() {
        *w = "world".into();
    }
    LogSetup {
        task: task.task.name.clone(),
        bodies,
        joints: sim.scalar_joint_names(),
        touch_sensors: touch_sensor_names(sim),
        tracked_joints: world
            .control
            .upper
            .group
            .joints
            .iter()
            .map(|j| j.name.clone())
            .collect(),
        geoms,
        metadata: vec![
            ("seed".into(), seed.to_string()),
            ("mujoco".into(), wbhold_sim::MUJOCO_VERSION.into()),
            ("wbhold".into(), env!("CARGO_PKG_VERSION").into()),
        ],
        epoch_ns: wbhold_log::DEFAULT_EPOCH_NS,
    }
}

fn touch_sensor_names(sim: &Sim) -> Vec<String> {
    sim.sensor_names()
        .into_iter()
        .filter(|n| n.starts_with("touch_"))
        .collect()
}

/// Index maps from the model to the logged arrays, resolved once.
struct LogIndex {
    joint_qpos: Vec<usize>,
    joint_dof: Vec<usize>,
    touch_adr: Vec<usize>,
    /// qpos address of each tracked (upper-body controller) joint, in controller order.
    tracked_qpos: Vec<usize>,
    /// First dof of the floating base.
    base_dof: usize,
}

impl LogIndex {
    fn new(sim: &Sim, setup: &LogSetup) -> Result<LogIndex, SimError> {
        let mut joint_qpos = Vec::new();
        let mut joint_dof = Vec::new();
        for name in &setup.joints {
            let j = sim.joint(name)?;
            joint_qpos.push(j.qpos);
            joint_dof.push(j.dof);
        }
        let touch_adr = setup
            .touch_sensors
            .iter()
            .map(|n| sim.sensor(n).map(|s| s.adr))
            .collect::<Result<_, _>>()?;
        let tracked_qpos = setup
            .tracked_joints
            .iter()
            .map(|n| sim.joint(n).map(|j| j.qpos))
            .collect::<Result<_, _>>()?;
        Ok(LogIndex {
            joint_qpos,
            joint_dof,
            touch_adr,
            tracked_qpos,
            base_dof: sim.joint("floating_base_joint")?.dof,
        })
    }

    fn fill(&self, world: &mut World, snap: &mut wbhold_log::Snapshot) {
        let sim = &world.sim;
        snap.time = sim.time();
        snap.body_pos.copy_from_slice(sim.body_xpos_all());
        snap.body_quat.copy_from_slice(sim.body_xquat_all());
        let (q, v, f) = (sim.qpos(), sim.qvel(), sim.qfrc_actuator());
        for (i, (&a, &d)) in self.joint_qpos.iter().zip(&self.joint_dof).enumerate() {
            snap.joint_pos[i] = q[a];
            snap.joint_vel[i] = v[d];
            snap.joint_torque[i] = f[d];
        }
        let s = sim.sensordata();
        for (o, &a) in snap.touch.iter_mut().zip(&self.touch_adr) {
            *o = s[a];
        }
        // Base velocity in the heading frame: the free joint's linear velocity is in world
        // coordinates, its angular velocity in the body's.
        let b = self.base_dof;
        let quat = sim.xquat(world.pelvis);
        let r = wbhold_kin::mat_from_quat(quat);
        let w_local = [v[b + 3], v[b + 4], v[b + 5]];
        let yaw_rate = r[6] * w_local[0] + r[7] * w_local[1] + r[8] * w_local[2];
        let yaw = r[3].atan2(r[0]);
        let (sn, cs) = yaw.sin_cos();
        snap.base_velocity = [
            cs * v[b] + sn * v[b + 1],
            -sn * v[b] + cs * v[b + 1],
            yaw_rate,
        ];
        snap.base_command = world.walk_command();
        let upper = &world.control.upper;
        for ((e, &a), t) in snap
            .tracking_error
            .iter_mut()
            .zip(&self.tracked_qpos)
            .zip(&upper.target)
        {
            *e = t - q[a];
        }
        for (side, wf) in snap.wrist_force.iter_mut().enumerate() {
            let arm = &world.arms[side];
            *wf = match arm.press_target() {
                Some(target) => [arm.press_force_filtered, target],
                None => [
                    world.zone_force(side, crate::manip::ArmFrame::Wrist),
                    f64::NAN,
                ],
            };
        }
        snap.contacts.clear();
        sim.for_each_contact_force(|pos, force| {
            if snap.contacts.len() < wbhold_log::MAX_CONTACTS {
                snap.contacts.push(ContactForce { pos, force });
            }
        });
        let World {
            sim, control, arms, ..
        } = world;
        for (side, arm) in arms.iter_mut().enumerate() {
            snap.ik_targets[side] = arm
                .reference_pose(sim, &control.upper, crate::manip::ArmFrame::Pinch)
                .ok()
                .map(|p| PoseW {
                    pos: p.pos,
                    quat: wbhold_kin::quat_from_mat(&p.rot),
                });
        }
    }
}

/// The default MCAP path: `runs/<task>-<UTC time>.mcap`.
pub fn default_mcap_path(task: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from("runs").join(format!("{task}-{}.mcap", utc_stamp(secs)))
}

/// `YYYYMMDDTHHMMSSZ` for Unix seconds (proleptic Gregorian calendar).
pub fn utc_stamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// The loop of a run, one pass at a time: the world, its MCAP log and its sequencer. Used by
/// [`run_task`] (as fast as possible) and by `wbhold serve` (paced, steered from outside).
pub struct Runner {
    pub world: World,
    pub logger: McapLogger,
    pub seq: Sequencer,
    index: LogIndex,
    cmd: Vec<f64>,
    log_every: u64,
    /// Ticks since the world was built.
    pub tick: u64,
    one_second: u64,
    pub pelvis0: [f64; 3],
    pelvis_at_1s: Option<[f64; 3]>,
    /// Largest horizontal pelvis displacement from its position at t = 1 s (m).
    pub max_drift: f64,
    pub fell: bool,
}

/// What a finished [`Runner`] leaves behind.
pub struct RunEnd {
    pub world: World,
    pub results: Vec<StepResult>,
    pub stats: LogStats,
    pub pelvis0: [f64; 3],
    pub max_drift: f64,
    pub fell: bool,
}

impl Runner {
    /// Builds the world of `task`, opens the MCAP log (with `tap`, if any, seeing every
    /// message) and readies the task's steps.
    pub fn new(
        task: &TaskFile,
        seed: u64,
        mcap_path: &Path,
        tap: Option<Box<dyn Tap>>,
    ) -> Result<Runner, RunError> {
        let assets = Assets::locate()?;
        let world = World::new(&assets, task)?;
        let setup = log_setup(&world, task, seed);
        let index = LogIndex::new(&world.sim, &setup)?;
        let logger = McapLogger::create_with_tap(mcap_path, setup, tap)?;
        let dt = world.sim.timestep();
        Ok(Runner {
            cmd: vec![0.0; world.sim.nu()],
            pelvis0: world.sim.xpos(world.pelvis),
            world,
            logger,
            seq: Sequencer::new(&task.steps),
            index,
            log_every: ((1.0 / task.sim.log_rate_hz) / dt).round().max(1.0) as u64,
            tick: 0,
            one_second: (1.0 / dt).round() as u64,
            pelvis_at_1s: None,
            max_drift: 0.0,
            fell: false,
        })
    }

    /// Replaces the world with a fresh one of `task` (the same scene as the log's) and its
    /// steps; the log goes on, its times continuing from where they were.
    pub fn reset(&mut self, task: &TaskFile) -> Result<(), RunError> {
        let assets = Assets::locate()?;
        let world = World::new(&assets, task)?;
        let setup = log_setup(&world, task, 0);
        self.index = LogIndex::new(&world.sim, &setup)?;
        self.cmd = vec![0.0; world.sim.nu()];
        self.pelvis0 = world.sim.xpos(world.pelvis);
        self.world = world;
        self.seq = Sequencer::new(&task.steps);
        self.tick = 0;
        self.pelvis_at_1s = None;
        self.max_drift = 0.0;
        self.fell = false;
        Ok(())
    }

    /// One pass of the loop: the sequencer, the stop request, one tick, logging, the fall
    /// check. `Some(reason)` ends the loop (the running step has been ended for it).
    /// `keep_standing`: once every step is done, keep ticking instead of completing.
    pub fn step(
        &mut self,
        keep_standing: bool,
        stop: bool,
    ) -> Result<Option<StopReason>, RunError> {
        match self.seq.update(&mut self.world, &mut self.logger)? {
            SeqState::Running => {}
            SeqState::Failed => return Ok(Some(StopReason::StepFailed)),
            SeqState::Finished if keep_standing => {}
            SeqState::Finished => return Ok(Some(StopReason::Completed)),
        }
        if stop {
            self.seq
                .abort(&self.world, &mut self.logger, "interrupted")?;
            return Ok(Some(StopReason::Interrupted));
        }
        if let Err(e) = self.world.tick(&mut self.cmd) {
            let reason = match e {
                RunError::Sim(SimError::Unstable { reason, .. }) => StopReason::Unstable(reason),
                other => return Err(other),
            };
            self.seq
                .abort(&self.world, &mut self.logger, &reason.label())?;
            return Ok(Some(reason));
        }
        self.tick += 1;
        if self.tick.is_multiple_of(self.log_every) {
            let mut snap = self.logger.snapshot_buffer();
            self.index.fill(&mut self.world, &mut snap);
            self.logger.log(snap)?;
        }
        let p = self.world.sim.xpos(self.world.pelvis);
        if self.tick == self.one_second {
            self.pelvis_at_1s = Some(p);
        }
        if let Some(p1) = self.pelvis_at_1s {
            self.max_drift = self.max_drift.max((p[0] - p1[0]).hypot(p[1] - p1[1]));
        }
        if self.world.fallen() {
            self.fell = true;
            self.seq
                .abort(&self.world, &mut self.logger, "the robot fell")?;
            return Ok(Some(StopReason::Fell));
        }
        Ok(None)
    }

    /// Closes the log after the loop: an `error` event for a loop error (returned once the
    /// file is closed), a `failure` event for any end but [`StopReason::Completed`].
    pub fn finish(
        self,
        reason: &StopReason,
        loop_result: Result<(), RunError>,
    ) -> Result<RunEnd, RunError> {
        let Runner {
            world,
            mut logger,
            seq,
            pelvis0,
            max_drift,
            fell,
            ..
        } = self;
        let time = world.sim.time();
        if let Err(e) = loop_result {
            // Still close the log properly before reporting.
            let _ = logger.event(Event {
                time,
                level: Level::Error,
                name: "error".into(),
                message: e.to_string(),
            });
            let _ = logger.finish();
            return Err(e);
        }
        if *reason != StopReason::Completed {
            logger.event(Event {
                time,
                level: Level::Error,
                name: "failure".into(),
                message: format!("run stopped: {}", reason.label()),
            })?;
        }
        let stats = logger.finish()?;
        Ok(RunEnd {
            world,
            results: seq.results,
            stats,
            pelvis0,
            max_drift,
            fell,
        })
    }
}

/// Runs a parsed task. The MCAP log is finalised on every path out of the loop.
pub fn run_task(task: &TaskFile, opts: &RunOptions) -> Result<Summary, RunError> {
    let wall = Instant::now();
    let seed = opts.seed.unwrap_or(task.sim.seed);
    let mcap_path = opts
        .mcap
        .clone()
        .unwrap_or_else(|| default_mcap_path(&task.task.name));
    let mut runner = Runner::new(task, seed, &mcap_path, None)?;

    let dt = runner.world.sim.timestep();
    let expected = opts.duration.unwrap_or_else(|| task.expected_duration());
    let cap_ticks = opts.duration.map(|d| (d / dt).round() as u64);
    let progress = make_progress(opts.progress, expected);
    let mut reason = StopReason::Completed;

    let loop_result: Result<(), RunError> = (|| {
        loop {
            if cap_ticks.is_some_and(|c| runner.tick >= c) {
                runner.seq.cut(&runner.world, &mut runner.logger)?;
                break;
            }
            // With --duration longer than the steps, keep standing until it is reached.
            if let Some(r) = runner.step(cap_ticks.is_some(), opts.stop.load(Ordering::Relaxed))? {
                reason = r;
                break;
            }
            if let Some(pb) = &progress
                && runner.tick.is_multiple_of(100)
            {
                pb.set_position(runner.tick);
            }
        }
        Ok(())
    })();

    // The success criteria on the final state, logged before the log closes.
    let mut criteria = Vec::new();
    if loop_result.is_ok() {
        criteria = crate::criteria::evaluate(&runner.world, task, &runner.seq.holds);
        let time = runner.world.sim.time();
        for c in &criteria {
            runner.logger.event(Event {
                time,
                level: if c.ok { Level::Info } else { Level::Error },
                name: "criterion".into(),
                message: format!(
                    "success criterion {} `{}` {}: {}",
                    c.kind,
                    c.object,
                    if c.ok { "met" } else { "NOT met" },
                    c.detail
                ),
            })?;
        }
    }
    let criteria_ok = criteria.iter().all(|c| c.ok);
    let held = runner.seq.holds.list().to_vec();
    let end = runner.finish(&reason, loop_result)?;
    if let Some(pb) = progress {
        pb.finish_and_clear();
    }
    let world = &end.world;
    let time = world.sim.time();
    let ok = reason == StopReason::Completed;
    let objects = world
        .objects
        .iter()
        .map(|(name, b)| ObjectPose {
            name: name.clone(),
            pos: world.sim.xpos(*b),
            quat: world.sim.xquat(*b),
        })
        .collect();
    let wall_s = wall.elapsed().as_secs_f64();
    Ok(Summary {
        task: task.task.name.clone(),
        task_file: opts.task_path.display().to_string(),
        seed,
        sim_time_s: time,
        wall_time_s: wall_s,
        real_time_factor: if wall_s > 0.0 { time / wall_s } else { 0.0 },
        fell: end.fell,
        success: ok && !end.fell && criteria_ok,
        stop_reason: reason.label(),
        steps: end.results,
        criteria,
        held,
        objects,
        pelvis_start: end.pelvis0,
        pelvis_end: world.sim.xpos(world.pelvis),
        max_pelvis_drift_m: end.max_drift,
        mcap: end.stats.path.display().to_string(),
        mcap_messages: end.stats.messages,
    })
}

fn make_progress(enabled: bool, total_s: f64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = indicatif::ProgressBar::new((total_s * 1000.0).round() as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} sim {pos:>6}/{len} ms [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    Some(pb)
}

/// Parses a task file and writes its composed scene as MJCF.
pub fn export_scene(task: &TaskFile, out: &Path) -> Result<(), RunError> {
    let assets = Assets::locate()?;
    let mut spec = wbhold_sim::scene::compose(&assets, task)?;
    wbhold_sim::scene::save_xml(&mut spec, out)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamp_known_dates() {
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(1_735_689_600), "20250101T000000Z");
        assert_eq!(utc_stamp(1_781_340_245), "20260613T084405Z");
    }
}
