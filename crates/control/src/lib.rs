//! wbhold control loops.
//!
//! - [`JointGroup`]: named joints resolved once at start-up to qpos/dof/actuator indices;
//! - [`StandingController`]: the lower-body standing controller (joint PD + centre-of-mass
//!   balance through the ankles), the default locomotion mode and the fallback of the policies;
//! - [`UpperBodyController`]: waist + arms, cascaded position–velocity PID with dynamic
//!   feedforward (and the paper's two baselines);
//! - [`traj`]: minimum-jerk and spline references with consistent q, q̇, q̈;
//! - [`Grippers`]: any hand (2F-85, Allegro synergies, none) in position and grip-force modes;
//! - [`Admittance`]: admittance control of a contact force along a normal (paper Eq. 2);
//! - [`VelocityTracker`]: an outer loop on the measured base velocity that trims a walking
//!   policy's command (opt-in: the `walk` step's `track_velocity`);
//! - [`WholeBody`]: all of the above writing one torque command per tick.
//!
//! Controllers read the simulation between `Sim::step1` and `Sim::step2` (kinematics, CoM and
//! bias forces are then those of the current state) and write into a caller-owned command
//! buffer of length `nu`. Nothing here allocates per tick.
use wbhold_sim::{Sim, SimError};

pub mod admittance;
mod gripper;
mod standing;
pub mod traj;
mod upper;
mod velocity_tracker;
pub use admittance::{Admittance, AdmittanceParams};
pub use gripper::{GripMode, Grippers, Synergy};
pub use standing::{StandConfig, StandingController};
pub use upper::{CASCADE_GAINS, CascadeGains, UpperBodyController, Variant};
pub use velocity_tracker::{TRACKER_GAINS, TrackerGains, VelocityTracker};

/// Errors of the control crate.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("controller configuration: {0}")]
    Config(String),
}

pub use wbhold_sim::g1::{G1_LEG_JOINTS, G1_UPPER_JOINTS};

/// One actuated joint, resolved by name.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSlot {
    pub name: String,
    pub qpos: usize,
    pub dof: usize,
    pub actuator: usize,
    /// Symmetric torque limit (N·m), from the actuator's control range.
    pub tau_max: f64,
    /// A placeholder joint (not on the robot, [`wbhold_sim::Model::is_placeholder_joint`]):
    /// controllers send it no torque.
    pub placeholder: bool,
}

/// A set of actuated joints, looked up by name once.
#[derive(Debug, Clone, PartialEq)]
pub struct JointGroup {
    pub joints: Vec<JointSlot>,
}

impl JointGroup {
    pub fn new(sim: &Sim, names: &[&str]) -> Result<JointGroup, ControlError> {
        let mut joints = Vec::with_capacity(names.len());
        for name in names {
            let j = sim.joint(name)?;
            let actuator = sim.actuator_for_joint(name)?;
            let tau_max = sim
                .ctrl_range(actuator)
                .map(|r| r[0].abs().min(r[1].abs()))
                .unwrap_or(j.force_range[1].abs());
            joints.push(JointSlot {
                name: name.to_string(),
                qpos: j.qpos,
                dof: j.dof,
                actuator,
                tau_max,
                placeholder: sim.is_placeholder_joint(name)?,
            });
        }
        Ok(JointGroup { joints })
    }

    pub fn len(&self) -> usize {
        self.joints.len()
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Position of the i-th joint in the group.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Reads the group's joint positions into `out`.
    pub fn read_positions(&self, sim: &Sim, out: &mut [f64]) {
        let q = sim.qpos();
        for (o, j) in out.iter_mut().zip(&self.joints) {
            *o = q[j.qpos];
        }
    }
}

/// Joint-space PD gains of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub kp: f64,
    pub kd: f64,
}

/// Standing legs + upper-body controller + grippers.
#[derive(Debug, Clone)]
pub struct WholeBody {
    pub legs: StandingController,
    pub upper: UpperBodyController,
    pub grippers: Grippers,
}

impl WholeBody {
    pub fn new(sim: &Sim, cfg: StandConfig) -> Result<WholeBody, ControlError> {
        Ok(WholeBody {
            legs: StandingController::new(sim, cfg)?,
            upper: UpperBodyController::new(sim, Variant::Full)?,
            grippers: Grippers::new(sim)?,
        })
    }

    /// One control tick: fills `cmd` (length nu).
    pub fn compute(&mut self, sim: &Sim, cmd: &mut [f64]) {
        self.legs.compute(sim, cmd);
        self.upper.compute(sim, cmd);
        self.grippers.compute(sim, cmd);
    }
}

/// Puts the robot in a pose: joint angles by name, pelvis at `base_xy` and yaw, and lowers or
/// raises it so the lowest foot contact point touches the floor (z = 0). Velocities are zeroed.
pub fn place_robot(
    sim: &mut Sim,
    joints: &[(&str, f64)],
    base_xy: [f64; 2],
    base_yaw: f64,
) -> Result<(), ControlError> {
    let base = sim.free_joint_qpos("floating_base_joint")?;
    for (name, value) in joints {
        let j = sim.joint(name)?;
        sim.qpos_mut()[j.qpos] = *value;
    }
    let (s, c) = (base_yaw * 0.5).sin_cos();
    {
        let q = sim.qpos_mut();
        q[base] = base_xy[0];
        q[base + 1] = base_xy[1];
        q[base + 2] = 1.0;
        q[base + 3..base + 7].copy_from_slice(&[c, 0.0, 0.0, s]);
    }
    sim.qvel_mut().iter_mut().for_each(|v| *v = 0.0);
    sim.forward();
    let mut lowest = f64::INFINITY;
    for foot in ["left_ankle_roll_link", "right_ankle_roll_link"] {
        let b = sim.body_id(foot)?;
        for g in sim.collision_geoms(b) {
            lowest = lowest.min(sim.geom_xpos(g)[2] - sim.geom_size(g)[0]);
        }
    }
    if !lowest.is_finite() {
        return Err(ControlError::Config(
            "the feet have no collision geoms".into(),
        ));
    }
    sim.qpos_mut()[base + 2] = 1.0 - lowest;
    sim.forward();
    Ok(())
}
