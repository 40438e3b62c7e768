//! Tasks: each gives an error e(q) and its Jacobian J = ∂e/∂Δq over the IK variables, so
//! e(q ⊕ Δq) ≈ e(q) + J·Δq. The IK asks every task for J·Δq = −gain·e(q) in the weighted
//! least-squares sense (mink's convention): with W = diag(weights) and r = W·gain·e the task adds
//!
//! ½‖W·J·Δq + r‖² + ½·μ‖Δq‖², μ = lm_damping·‖r‖²  (Levenberg–Marquardt damping)
//!
//! to the QP objective, i.e. H += JᵀW²J + μI and c += JᵀW·r. Weights multiply the residual (they
//! enter the objective squared), as mink's `cost`.
use crate::configuration::{Frame, JacobianScratch, check_finite, check_len};
use crate::pose::{left_jacobian_inverse, log_so3, skew};
use crate::{Configuration, IkError, Objective, Pose};
use nalgebra::{Matrix3, Vector3};

/// Tracking errors of a frame task at its last evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameError {
    /// Position error (m), `None` if the task has no position cost.
    pub position: Option<f64>,
    /// Orientation error (rad), `None` if the task has no orientation cost.
    pub orientation: Option<f64>,
}

/// A weighted least-squares objective term (see the module docs).
pub trait Task {
    /// Number of error rows.
    fn dim(&self) -> usize;
    /// Writes e(q) (`dim` values) and J (`dim` × n row-major, n = `cfg.dim()`) at `cfg`.
    fn compute(
        &mut self,
        cfg: &Configuration,
        error: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), IkError>;
    /// Per-row weights (`dim` values).
    fn weights(&self) -> &[f64];
    /// Fraction of the error removed per step, in (0, 1].
    fn gain(&self) -> f64;
    /// Levenberg–Marquardt damping coefficient (≥ 0).
    fn lm_damping(&self) -> f64;

    /// Adds this task's term to the objective. The default goes through [`Task::compute`] with
    /// the objective's scratch buffers; tasks override it with a faster path.
    fn add_objective(&mut self, cfg: &Configuration, obj: &mut Objective) -> Result<(), IkError> {
        let (m, n) = (self.dim(), cfg.dim());
        let mut scratch = obj.take_scratch(m, n);
        let res = self.compute(cfg, &mut scratch.0[..m], &mut scratch.1[..m * n]);
        if res.is_ok() {
            obj.add_rows(
                &scratch.1[..m * n],
                &scratch.0[..m],
                self.weights(),
                self.gain(),
                self.lm_damping(),
            );
        }
        obj.put_scratch(scratch);
        res
    }

    /// Tracking errors, for frame tasks (used by the converge helper).
    fn frame_error(&self) -> Option<FrameError> {
        None
    }

    /// For frame tasks: the tracked frame and the frame the target is expressed in (`None`:
    /// the world). The converge helper's restarts use them to re-seed only the joints of the
    /// frames that are off target.
    fn frames(&self) -> Option<(Frame, Option<Frame>)> {
        None
    }
}

fn check_gain(gain: f64) -> Result<(), IkError> {
    if !(gain.is_finite() && gain > 0.0 && gain <= 1.0) {
        return Err(IkError::Parameter {
            name: "gain",
            value: gain,
            reason: "must be in (0, 1]",
        });
    }
    Ok(())
}

fn check_nonneg(name: &'static str, v: f64) -> Result<(), IkError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(IkError::Parameter {
            name,
            value: v,
            reason: "must be finite and ≥ 0",
        });
    }
    Ok(())
}

/// Pose tracking of a site or body in the world frame: position rows (world x, y, z) then
/// orientation rows (rotation vector log(R·R_targetᵀ), world frame).
///
/// Defaults: position cost 1, orientation cost 1, gain 1, LM damping 0.
#[derive(Debug, Clone)]
pub struct FrameTask {
    frame: Frame,
    root: Option<Frame>,
    target: Option<Pose>,
    weights: [f64; 6],
    gain: f64,
    lm_damping: f64,
    err: [f64; 6],
    jac: Vec<f64>,
    lin: Vec<f64>,
    ang: Vec<f64>,
    root_lin: Vec<f64>,
    root_ang: Vec<f64>,
    scratch: JacobianScratch,
    last: Option<FrameError>,
}

