//! The robot: one simulation and everything that commands it, ticked at 1 kHz.
use crate::RobotError;
use crate::arm::{ArmDriver, Contact, Follow, Keypoint, PlanError, SHOULDER_ROLL_CLEARANCE};
use crate::frame::ArmFrame;
use crate::helper::Helper;
use crate::index::{ModelIndex, Object};
use crate::locomotion::Locomotion;
use crate::waist::WaistDriver;
use wbhold_control::{
    AdmittanceParams, GripMode, Grippers, StandConfig, UpperBodyController, Variant, WholeBody,
    place_robot,
};
use wbhold_kin::frames::{Heading, tilt_deg, unrotate_yaw, yaw_of_quat};
use wbhold_kin::{IkError, Pose};
use wbhold_sim::scene::SceneOptions;
use wbhold_sim::{Assets, ModelCache, Side, Sim, SimError};
use wbhold_task::{PolicyName, TargetFrame, TaskFile, UpperController, Walk};

/// Pelvis height under which the robot counts as fallen (m).
pub const FALL_HEIGHT: f64 = 0.5;
/// Pelvis tilt over which the robot counts as fallen (degrees).
pub const FALL_TILT_DEG: f64 = 45.0;

/// The robot of a task: its simulation (the only MjData, owned here), the model index, the
/// whole-body controllers, locomotion, the arm and waist drivers, and the helper's hands.
///
/// Who writes what, every tick ([`Robot::tick`]): the arm drivers write the references of their
/// arm's seven joints and the waist driver those of the waist's three, into the upper-body
/// controller; the upper-body controller writes the torques of the waist and arm actuators;
/// the legs' owner — the standing controller, or the walking policy, which for AMO also owns
/// the waist and overrides the upper-body controller there — writes the leg actuators; the
/// hand controller writes the hands' actuators. Nothing else writes a command.
pub struct Robot {
    sim: Sim,
    index: ModelIndex,
    control: WholeBody,
    locomotion: Locomotion,
    arms: [ArmDriver; 2],
    waist: WaistDriver,
    helper: Helper,
    /// The actuator command of the tick (length nu).
    cmd: Vec<f64>,
}

impl Robot {
    /// Composes the task's scene, places the robot in its standing pose and starts the
    /// controllers.
    pub fn new(assets: &Assets, task: &TaskFile) -> Result<Robot, RobotError> {
        Robot::with_options(assets, task, SceneOptions::default())
    }

    /// [`Robot::new`] with its compiled model from `cache` when the scene was built before
    /// (and stored there when not): what a task run does, see [`ModelCache`]. Experiments and
    /// tests, whose scenes rarely repeat, compile.
    pub fn cached(
        assets: &Assets,
        task: &TaskFile,
        cache: &ModelCache,
    ) -> Result<Robot, RobotError> {
        Robot::build(assets, task, SceneOptions::default(), cache)
    }

    /// [`Robot::new`] with composition options (e.g. a welded pelvis for controller tests).
    /// A welded pelvis is welded where the robot stands after placement.
    pub fn with_options(
        assets: &Assets,
        task: &TaskFile,
        opts: SceneOptions,
    ) -> Result<Robot, RobotError> {
        if opts.weld_pelvis.is_some() {
            let free = Robot::new(assets, task)?;
            let at = free.sim.xpos(free.index.pelvis);
            let mut r = Robot::build(
                assets,
                task,
                SceneOptions {
                    weld_pelvis: Some(at),
                    ..opts
                },
                &ModelCache::off(),
            )?;
            let base = r.sim.free_joint_qpos("floating_base_joint")?;
            r.sim.qpos_mut()[base..base + 7]
                .copy_from_slice(&[at[0], at[1], at[2], 1.0, 0.0, 0.0, 0.0]);
            r.sim.forward();
            return Ok(r);
        }
        Robot::build(assets, task, opts, &ModelCache::off())
    }

