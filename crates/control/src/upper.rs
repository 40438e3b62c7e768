//! The upper-body 1 kHz controller (paper §II-B, Fig. 3, Eq. 1): a cascaded position → velocity
//! PID plus the dynamic feedforward τ_dynamic = M(q_des)·q̈_des + C(q_des, q̇_des)·q̇_des + G(q_des),
//! for the 17 waist and arm joints.
//!
//! What the feedforward models: the rigid-body dynamics of the whole robot model (link masses
//! and inertias, rotor armature, gravity, Coriolis and centrifugal terms) evaluated at the
//! *desired* upper-body state, with the floating base and legs at their measured positions and
//! at rest. What it does not model: a held object's mass (unless it is part of the model),
//! contact forces, the base's own acceleration while walking, joint friction loss and actuator
//! dynamics. The PID terms absorb these.
use crate::{ControlError, G1_UPPER_JOINTS, JointGroup};
use wbhold_sim::{Kinematics, Sim};

/// The paper's controller and its two baselines (Table I).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// Cascaded position PID → velocity PID, plus dynamic feedforward ("Ours").
    Full,
    /// Position PID (with derivative on the velocity error) plus dynamic feedforward
    /// ("w/o vel PID").
    NoVelPid,
    /// PD without feedforward ("w/o vel PID and w/o DFF").
    Pd,
}

impl Variant {
    pub const ALL: [Variant; 3] = [Variant::Full, Variant::NoVelPid, Variant::Pd];

    pub fn name(self) -> &'static str {
        match self {
            Variant::Full => "full",
            Variant::NoVelPid => "no_vel_pid",
            Variant::Pd => "pd",
        }
    }

    pub fn parse(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.name() == s)
    }
}

/// Gains of one joint. The inner loop works in torque per velocity error; the outer loop turns
/// position error into a velocity reference. The baselines keep the outer loop's gains scaled
/// by the inner proportional gain — stiffness `vel_kp·pos_kp`, damping `vel_kp`, and (for
/// `no_vel_pid`) integral `vel_kp·pos_ki` — and drop the inner loop's integral, so the
/// comparison isolates the velocity loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CascadeGains {
    /// Outer loop: velocity reference per position error (1/s).
    pub pos_kp: f64,
    /// Outer loop integral (1/s²).
    pub pos_ki: f64,
    /// Inner loop: torque per velocity error (N·m·s/rad).
    pub vel_kp: f64,
    /// Inner loop integral (N·m/rad).
    pub vel_ki: f64,
}

/// Default gains for waist yaw/roll/pitch, shoulder ×3, elbow, wrist ×3 (per arm).
pub const CASCADE_GAINS: [CascadeGains; 17] = {
    const fn g(vel_kp: f64) -> CascadeGains {
        CascadeGains {
            pos_kp: 40.0,
            pos_ki: 20.0,
            vel_kp,
            vel_ki: vel_kp * 10.0,
        }
    }
    const W: CascadeGains = g(30.0);
    const S: CascadeGains = g(12.0);
    const E: CascadeGains = g(6.0);
    const R: CascadeGains = g(1.2);
    [W, W, W, S, S, S, E, R, R, R, S, S, S, E, R, R, R]
};

/// The upper-body controller.
#[derive(Debug, Clone)]
pub struct UpperBodyController {
    pub group: JointGroup,
    pub variant: Variant,
    pub gains: Vec<CascadeGains>,
    /// Desired joint positions, velocities and accelerations (G1_UPPER_JOINTS order): written
    /// by the reference generators through [`UpperBodyController::set_reference`].
    target: Vec<f64>,
    target_vel: Vec<f64>,
    target_acc: Vec<f64>,
    /// Turn the feedforward off (only for experiments; `Variant::Pd` never uses it).
    pub feedforward: bool,
    dt: f64,
    kin: Kinematics,
    tau_ff: Vec<f64>,
    pos_int: Vec<f64>,
    vel_int: Vec<f64>,
}

impl UpperBodyController {
    /// Holds the current pose with the full controller.
    pub fn new(sim: &Sim, variant: Variant) -> Result<UpperBodyController, ControlError> {
        let group = JointGroup::new(sim, &G1_UPPER_JOINTS)?;
        let n = group.len();
        let mut target = vec![0.0; n];
        group.read_positions(sim, &mut target);
        Ok(UpperBodyController {
            group,
            variant,
            gains: CASCADE_GAINS.to_vec(),
            target,
            target_vel: vec![0.0; n],
            target_acc: vec![0.0; n],
            feedforward: true,
            dt: sim.timestep(),
            kin: sim.kinematics(),
            tau_ff: vec![0.0; sim.nv()],
            pos_int: vec![0.0; n],
            vel_int: vec![0.0; n],
        })
    }