impl FrameTask {
    /// A world-frame task on `frame` (no target yet).
    pub fn new(cfg: &Configuration, frame: Frame) -> Result<FrameTask, IkError> {
        if !cfg.has_frame(frame) {
            return Err(IkError::UnknownFrame);
        }
        let n = cfg.dim();
        Ok(FrameTask {
            frame,
            root: None,
            target: None,
            weights: [1.0; 6],
            gain: 1.0,
            lm_damping: 0.0,
            err: [0.0; 6],
            jac: vec![0.0; 6 * n],
            lin: vec![0.0; 3 * n],
            ang: vec![0.0; 3 * n],
            root_lin: vec![0.0; 3 * n],
            root_ang: vec![0.0; 3 * n],
            scratch: JacobianScratch::new(cfg.nv()),
            last: None,
        })
    }

    /// Builder: position and orientation costs (≥ 0).
    pub fn with_costs(mut self, position: f64, orientation: f64) -> Result<FrameTask, IkError> {
        self.set_position_cost(position)?;
        self.set_orientation_cost(orientation)?;
        Ok(self)
    }
    /// Builder: gain in (0, 1].
    pub fn with_gain(mut self, gain: f64) -> Result<FrameTask, IkError> {
        self.set_gain(gain)?;
        Ok(self)
    }
    /// Builder: Levenberg–Marquardt damping (≥ 0).
    pub fn with_lm_damping(mut self, lm: f64) -> Result<FrameTask, IkError> {
        self.set_lm_damping(lm)?;
        Ok(self)
    }

    pub fn set_position_cost(&mut self, cost: f64) -> Result<(), IkError> {
        check_nonneg("position cost", cost)?;
        self.weights[..3].iter_mut().for_each(|w| *w = cost);
        Ok(())
    }
    pub fn set_orientation_cost(&mut self, cost: f64) -> Result<(), IkError> {
        check_nonneg("orientation cost", cost)?;
        self.weights[3..].iter_mut().for_each(|w| *w = cost);
        Ok(())
    }
    pub fn set_gain(&mut self, gain: f64) -> Result<(), IkError> {
        check_gain(gain)?;
        self.gain = gain;
        Ok(())
    }
    pub fn set_lm_damping(&mut self, lm: f64) -> Result<(), IkError> {
        check_nonneg("lm_damping", lm)?;
        self.lm_damping = lm;
        Ok(())
    }
    pub fn frame(&self) -> Frame {
        self.frame
    }
    /// The frame the target is expressed in (`None`: the world).
    pub fn root(&self) -> Option<Frame> {
        self.root
    }

    /// Sets the target pose (in the world for a [`FrameTask`], in the root frame for a
    /// [`RelativeFrameTask`]).
    pub fn set_target(&mut self, target: Pose) -> Result<(), IkError> {
        check_finite("target position", &target.pos)?;
        check_finite("target rotation", &target.rot)?;
        self.target = Some(target);
        Ok(())
    }
    pub fn target(&self) -> Option<&Pose> {
        self.target.as_ref()
    }
    /// Targets the frame's current pose (relative to the root for a relative task).
    pub fn set_target_from_configuration(&mut self, cfg: &Configuration) {
        self.target = Some(self.current_pose(cfg));
    }

    /// The frame's pose at `cfg` in the target's frame (world or root).
    pub fn current_pose(&self, cfg: &Configuration) -> Pose {
        let pose = cfg.pose(self.frame);
        match self.root {
            Some(root) => pose.relative_to(&cfg.pose(root)),
            None => pose,
        }
    }

