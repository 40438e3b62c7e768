//! The IK configuration: a scratch MjData over the composed model, restricted to a named set of
//! scalar joints (the IK variables). Every other dof (floating base, legs, gripper linkages) is
//! held at the value last given by [`Configuration::set_qpos`] / [`Configuration::set_held`].
//!
//! # Two ways to evaluate poses and Jacobians
//!
//! [`Backend::MjData`] runs MuJoCo's forward kinematics (`mj_kinematics` + `mj_comPos` on the
//! whole composed model, ~5–8 µs here) after every change of the IK joints and reads poses and
//! `mj_jac*` Jacobians from it.
//!
//! [`Backend::Chain`] (the default) uses the MjData only when the held dofs change (the
//! *reference*): there it reads each IK joint's world axis and a point on it (from the
//! Jacobian column of its dof) and the reference pose of every registered frame. With the held
//! dofs fixed, the pose of a frame is then exactly the product of exponentials
//! X(q) = Π exp(Sᵢ·(qᵢ − qᵢ⁰)) · X(q⁰) over its IK ancestors (hinge and slide joints of a tree),
//! and the Jacobian columns are the current joint screws — a few hundred flops instead of the
//! whole model's kinematics. Both backends agree to round-off (tested on the real model).
use crate::pose::skew;
use crate::{IkError, Pose};
use nalgebra::{Matrix3, Vector3};
use wbhold_sim::{Kinematics, Model};

/// The G1's 17 upper-body joints, the default IK joint set: waist yaw/roll/pitch, then per arm
/// (left, right) shoulder pitch/roll/yaw, elbow, wrist roll/pitch/yaw.
pub const G1_UPPER_BODY_JOINTS: [&str; 17] = wbhold_sim::g1::G1_UPPER_JOINTS;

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

/// A frame registered with a [`Configuration`] ([`Configuration::site`],
/// [`Configuration::body`]); valid for that configuration and its clones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame(usize);

/// How poses and Jacobians are evaluated (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// Product of exponentials over the IK joints, re-referenced from MjData when the held dofs
    /// change.
    #[default]
    Chain,
    /// MuJoCo's kinematics and Jacobians on every update.
    MjData,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FrameKind {
    Site(usize),
    Body(usize),
}

#[derive(Debug, Clone)]
struct FrameInfo {
    kind: FrameKind,
    name: String,
    /// IK joints (indices into `joints`) that move this frame.
    ancestors: Vec<usize>,
    /// The deepest of them.
    last: Option<usize>,
    /// World pose at the reference.
    reference: Pose,
}

/// Per IK joint: its place in the tree and its screw.
#[derive(Debug, Clone)]
struct ChainJoint {
    /// Body the joint belongs to.
    body: usize,
    /// Nearest IK ancestor joint.
    parent: Option<usize>,
    slide: bool,
    /// Axis and a point on it in the body's frame (constant).
    axis_local: Vector3<f64>,
    point_local: Vector3<f64>,
    /// At the reference, in the world.
    axis0: Vector3<f64>,
    point0: Vector3<f64>,
    q0: f64,
    /// Current cumulative transform Π_{ancestors and self} exp(S·Δq) (rotation, translation).
    g_rot: Matrix3<f64>,
    g_pos: Vector3<f64>,
    /// Current world axis and point (the screw at the current configuration).
    axis: Vector3<f64>,
    point: Vector3<f64>,
}

/// Kinematics over the composed model with a named joint subset as IK variables.
#[derive(Clone)]
pub struct Configuration {
    kin: Kinematics,
    qpos: Vec<f64>,
    joints: Vec<IkJoint>,
    /// For each qpos index, whether it belongs to an IK variable (for `set_held`).
    is_var_qpos: Vec<bool>,
    chain: Vec<ChainJoint>,
    /// IK joint indices sorted by dof (parents before children).
    order: Vec<usize>,
    frames: Vec<FrameInfo>,
    backend: Backend,
    /// Whether the MjData holds `qpos` (its kinematics are current).
    mj_synced: bool,
    jacp: Vec<f64>,
    jacr: Vec<f64>,
}