    fn build(
        assets: &Assets,
        task: &TaskFile,
        opts: SceneOptions,
        cache: &ModelCache,
    ) -> Result<Robot, RobotError> {
        let mut sim = wbhold_sim::build_cached(assets, &task.scene(), opts, cache)?;
        let mut control = WholeBody::new(&sim, StandConfig::default())?;
        let pose = control.legs.pose_by_name();
        place_robot(
            &mut sim,
            &pose,
            [task.robot.base_pos[0], task.robot.base_pos[1]],
            task.robot.base_yaw_deg.to_radians(),
        )?;
        control.upper.target_measured(&sim);
        control.upper.variant = match task.robot.upper_controller {
            UpperController::Full => Variant::Full,
            UpperController::NoVelPid => Variant::NoVelPid,
            UpperController::Pd => Variant::Pd,
        };
        let index = ModelIndex::new(&sim, &task.objects)?;
        let arm = |side| {
            let zones = ArmFrame::ALL.map(|f| index.zone(side, f));
            ArmDriver::new(&sim, &control.upper, side, zones, index.torso_body)
        };
        let arms = [arm(Side::Left)?, arm(Side::Right)?];
        let waist = WaistDriver::new(&control.upper)?;
        Ok(Robot {
            cmd: vec![0.0; sim.nu()],
            helper: Helper::with_capacity(task.objects.len()),
            index,
            sim,
            control,
            locomotion: Locomotion::default(),
            arms,
            waist,
        })
    }

    /// One 1 kHz tick: the controllers on the current state, then physics.
    pub fn tick(&mut self) -> Result<(), RobotError> {
        let Robot {
            sim,
            index,
            control,
            locomotion,
            arms,
            waist,
            helper,
            cmd,
        } = self;
        // Kinematics, CoM and bias forces of the current state.
        sim.step1();
        // The environment: helpers' hands hold the objects they hold.
        helper.apply(sim, &index.objects);
        // References: each driver writes its own joints' references.
        for arm in arms.iter_mut() {
            arm.apply(sim, &mut control.upper);
        }
        waist.apply(sim, &mut control.upper);
        // Torques: each controller writes its own actuators.
        match locomotion.walker() {
            Some(legs) => {
                control.upper.compute(sim, cmd);
                // After the upper body: a policy that owns waist joints (AMO) overrides them.
                legs.compute(sim, cmd)?;
                control.grippers.compute(sim, cmd);
            }
            None => control.compute(sim, cmd),
        }
        sim.ctrl_mut().copy_from_slice(cmd);
        // Physics.
        sim.step2()?;
        Ok(())
    }

    // ---- Read-only views -------------------------------------------------------------------

    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    pub fn index(&self) -> &ModelIndex {
        &self.index
    }

    pub fn upper(&self) -> &UpperBodyController {
        &self.control.upper
    }

    pub fn grippers(&self) -> &Grippers {
        &self.control.grippers
    }

    pub fn arm(&self, side: Side) -> &ArmDriver {
        &self.arms[side.index()]
    }

    /// The pelvis body's id.
    pub fn pelvis(&self) -> usize {
        self.index.pelvis
    }

    /// A task object, by name.
    pub fn object(&self, name: &str) -> Option<&Object> {
        self.index.object(name)
    }

    /// The task objects, in the task's order.
    pub fn objects(&self) -> &[Object] {
        &self.index.objects
    }

    /// The pelvis's horizontal velocity in its heading frame (m/s: forward, left), as a walking
    /// policy's command is given.
    pub fn planar_velocity(&self) -> [f64; 2] {
        let v = &self.sim.qvel()[self.index.base_dof..self.index.base_dof + 2];
        let yaw = yaw_of_quat(self.sim.xquat(self.index.pelvis));
        let [vx, vy, _] = unrotate_yaw(yaw, [v[0], v[1], 0.0]);
        [vx, vy]
    }

    /// The pelvis's heading frame now.
    pub fn heading(&self) -> Heading {
        Heading::of_body(
            self.sim.xpos(self.index.pelvis),
            self.sim.xquat(self.index.pelvis),
        )
    }

