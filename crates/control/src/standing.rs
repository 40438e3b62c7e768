//! Standing without a policy: leg joint PD around a slightly crouched pose, plus a balance term
//! that keeps the centre of mass over the middle of the support polygon through ankle torques.
//!
//! Joint PD alone does not stand this robot (`docs/models.md`: at HOMIE's gains and
//! default pose it falls forward in ~1.6 s): the ankles must act on where the CoM is. The balance
//! term is an ankle strategy, τ_pitch = k·(x_com − x_support) + d·ẋ_com (and the same on roll for
//! y), with an integral on the CoM offset so the pelvis does not creep.
use crate::{ControlError, G1_LEG_JOINTS, Gains, JointGroup};
use wbhold_sim::Sim;

/// Gains and pose of the standing controller.
#[derive(Debug, Clone, PartialEq)]
pub struct StandConfig {
    /// Leg joint targets (rad) per leg: hip pitch, hip roll, hip yaw, knee, ankle pitch, ankle roll.
    pub pose: [f64; 6],
    /// PD gains per leg joint, same order.
    pub gains: [Gains; 6],
    /// CoM balance stiffness (N·m of ankle torque per m of CoM offset, per ankle).
    pub com_kp: f64,
    /// CoM balance damping (N·m per m/s, per ankle).
    pub com_kd: f64,
    /// CoM balance integral gain (N·m per m·s, per ankle).
    pub com_ki: f64,
    /// Target CoM position relative to the support centre, in the robot's heading frame (m).
    pub com_offset: [f64; 2],
}

impl Default for StandConfig {
    fn default() -> Self {
        StandConfig {
            // HOMIE's default leg pose (policy SPEC), so switching to the policy is bumpless.
            pose: [-0.1, 0.0, 0.0, 0.3, -0.2, 0.0],
            gains: [
                Gains { kp: 200.0, kd: 5.0 },
                Gains { kp: 200.0, kd: 5.0 },
                Gains { kp: 200.0, kd: 5.0 },
                Gains { kp: 300.0, kd: 6.0 },
                Gains { kp: 60.0, kd: 3.0 },
                Gains { kp: 60.0, kd: 3.0 },
            ],
            com_kp: 1000.0,
            com_kd: 100.0,
            com_ki: 500.0,
            com_offset: [0.0, 0.0],
        }
    }
}

/// The standing controller (legs only).
#[derive(Debug, Clone)]
pub struct StandingController {
    pub cfg: StandConfig,
    legs: JointGroup,
    pelvis: usize,
    feet_geoms: Vec<usize>,
    /// Indices into `legs` of the ankle pitch/roll joints, left and right.
    ankle_pitch: [usize; 2],
    ankle_roll: [usize; 2],
    dt: f64,
    prev_com: Option<[f64; 2]>,
    com_vel: [f64; 2],
    integral: [f64; 2],
    /// Leg targets (rad), in `G1_LEG_JOINTS` order; may be changed between ticks.
    pub target: [f64; 12],
}

impl StandingController {
    pub fn new(sim: &Sim, cfg: StandConfig) -> Result<StandingController, ControlError> {
        let legs = JointGroup::new(sim, &G1_LEG_JOINTS)?;
        let mut feet_geoms = Vec::new();
        for foot in ["left_ankle_roll_link", "right_ankle_roll_link"] {
            feet_geoms.extend(sim.collision_geoms(sim.body_id(foot)?));
        }
        if feet_geoms.is_empty() {
            return Err(ControlError::Config(
                "the feet have no collision geoms".into(),
            ));
        }
        let idx = |n: &str| {
            legs.index_of(n)
                .ok_or_else(|| ControlError::Config(format!("leg joint {n} missing")))
        };
        let mut target = [0.0; 12];
        for leg in 0..2 {
            target[leg * 6..leg * 6 + 6].copy_from_slice(&cfg.pose);
        }
        Ok(StandingController {
            ankle_pitch: [
                idx("left_ankle_pitch_joint")?,
                idx("right_ankle_pitch_joint")?,
            ],
            ankle_roll: [
                idx("left_ankle_roll_joint")?,
                idx("right_ankle_roll_joint")?,
            ],
            pelvis: sim.body_id("pelvis")?,
            dt: sim.timestep(),
            feet_geoms,
            legs,
            cfg,
            prev_com: None,
            com_vel: [0.0; 2],
            integral: [0.0; 2],
            target,
        })
    }

