//! Stacking tasks and limits into the box QP, solving it, and the converge loop.
use crate::configuration::check_len;
use crate::qp::{BoxQp, BoxQpSolver, QpSolver, QpStats};
use crate::{Configuration, IkError, Limit, Task};

/// The QP objective ½ Δqᵀ H Δq + cᵀ Δq being assembled from the tasks. `h` is n × n
/// row-major; between [`Objective::reset`] and [`Objective::symmetrize`] only its upper
/// triangle (j ≥ i) is filled.
#[derive(Debug, Clone)]
pub struct Objective {
    n: usize,
    h: Vec<f64>,
    c: Vec<f64>,
    merit: f64,
    scratch: (Vec<f64>, Vec<f64>),
}

impl Objective {
    pub fn new(n: usize) -> Objective {
        Objective {
            n,
            h: vec![0.0; n * n],
            c: vec![0.0; n],
            merit: 0.0,
            scratch: (Vec::new(), Vec::new()),
        }
    }
    pub fn dim(&self) -> usize {
        self.n
    }
    pub fn reset(&mut self) {
        self.h.iter_mut().for_each(|v| *v = 0.0);
        self.c.iter_mut().for_each(|v| *v = 0.0);
        self.merit = 0.0;
    }
    /// Σ‖W·e‖² over the tasks added since the last reset: the nonlinear cost the IK descends
    /// (used by the line search of [`IkSolver::converge`]).
    pub fn merit(&self) -> f64 {
        self.merit
    }
    pub fn h(&self) -> &[f64] {
        &self.h
    }
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// Adds ½‖W(JΔq + gain·e)‖² + ½μ‖Δq‖², μ = lm·‖W·gain·e‖², for dense rows `jac` (m × n).
    pub fn add_rows(&mut self, jac: &[f64], err: &[f64], weights: &[f64], gain: f64, lm: f64) {
        let n = self.n;
        let mut r2 = 0.0;
        for (r, (&e, &w)) in err.iter().zip(weights).enumerate() {
            if w == 0.0 {
                continue;
            }
            let row = &jac[r * n..(r + 1) * n];
            let w2 = w * w;
            let res = gain * e;
            r2 += w2 * res * res;
            self.merit += w2 * e * e;
            for i in 0..n {
                let ai = w2 * row[i];
                if ai == 0.0 {
                    continue;
                }
                self.c[i] += ai * res;
                for (hij, rj) in self.h[i * n + i..(i + 1) * n].iter_mut().zip(&row[i..]) {
                    *hij += ai * rj;
                }
            }
        }
        let mu = lm * r2;
        if mu != 0.0 {
            for i in 0..n {
                self.h[i * n + i] += mu;
            }
        }
    }

    /// Adds a task with J = I: ½‖W(Δq + gain·e)‖² + ½μ‖Δq‖² (`err = None`: e = 0).
    pub fn add_diagonal(&mut self, weights: &[f64], err: Option<&[f64]>, gain: f64, lm: f64) {
        let n = self.n;
        let mut r2 = 0.0;
        for (i, &w) in weights.iter().enumerate().take(n) {
            let w2 = w * w;
            self.h[i * n + i] += w2;
            if let Some(e) = err {
                let res = gain * e[i];
                self.c[i] += w2 * res;
                r2 += w2 * res * res;
                self.merit += w2 * e[i] * e[i];
            }
        }
        let mu = lm * r2;
        if mu != 0.0 {
            for i in 0..n {
                self.h[i * n + i] += mu;
            }
        }
    }

    /// Adds `lambda`·I to H.
    pub fn add_regularization(&mut self, lambda: f64) {
        let n = self.n;
        for i in 0..n {
            self.h[i * n + i] += lambda;
        }
    }

    /// Copies the upper triangle of H into the lower one.
    pub fn symmetrize(&mut self) {
        let n = self.n;
        for i in 0..n {
            for j in 0..i {
                self.h[i * n + j] = self.h[j * n + i];
            }
        }
    }

    /// Scratch buffers for tasks without a fast path (grown on first use only).
    pub(crate) fn take_scratch(&mut self, m: usize, n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut s = std::mem::take(&mut self.scratch);
        if s.0.len() < m {
            s.0.resize(m, 0.0);
        }
        if s.1.len() < m * n {
            s.1.resize(m * n, 0.0);
        }
        s
    }
    pub(crate) fn put_scratch(&mut self, s: (Vec<f64>, Vec<f64>)) {
        self.scratch = s;
    }
}