    /// A point given in the pelvis's heading frame (x forward, y left, z up from the pelvis
    /// origin, yaw only) in world coordinates.
    pub fn pelvis_to_world(&self, p: [f64; 3]) -> [f64; 3] {
        self.heading().to_world(p)
    }

    /// A world point in the pelvis's heading frame (the inverse of [`Robot::pelvis_to_world`]).
    pub fn world_to_pelvis(&self, p: [f64; 3]) -> [f64; 3] {
        self.heading().from_world(p)
    }

    /// A step's target in world coordinates (see [`TargetFrame`]), resolved now.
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

    /// Touch force on an arm frame's zone (N).
    pub fn zone_force(&self, side: Side, frame: ArmFrame) -> f64 {
        self.index.zone(side, frame).sensors.read(&self.sim)
    }

    /// The site of an arm frame's zone.
    pub fn zone_site(&self, side: Side, frame: ArmFrame) -> usize {
        self.index.zone(side, frame).site
    }

    /// Vertical load on a wrist's force sensor (N): what the gripper and its contents weigh on
    /// the arm.
    pub fn wrist_load(&self, side: Side) -> f64 {
        let (adr, site) = self.index.wrist_force(side);
        let f = &self.sim.sensordata()[adr..adr + 3];
        let r = self.sim.site_xmat(site);
        (r[6] * f[0] + r[7] * f[1] + r[8] * f[2]).abs()
    }

    /// The smaller of a hand's two grasp sides' forces (N).
    pub fn min_pad_force(&self, side: Side) -> f64 {
        self.control.grippers.min_pad_force(&self.sim, side)
    }

    /// The policy walking now, if any.
    pub fn walking(&self) -> Option<PolicyName> {
        self.locomotion.walking()
    }

    /// The walking velocity command (vx, vy, yaw rate); zero while the standing controller
    /// has the legs.
    pub fn walk_command(&self) -> [f64; 3] {
        self.locomotion.command()
    }

    /// Pelvis height (m) and tilt from upright (degrees).
    pub fn pelvis_height_tilt(&self) -> (f64, f64) {
        let p = self.sim.xpos(self.index.pelvis);
        (p[2], tilt_deg(self.sim.xquat(self.index.pelvis)))
    }

    pub fn fallen(&self) -> bool {
        let (h, tilt) = self.pelvis_height_tilt();
        h < FALL_HEIGHT || tilt > FALL_TILT_DEG
    }

    /// Whether a helper holds the object.
    pub fn is_presented(&self, object: &str) -> bool {
        self.index
            .object_index(object)
            .is_some_and(|i| self.helper.holds(i))
    }

    // ---- The arms ---------------------------------------------------------------------------

    /// An arm's reference joint positions.
    pub fn arm_reference(&self, side: Side) -> [f64; 7] {
        self.arms[side.index()].reference(&self.control.upper)
    }

    /// World pose of an arm frame with the arm at its reference and the rest of the body
    /// measured. (Solves nothing, but uses the arm's IK configuration as scratch.)
    pub fn reference_pose(&mut self, side: Side, frame: ArmFrame) -> Result<Pose, PlanError> {
        self.arms[side.index()].reference_pose(&self.sim, &self.control.upper, frame)
    }

    /// Distance (m) between an arm frame's measured position and its reference's.
    pub fn tracking_error(&mut self, side: Side, frame: ArmFrame) -> Result<f64, PlanError> {
        self.arms[side.index()].tracking_error(&self.sim, &self.control.upper, frame)
    }

    /// Plans a straight-line move of an arm frame to a keypoint, starting now.
    pub fn move_arm(&mut self, side: Side, kp: &Keypoint, tolerance: f64) -> Result<(), PlanError> {
        self.move_arm_with(side, kp, tolerance, None)
    }