    fn evaluate(&mut self, cfg: &Configuration) -> Result<(), IkError> {
        let n = cfg.dim();
        check_len("frame task Jacobian", self.jac.len(), 6 * n)?;
        let Some(target) = self.target else {
            self.last = None;
            return Err(IkError::NoTarget(cfg.frame_label(self.frame)));
        };
        let pose = cfg.pose(self.frame);
        cfg.frame_jacobian(self.frame, &mut self.scratch, &mut self.lin, &mut self.ang);
        let (p, r) = (pose.p(), pose.r());
        let (p_rel, r_rel) = match self.root {
            None => {
                self.jac[..3 * n].copy_from_slice(&self.lin);
                (p, r)
            }
            Some(root) => {
                let rp = cfg.pose(root);
                cfg.frame_jacobian(
                    root,
                    &mut self.scratch,
                    &mut self.root_lin,
                    &mut self.root_ang,
                );
                let rbt = rp.r().transpose();
                let d = p - rp.p();
                let dx = skew(&d);
                for k in 0..n {
                    let col = |m: &[f64]| Vector3::new(m[k], m[n + k], m[2 * n + k]);
                    let jl =
                        rbt * (col(&self.lin) - col(&self.root_lin) + dx * col(&self.root_ang));
                    let ja = rbt * (col(&self.ang) - col(&self.root_ang));
                    for row in 0..3 {
                        self.jac[row * n + k] = jl[row];
                        self.ang[row * n + k] = ja[row];
                    }
                }
                (rbt * d, rbt * r)
            }
        };
        let e_p = p_rel - target.p();
        let r_err: Matrix3<f64> = r_rel * target.r().transpose();
        let phi = log_so3(&r_err);
        let jinv = left_jacobian_inverse(&phi);
        for k in 0..n {
            let ja = Vector3::new(self.ang[k], self.ang[n + k], self.ang[2 * n + k]);
            let jr = jinv * ja;
            for row in 0..3 {
                self.jac[(3 + row) * n + k] = jr[row];
            }
        }
        self.err[..3].copy_from_slice(e_p.as_slice());
        self.err[3..].copy_from_slice(phi.as_slice());
        if self.err.iter().chain(&self.jac).any(|v| !v.is_finite()) {
            return Err(IkError::NonFiniteResult("frame task error or Jacobian"));
        }
        self.last = Some(FrameError {
            position: (self.weights[0] > 0.0).then(|| e_p.norm()),
            orientation: (self.weights[3] > 0.0).then(|| phi.norm()),
        });
        Ok(())
    }
}

impl Task for FrameTask {
    fn dim(&self) -> usize {
        6
    }
    fn compute(
        &mut self,
        cfg: &Configuration,
        error: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), IkError> {
        check_len("frame task error", error.len(), 6)?;
        check_len("frame task Jacobian", jacobian.len(), 6 * cfg.dim())?;
        self.evaluate(cfg)?;
        error.copy_from_slice(&self.err);
        jacobian.copy_from_slice(&self.jac);
        Ok(())
    }
    fn weights(&self) -> &[f64] {
        &self.weights
    }
    fn gain(&self) -> f64 {
        self.gain
    }
    fn lm_damping(&self) -> f64 {
        self.lm_damping
    }
    fn add_objective(&mut self, cfg: &Configuration, obj: &mut Objective) -> Result<(), IkError> {
        self.evaluate(cfg)?;
        obj.add_rows(
            &self.jac,
            &self.err,
            &self.weights,
            self.gain,
            self.lm_damping,
        );
        Ok(())
    }
    fn frame_error(&self) -> Option<FrameError> {
        self.last
    }
    fn frames(&self) -> Option<(Frame, Option<Frame>)> {
        Some((self.frame, self.root))
    }
}

/// Pose tracking of a frame relative to another one (the local mode): the target is expressed
/// in the root frame (e.g. `pelvis` or `torso_link`), so it moves with the root. Errors and
/// Jacobian rows are in the root frame; the root's own motion through the IK joints (e.g. the
/// waist moving `torso_link`) is part of the Jacobian. All of [`FrameTask`]'s setters apply
/// (through `Deref`).
#[derive(Debug, Clone)]
pub struct RelativeFrameTask(FrameTask);