/// Why [`IkSolver::converge`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkStatus {
    /// Every frame task is within the tolerances (with no frame task: the step vanished).
    Converged,
    /// The step became smaller than `min_step` before the tolerances were met: a local optimum
    /// (typically the target is out of reach, or held back by joint limits). The configuration
    /// is the closest the IK gets.
    Stalled,
    /// `max_iterations` steps were taken without meeting the tolerances.
    MaxIterations,
}

impl IkStatus {
    pub fn label(&self) -> &'static str {
        match self {
            IkStatus::Converged => "converged",
            IkStatus::Stalled => "stalled (no further progress: target out of reach or blocked)",
            IkStatus::MaxIterations => "max iterations reached",
        }
    }
}

impl std::fmt::Display for IkStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// Tolerances and limits of the converge loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergeOptions {
    /// Time of one iteration (s): the velocity limits allow v_max·dt per step.
    pub dt: f64,
    pub max_iterations: usize,
    /// Position tolerance (m) on every frame task with a position cost.
    pub position_tolerance: f64,
    /// Orientation tolerance (rad) on every frame task with an orientation cost.
    pub orientation_tolerance: f64,
    /// Stop as [`IkStatus::Stalled`] when ‖Δq‖∞ falls below this (rad or m)…
    pub min_step: f64,
    /// …or when over `restart_window` accepted steps the cost fell by less than this fraction.
    pub stall_progress: f64,
    /// Levenberg–Marquardt step control on the total task cost Σ‖W·e‖²: a step that does not
    /// lower it is undone (it still counts as an iteration) and retried with more damping μ
    /// (×4) added to H; an accepted one lowers μ (÷3). Off: every step is taken in full, as a
    /// real-time loop of solve + integrate does.
    pub adaptive_damping: bool,
    /// μ at the start and after a rejected step from μ = 0.
    pub damping_init: f64,
    /// Floor of μ after accepted steps.
    pub damping_min: f64,
    /// μ above which the IK gives up as [`IkStatus::Stalled`] (a local optimum).
    pub damping_max: f64,
    /// Restarts: when a run stalls, or when over `restart_window` accepted steps the cost fell by
    /// less than the fraction `restart_progress` while the position error is above
    /// `restart_min_error` (m), the IK joints that move the frames still off target are set to
    /// random in-limit values (drawn from `restart_seed`, 5 % inside each range) and the
    /// descent starts again. The iterations of every run count against `max_iterations`; the
    /// configuration ends at the best one seen. 0 (the default) is the plain local method:
    /// use restarts for reachability queries, not to track a moving target.
    pub restarts: usize,
    pub restart_seed: u64,
    /// ≤ 64.
    pub restart_window: usize,
    pub restart_progress: f64,
    pub restart_min_error: f64,
}

impl Default for ConvergeOptions {
    fn default() -> Self {
        ConvergeOptions {
            dt: 0.01,
            max_iterations: 100,
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            min_step: 1e-7,
            stall_progress: 1e-4,
            adaptive_damping: true,
            damping_init: 1e-3,
            damping_min: 1e-9,
            damping_max: 1e3,
            restarts: 0,
            restart_seed: 0,
            restart_window: 4,
            restart_progress: 0.2,
            restart_min_error: 2e-3,
        }
    }
}

impl ConvergeOptions {
    fn validate(&self) -> Result<(), IkError> {
        for (name, v) in [
            ("dt", self.dt),
            ("position_tolerance", self.position_tolerance),
            ("orientation_tolerance", self.orientation_tolerance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(IkError::Parameter {
                    name,
                    value: v,
                    reason: "must be finite and > 0",
                });
            }
        }
        if !(self.stall_progress.is_finite() && (0.0..1.0).contains(&self.stall_progress)) {
            return Err(IkError::Parameter {
                name: "stall_progress",
                value: self.stall_progress,
                reason: "must be in [0, 1)",
            });
        }
        if !(self.min_step.is_finite() && self.min_step >= 0.0) {
            return Err(IkError::Parameter {
                name: "min_step",
                value: self.min_step,
                reason: "must be finite and ≥ 0",
            });
        }
        Ok(())
    }
}

/// The outcome of [`IkSolver::converge`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergeReport {
    pub status: IkStatus,
    /// QP solves, each followed by a trial step (accepted or undone), over all runs.
    pub iterations: usize,
    /// Restarts used.
    pub restarts: usize,
    /// Largest position error over the frame tasks at the final configuration (m).
    pub position_error: f64,
    /// Largest orientation error over the frame tasks at the final configuration (rad).
    pub orientation_error: f64,
    /// ‖Δq‖∞ of the last step taken (0 if none).
    pub last_step: f64,
}

