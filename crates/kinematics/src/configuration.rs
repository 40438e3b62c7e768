//! The IK configuration: a scratch MjData over the composed model, restricted to a named set of
//! scalar joints (the IK variables). Every other dof (floating base, legs, gripper linkages) is
//! held at the value last given by [`Configuration::set_qpos`] / [`Configuration::set_held`].
use crate::{IkError, Pose};
use wbhold_sim::{Kinematics, Model};

/// The G1's 17 upper-body joints, the default IK joint set: waist yaw/roll/pitch, then per arm
/// (left, right) shoulder pitch/roll/yaw, elbow, wrist roll/pitch/yaw.
pub const G1_UPPER_BODY_JOINTS: [&str; 17] = [
    "waist_yaw_joint",
    "waist_roll_joint",
    "waist_pitch_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "left_wrist_roll_joint",
    "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
    "right_wrist_roll_joint",
    "right_wrist_pitch_joint",
    "right_wrist_yaw_joint",
];

/// One IK variable: a hinge or slide joint resolved by name.
#[derive(Debug, Clone, PartialEq)]
pub struct IkJoint {
    pub name: String,
    /// Index into qpos.
    pub qpos: usize,
    /// Index into qvel (the model's dof).
    pub dof: usize,
    /// Position limits, if the joint is limited.
    pub range: Option<[f64; 2]>,
}

/// A frame the tasks can track: a site or a body (its frame origin), resolved by name once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    Site(usize),
    Body(usize),
}

/// Kinematics over the composed model with a named joint subset as IK variables.
pub struct Configuration {
    kin: Kinematics,
    joints: Vec<IkJoint>,
    /// For each qpos index, whether it belongs to an IK variable (for `set_held`).
    is_var_qpos: Vec<bool>,
}

impl std::fmt::Debug for Configuration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Configuration")
            .field("joints", &self.joints.len())
            .field("nq", &self.kin.nq())
            .field("nv", &self.kin.nv())
            .finish()
    }
}

impl Clone for Configuration {
    fn clone(&self) -> Self {
        Configuration {
            kin: self.kin.clone(),
            joints: self.joints.clone(),
            is_var_qpos: self.is_var_qpos.clone(),
        }
    }
}

impl Configuration {
    /// The default IK joint set ([`G1_UPPER_BODY_JOINTS`]) at the given full qpos (nq values:
    /// the measured state of the robot; everything outside the joint set is held there).
    pub fn new(model: &Model, qpos: &[f64]) -> Result<Configuration, IkError> {
        Configuration::with_joints(model, qpos, &G1_UPPER_BODY_JOINTS)
    }

    /// A custom IK joint set (hinge or slide joints, looked up by name here, once).
    pub fn with_joints(
        model: &Model,
        qpos: &[f64],
        names: &[&str],
    ) -> Result<Configuration, IkError> {
        if names.is_empty() {
            return Err(IkError::EmptyJointSet);
        }
        let scalar = model.scalar_joint_names();
        let mut joints: Vec<IkJoint> = Vec::with_capacity(names.len());
        for name in names {
            let j = model.joint(name)?;
            if !scalar.iter().any(|s| s == name) {
                return Err(IkError::NotScalarJoint(name.to_string()));
            }
            if joints.iter().any(|k| k.name == *name) {
                return Err(IkError::DuplicateJoint(name.to_string()));
            }
            joints.push(IkJoint {
                name: j.name,
                qpos: j.qpos,
                dof: j.dof,
                range: j.range,
            });
        }
        let mut is_var_qpos = vec![false; model.nq()];
        for j in &joints {
            is_var_qpos[j.qpos] = true;
        }
        let mut cfg = Configuration {
            kin: Kinematics::new(model),
            joints,
            is_var_qpos,
        };
        cfg.set_qpos(qpos)?;
        Ok(cfg)
    }