    /// [`Self::move_arm`]; with `follow`, keeping the target still in the world while the torso
    /// sways (see [`Follow`]).
    pub fn move_arm_with(
        &mut self,
        side: Side,
        kp: &Keypoint,
        tolerance: f64,
        follow: Option<Follow>,
    ) -> Result<(), PlanError> {
        let t = self.sim.time();
        self.arms[side.index()].move_to(&self.sim, &self.control.upper, kp, tolerance, t, follow)
    }

    /// Whether an arm reaches a keypoint from its reference (nothing moves).
    pub fn check_reach(
        &mut self,
        side: Side,
        kp: &Keypoint,
        tolerance: f64,
    ) -> Result<(), PlanError> {
        self.arms[side.index()].check_reach(&self.sim, &self.control.upper, kp, tolerance)
    }

    /// Where frame `frame` of an arm would be (world pose) at the IK solution of a keypoint, if
    /// it can be reached (nothing moves).
    pub fn reach_frame_pose(
        &mut self,
        side: Side,
        kp: &Keypoint,
        tolerance: f64,
        frame: ArmFrame,
    ) -> Result<Pose, PlanError> {
        self.arms[side.index()].reach_frame_pose(
            &self.sim,
            &self.control.upper,
            kp,
            tolerance,
            frame,
        )
    }

    /// Moves an arm's joints to `q` (joint space, minimum jerk), starting now.
    pub fn move_arm_joints(&mut self, side: Side, q: &[f64; 7], duration: f64) {
        let t = self.sim.time();
        self.arms[side.index()].move_joints(&self.control.upper, q, duration, t);
    }

    /// Moves an arm back to its start-up joint pose.
    pub fn arm_home(&mut self, side: Side, duration: f64) {
        let home = self.arms[side.index()].home();
        self.move_arm_joints(side, &home, duration);
    }

    /// The arm stops where its reference is (a move is cut short).
    pub fn stop_arm(&mut self, side: Side) {
        self.arms[side.index()].stop(&mut self.control.upper);
    }

    /// Keeps an arm's shoulder rolled out by at least `outward` rad in its IK.
    pub fn set_roll_floor(&mut self, side: Side, outward: f64) -> Result<(), IkError> {
        self.arms[side.index()].set_roll_floor(outward)
    }

    /// Every arm's IK back to its default shoulder-roll bound ([`SHOULDER_ROLL_CLEARANCE`]).
    pub fn reset_roll_floors(&mut self) -> Result<(), RobotError> {
        for arm in &mut self.arms {
            arm.set_roll_floor(SHOULDER_ROLL_CLEARANCE)
                .map_err(|e| RobotError::ik("shoulder roll bound", e))?;
        }
        Ok(())
    }

    /// Starts pressing an arm frame along `-normal` under admittance control.
    pub fn press(
        &mut self,
        side: Side,
        frame: ArmFrame,
        normal: [f64; 3],
        params: AdmittanceParams,
    ) -> Result<(), PlanError> {
        self.arms[side.index()].press(&self.sim, &self.control.upper, frame, normal, params)
    }

    /// Holds an arm frame at a fixed offset `x` along a contact's normal (the position
    /// strategy), reached in `duration` s from now.
    pub fn press_position(
        &mut self,
        side: Side,
        contact: Contact,
        x: f64,
        duration: f64,
    ) -> Result<(), PlanError> {
        let t = self.sim.time();
        self.arms[side.index()].press_position(
            &self.sim,
            &self.control.upper,
            contact,
            x,
            duration,
            t,
        )
    }

    // ---- Waist, hands, legs, helpers --------------------------------------------------------

    /// The waist's (yaw, roll, pitch) reference.
    pub fn waist_reference(&self) -> [f64; 3] {
        self.waist.reference(&self.control.upper)
    }

    pub fn waist_moving(&self) -> bool {
        self.waist.moving(self.sim.time())
    }

    /// Moves the waist to (yaw, roll, pitch) rad over `duration` s from now.
    pub fn move_waist(&mut self, q: [f64; 3], duration: f64) {
        let t = self.sim.time();
        self.waist.move_to(&self.control.upper, q, duration, t);
    }