impl ConvergeReport {
    pub fn converged(&self) -> bool {
        self.status == IkStatus::Converged
    }
}

/// The differential IK: stacks tasks and limits into a box QP on Δq, solves it with `S`, and
/// returns joint velocities Δq/dt. Holds every buffer, so [`IkSolver::solve`] allocates nothing
/// (after the first call with tasks lacking a fast objective path).
#[derive(Debug, Clone)]
pub struct IkSolver<S: QpSolver = BoxQpSolver> {
    pub qp: S,
    /// Added to H's diagonal so that a problem without a posture/damping task stays positive
    /// definite (mink's `damping` argument of `solve_ik`).
    pub regularization: f64,
    objective: Objective,
    lower: Vec<f64>,
    upper: Vec<f64>,
    dq: Vec<f64>,
    q_save: Vec<f64>,
    q_best: Vec<f64>,
    reseed: Vec<bool>,
    keep: Vec<bool>,
    last_qp: QpStats,
}

impl IkSolver<BoxQpSolver> {
    /// Sized for `cfg`'s IK variables, with the dense active-set box-QP solver (warm-started
    /// from the previous step's active limits).
    pub fn new(cfg: &Configuration) -> IkSolver<BoxQpSolver> {
        let mut qp = BoxQpSolver::new(cfg.dim());
        qp.warm_start = true;
        IkSolver::with_qp(cfg, qp)
    }
}

impl<S: QpSolver> IkSolver<S> {
    pub fn with_qp(cfg: &Configuration, qp: S) -> IkSolver<S> {
        let n = cfg.dim();
        IkSolver {
            qp,
            regularization: 1e-10,
            objective: Objective::new(n),
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            dq: vec![0.0; n],
            q_save: vec![0.0; n],
            q_best: vec![0.0; n],
            reseed: vec![false; n],
            keep: vec![false; n],
            last_qp: QpStats::default(),
        }
    }