    pub fn model(&self) -> &Model {
        self.kin.model()
    }
    /// The scratch kinematics (at the current configuration).
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }
    /// The IK variables, in order.
    pub fn joints(&self) -> &[IkJoint] {
        &self.joints
    }
    /// Number of IK variables.
    pub fn dim(&self) -> usize {
        self.joints.len()
    }
    pub fn nv(&self) -> usize {
        self.kin.nv()
    }
    /// Index of a joint in the IK variables.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Looks up a site by name.
    pub fn site(&self, name: &str) -> Result<Frame, IkError> {
        Ok(Frame::Site(self.kin.site_id(name)?))
    }
    /// Looks up a body by name.
    pub fn body(&self, name: &str) -> Result<Frame, IkError> {
        Ok(Frame::Body(self.kin.body_id(name)?))
    }

    /// The full qpos (nq).
    pub fn qpos(&self) -> &[f64] {
        self.kin.qpos()
    }

    /// Sets the whole configuration (nq values) and updates the kinematics.
    pub fn set_qpos(&mut self, qpos: &[f64]) -> Result<(), IkError> {
        check_len("qpos", qpos.len(), self.kin.nq())?;
        check_finite("qpos", qpos)?;
        self.kin.qpos_mut().copy_from_slice(qpos);
        self.kin.update();
        Ok(())
    }

    /// Sets every qpos value *outside* the IK joint set from a measured full qpos (floating
    /// base, legs, grippers), keeping the IK joints where they are, and updates the kinematics.
    pub fn set_held(&mut self, qpos: &[f64]) -> Result<(), IkError> {
        check_len("qpos", qpos.len(), self.kin.nq())?;
        check_finite("qpos", qpos)?;
        for ((dst, src), var) in self
            .kin
            .qpos_mut()
            .iter_mut()
            .zip(qpos)
            .zip(&self.is_var_qpos)
        {
            if !var {
                *dst = *src;
            }
        }
        self.kin.update();
        Ok(())
    }

    /// Writes the IK joints' positions into `out` (length [`Configuration::dim`]).
    pub fn joint_positions(&self, out: &mut [f64]) {
        let q = self.kin.qpos();
        for (o, j) in out.iter_mut().zip(&self.joints) {
            *o = q[j.qpos];
        }
    }

    /// The IK joints' positions (allocates).
    pub fn joint_positions_vec(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.dim()];
        self.joint_positions(&mut v);
        v
    }

    /// Sets the IK joints' positions and updates the kinematics.
    pub fn set_joint_positions(&mut self, q: &[f64]) -> Result<(), IkError> {
        check_len("joint positions", q.len(), self.dim())?;
        check_finite("joint positions", q)?;
        let qpos = self.kin.qpos_mut();
        for (v, j) in q.iter().zip(&self.joints) {
            qpos[j.qpos] = *v;
        }
        self.kin.update();
        Ok(())
    }

    /// Integrates a joint velocity of the IK variables for `dt` (the held dofs do not move) and
    /// updates the kinematics. Allocation-free.
    pub fn integrate(&mut self, velocity: &[f64], dt: f64) -> Result<(), IkError> {
        check_len("velocity", velocity.len(), self.dim())?;
        check_finite("velocity", velocity)?;
        if !dt.is_finite() {
            return Err(IkError::Parameter {
                name: "dt",
                value: dt,
                reason: "must be finite",
            });
        }
        // Hinge and slide joints integrate linearly: this is mj_integratePos restricted to the
        // IK variables, without copying qpos.
        let qpos = self.kin.qpos_mut();
        for (v, j) in velocity.iter().zip(&self.joints) {
            qpos[j.qpos] += v * dt;
        }
        self.kin.update();
        Ok(())
    }

    /// World pose of a frame at the current configuration.
    pub fn pose(&self, frame: Frame) -> Pose {
        match frame {
            Frame::Site(s) => Pose {
                pos: self.kin.site_pos(s),
                rot: self.kin.site_mat(s),
            },
            Frame::Body(b) => Pose {
                pos: self.kin.body_pos(b),
                rot: self.kin.body_mat(b),
            },
        }
    }

    /// World-frame Jacobians of a frame restricted to the IK variables: `lin` and `ang` are
    /// 3 × dim row-major (d position/dq and angular velocity/dq). `scratch` holds the model-wide
    /// Jacobians (see [`JacobianScratch`]). Allocation-free.
    pub fn frame_jacobian(
        &self,
        frame: Frame,
        scratch: &mut JacobianScratch,
        lin: &mut [f64],
        ang: &mut [f64],
    ) {
        let nv = self.nv();
        let n = self.dim();
        scratch.ensure(nv);
        match frame {
            Frame::Site(s) => self.kin.site_jacobian(s, &mut scratch.jacp, &mut scratch.jacr),
            Frame::Body(b) => self.kin.body_jacobian(b, &mut scratch.jacp, &mut scratch.jacr),
        }
        for r in 0..3 {
            for (k, j) in self.joints.iter().enumerate() {
                lin[r * n + k] = scratch.jacp[r * nv + j.dof];
                ang[r * n + k] = scratch.jacr[r * nv + j.dof];
            }
        }
    }
}

/// Model-wide 3 × nv Jacobian buffers, reused between calls.
#[derive(Debug, Clone, Default)]
pub struct JacobianScratch {
    jacp: Vec<f64>,
    jacr: Vec<f64>,
}

impl JacobianScratch {
    pub fn new(nv: usize) -> JacobianScratch {
        JacobianScratch {
            jacp: vec![0.0; 3 * nv],
            jacr: vec![0.0; 3 * nv],
        }
    }
    fn ensure(&mut self, nv: usize) {
        if self.jacp.len() < 3 * nv {
            self.jacp.resize(3 * nv, 0.0);
            self.jacr.resize(3 * nv, 0.0);
        }
    }
}

pub(crate) fn check_len(what: &'static str, found: usize, expected: usize) -> Result<(), IkError> {
    if found != expected {
        return Err(IkError::Dimension {
            what,
            found,
            expected,
        });
    }
    Ok(())
}

pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), IkError> {
    match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        Some((index, value)) => Err(IkError::NonFinite {
            what,
            index,
            value: *value,
        }),
        None => Ok(()),
    }
}