    /// The leg pose the controller holds, by joint name (for placing the robot at start-up).
    pub fn pose_by_name(&self) -> Vec<(&str, f64)> {
        G1_LEG_JOINTS.iter().copied().zip(self.target).collect()
    }

    /// Resets the balance filter and integral (e.g. when switching back from a policy).
    pub fn reset(&mut self) {
        self.prev_com = None;
        self.com_vel = [0.0; 2];
        self.integral = [0.0; 2];
    }

    /// The CoM offset from the support centre in the heading frame (m): x forward, y left.
    pub fn com_offset(&self, sim: &Sim) -> [f64; 2] {
        let (com, centre, yaw) = self.measure(sim);
        heading_frame(yaw, [com[0] - centre[0], com[1] - centre[1]])
    }

    fn measure(&self, sim: &Sim) -> ([f64; 2], [f64; 2], f64) {
        let com = sim.subtree_com(self.pelvis);
        let mut centre = [0.0; 2];
        for &g in &self.feet_geoms {
            let p = sim.geom_xpos(g);
            centre[0] += p[0];
            centre[1] += p[1];
        }
        let n = self.feet_geoms.len() as f64;
        centre[0] /= n;
        centre[1] /= n;
        let q = sim.xquat(self.pelvis);
        let yaw =
            (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
        ([com[0], com[1]], centre, yaw)
    }

    /// Writes the leg torques into `cmd` (indexed by actuator).
    pub fn compute(&mut self, sim: &Sim, cmd: &mut [f64]) {
        let (com, centre, yaw) = self.measure(sim);
        let vel = match self.prev_com {
            Some(p) => [(com[0] - p[0]) / self.dt, (com[1] - p[1]) / self.dt],
            None => [0.0; 2],
        };
        self.prev_com = Some(com);
        // First-order low-pass (~16 Hz at 1 kHz) on the differentiated CoM.
        let a = (self.dt * 100.0).min(1.0);
        for (cv, v) in self.com_vel.iter_mut().zip(vel) {
            *cv += a * (v - *cv);
        }
        let off = heading_frame(yaw, [com[0] - centre[0], com[1] - centre[1]]);
        let v = heading_frame(yaw, self.com_vel);
        let mut bal = [0.0; 2];
        for k in 0..2 {
            let e = off[k] - self.cfg.com_offset[k];
            self.integral[k] = (self.integral[k] + e * self.dt).clamp(-0.05, 0.05);
            bal[k] =
                self.cfg.com_kp * e + self.cfg.com_kd * v[k] + self.cfg.com_ki * self.integral[k];
        }
        let (q, qd) = (sim.qpos(), sim.qvel());
        for (i, j) in self.legs.joints.iter().enumerate() {
            let g = self.cfg.gains[i % 6];
            let mut tau = g.kp * (self.target[i] - q[j.qpos]) - g.kd * qd[j.dof];
            if self.ankle_pitch.contains(&i) {
                // CoM ahead of the support centre: push the toes down (positive pitch torque).
                tau += bal[0];
            } else if self.ankle_roll.contains(&i) {
                // CoM to the left (+y): roll the feet so the body is pushed right.
                tau -= bal[1];
            }
            cmd[j.actuator] = tau.clamp(-j.tau_max, j.tau_max);
        }
    }
}

/// Rotates a world-frame horizontal vector into the heading frame of yaw `yaw`.
fn heading_frame(yaw: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
}