    /// Commands a hand (and, if given, the closure rate of both hands).
    pub fn grip(&mut self, side: Side, mode: GripMode, rate: Option<f64>) {
        self.control.grippers.set_mode(side, mode);
        if let Some(r) = rate {
            self.control.grippers.set_rate(r);
        }
    }

    /// The hand controller, to command postures (tests, variants).
    pub fn grippers_mut(&mut self) -> &mut Grippers {
        &mut self.control.grippers
    }

    /// The upper-body controller, to change its variant or gains (experiments, tests).
    pub fn upper_mut(&mut self) -> &mut UpperBodyController {
        &mut self.control.upper
    }

    /// The whole-body controllers (benches of their parts).
    pub fn control(&self) -> &WholeBody {
        &self.control
    }

    /// Loads the walking policies `names` now (see [`TaskFile::policies`]): a missing or wrong
    /// weights file fails here, before the first tick.
    pub fn load_policies(&mut self, names: &[PolicyName]) -> Result<(), RobotError> {
        self.locomotion.preload(&self.sim, names)
    }

    /// Sets the walking policy's velocity command (heading frame), switching to the policy
    /// (with a fresh history) if the standing controller had the legs.
    pub fn set_walk_command(
        &mut self,
        name: PolicyName,
        vx: f64,
        vy: f64,
        yaw_rate: f64,
    ) -> Result<(), RobotError> {
        self.locomotion
            .set_command(&self.sim, name, vx, vy, yaw_rate)
    }

    /// Sets the policies' base-height command (m; `None`: their default) and applies it now
    /// if a policy is walking.
    pub fn set_height(&mut self, height: Option<f64>) -> Result<(), RobotError> {
        self.locomotion.set_height(&self.sim, height)
    }

    /// Keep still and keep the grasps: a walking policy gets a zero command (it balances in
    /// place), otherwise the standing controller keeps the legs.
    pub fn keep_still(&mut self) -> Result<(), RobotError> {
        match self.locomotion.walking() {
            Some(name) => self.set_walk_command(name, 0.0, 0.0, 0.0),
            None => Ok(()),
        }
    }

    /// The standing controller takes the legs (bumpless: its balance filter restarts from the
    /// current state).
    pub fn stand(&mut self) {
        if self.locomotion.stop_walking() {
            self.control.legs.reset();
        }
    }

    /// Start (or change) walking with a velocity command.
    /// HOMIE is not trained to walk squatting, so a walk restores the default base height.
    pub fn walk(&mut self, walk: &Walk) -> Result<(), RobotError> {
        self.locomotion.clear_height();
        self.set_walk_command(walk.policy, walk.vx, walk.vy, walk.yaw_rate)
    }

    /// A helper's hand takes the object to a world pose (position, quaternion `[w, x, y, z]`)
    /// and holds it there as a person would, until [`Robot::let_go`]: the object is put there
    /// at rest now, then a spring–damper wrench on it (its weight carried) keeps it there every
    /// tick. The spring is soft ([`crate::helper::HELPER_STIFFNESS`]), so the robot can push the
    /// object a few centimetres, e.g. against its torso. (A helper that followed the robot's
    /// sway instead moved the object away from the arm's world-frame keypoints.)
    pub fn present(&mut self, object: &str, pos: [f64; 3], quat: [f64; 4]) -> Result<(), SimError> {
        let index = self
            .index
            .object_index(object)
            .ok_or_else(|| SimError::MissingName {
                kind: "object",
                name: object.into(),
            })?;
        self.helper
            .present(&mut self.sim, index, &self.index.objects[index], pos, quat);
        Ok(())
    }

    /// The helper lets go of the object (if it held it): physics alone takes it from here.
    pub fn let_go(&mut self, object: &str) {
        if let Some(index) = self.index.object_index(object) {
            self.helper
                .let_go(&mut self.sim, index, &self.index.objects[index]);
        }
    }

    /// The simulation, to set up states in tests and benches (not for controllers: they
    /// command the robot through its methods).
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }
}
