//! Dense box-constrained QP: minimise ½ xᵀHx + cᵀx subject to l ≤ x ≤ u, H symmetric positive
//! definite. Every IK limit here is a box on Δq, so this is the whole QP of the IK.
//!
//! [`BoxQpSolver`] is a primal active-set method specialised to boxes. It starts from the
//! caller's point clamped into the box (the IK starts from Δq = 0), variables on a bound forming
//! the initial working set. Then, repeatedly: minimise over the free variables with the working
//! set held at its bounds; if that point is outside the box, step to the first bound on the way
//! (exact ratio test) and add it to the working set; otherwise x is optimal on its face, and the
//! working-set variable whose multiplier (gradient) has the most wrong sign is released — or, if
//! none, x satisfies the KKT conditions and is the exact optimum. The objective never
//! increases, and for a strictly convex QP this ends in a finite number of steps.
//!
//! The Cholesky factor of the free block of H is computed once (its pivots are the
//! conditioning check: a pivot that is not clearly positive is an error) and then updated in
//! O(m²) per working-set change — deleting a row and column is a rank-one update of the
//! trailing block, adding one is a bordered solve — so a solve costs one O(m³/6) factorisation
//! of a ≤ 17 × 17 matrix plus O(m²) per bound that ends up active.
//!
//! Two alternatives were tried on the IK's QPs and dropped: projected Newton with a
//! backtracking line search (Bertsekas; Tassa et al. 2014) stalls when a free variable starts
//! within round-off of a bound, which happens whenever a joint rests at its limit; and the
//! primal-dual active-set method (Hintermüller et al. 2002) cycles on these JᵀJ Hessians, which
//! are far from M-matrices.
use crate::QpError;

/// A box QP, borrowed: `h` is n × n row-major (symmetric), bounds may be infinite.
#[derive(Debug, Clone, Copy)]
pub struct BoxQp<'a> {
    pub h: &'a [f64],
    pub c: &'a [f64],
    pub lower: &'a [f64],
    pub upper: &'a [f64],
}

impl BoxQp<'_> {
    pub fn dim(&self) -> usize {
        self.c.len()
    }

    /// ½ xᵀHx + cᵀx.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let n = self.dim();
        let mut f = 0.0;
        for i in 0..n {
            let row = &self.h[i * n..(i + 1) * n];
            let hx: f64 = row.iter().zip(x).map(|(a, b)| a * b).sum();
            f += x[i] * (0.5 * hx + self.c[i]);
        }
        f
    }

    /// Checks lengths, finiteness and l ≤ u.
    pub fn validate(&self) -> Result<(), QpError> {
        let n = self.dim();
        for (what, len, expected) in [
            ("h", self.h.len(), n * n),
            ("lower", self.lower.len(), n),
            ("upper", self.upper.len(), n),
        ] {
            if len != expected {
                return Err(QpError::Dimension {
                    what,
                    found: len,
                    expected,
                });
            }
        }
        for (what, v) in [("h", self.h), ("c", self.c)] {
            if let Some((index, value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(QpError::NonFinite {
                    what,
                    index,
                    value: *value,
                });
            }
        }
        for i in 0..n {
            let (l, u) = (self.lower[i], self.upper[i]);
            if l.is_nan() || u.is_nan() || l == f64::INFINITY || u == f64::NEG_INFINITY {
                return Err(QpError::NonFinite {
                    what: if l.is_nan() || l == f64::INFINITY {
                        "lower"
                    } else {
                        "upper"
                    },
                    index: i,
                    value: if l.is_nan() || l == f64::INFINITY {
                        l
                    } else {
                        u
                    },
                });
            }
            if l > u {
                return Err(QpError::InfeasibleBounds {
                    index: i,
                    lower: l,
                    upper: u,
                });
            }
        }
        Ok(())
    }
}

/// What a solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QpStats {
    pub iterations: usize,
    pub factorizations: usize,
    /// Variables at a bound at the solution.
    pub active: usize,
    /// ∞-norm of the projected gradient at the solution.
    pub residual: f64,
}