    /// The last QP's objective (H symmetric) and box.
    pub fn objective(&self) -> &Objective {
        &self.objective
    }
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }
    /// The last solution Δq (= velocity · dt).
    pub fn displacement(&self) -> &[f64] {
        &self.dq
    }
    pub fn last_qp_stats(&self) -> QpStats {
        self.last_qp
    }

    fn build(
        &mut self,
        cfg: &Configuration,
        tasks: &mut [&mut dyn Task],
        limits: &[&dyn Limit],
        dt: f64,
    ) -> Result<(), IkError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(IkError::Parameter {
                name: "dt",
                value: dt,
                reason: "must be finite and > 0",
            });
        }
        let n = cfg.dim();
        if self.objective.dim() != n {
            // A configuration of another size than the solver was made for: resize once.
            self.objective = Objective::new(n);
            self.lower.resize(n, 0.0);
            self.upper.resize(n, 0.0);
            self.dq.resize(n, 0.0);
        }
        self.objective.reset();
        for t in tasks.iter_mut() {
            t.add_objective(cfg, &mut self.objective)?;
        }
        self.objective.add_regularization(self.regularization);
        self.objective.symmetrize();
        self.lower.iter_mut().for_each(|v| *v = f64::NEG_INFINITY);
        self.upper.iter_mut().for_each(|v| *v = f64::INFINITY);
        for l in limits {
            l.constrain(cfg, dt, &mut self.lower, &mut self.upper)?;
        }
        for (k, j) in cfg.joints().iter().enumerate() {
            let (lo, up) = (self.lower[k], self.upper[k]);
            if lo.is_nan() || up.is_nan() || lo > up {
                return Err(IkError::InfeasibleLimits {
                    joint: j.name.clone(),
                    lower: lo,
                    upper: up,
                });
            }
        }
        Ok(())
    }

    /// Solves the built QP, with `extra_damping`·I added to H for this solve only.
    fn solve_dq(&mut self, extra_damping: f64) -> Result<(), IkError> {
        self.dq.iter_mut().for_each(|v| *v = 0.0);
        if extra_damping != 0.0 {
            self.objective.add_regularization(extra_damping);
        }
        let qp = BoxQp {
            h: self.objective.h(),
            c: self.objective.c(),
            lower: &self.lower,
            upper: &self.upper,
        };
        let res = self.qp.solve(&qp, &mut self.dq);
        if extra_damping != 0.0 {
            self.objective.add_regularization(-extra_damping);
        }
        self.last_qp = res?;
        if self.dq.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFiniteResult("joint displacement"));
        }
        Ok(())
    }

    /// One differential-IK step at `cfg`: writes the joint velocity (length n) that best
    /// achieves the tasks within the limits over `dt`.
    pub fn solve(
        &mut self,
        cfg: &Configuration,
        tasks: &mut [&mut dyn Task],
        limits: &[&dyn Limit],
        dt: f64,
        velocity: &mut [f64],
    ) -> Result<QpStats, IkError> {
        check_len("velocity", velocity.len(), cfg.dim())?;
        self.build(cfg, tasks, limits, dt)?;
        self.solve_dq(0.0)?;
        for (v, d) in velocity.iter_mut().zip(&self.dq) {
            *v = d / dt;
        }
        Ok(self.last_qp)
    }

    /// Iterates solve + integrate from `cfg` until the frame tasks are within tolerance, the
    /// step vanishes, or `max_iterations`; `cfg` ends at the last configuration.
    pub fn converge(
        &mut self,
        cfg: &mut Configuration,
        tasks: &mut [&mut dyn Task],
        limits: &[&dyn Limit],
        opts: &ConvergeOptions,
    ) -> Result<ConvergeReport, IkError> {
        self.converge_with(cfg, tasks, limits, opts, |_, _| {})
    }

    /// [`IkSolver::converge`], calling `observer(cfg, iteration)` after every step.
    pub fn converge_with(
        &mut self,
        cfg: &mut Configuration,
        tasks: &mut [&mut dyn Task],
        limits: &[&dyn Limit],
        opts: &ConvergeOptions,
        mut observer: impl FnMut(&Configuration, usize),
    ) -> Result<ConvergeReport, IkError> {
        opts.validate()?;
        let n = cfg.dim();
        self.q_save.resize(n, 0.0);
        self.q_best.resize(n, 0.0);
        self.reseed.resize(n, false);
        self.keep.resize(n, false);
        let mut rng = SplitMix64(opts.restart_seed);
        let mut restarts_left = opts.restarts;
        let mut restarts = 0;
        let mut iterations = 0;
        let mut last_step = 0.0;
        let mu0 = if opts.adaptive_damping {
            opts.damping_init
        } else {
            0.0
        };
        let mut mu = mu0;
        // Merit some iterations back, for the progress test of restarts.
        let w = opts.restart_window.clamp(1, MAX_WINDOW);
        let mut window = [f64::INFINITY; MAX_WINDOW];
        let mut since_restart = 0usize;
        let mut fresh = true;
        // The objective at the current configuration also refreshes the tasks' errors.
        self.build(cfg, tasks, limits, opts.dt)?;
        let mut best = self.objective.merit();
        cfg.joint_positions(&mut self.q_best);
        let status = loop {
            let (pos, rot, has_frame) = frame_errors(tasks);
            let merit = self.objective.merit();
            if merit < best {
                best = merit;
                cfg.joint_positions(&mut self.q_best);
            }
            if has_frame && pos <= opts.position_tolerance && rot <= opts.orientation_tolerance {
                break IkStatus::Converged;
            }
            if iterations >= opts.max_iterations {
                break IkStatus::MaxIterations;
            }
            // Progress over the last `w` accepted steps (rejected trials are part of LM).
            let mut stalled = false;
            if fresh {
                fresh = false;
                window[since_restart % w] = merit;
                since_restart += 1;
                let old = window[since_restart % w];
                if since_restart > w {
                    // Stuck far from the target (restart), or not moving at all (stop).
                    let stuck_far = opts.restarts > 0
                        && merit > (1.0 - opts.restart_progress) * old
                        && pos > opts.restart_min_error;
                    stalled = stuck_far || merit > (1.0 - opts.stall_progress) * old;
                }
            }
            if !stalled {
                self.solve_dq(mu)?;
                let step = self.dq.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                if step < opts.min_step {
                    if !has_frame {
                        break IkStatus::Converged;
                    }
                    stalled = true;
                } else {
                    // Levenberg–Marquardt on the nonlinear cost Σ‖W·e‖²: take the step if it
                    // lowers the cost (then trust the model more), else go back and damp the
                    // step more. Every trial stays inside the limits' box.
                    cfg.joint_positions(&mut self.q_save);
                    cfg.integrate(&self.dq, 1.0)?;
                    iterations += 1;
                    self.build(cfg, tasks, limits, opts.dt)?;
                    if opts.adaptive_damping && self.objective.merit() >= merit {
                        cfg.set_joint_positions(&self.q_save)?;
                        self.build(cfg, tasks, limits, opts.dt)?;
                        mu = if mu > 0.0 {
                            mu * 4.0
                        } else {
                            opts.damping_init
                        };
                        stalled = mu > opts.damping_max;
                    } else {
                        mu = (mu / 3.0).max(opts.damping_min);
                        last_step = step;
                        fresh = true;
                    }
                    observer(cfg, iterations);
                }
            }
            if stalled {
                if restarts_left == 0 {
                    break IkStatus::Stalled;
                }
                restarts_left -= 1;
                restarts += 1;
                // Re-seed the joints that move a frame that is off target (both sides of a
                // relative task); the others keep what they achieved.
                self.reseed.iter_mut().for_each(|r| *r = false);
                self.keep.iter_mut().for_each(|r| *r = false);
                for t in tasks.iter() {
                    let (Some(e), Some((frame, root))) = (t.frame_error(), t.frames()) else {
                        continue;
                    };
                    let off = e.position.unwrap_or(0.0) > opts.position_tolerance
                        || e.orientation.unwrap_or(0.0) > opts.orientation_tolerance;
                    let mark = if off {
                        &mut self.reseed
                    } else {
                        &mut self.keep
                    };
                    for &k in cfg
                        .frame_joints(frame)
                        .iter()
                        .chain(root.map(|r| cfg.frame_joints(r)).unwrap_or(&[]))
                    {
                        mark[k] = true;
                    }
                }
                // Every other restart also keeps the joints shared with frames on target
                // (e.g. the waist when one arm is done).
                if restarts % 2 == 1 {
                    for (r, k) in self.reseed.iter_mut().zip(&self.keep) {
                        *r &= !k;
                    }
                }
                if !self.reseed.iter().any(|r| *r) {
                    self.reseed.iter_mut().for_each(|r| *r = true);
                }
                cfg.joint_positions(&mut self.q_save);
                for (k, j) in cfg.joints().iter().enumerate() {
                    if let (true, Some([lo, hi])) = (self.reseed[k], j.range) {
                        let m = 0.05 * (hi - lo);
                        self.q_save[k] = lo + m + (hi - lo - 2.0 * m) * rng.uniform();
                    }
                }
                cfg.set_joint_positions(&self.q_save)?;
                self.build(cfg, tasks, limits, opts.dt)?;
                mu = mu0;
                since_restart = 0;
                fresh = true;
            }
        };
        // End at the best configuration seen (after restarts the last one may be worse).
        if status != IkStatus::Converged && best < self.objective.merit() {
            cfg.set_joint_positions(&self.q_best)?;
            self.build(cfg, tasks, limits, opts.dt)?;
        }
        let (pos, rot, _) = frame_errors(tasks);
        Ok(ConvergeReport {
            status,
            iterations,
            restarts,
            position_error: pos,
            orientation_error: rot,
            last_step,
        })
    }
}

