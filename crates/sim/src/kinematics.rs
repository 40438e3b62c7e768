//! Scratch model data for kinematics, Jacobians and inverse dynamics, apart from the simulation's
//! own MjData (the IK and the feedforward evaluate configurations the robot is not in).
//! Every call writes into caller-owned buffers: nothing allocates after construction.
use crate::model::Model;
use mujoco_rs::mujoco_c;
use mujoco_rs::prelude::*;
use std::sync::Arc;

/// A second MjData on the same model.
pub struct Kinematics {
    model: Model,
    data: MjData<Arc<MjModel>>,
}

impl std::fmt::Debug for Kinematics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kinematics")
            .field("model", &self.model)
            .finish()
    }
}

impl std::ops::Deref for Kinematics {
    type Target = Model;
    fn deref(&self) -> &Model {
        &self.model
    }
}

impl Clone for Kinematics {
    fn clone(&self) -> Self {
        let mut k = Kinematics::new(&self.model);
        k.qpos_mut().copy_from_slice(self.qpos());
        k.qvel_mut().copy_from_slice(self.qvel());
        k.update();
        k
    }
}

impl Kinematics {
    /// Scratch data at the model's reference configuration (qpos0), kinematics computed.
    pub fn new(model: &Model) -> Kinematics {
        let mut k = Kinematics {
            model: model.clone(),
            data: MjData::new(model.inner.clone()),
        };
        k.update();
        k
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn qpos(&self) -> &[f64] {
        self.data.qpos()
    }
    pub fn qpos_mut(&mut self) -> &mut [f64] {
        self.data.qpos_mut()
    }
    pub fn qvel(&self) -> &[f64] {
        self.data.qvel()
    }
    pub fn qvel_mut(&mut self) -> &mut [f64] {
        self.data.qvel_mut()
    }
    pub fn qacc_mut(&mut self) -> &mut [f64] {
        self.data.qacc_mut()
    }

    /// Forward kinematics and CoM positions for the current qpos (what Jacobians need).
    pub fn update(&mut self) {
        let m: *const mujoco_c::mjModel = self.model.inner.ffi();
        // SAFETY: model and data belong together (same Arc); the data is exclusively borrowed.
        unsafe {
            let d = self.data.ffi_mut();
            mujoco_c::mj_kinematics(m, d);
            mujoco_c::mj_comPos(m, d);
        }
    }

    pub fn body_pos(&self, body: usize) -> [f64; 3] {
        self.data.xpos()[body]
    }
    pub fn body_quat(&self, body: usize) -> [f64; 4] {
        self.data.xquat()[body]
    }
    /// Row-major world rotation of a body.
    pub fn body_mat(&self, body: usize) -> [f64; 9] {
        self.data.xmat()[body]
    }
    pub fn site_pos(&self, site: usize) -> [f64; 3] {
        self.data.site_xpos()[site]
    }
    /// Row-major world rotation of a site.
    pub fn site_mat(&self, site: usize) -> [f64; 9] {
        self.data.site_xmat()[site]
    }

    /// Translational and rotational Jacobians (3 × nv each, row-major) of a site, at the last
    /// [`Kinematics::update`].
    ///
    /// # Panics
    /// If a buffer is shorter than 3·nv (a programming error, not an input one).
    pub fn site_jacobian(&self, site: usize, jacp: &mut [f64], jacr: &mut [f64]) {
        let nv = self.nv();
        assert!(
            jacp.len() >= 3 * nv
                && jacr.len() >= 3 * nv
                && site < self.model.inner.ffi().nsite as usize
        );
        // SAFETY: buffers hold 3·nv values, the site id is in range, model and data match.
        unsafe {
            mujoco_c::mj_jacSite(
                self.model.inner.ffi(),
                self.data.ffi(),
                jacp.as_mut_ptr(),
                jacr.as_mut_ptr(),
                site as i32,
            );
        }
    }

    /// Translational and rotational Jacobians (3 × nv each, row-major) of a body's frame origin.
    ///
    /// # Panics
    /// If a buffer is shorter than 3·nv.
    pub fn body_jacobian(&self, body: usize, jacp: &mut [f64], jacr: &mut [f64]) {
        let nv = self.nv();
        assert!(jacp.len() >= 3 * nv && jacr.len() >= 3 * nv && body < self.nbody());
        // SAFETY: as in site_jacobian.
        unsafe {
            mujoco_c::mj_jacBody(
                self.model.inner.ffi(),
                self.data.ffi(),
                jacp.as_mut_ptr(),
                jacr.as_mut_ptr(),
                body as i32,
            );
        }
    }

    /// qpos ← qpos ⊕ qvel·dt (quaternion-aware, mj_integratePos) on a caller-owned vector.
    ///
    /// # Panics
    /// If the lengths are not nq and nv.
    pub fn integrate(&self, qpos: &mut [f64], qvel: &[f64], dt: f64) {
        assert!(qpos.len() == self.nq() && qvel.len() == self.nv());
        // SAFETY: lengths checked above.
        unsafe {
            mujoco_c::mj_integratePos(self.model.inner.ffi(), qpos.as_mut_ptr(), qvel.as_ptr(), dt);
        }
    }

    /// Rigid-body inverse dynamics at the scratch state without constraints or collisions:
    /// M(q)·q̈ + C(q, q̇)·q̇ + G(q), rotor armature included, into `out` (length nv). Recomputes
    /// kinematics and CoM velocities from qpos/qvel first; costs no collision detection.
    ///
    /// # Panics
    /// If `out` is not nv long.
    pub fn rne(&mut self, out: &mut [f64]) {
        assert!(out.len() == self.nv());
        let m: *const mujoco_c::mjModel = self.model.inner.ffi();
        // SAFETY: model and data match; `out` holds nv values.
        unsafe {
            let d = self.data.ffi_mut();
            mujoco_c::mj_kinematics(m, d);
            mujoco_c::mj_comPos(m, d);
            mujoco_c::mj_comVel(m, d);
            mujoco_c::mj_rne(m, d, 1, out.as_mut_ptr());
        }
        let arm = self.model.inner.dof_armature();
        for ((o, a), qa) in out.iter_mut().zip(arm).zip(self.data.qacc()) {
            *o += a * qa;
        }
    }

    /// Inverse dynamics at the scratch state (qpos, qvel, qacc): the generalized forces
    /// M(q)·q̈ + C(q, q̇)·q̇ + G(q) (plus passive and constraint terms MuJoCo includes) into `out`.
    ///
    /// # Panics
    /// If `out` is not nv long.
    pub fn inverse_dynamics(&mut self, out: &mut [f64]) {
        assert!(out.len() == self.nv());
        let m: *const mujoco_c::mjModel = self.model.inner.ffi();
        // SAFETY: model and data match; the data is exclusively borrowed.
        unsafe { mujoco_c::mj_inverse(m, self.data.ffi_mut()) };
        out.copy_from_slice(self.data.qfrc_inverse());
    }
}