impl RelativeFrameTask {
    pub fn new(
        cfg: &Configuration,
        frame: Frame,
        root: Frame,
    ) -> Result<RelativeFrameTask, IkError> {
        if !cfg.has_frame(root) {
            return Err(IkError::UnknownFrame);
        }
        let mut t = FrameTask::new(cfg, frame)?;
        t.root = Some(root);
        Ok(RelativeFrameTask(t))
    }
    /// Builder: position and orientation costs (≥ 0).
    pub fn with_costs(self, position: f64, orientation: f64) -> Result<Self, IkError> {
        Ok(RelativeFrameTask(self.0.with_costs(position, orientation)?))
    }
    /// Builder: gain in (0, 1].
    pub fn with_gain(self, gain: f64) -> Result<Self, IkError> {
        Ok(RelativeFrameTask(self.0.with_gain(gain)?))
    }
    /// Builder: Levenberg–Marquardt damping (≥ 0).
    pub fn with_lm_damping(self, lm: f64) -> Result<Self, IkError> {
        Ok(RelativeFrameTask(self.0.with_lm_damping(lm)?))
    }
}

impl std::ops::Deref for RelativeFrameTask {
    type Target = FrameTask;
    fn deref(&self) -> &FrameTask {
        &self.0
    }
}
impl std::ops::DerefMut for RelativeFrameTask {
    fn deref_mut(&mut self) -> &mut FrameTask {
        &mut self.0
    }
}

impl Task for RelativeFrameTask {
    fn dim(&self) -> usize {
        6
    }
    fn compute(
        &mut self,
        cfg: &Configuration,
        error: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), IkError> {
        self.0.compute(cfg, error, jacobian)
    }
    fn weights(&self) -> &[f64] {
        &self.0.weights
    }
    fn gain(&self) -> f64 {
        self.0.gain
    }
    fn lm_damping(&self) -> f64 {
        self.0.lm_damping
    }
    fn add_objective(&mut self, cfg: &Configuration, obj: &mut Objective) -> Result<(), IkError> {
        self.0.add_objective(cfg, obj)
    }
    fn frame_error(&self) -> Option<FrameError> {
        self.0.last
    }
    fn frames(&self) -> Option<(Frame, Option<Frame>)> {
        Some((self.0.frame, self.0.root))
    }
}

/// Nominal joint pose: e = q − q_nominal over the IK variables, J = I.
///
/// Defaults: cost 1 on every joint, gain 1, LM damping 0; the target is the configuration the
/// task was made from.
#[derive(Debug, Clone)]
pub struct PostureTask {
    target: Vec<f64>,
    weights: Vec<f64>,
    gain: f64,
    lm_damping: f64,
    q: Vec<f64>,
    err: Vec<f64>,
}

impl PostureTask {
    pub fn new(cfg: &Configuration) -> PostureTask {
        let n = cfg.dim();
        PostureTask {
            target: cfg.joint_positions_vec(),
            weights: vec![1.0; n],
            gain: 1.0,
            lm_damping: 0.0,
            q: vec![0.0; n],
            err: vec![0.0; n],
        }
    }
    /// Builder: one cost for every joint.
    pub fn with_cost(mut self, cost: f64) -> Result<PostureTask, IkError> {
        self.set_cost(cost)?;
        Ok(self)
    }
    pub fn set_cost(&mut self, cost: f64) -> Result<(), IkError> {
        check_nonneg("posture cost", cost)?;
        self.weights.iter_mut().for_each(|w| *w = cost);
        Ok(())
    }
    /// Per-joint costs (length n).
    pub fn set_costs(&mut self, costs: &[f64]) -> Result<(), IkError> {
        check_len("posture costs", costs.len(), self.weights.len())?;
        for c in costs {
            check_nonneg("posture cost", *c)?;
        }
        self.weights.copy_from_slice(costs);
        Ok(())
    }
    pub fn set_gain(&mut self, gain: f64) -> Result<(), IkError> {
        check_gain(gain)?;
        self.gain = gain;
        Ok(())
    }
    pub fn set_lm_damping(&mut self, lm: f64) -> Result<(), IkError> {
        check_nonneg("lm_damping", lm)?;
        self.lm_damping = lm;
        Ok(())
    }
    /// Nominal joint positions (length n, IK-variable order).
    pub fn set_target(&mut self, q: &[f64]) -> Result<(), IkError> {
        check_len("posture target", q.len(), self.target.len())?;
        check_finite("posture target", q)?;
        self.target.copy_from_slice(q);
        Ok(())
    }
    pub fn set_target_from_configuration(&mut self, cfg: &Configuration) {
        cfg.joint_positions(&mut self.target);
    }
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    fn evaluate(&mut self, cfg: &Configuration) -> Result<(), IkError> {
        check_len("posture task", self.target.len(), cfg.dim())?;
        cfg.joint_positions(&mut self.q);
        for ((e, q), t) in self.err.iter_mut().zip(&self.q).zip(&self.target) {
            *e = q - t;
        }
        Ok(())
    }
}

