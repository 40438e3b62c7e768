//! Cartesian reference generation for an arm: differential IK along a path of pinch-point
//! targets, a joint spline through the IK solutions (consistent q, q̇, q̈ for the feedforward),
//! and an online IK correction at a lower rate against the measured floating base.
//!
//! Offline: the path is sampled at `ik_rate` Hz; each sample is solved by IK (warm-started from
//! the previous one) with the base and legs where they are at the start; a C¹ cubic spline runs
//! through the solutions. Online: every `1/ik_rate` s the IK is run from the spline's
//! configuration with the *measured* base, legs and waist, and the resulting joint offset is added
//! to the spline's positions, so base sway while standing or walking does not become pinch-point
//! error.
use crate::{Robot, RobotError};
use wbhold_control::traj::JointSpline;
use wbhold_kin::{Configuration, ConfigurationLimit, ConvergeOptions, FrameTask, IkStack, Pose};

/// A world-frame pinch-point path: position at time t (s).
pub trait Path: Send {
    fn at(&self, t: f64) -> [f64; 3];
    fn duration(&self) -> f64;
}

/// A straight line from `from` to `to` with minimum-jerk timing, then holding.
#[derive(Debug, Clone)]
pub struct Line {
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub move_time: f64,
    pub total: f64,
}

impl Path for Line {
    fn at(&self, t: f64) -> [f64; 3] {
        let s = wbhold_control::traj::min_jerk(t, self.move_time).s;
        [0, 1, 2].map(|k| self.from[k] + (self.to[k] - self.from[k]) * s)
    }
    fn duration(&self) -> f64 {
        self.total
    }
}

/// A circle of `radius` in the world y–z plane starting (θ = 0) at `start` and centred at
/// `start + (0, radius, 0)` (outward for the left arm, clear of the torso), once around with
/// minimum-jerk timing of the angle.
#[derive(Debug, Clone)]
pub struct Circle {
    pub start: [f64; 3],
    pub radius: f64,
    pub total: f64,
}

impl Path for Circle {
    fn at(&self, t: f64) -> [f64; 3] {
        let th = std::f64::consts::TAU * wbhold_control::traj::min_jerk(t, self.total).s;
        let c = [self.start[0], self.start[1] + self.radius, self.start[2]];
        [
            c[0],
            c[1] - self.radius * th.cos(),
            c[2] + self.radius * th.sin(),
        ]
    }
    fn duration(&self) -> f64 {
        self.total
    }
}

/// Reference generator for one pinch site.
pub struct ArmReference {
    spline: JointSpline,
    path: Box<dyn Path>,
    cfg: Configuration,
    reach: FrameTask,
    stack: IkStack,
    limit: ConfigurationLimit,
    /// Controller index of each IK joint.
    map: Vec<usize>,
    offset: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    qfull: Vec<f64>,
    buf: Vec<f64>,
    period: f64,
    next_update: f64,
    pub worst_ik_error: f64,
}