impl std::fmt::Debug for Configuration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Configuration")
            .field("joints", &self.joints.len())
            .field("nq", &self.kin.nq())
            .field("nv", &self.kin.nv())
            .field("backend", &self.backend)
            .finish()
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
        check_len("qpos", qpos.len(), model.nq())?;
        check_finite("qpos", qpos)?;
        let nv = model.nv();
        let mut is_var_qpos = vec![false; model.nq()];
        for j in &joints {
            is_var_qpos[j.qpos] = true;
        }
        let mut order: Vec<usize> = (0..joints.len()).collect();
        order.sort_by_key(|&i| joints[i].dof);
        let mut cfg = Configuration {
            kin: Kinematics::new(model),
            qpos: qpos.to_vec(),
            joints,
            is_var_qpos,
            chain: Vec::new(),
            order,
            frames: Vec::new(),
            backend: Backend::default(),
            mj_synced: false,
            jacp: vec![0.0; 3 * nv],
            jacr: vec![0.0; 3 * nv],
        };
        cfg.sync_mjdata();
        cfg.build_chain()?;
        cfg.refresh_reference();
        Ok(cfg)
    }

    /// Finds each IK joint's body and IK parent from the Jacobians' sparsity (a dof's column of
    /// a body's Jacobian is non-zero exactly when the dof moves the body), and its screw in the
    /// body frame.
    fn build_chain(&mut self) -> Result<(), IkError> {
        let nv = self.nv();
        let nbody = self.kin.nbody();
        let mut chain = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.iter().enumerate() {
            // Bodies come parent-first: the joint's body is the first one the dof moves.
            let mut found = None;
            for b in 1..nbody {
                self.kin.body_jacobian(b, &mut self.jacp, &mut self.jacr);
                if moves(&self.jacp, &self.jacr, nv, j.dof) {
                    found = Some(b);
                    break;
                }
            }
            let Some(body) = found else {
                return Err(IkError::NotScalarJoint(j.name.clone()));
            };
            // Here jacp/jacr are the body's Jacobians.
            let w = Vector3::new(
                self.jacr[j.dof],
                self.jacr[nv + j.dof],
                self.jacr[2 * nv + j.dof],
            );
            let v = Vector3::new(
                self.jacp[j.dof],
                self.jacp[nv + j.dof],
                self.jacp[2 * nv + j.dof],
            );
            let slide = w.norm() < 1e-12;
            let p = Vector3::from(self.kin.body_pos(body));
            let r = Matrix3::from_row_slice(&self.kin.body_mat(body));
            // Hinge: v = ω × (p − a), so a = p + ω × v is on the axis. Slide: v is the axis.
            let (axis, point) = if slide {
                (v.normalize(), p)
            } else {
                let w = w.normalize();
                (w, p + w.cross(&v))
            };
            let parent = self
                .joints
                .iter()
                .enumerate()
                .filter(|(k, o)| {
                    *k != i && o.dof < j.dof && moves(&self.jacp, &self.jacr, nv, o.dof)
                })
                .max_by_key(|(_, o)| o.dof)
                .map(|(k, _)| k);
            chain.push(ChainJoint {
                body,
                parent,
                slide,
                axis_local: r.transpose() * axis,
                point_local: r.transpose() * (point - p),
                axis0: axis,
                point0: point,
                q0: 0.0,
                g_rot: Matrix3::identity(),
                g_pos: Vector3::zeros(),
                axis,
                point,
            });
        }
        self.chain = chain;
        Ok(())
    }

    /// MjData ← qpos, kinematics updated.
    fn sync_mjdata(&mut self) {
        self.kin.qpos_mut().copy_from_slice(&self.qpos);
        self.kin.update();
        self.mj_synced = true;
    }

    /// Makes the current configuration the chain's reference (MjData must be in sync).
    fn refresh_reference(&mut self) {
        for (cj, j) in self.chain.iter_mut().zip(&self.joints) {
            let p = Vector3::from(self.kin.body_pos(cj.body));
            let r = Matrix3::from_row_slice(&self.kin.body_mat(cj.body));
            cj.axis0 = r * cj.axis_local;
            cj.point0 = p + r * cj.point_local;
            cj.q0 = self.qpos[j.qpos];
            cj.g_rot = Matrix3::identity();
            cj.g_pos = Vector3::zeros();
            cj.axis = cj.axis0;
            cj.point = cj.point0;
        }
        for f in &mut self.frames {
            f.reference = mj_pose(&self.kin, f.kind);
        }
    }

    /// Recomputes the chain's transforms for the current IK joint values.
    fn update_chain(&mut self) {
        for &i in &self.order {
            let (parent_rot, parent_pos) = match self.chain[i].parent {
                Some(p) => (self.chain[p].g_rot, self.chain[p].g_pos),
                None => (Matrix3::identity(), Vector3::zeros()),
            };
            let dq = self.qpos[self.joints[i].qpos] - self.chain[i].q0;
            let cj = &mut self.chain[i];
            cj.axis = parent_rot * cj.axis0;
            cj.point = parent_rot * cj.point0 + parent_pos;
            // exp(S·dq) in the world: x ↦ R x + t.
            let (r, t) = if cj.slide {
                (Matrix3::identity(), cj.axis0 * dq)
            } else {
                let r = rotation(&cj.axis0, dq);
                let t = cj.point0 - r * cj.point0;
                (r, t)
            };
            cj.g_rot = parent_rot * r;
            cj.g_pos = parent_rot * t + parent_pos;
        }
    }

    /// After the IK joints changed.
    fn joints_changed(&mut self) {
        match self.backend {
            Backend::Chain => {
                self.mj_synced = false;
                self.update_chain();
            }
            Backend::MjData => self.sync_mjdata(),
        }
    }

    pub fn model(&self) -> &Model {
        self.kin.model()
    }
    /// The scratch kinematics, brought up to date with the configuration first.
    pub fn kinematics(&mut self) -> &Kinematics {
        if !self.mj_synced {
            self.sync_mjdata();
        }
        &self.kin
    }
    pub fn backend(&self) -> Backend {
        self.backend
    }
    pub fn set_backend(&mut self, backend: Backend) {
        self.backend = backend;
        if !self.mj_synced {
            self.sync_mjdata();
        }
        // Re-reference at the current state: both backends then start in agreement.
        self.refresh_reference();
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
    pub fn nq(&self) -> usize {
        self.kin.nq()
    }
    /// Index of a joint in the IK variables.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Registers a site by name (idempotent).
    pub fn site(&mut self, name: &str) -> Result<Frame, IkError> {
        let id = self.kin.site_id(name)?;
        Ok(self.register(FrameKind::Site(id), name))
    }
    /// Registers a body (its frame origin) by name (idempotent).
    pub fn body(&mut self, name: &str) -> Result<Frame, IkError> {
        let id = self.kin.body_id(name)?;
        Ok(self.register(FrameKind::Body(id), name))
    }

    fn register(&mut self, kind: FrameKind, name: &str) -> Frame {
        if let Some(i) = self.frames.iter().position(|f| f.kind == kind) {
            return Frame(i);
        }
        if !self.mj_synced {
            self.sync_mjdata();
            self.refresh_reference();
        }
        let nv = self.nv();
        match kind {
            FrameKind::Site(s) => self.kin.site_jacobian(s, &mut self.jacp, &mut self.jacr),
            FrameKind::Body(b) => self.kin.body_jacobian(b, &mut self.jacp, &mut self.jacr),
        }
        let ancestors: Vec<usize> = (0..self.joints.len())
            .filter(|&k| moves(&self.jacp, &self.jacr, nv, self.joints[k].dof))
            .collect();
        let last = ancestors
            .iter()
            .copied()
            .max_by_key(|&k| self.joints[k].dof);
        self.frames.push(FrameInfo {
            kind,
            name: name.to_string(),
            ancestors,
            last,
            reference: mj_pose(&self.kin, kind),
        });
        Frame(self.frames.len() - 1)
    }

    /// `site `name`` / `body `name``, for messages.
    pub fn frame_label(&self, frame: Frame) -> String {
        let f = &self.frames[frame.0];
        match f.kind {
            FrameKind::Site(_) => format!("site `{}`", f.name),
            FrameKind::Body(_) => format!("body `{}`", f.name),
        }
    }

    /// The IK joints (indices into [`Configuration::joints`]) that move `frame`.
    ///
    /// # Panics
    /// If `frame` was not registered with this configuration.
    pub fn frame_joints(&self, frame: Frame) -> &[usize] {
        &self.frames[frame.0].ancestors
    }

    /// Whether `frame` was registered with this configuration (or the one it was cloned from).
    pub fn has_frame(&self, frame: Frame) -> bool {
        frame.0 < self.frames.len()
    }

    /// The full qpos (nq).
    pub fn qpos(&self) -> &[f64] {
        &self.qpos
    }

    /// Sets the whole configuration (nq values, e.g. the measured state) and re-references.
    pub fn set_qpos(&mut self, qpos: &[f64]) -> Result<(), IkError> {
        check_len("qpos", qpos.len(), self.nq())?;
        check_finite("qpos", qpos)?;
        self.qpos.copy_from_slice(qpos);
        self.sync_mjdata();
        self.refresh_reference();
        Ok(())
    }

    /// Sets every qpos value *outside* the IK joint set from a measured full qpos (floating
    /// base, legs, grippers), keeping the IK joints where they are, and re-references.
    pub fn set_held(&mut self, qpos: &[f64]) -> Result<(), IkError> {
        check_len("qpos", qpos.len(), self.nq())?;
        check_finite("qpos", qpos)?;
        for ((dst, src), var) in self.qpos.iter_mut().zip(qpos).zip(&self.is_var_qpos) {
            if !var {
                *dst = *src;
            }
        }
        self.sync_mjdata();
        self.refresh_reference();
        Ok(())
    }

    /// Writes the IK joints' positions into `out` (length [`Configuration::dim`]).
    pub fn joint_positions(&self, out: &mut [f64]) {
        for (o, j) in out.iter_mut().zip(&self.joints) {
            *o = self.qpos[j.qpos];
        }
    }

    /// The IK joints' positions (allocates).
    pub fn joint_positions_vec(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.dim()];
        self.joint_positions(&mut v);
        v
    }

    /// Sets the IK joints' positions.
    pub fn set_joint_positions(&mut self, q: &[f64]) -> Result<(), IkError> {
        check_len("joint positions", q.len(), self.dim())?;
        check_finite("joint positions", q)?;
        for (v, j) in q.iter().zip(&self.joints) {
            self.qpos[j.qpos] = *v;
        }
        self.joints_changed();
        Ok(())
    }

    /// Integrates a joint velocity of the IK variables for `dt` (the held dofs do not move).
    /// Hinge and slide joints integrate linearly, so this is `mj_integratePos` restricted to
    /// the IK variables. Allocation-free.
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
        for (v, j) in velocity.iter().zip(&self.joints) {
            self.qpos[j.qpos] += v * dt;
        }
        self.joints_changed();
        Ok(())
    }

    /// World pose of a frame at the current configuration.
    ///
    /// # Panics
    /// If `frame` was not registered with this configuration (a programming error).
    pub fn pose(&self, frame: Frame) -> Pose {
        let f = &self.frames[frame.0];
        match self.backend {
            Backend::MjData => mj_pose(&self.kin, f.kind),
            Backend::Chain => match f.last {
                None => f.reference,
                Some(k) => {
                    let cj = &self.chain[k];
                    let r0 = f.reference.r();
                    let p0 = f.reference.p();
                    Pose::from_na(&(cj.g_rot * p0 + cj.g_pos), &(cj.g_rot * r0))
                }
            },
        }
    }

    /// World-frame Jacobians of a frame restricted to the IK variables: `lin` and `ang` are
    /// 3 × dim row-major (d position/dq and angular velocity/dq). Allocation-free.
    ///
    /// # Panics
    /// If `frame` was not registered with this configuration, or a buffer is shorter than
    /// 3 × dim (programming errors).
    pub fn frame_jacobian(
        &self,
        frame: Frame,
        scratch: &mut JacobianScratch,
        lin: &mut [f64],
        ang: &mut [f64],
    ) {
        let n = self.dim();
        assert!(lin.len() >= 3 * n && ang.len() >= 3 * n);
        let f = &self.frames[frame.0];
        match self.backend {
            Backend::MjData => {
                let nv = self.nv();
                scratch.ensure(nv);
                match f.kind {
                    FrameKind::Site(s) => {
                        self.kin
                            .site_jacobian(s, &mut scratch.jacp, &mut scratch.jacr)
                    }
                    FrameKind::Body(b) => {
                        self.kin
                            .body_jacobian(b, &mut scratch.jacp, &mut scratch.jacr)
                    }
                }
                for r in 0..3 {
                    for (k, j) in self.joints.iter().enumerate() {
                        lin[r * n + k] = scratch.jacp[r * nv + j.dof];
                        ang[r * n + k] = scratch.jacr[r * nv + j.dof];
                    }
                }
            }
            Backend::Chain => {
                lin[..3 * n].iter_mut().for_each(|v| *v = 0.0);
                ang[..3 * n].iter_mut().for_each(|v| *v = 0.0);
                if f.ancestors.is_empty() {
                    return;
                }
                let p = Vector3::from(self.pose(frame).pos);
                for &k in &f.ancestors {
                    let cj = &self.chain[k];
                    let (l, a) = if cj.slide {
                        (cj.axis, Vector3::zeros())
                    } else {
                        (cj.axis.cross(&(p - cj.point)), cj.axis)
                    };
                    for r in 0..3 {
                        lin[r * n + k] = l[r];
                        ang[r * n + k] = a[r];
                    }
                }
            }
        }
    }
}

/// Whether column `dof` of a 3 × nv Jacobian pair is non-zero.
fn moves(jacp: &[f64], jacr: &[f64], nv: usize, dof: usize) -> bool {
    (0..3).any(|r| jacp[r * nv + dof] != 0.0 || jacr[r * nv + dof] != 0.0)
}

fn mj_pose(kin: &Kinematics, kind: FrameKind) -> Pose {
    match kind {
        FrameKind::Site(s) => Pose {
            pos: kin.site_pos(s),
            rot: kin.site_mat(s),
        },
        FrameKind::Body(b) => Pose {
            pos: kin.body_pos(b),
            rot: kin.body_mat(b),
        },
    }
}

/// Rotation by `angle` about the unit `axis` (Rodrigues).
fn rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = skew(axis);
    Matrix3::identity() + s * k + (1.0 - c) * (k * k)
}

/// Model-wide 3 × nv Jacobian buffers, reused between calls (used by [`Backend::MjData`]).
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
