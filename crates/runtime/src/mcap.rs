//! The MCAP log as an observer of the run: the scene once, then every `1 / log_rate` s a
//! snapshot of the state (bodies, joints, touch, base velocity and command, tracking errors,
//! wrist forces, contacts, IK targets), and every event. Writing happens on the logger's own
//! thread behind a bounded queue.
use crate::error::RunError;
use crate::observer::{Observed, Observer};
use std::path::Path;
use wbhold_kin::frames::{unrotate_yaw, yaw_of_mat};
use wbhold_log::{
    ContactForce, Event, GeomShape, GeomVisual, LogSetup, LogStats, McapLogger, PoseW, Tap,
};
use wbhold_robot::{ArmFrame, Robot};
use wbhold_sim::{GeomKind, Side, Sim, SimError};

/// A run's MCAP log.
pub struct McapLog {
    logger: McapLogger,
    index: LogIndex,
    /// Log a snapshot every this many ticks.
    every: u64,
}

impl McapLog {
    /// Creates the log of `robot`'s run of task `task` at `seed`, a snapshot every
    /// `1 / log_rate_hz` s; `tap` (if any) sees every message.
    pub fn create(
        path: &Path,
        robot: &Robot,
        task: &str,
        seed: u64,
        log_rate_hz: f64,
        tap: Option<Box<dyn Tap>>,
    ) -> Result<McapLog, RunError> {
        let setup = log_setup(robot, task, seed);
        let index = LogIndex::new(robot.sim(), &setup)?;
        let logger = McapLogger::create_with_tap(path, setup, tap)?;
        let dt = robot.sim().timestep();
        Ok(McapLog {
            logger,
            index,
            every: ((1.0 / log_rate_hz) / dt).round().max(1.0) as u64,
        })
    }

    /// The log goes on with another robot (the same scene, rebuilt): its index is resolved
    /// again, times continue from `offset_s`.
    pub fn restart(&mut self, robot: &Robot, task: &str, offset_s: f64) -> Result<(), RunError> {
        let setup = log_setup(robot, task, 0);
        self.index = LogIndex::new(robot.sim(), &setup)?;
        self.logger.set_time_offset(offset_s)?;
        Ok(())
    }

    pub fn path(&self) -> &Path {
        self.logger.path()
    }

    /// Writes everything still queued and closes the file.
    pub fn finish(self) -> Result<LogStats, RunError> {
        Ok(self.logger.finish()?)
    }
}

impl Observer for McapLog {
    fn event(&mut self, event: &Event) -> Result<(), RunError> {
        Ok(self.logger.event(event.clone())?)
    }

    fn after_tick(&mut self, view: &mut Observed<'_>, tick: u64) -> Result<(), RunError> {
        if tick.is_multiple_of(self.every) {
            let mut snap = self.logger.snapshot_buffer();
            self.index.fill(view, &mut snap);
            self.logger.log(snap)?;
        }
        Ok(())
    }
}