/// A box-QP solver. `x` holds the warm start on entry (it is clamped into the box first) and the
/// solution on success. Implementations must not allocate once sized for a dimension.
pub trait QpSolver {
    fn solve(&mut self, qp: &BoxQp<'_>, x: &mut [f64]) -> Result<QpStats, QpError>;
}

/// The active-set box-QP solver (see the module docs).
#[derive(Debug, Clone)]
pub struct BoxQpSolver {
    /// Iteration limit (each iteration adds or releases one bound); 0 means 10·n + 10.
    pub max_iterations: usize,
    /// Relative KKT tolerance on the gradient.
    pub tolerance: f64,
    /// A Cholesky pivot below `min_pivot_ratio` × the largest diagonal of H is ill-conditioning.
    pub min_pivot_ratio: f64,
    /// Start from the previous solve's working set (variables that ended on a bound start on
    /// that bound). Consecutive IK steps share most of their active limits, so this saves
    /// most of the working-set changes; a wrong guess only costs releases.
    pub warm_start: bool,
    has_state: bool,
    // workspace
    n: usize,
    g: Vec<f64>,
    /// Working set: 0 free, −1 held at the lower bound, +1 at the upper one.
    state: Vec<i8>,
    /// Free variables in the factor's order (first `m`).
    fidx: Vec<usize>,
    m: usize,
    /// Lower Cholesky factor of H restricted to `fidx[..m]`, row stride n.
    l: Vec<f64>,
    /// 1 / diagonal of `l` (substitutions multiply: a division per row would be the
    /// critical path).
    dinv: Vec<f64>,
    rhs: Vec<f64>,
    w: Vec<f64>,
}

impl Default for BoxQpSolver {
    fn default() -> Self {
        BoxQpSolver::new(0)
    }
}

impl BoxQpSolver {
    /// A solver with its workspace sized for n variables (it grows on demand otherwise).
    pub fn new(n: usize) -> BoxQpSolver {
        let mut s = BoxQpSolver {
            max_iterations: 0,
            tolerance: 1e-10,
            min_pivot_ratio: 1e-14,
            warm_start: false,
            has_state: false,
            n: 0,
            g: Vec::new(),
            state: Vec::new(),
            fidx: Vec::new(),
            m: 0,
            l: Vec::new(),
            dinv: Vec::new(),
            rhs: Vec::new(),
            w: Vec::new(),
        };
        s.resize(n);
        s
    }

    fn resize(&mut self, n: usize) {
        if self.n == n {
            return;
        }
        self.n = n;
        self.has_state = false;
        self.g.resize(n, 0.0);
        self.rhs.resize(n, 0.0);
        self.w.resize(n, 0.0);
        self.dinv.resize(n, 0.0);
        self.state.resize(n, 0);
        self.fidx.resize(n, 0);
        self.l.resize(n * n, 0.0);
    }

    /// Cholesky of H restricted to `fidx[..m]`, from scratch.
    fn factor(&mut self, h: &[f64], min_pivot: f64, max_diag: f64) -> Result<(), QpError> {
        let (n, m) = (self.n, self.m);
        let l = &mut self.l;
        let idx = &self.fidx;
        for i in 0..m {
            let hi = &h[idx[i] * n..(idx[i] + 1) * n];
            for j in 0..=i {
                let (ri, rj) = (i * n, j * n);
                let s = hi[idx[j]] - dot(&l[ri..ri + j], &l[rj..rj + j]);
                if i == j {
                    if s.is_nan() || s <= min_pivot {
                        return Err(QpError::IllConditioned {
                            index: idx[i],
                            pivot: s,
                            max_diagonal: max_diag,
                        });
                    }
                    l[ri + i] = s.sqrt();
                    self.dinv[i] = 1.0 / l[ri + i];
                } else {
                    l[ri + j] = s * self.dinv[j];
                }
            }
        }
        Ok(())
    }

    /// Removes the free variable at factor position k: delete its row and column and restore
    /// the trailing block by a rank-one update with the deleted column.
    fn remove_free(&mut self, k: usize) {
        let (n, m) = (self.n, self.m);
        let l = &mut self.l;
        let t = m - k - 1;
        for j in 0..t {
            self.w[j] = l[(k + 1 + j) * n + k];
        }
        for i in k + 1..m {
            let (src, dst) = (i * n, (i - 1) * n);
            l.copy_within(src..src + k, dst);
            l.copy_within(src + k + 1..src + i + 1, dst + k);
        }
        let w = &mut self.w;
        for jj in 0..t {
            let j = k + jj;
            let ljj = l[j * n + j];
            // Givens-style rank-one update (no overflow at these magnitudes: plain sqrt).
            let r = (ljj * ljj + w[jj] * w[jj]).sqrt();
            let (cth, sth) = (r / ljj, w[jj] / ljj);
            let inv_c = 1.0 / cth;
            l[j * n + j] = r;
            self.dinv[j] = 1.0 / r;
            for (ii, wi) in w.iter_mut().enumerate().take(t).skip(jj + 1) {
                let i = k + ii;
                let v = (l[i * n + j] + sth * *wi) * inv_c;
                l[i * n + j] = v;
                *wi = cth * *wi - sth * v;
            }
        }
        for p in k..m - 1 {
            self.fidx[p] = self.fidx[p + 1];
        }
        self.m -= 1;
    }