impl Task for PostureTask {
    fn dim(&self) -> usize {
        self.target.len()
    }
    fn compute(
        &mut self,
        cfg: &Configuration,
        error: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), IkError> {
        let n = self.target.len();
        check_len("posture task error", error.len(), n)?;
        check_len("posture task Jacobian", jacobian.len(), n * n)?;
        self.evaluate(cfg)?;
        error.copy_from_slice(&self.err);
        jacobian.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            jacobian[i * n + i] = 1.0;
        }
        Ok(())
    }
    fn weights(&self) -> &[f64] {
        &self.weights
    }
    fn gain(&self) -> f64 {
        self.gain
    }
    fn lm_damping(&self) -> f64 {
        self.lm_damping
    }
    fn add_objective(&mut self, cfg: &Configuration, obj: &mut Objective) -> Result<(), IkError> {
        self.evaluate(cfg)?;
        obj.add_diagonal(&self.weights, Some(&self.err), self.gain, self.lm_damping);
        Ok(())
    }
}

/// Joint-velocity damping: e = 0, J = I, so the term is ½‖W·Δq‖² (it regularises the step
/// without pulling anywhere).
#[derive(Debug, Clone)]
pub struct DampingTask {
    weights: Vec<f64>,
}

impl DampingTask {
    pub fn new(cfg: &Configuration, cost: f64) -> Result<DampingTask, IkError> {
        check_nonneg("damping cost", cost)?;
        Ok(DampingTask {
            weights: vec![cost; cfg.dim()],
        })
    }
    /// Per-joint costs (length n).
    pub fn set_costs(&mut self, costs: &[f64]) -> Result<(), IkError> {
        check_len("damping costs", costs.len(), self.weights.len())?;
        for c in costs {
            check_nonneg("damping cost", *c)?;
        }
        self.weights.copy_from_slice(costs);
        Ok(())
    }
}

impl Task for DampingTask {
    fn dim(&self) -> usize {
        self.weights.len()
    }
    fn compute(
        &mut self,
        cfg: &Configuration,
        error: &mut [f64],
        jacobian: &mut [f64],
    ) -> Result<(), IkError> {
        let n = self.weights.len();
        check_len("damping task", n, cfg.dim())?;
        check_len("damping task error", error.len(), n)?;
        check_len("damping task Jacobian", jacobian.len(), n * n)?;
        error.iter_mut().for_each(|v| *v = 0.0);
        jacobian.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            jacobian[i * n + i] = 1.0;
        }
        Ok(())
    }
    fn weights(&self) -> &[f64] {
        &self.weights
    }
    fn gain(&self) -> f64 {
        1.0
    }
    fn lm_damping(&self) -> f64 {
        0.0
    }
    fn add_objective(&mut self, cfg: &Configuration, obj: &mut Objective) -> Result<(), IkError> {
        check_len("damping task", self.weights.len(), cfg.dim())?;
        obj.add_diagonal(&self.weights, None, 1.0, 0.0);
        Ok(())
    }
}