/// What the logger needs to know about the model.
fn log_setup(robot: &Robot, task: &str, seed: u64) -> LogSetup {
    let sim = robot.sim();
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
        task: task.to_string(),
        bodies,
        joints: sim.scalar_joint_names(),
        touch_sensors: touch_sensor_names(sim),
        objects: robot.objects().iter().map(|o| o.name.clone()).collect(),
        tracked_joints: robot
            .upper()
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
    /// The torso body (the frame of `/objects`).
    torso: usize,
    /// Each logged object's body, its centre in the torso frame at the last snapshot and when.
    objects: Vec<usize>,
    last: Vec<([f64; 3], f64)>,
    /// Summed friction vectors per object and touching body (world frame), per snapshot.
    friction: Vec<[[f64; 3]; wbhold_log::MAX_OBJECT_CONTACTS]>,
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
            torso: sim.body_id("torso_link")?,
            objects: setup
                .objects
                .iter()
                .map(|o| sim.body_id(o))
                .collect::<Result<_, _>>()?,
            last: vec![([0.0; 3], f64::NAN); setup.objects.len()],
            friction: vec![[[0.0; 3]; wbhold_log::MAX_OBJECT_CONTACTS]; setup.objects.len()],
        })
    }

    /// `/objects`: each object's centre and slip in the torso frame, its tilt, and its contacts
    /// summed per touching body.
    fn fill_objects(&mut self, sim: &Sim, snap: &mut wbhold_log::Snapshot) {
        let t = sim.time();
        let p0 = sim.xpos(self.torso);
        let r = wbhold_kin::mat_from_quat(sim.xquat(self.torso));
        for (k, o) in snap.objects.iter_mut().enumerate() {
            let body = self.objects[k];
            let p = sim.xpos(body);
            let local =
                wbhold_kin::frames::mat_t_vec(&r, [p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]]);
            let (before, at) = self.last[k];
            let dt = t - at;
            o.slip = if dt > 0.0 {
                std::array::from_fn(|c| (local[c] - before[c]) / dt)
            } else {
                [0.0; 3]
            };
            o.in_torso = local;
            self.last[k] = (local, t);
            let zz = wbhold_kin::mat_from_quat(sim.xquat(body))[8];
            o.tilt_deg = zz.clamp(-1.0, 1.0).acos().to_degrees();
            o.contacts.clear();
            self.friction[k] = [[0.0; 3]; wbhold_log::MAX_OBJECT_CONTACTS];
        }
        let (objects, friction) = (&self.objects, &mut self.friction);
        sim.for_each_contact_detail(|c| {
            let bodies = [sim.geom_body(c.geoms[0]), sim.geom_body(c.geoms[1])];
            for (k, &body) in objects.iter().enumerate() {
                let other = match bodies {
                    [a, b] if a == body && b != body => b,
                    [a, b] if b == body && a != body => a,
                    _ => continue,
                };
                let list = &mut snap.objects[k].contacts;
                let i = match list.iter().position(|e| e.body == other) {
                    Some(i) => i,
                    None if list.len() < wbhold_log::MAX_OBJECT_CONTACTS => {
                        list.push(wbhold_log::BodyContact {
                            body: other,
                            ..Default::default()
                        });
                        list.len() - 1
                    }
                    None => continue,
                };
                let e = &mut list[i];
                let n = c.normal_force.max(0.0);
                let tf = c.tangential;
                e.points += 1;
                e.normal += n;
                for (a, b) in friction[k][i].iter_mut().zip(tf) {
                    *a += b;
                }
                let f = friction[k][i];
                e.friction = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                if n > 1e-9 && c.mu > 0.0 {
                    let ratio = (tf[0] * tf[0] + tf[1] * tf[1] + tf[2] * tf[2]).sqrt() / (c.mu * n);
                    e.cone = e.cone.max(ratio);
                }
            }
        });
    }

    fn fill(&mut self, view: &mut Observed<'_>, snap: &mut wbhold_log::Snapshot) {
        let robot = view.robot();
        let sim = robot.sim();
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
        let r = wbhold_kin::mat_from_quat(sim.xquat(robot.pelvis()));
        let w_local = [v[b + 3], v[b + 4], v[b + 5]];
        let yaw_rate = r[6] * w_local[0] + r[7] * w_local[1] + r[8] * w_local[2];
        let [vx, vy, _] = unrotate_yaw(yaw_of_mat(&r), [v[b], v[b + 1], 0.0]);
        snap.base_velocity = [vx, vy, yaw_rate];
        snap.base_command = robot.walk_command();
        for ((e, &a), t) in snap
            .tracking_error
            .iter_mut()
            .zip(&self.tracked_qpos)
            .zip(robot.upper().target())
        {
            *e = t - q[a];
        }
        for (side, wf) in Side::BOTH.iter().zip(snap.wrist_force.iter_mut()) {
            let arm = robot.arm(*side);
            let offset = arm.press_offset().unwrap_or(f64::NAN);
            *wf = match arm.press_target() {
                Some(target) => [arm.press_force_filtered(), target, offset],
                None => [robot.zone_force(*side, ArmFrame::Wrist), f64::NAN, offset],
            };
        }
        self.fill_objects(sim, snap);
        snap.contacts.clear();
        sim.for_each_contact_force(|pos, force| {
            if snap.contacts.len() < wbhold_log::MAX_CONTACTS {
                snap.contacts.push(ContactForce { pos, force });
            }
        });
        for side in Side::BOTH {
            snap.ik_targets[side.index()] =
                view.reference_pose(side, ArmFrame::Pinch)
                    .ok()
                    .map(|p| PoseW {
                        pos: p.pos,
                        quat: wbhold_kin::quat_from_mat(&p.rot),
                    });
        }
    }
}