    /// Appends variable v to the free set: a new last row of the factor.
    fn add_free(
        &mut self,
        h: &[f64],
        v: usize,
        min_pivot: f64,
        max_diag: f64,
    ) -> Result<(), QpError> {
        let (n, m) = (self.n, self.m);
        let l = &mut self.l;
        let mut d2 = h[v * n + v];
        for j in 0..m {
            let (rj, rm) = (j * n, m * n);
            let s = h[self.fidx[j] * n + v] - dot(&l[rj..rj + j], &l[rm..rm + j]);
            let y = s * self.dinv[j];
            l[rm + j] = y;
            d2 -= y * y;
        }
        if d2.is_nan() || d2 <= min_pivot {
            return Err(QpError::IllConditioned {
                index: v,
                pivot: d2,
                max_diagonal: max_diag,
            });
        }
        l[m * n + m] = d2.sqrt();
        self.dinv[m] = 1.0 / l[m * n + m];
        self.fidx[m] = v;
        self.m += 1;
        Ok(())
    }

    /// Minimiser over the free variables with the others held where `x` has them, into
    /// `rhs[..m]` (factor order).
    fn face_minimizer(&mut self, h: &[f64], c: &[f64], x: &[f64]) {
        let (n, m) = (self.n, self.m);
        // w = x on the working set, 0 elsewhere.
        for ((w, &xj), &s) in self.w.iter_mut().zip(x).zip(&self.state) {
            *w = if s != 0 { xj } else { 0.0 };
        }
        for k in 0..m {
            let i = self.fidx[k];
            self.rhs[k] = -(c[i] + dot(&h[i * n..(i + 1) * n], &self.w));
        }
        let l = &self.l;
        let d = &self.dinv;
        let y = &mut self.rhs;
        // L z = rhs (row-oriented), then Lᵀ y = z (column sweeps along rows of L).
        for i in 0..m {
            let ri = i * n;
            y[i] = (y[i] - dot(&l[ri..ri + i], &y[..i])) * d[i];
        }
        for i in (0..m).rev() {
            let ri = i * n;
            y[i] *= d[i];
            let yi = y[i];
            for (yk, lik) in y[..i].iter_mut().zip(&l[ri..ri + i]) {
                *yk -= lik * yi;
            }
        }
    }
}

/// Dot product with four partial sums (lets the compiler use SIMD: a single running float sum
/// cannot be reordered).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ac, bc) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ar.iter().zip(br) {
        s += x * y;
    }
    s
}

fn matvec(h: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (o, row) in out.iter_mut().zip(h.chunks_exact(n)) {
        *o = dot(row, x);
    }
}