    /// The desired joint positions (the group's order).
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// The desired position, velocity and acceleration of the group's joint `i`.
    pub fn reference(&self, i: usize) -> (f64, f64, f64) {
        (self.target[i], self.target_vel[i], self.target_acc[i])
    }

    /// Sets the desired position, velocity and acceleration of the group's joint `i`.
    pub fn set_reference(&mut self, i: usize, q: f64, qd: f64, qdd: f64) {
        self.target[i] = q;
        self.target_vel[i] = qd;
        self.target_acc[i] = qdd;
    }

    /// Keeps joint `i`'s desired position and brings its desired velocity and acceleration to
    /// zero (the joint holds where its reference is).
    pub fn freeze(&mut self, i: usize) {
        self.target_vel[i] = 0.0;
        self.target_acc[i] = 0.0;
    }

    /// Sets the desired positions to the joints' measured positions (velocities and
    /// accelerations stay as they are).
    pub fn target_measured(&mut self, sim: &Sim) {
        self.group.read_positions(sim, &mut self.target);
    }

    /// Sets a static target (velocity and acceleration zero).
    pub fn hold(&mut self, q: &[f64]) {
        self.target.copy_from_slice(q);
        self.target_vel.iter_mut().for_each(|v| *v = 0.0);
        self.target_acc.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Clears the integrators (bumpless restart).
    pub fn reset(&mut self) {
        self.pos_int.iter_mut().for_each(|v| *v = 0.0);
        self.vel_int.iter_mut().for_each(|v| *v = 0.0);
    }

    /// τ_dynamic for the current target into `tau_ff` (indexed by dof).
    fn compute_feedforward(&mut self, sim: &Sim) {
        let k = &mut self.kin;
        k.qpos_mut().copy_from_slice(sim.qpos());
        k.qvel_mut().iter_mut().for_each(|v| *v = 0.0);
        k.qacc_mut().iter_mut().for_each(|v| *v = 0.0);
        for (i, j) in self.group.joints.iter().enumerate() {
            k.qpos_mut()[j.qpos] = self.target[i];
            k.qvel_mut()[j.dof] = self.target_vel[i];
            k.qacc_mut()[j.dof] = self.target_acc[i];
        }
        k.rne(&mut self.tau_ff);
    }

    /// Writes the upper-body torques into `cmd` (indexed by actuator).
    pub fn compute(&mut self, sim: &Sim, cmd: &mut [f64]) {
        let use_ff = self.feedforward && self.variant != Variant::Pd;
        if use_ff {
            self.compute_feedforward(sim);
        }
        let dt = self.dt;
        for (i, j) in self.group.joints.iter().enumerate() {
            if j.placeholder {
                cmd[j.actuator] = 0.0;
                continue;
            }
            let (q, v) = (sim.qpos()[j.qpos], sim.qvel()[j.dof]);
            let g = self.gains[i];
            let e = self.target[i] - q;
            let ff = if use_ff { self.tau_ff[j.dof] } else { 0.0 };
            let lim = j.tau_max;
            let fb = {
                match self.variant {
                    Variant::Full => {
                        let v_ref = self.target_vel[i] + g.pos_kp * e + g.pos_ki * self.pos_int[i];
                        let ev = v_ref - v;
                        g.vel_kp * ev + g.vel_ki * self.vel_int[i]
                    }
                    Variant::NoVelPid => {
                        let kp = g.vel_kp * g.pos_kp;
                        let ki = g.vel_kp * g.pos_ki;
                        kp * e + ki * self.pos_int[i] + g.vel_kp * (self.target_vel[i] - v)
                    }
                    Variant::Pd => g.vel_kp * g.pos_kp * e + g.vel_kp * (self.target_vel[i] - v),
                }
            };
            let raw = fb + ff;
            let tau = raw.clamp(-lim, lim);
            // Conditional integration (anti-windup): integrate only while the output is not
            // saturated in the direction the error pushes.
            let saturated = raw != tau && (raw > 0.0) == (e > 0.0);
            if !saturated {
                match self.variant {
                    Variant::Full => {
                        self.pos_int[i] = (self.pos_int[i] + e * dt).clamp(-0.05, 0.05);
                        let v_ref = self.target_vel[i] + g.pos_kp * e + g.pos_ki * self.pos_int[i];
                        let wind = lim / g.vel_ki.max(1e-9);
                        self.vel_int[i] = (self.vel_int[i] + (v_ref - v) * dt).clamp(-wind, wind);
                    }
                    Variant::NoVelPid => {
                        self.pos_int[i] = (self.pos_int[i] + e * dt).clamp(-0.05, 0.05);
                    }
                    Variant::Pd => {}
                }
            }
            cmd[j.actuator] = tau;
        }
    }
}