const MAX_WINDOW: usize = 64;

/// Largest position and orientation errors over the frame tasks, and whether there are any.
fn frame_errors(tasks: &[&mut dyn Task]) -> (f64, f64, bool) {
    let (mut pos, mut rot, mut has_frame) = (0.0f64, 0.0f64, false);
    for t in tasks {
        if let Some(e) = t.frame_error() {
            has_frame = true;
            pos = pos.max(e.position.unwrap_or(0.0));
            rot = rot.max(e.orientation.unwrap_or(0.0));
        }
    }
    (pos, rot, has_frame)
}

/// SplitMix64, for the restarts' random configurations (deterministic given the seed).
struct SplitMix64(u64);

impl SplitMix64 {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One differential-IK step with a fresh solver (allocates; use [`IkSolver`] in loops): the
/// joint velocity of the IK variables.
pub fn solve(
    cfg: &Configuration,
    tasks: &mut [&mut dyn Task],
    limits: &[&dyn Limit],
    dt: f64,
) -> Result<Vec<f64>, IkError> {
    let mut v = vec![0.0; cfg.dim()];
    IkSolver::new(cfg).solve(cfg, tasks, limits, dt, &mut v)?;
    Ok(v)
}

/// Integrates a joint velocity of the IK variables for `dt` (see [`Configuration::integrate`]).
pub fn integrate(cfg: &mut Configuration, velocity: &[f64], dt: f64) -> Result<(), IkError> {
    cfg.integrate(velocity, dt)
}