impl QpSolver for BoxQpSolver {
    fn solve(&mut self, qp: &BoxQp<'_>, x: &mut [f64]) -> Result<QpStats, QpError> {
        qp.validate()?;
        let n = qp.dim();
        if x.len() != n {
            return Err(QpError::Dimension {
                what: "x",
                found: x.len(),
                expected: n,
            });
        }
        self.resize(n);
        let mut stats = QpStats::default();
        if n == 0 {
            return Ok(stats);
        }
        let (h, c, lo, up) = (qp.h, qp.c, qp.lower, qp.upper);
        let mut max_diag = 0.0f64;
        for i in 0..n {
            max_diag = max_diag.max(h[i * n + i]);
        }
        if max_diag.is_nan() || max_diag <= 0.0 {
            return Err(QpError::IllConditioned {
                index: 0,
                pivot: max_diag,
                max_diagonal: max_diag,
            });
        }
        let min_pivot = self.min_pivot_ratio * max_diag;
        // Start: x clamped into the box (the caller's warm start, typically 0); variables on a
        // bound start in the working set, and with `warm_start` so do those that ended the
        // previous solve on a (finite) bound.
        let warm = self.warm_start && self.has_state;
        self.has_state = false;
        self.m = 0;
        for i in 0..n {
            let v = if x[i].is_finite() { x[i] } else { 0.0 };
            x[i] = v.clamp(lo[i], up[i]);
            if warm {
                if self.state[i] < 0 && lo[i] > f64::NEG_INFINITY {
                    x[i] = lo[i];
                } else if self.state[i] > 0 && up[i] < f64::INFINITY {
                    x[i] = up[i];
                }
            }
            self.state[i] = if x[i] <= lo[i] {
                -1
            } else if x[i] >= up[i] {
                1
            } else {
                self.fidx[self.m] = i;
                self.m += 1;
                0
            };
        }
        self.factor(h, min_pivot, max_diag)?;
        stats.factorizations = 1;
        let c_norm = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let max_iterations = if self.max_iterations == 0 {
            10 * n + 10
        } else {
            self.max_iterations
        };
        let mut updates = 0;
        for iter in 0..max_iterations {
            stats.iterations = iter + 1;
            // Round-off builds up in the updated factor: refresh it now and then.
            if updates > 2 * n {
                self.factor(h, min_pivot, max_diag)?;
                stats.factorizations += 1;
                updates = 0;
            }
            self.face_minimizer(h, c, x);
            let m = self.m;
            // Step towards the face minimiser, stopping at the first bound on the way.
            let mut alpha = 1.0f64;
            let mut block = None;
            for k in 0..m {
                let i = self.fidx[k];
                let p = self.rhs[k] - x[i];
                if p < 0.0 && lo[i] > f64::NEG_INFINITY {
                    let a = (lo[i] - x[i]) / p;
                    if a < alpha {
                        alpha = a;
                        block = Some((k, -1i8));
                    }
                } else if p > 0.0 && up[i] < f64::INFINITY {
                    let a = (up[i] - x[i]) / p;
                    if a < alpha {
                        alpha = a;
                        block = Some((k, 1i8));
                    }
                }
            }
            if let Some((kb, side)) = block {
                let alpha = alpha.max(0.0);
                for k in 0..m {
                    let j = self.fidx[k];
                    x[j] = (x[j] + alpha * (self.rhs[k] - x[j])).clamp(lo[j], up[j]);
                }
                let i = self.fidx[kb];
                x[i] = if side < 0 { lo[i] } else { up[i] };
                self.state[i] = side;
                self.remove_free(kb);
                updates += 1;
                continue;
            }
            for k in 0..m {
                x[self.fidx[k]] = self.rhs[k];
            }
            // x minimises the face: check the multipliers of the working set.
            matvec(h, x, &mut self.g);
            for (g, ci) in self.g.iter_mut().zip(c) {
                *g += ci;
            }
            let x_norm = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let tol = self.tolerance * (1.0 + c_norm + max_diag * x_norm);
            let mut worst = None;
            let mut worst_v = tol;
            let mut residual = 0.0f64;
            let mut active = 0;
            for i in 0..n {
                let g = self.g[i];
                let violation = match self.state[i] {
                    0 => {
                        residual = residual.max(g.abs());
                        0.0
                    }
                    // Held at the lower bound: optimal iff g ≥ 0 (or the box is a point).
                    -1 if lo[i] < up[i] => (-g).max(0.0),
                    1 if lo[i] < up[i] => g.max(0.0),
                    _ => 0.0,
                };
                if self.state[i] != 0 {
                    active += 1;
                }
                if violation > worst_v {
                    worst_v = violation;
                    worst = Some(i);
                }
            }
            stats.active = active;
            stats.residual = residual;
            match worst {
                None => {
                    if let Some((index, value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite())
                    {
                        return Err(QpError::NonFinite {
                            what: "solution",
                            index,
                            value: *value,
                        });
                    }
                    self.has_state = true;
                    return Ok(stats);
                }
                Some(i) => {
                    self.state[i] = 0;
                    self.add_free(h, i, min_pivot, max_diag)?;
                    updates += 1;
                }
            }
        }
        Err(QpError::NoConvergence {
            iterations: max_iterations,
            residual: stats.residual,
        })
    }
}