impl ArmReference {
    /// Plans `path` for `site` from the world's current state; `ik_rate` in Hz.
    pub fn plan(
        robot: &Robot,
        site: &str,
        path: Box<dyn Path>,
        ik_rate: f64,
    ) -> Result<ArmReference, RobotError> {
        let err = |e| RobotError::ik(&format!("IK for {site}"), e);
        let mut cfg = Configuration::new(robot.sim().model(), robot.sim().qpos()).map_err(err)?;
        let frame = cfg.site(site).map_err(err)?;
        // Position tracking first; orientation kept near the start with a small cost.
        let mut reach = FrameTask::new(&cfg, frame)
            .and_then(|t| t.with_costs(1.0, 0.05))
            .and_then(|t| t.with_lm_damping(1e-3))
            .map_err(err)?;
        let start = reach.current_pose(&cfg);
        let mut stack = IkStack::new(&cfg, 1e-3, 1e-4).map_err(err)?;
        stack.posture.set_target_from_configuration(&cfg);
        let limit = ConfigurationLimit::new(&cfg);
        let opts = ConvergeOptions {
            max_iterations: 60,
            position_tolerance: 5e-5,
            orientation_tolerance: 1.0,
            ..ConvergeOptions::default()
        };
        let step = 1.0 / ik_rate;
        let n_pts = (path.duration() / step).ceil() as usize + 1;
        let mut points = Vec::with_capacity(n_pts);
        let mut worst: f64 = 0.0;
        for i in 0..n_pts {
            let t = (i as f64 * step).min(path.duration());
            let target = Pose {
                pos: path.at(t),
                rot: start.rot,
            };
            reach.set_target(target).map_err(err)?;
            let rep = stack
                .converge_undamped(&mut cfg, &mut reach, &[&limit], &opts)
                .map_err(err)?;
            worst = worst.max(rep.position_error);
            points.push(cfg.joint_positions_vec());
        }
        let map = cfg
            .joints()
            .iter()
            .map(|j| {
                robot
                    .upper()
                    .group
                    .index_of(&j.name)
                    .ok_or_else(|| RobotError::NotControlled {
                        joint: j.name.clone(),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let spline = JointSpline::new(points, step, true);
        let n = cfg.dim();
        // Restart the online configuration where the plan starts.
        let start_q = {
            let mut q = vec![0.0; n];
            let (mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n]);
            spline.eval(0.0, &mut q, &mut qd, &mut qdd);
            q
        };
        cfg.set_joint_positions(&start_q).map_err(err)?;
        Ok(ArmReference {
            spline,
            path,
            cfg,
            reach,
            stack,
            limit,
            map,
            offset: vec![0.0; n],
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            qfull: vec![0.0; robot.sim().nq()],
            buf: vec![0.0; n],
            period: step,
            next_update: 0.0,
            worst_ik_error: worst,
        })
    }

    /// The target pinch position at time t.
    pub fn target(&self, t: f64) -> [f64; 3] {
        self.path.at(t)
    }

    /// Writes the reference at time `t` (since the plan started) into the upper-body controller;
    /// runs the online IK correction when due.
    pub fn apply(&mut self, robot: &mut Robot, t: f64) -> Result<(), RobotError> {
        self.spline
            .eval(t, &mut self.q, &mut self.qd, &mut self.qdd);
        if t + 1e-9 >= self.next_update {
            self.next_update += self.period;
            self.correct(robot, t)?;
        }
        let upper = robot.upper_mut();
        for (i, &c) in self.map.iter().enumerate() {
            upper.set_reference(c, self.q[i] + self.offset[i], self.qd[i], self.qdd[i]);
        }
        Ok(())
    }

    fn correct(&mut self, robot: &Robot, t: f64) -> Result<(), RobotError> {
        self.qfull.copy_from_slice(robot.sim().qpos());
        let err = |e| RobotError::ik("online IK", e);
        self.cfg.set_held(&self.qfull).map_err(err)?;
        for ((b, q), o) in self.buf.iter_mut().zip(&self.q).zip(&self.offset) {
            *b = q + o;
        }
        self.cfg.set_joint_positions(&self.buf).map_err(err)?;
        let pos = self.path.at(t);
        let rot = self
            .reach
            .target()
            .map(|p| p.rot)
            .unwrap_or(Pose::IDENTITY.rot);
        self.reach.set_target(Pose { pos, rot }).map_err(err)?;
        self.stack.posture.set_target(&self.buf).map_err(err)?;
        let opts = ConvergeOptions {
            max_iterations: 3,
            position_tolerance: 5e-5,
            orientation_tolerance: 1.0,
            ..ConvergeOptions::default()
        };
        self.stack
            .converge(&mut self.cfg, &mut self.reach, &[&self.limit], &opts)
            .map_err(err)?;
        self.cfg.joint_positions(&mut self.buf);
        for ((o, b), q) in self.offset.iter_mut().zip(&self.buf).zip(&self.q) {
            *o = b - q;
        }
        Ok(())
    }
}
