//! The dense box-QP solver on its own: random SPD problems against a dense solve, brute force
//! over every active set, KKT checks on IK-like problems, a real IK problem, degenerate boxes,
//! and the typed errors.
mod common;
use common::Rng;
use nalgebra::{DMatrix, DVector};
use wbhold_kin::{BoxQp, BoxQpSolver, QpError, QpSolver};

struct Problem {
    n: usize,
    h: Vec<f64>,
    c: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Problem {
    fn qp(&self) -> BoxQp<'_> {
        BoxQp {
            h: &self.h,
            c: &self.c,
            lower: &self.lower,
            upper: &self.upper,
        }
    }
    fn gradient(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n)
            .map(|i| {
                (0..self.n)
                    .map(|j| self.h[i * self.n + j] * x[j])
                    .sum::<f64>()
                    + self.c[i]
            })
            .collect()
    }
}

/// H = AᵀA + ε·I with A m × n (m < n gives the IK's rank-deficient JᵀJ plus a small ridge).
fn random_spd(rng: &mut Rng, n: usize, m: usize, ridge: f64) -> Vec<f64> {
    let a: Vec<f64> = (0..m * n).map(|_| rng.normal()).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] = (0..m).map(|r| a[r * n + i] * a[r * n + j]).sum::<f64>();
        }
        h[i * n + i] += ridge;
    }
    h
}

fn random_problem(rng: &mut Rng, n: usize, m: usize, ridge: f64, box_scale: f64) -> Problem {
    let h = random_spd(rng, n, m, ridge);
    let c: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for _ in 0..n {
        // Boxes around 0 of random width, sometimes one-sided or infinite, sometimes excluding
        // 0 (like a joint outside its range pulled back in).
        let kind = rng.uniform();
        let (mut lo, mut hi) = (
            -box_scale * rng.range(0.05, 1.0),
            box_scale * rng.range(0.05, 1.0),
        );
        if kind < 0.1 {
            lo = f64::NEG_INFINITY;
        } else if kind < 0.2 {
            hi = f64::INFINITY;
        } else if kind < 0.25 {
            (lo, hi) = (f64::NEG_INFINITY, f64::INFINITY);
        } else if kind < 0.3 {
            let s = box_scale * rng.range(0.01, 0.3);
            (lo, hi) = (s, s + box_scale * rng.range(0.0, 0.5));
        }
        lower.push(lo);
        upper.push(hi);
    }
    Problem {
        n,
        h,
        c,
        lower,
        upper,
    }
}

/// KKT of a box QP: feasible, zero gradient on free variables, outward gradient at bounds.
fn assert_kkt(p: &Problem, x: &[f64], tol: f64) {
    let g = p.gradient(x);
    let scale = 1.0 + p.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for i in 0..p.n {
        assert!(x[i].is_finite(), "x[{i}] = {}", x[i]);
        assert!(
            x[i] >= p.lower[i] && x[i] <= p.upper[i],
            "x[{i}] = {} outside [{}, {}]",
            x[i],
            p.lower[i],
            p.upper[i]
        );
        let at_lo = x[i] == p.lower[i];
        let at_hi = x[i] == p.upper[i];
        if at_lo && at_hi {
            continue;
        }
        if at_lo {
            assert!(
                g[i] >= -tol * scale,
                "at lower bound with g[{i}] = {}",
                g[i]
            );
        } else if at_hi {
            assert!(g[i] <= tol * scale, "at upper bound with g[{i}] = {}", g[i]);
        } else {
            assert!(g[i].abs() <= tol * scale, "free x[{i}] with g = {}", g[i]);
        }
    }
}

/// Exact optimum by enumerating every assignment free / at lower / at upper (3ⁿ).
fn brute_force(p: &Problem) -> Vec<f64> {
    let n = p.n;
    let mut best: Option<(f64, Vec<f64>)> = None;
    let total = 3usize.pow(n as u32);
    'sets: for code in 0..total {
        let mut state = vec![0i8; n];
        let mut k = code;
        for s in state.iter_mut() {
            *s = (k % 3) as i8 - 1;
            k /= 3;
        }
        let mut x = vec![0.0; n];
        for i in 0..n {
            match state[i] {
                -1 if p.lower[i].is_finite() => x[i] = p.lower[i],
                1 if p.upper[i].is_finite() => x[i] = p.upper[i],
                0 => {}
                _ => continue 'sets,
            }
        }
        let free: Vec<usize> = (0..n).filter(|&i| state[i] == 0).collect();
        if !free.is_empty() {
            let hf = DMatrix::from_fn(free.len(), free.len(), |a, b| p.h[free[a] * n + free[b]]);
            let rhs = DVector::from_fn(free.len(), |a, _| {
                let i = free[a];
                -(p.c[i]
                    + (0..n)
                        .filter(|&j| state[j] != 0)
                        .map(|j| p.h[i * n + j] * x[j])
                        .sum::<f64>())
            });
            let Some(sol) = hf.cholesky().map(|ch| ch.solve(&rhs)) else {
                continue;
            };
            for (a, &i) in free.iter().enumerate() {
                x[i] = sol[a];
                if x[i] < p.lower[i] || x[i] > p.upper[i] {
                    continue 'sets;
                }
            }
        }
        let f = p.qp().objective(&x);
        if best.as_ref().is_none_or(|(bf, _)| f < *bf) {
            best = Some((f, x));
        }
    }
    best.map(|b| b.1).unwrap_or_default()
}

#[test]
fn unconstrained_problems_match_a_dense_solve() {
    let mut rng = Rng::new(11);
    let mut solver = BoxQpSolver::new(0);
    for trial in 0..200 {
        let n = 1 + trial % 17;
        let h = random_spd(&mut rng, n, n + 2, 1e-3);
        let c: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let p = Problem {
            n,
            h,
            c,
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
        };
        let mut x = vec![0.0; n];
        let stats = solver
            .solve(&p.qp(), &mut x)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(stats.active, 0);
        let hm = DMatrix::from_row_slice(n, n, &p.h);
        let expected = hm
            .cholesky()
            .expect("SPD")
            .solve(&-DVector::from_column_slice(&p.c));
        for i in 0..n {
            let tol = 1e-9 * (1.0 + expected[i].abs());
            assert!(
                (x[i] - expected[i]).abs() < tol,
                "trial {trial}: x[{i}] {} vs {}",
                x[i],
                expected[i]
            );
        }
    }
}

#[test]
fn small_problems_match_brute_force_over_all_active_sets() {
    let mut rng = Rng::new(12);
    let mut solver = BoxQpSolver::new(0);
    let mut active_total = 0;
    for trial in 0..400 {
        let n = 1 + trial % 6;
        // Both well-conditioned (m > n) and rank-deficient + ridge (m < n) Hessians.
        let m = if trial % 2 == 0 {
            n + 2
        } else {
            (n / 2).max(1)
        };
        let p = random_problem(&mut rng, n, m, if m < n { 1e-4 } else { 1e-2 }, 0.5);
        let mut x = vec![0.0; n];
        let stats = solver
            .solve(&p.qp(), &mut x)
            .unwrap_or_else(|e| panic!("{e}"));
        active_total += stats.active;
        let exact = brute_force(&p);
        let (f, fe) = (p.qp().objective(&x), p.qp().objective(&exact));
        assert!(
            f <= fe + 1e-9 * (1.0 + fe.abs()),
            "trial {trial}: objective {f} vs brute force {fe}"
        );
        for i in 0..n {
            assert!(
                (x[i] - exact[i]).abs() < 1e-6 * (1.0 + exact[i].abs()),
                "trial {trial}: x = {x:?}, brute force {exact:?}"
            );
        }
        assert_kkt(&p, &x, 1e-8);
    }
    // The problems do exercise the bounds.
    assert!(
        active_total > 300,
        "only {active_total} active bounds in total"
    );
}

#[test]
fn ik_sized_ill_conditioned_problems_satisfy_kkt_warm_or_cold() {
    // 17 variables, H = JᵀJ (rank 12) + 1e-6·I: the conditioning of the IK's QP with a tiny
    // posture cost, and boxes like velocity limits.
    let mut rng = Rng::new(13);
    let mut cold = BoxQpSolver::new(17);
    let mut warm = BoxQpSolver::new(17);
    warm.warm_start = true;
    let mut max_active = 0;
    for trial in 0..500 {
        let p = random_problem(&mut rng, 17, 12, 1e-6, 0.3);
        let mut x = vec![0.0; 17];
        let stats = cold
            .solve(&p.qp(), &mut x)
            .unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        max_active = max_active.max(stats.active);
        assert_kkt(&p, &x, 1e-7);
        // No other feasible point does better: 0 clamped, and the clamped unconstrained point.
        let f = p.qp().objective(&x);
        let zero: Vec<f64> = (0..17)
            .map(|i| 0.0f64.clamp(p.lower[i], p.upper[i]))
            .collect();
        assert!(f <= p.qp().objective(&zero) + 1e-12);
        let mut y = vec![0.0; 17];
        warm.solve(&p.qp(), &mut y)
            .unwrap_or_else(|e| panic!("trial {trial} (warm): {e}"));
        for i in 0..17 {
            assert!(
                (x[i] - y[i]).abs() < 1e-6 * (1.0 + x[i].abs()),
                "warm start differs at {i}"
            );
        }
    }
    assert!(max_active >= 8, "max active {max_active}");
}

#[test]
fn real_ik_problem_with_a_joint_at_its_limit() {
    // Recorded from the IK: two pinch targets far away, waist pitch resting at its limit
    // (upper bound of Δq ≈ 9e-10), velocity limits. A projected-Newton solver stalled on it.
    let v: serde_json::Value =
        serde_json::from_str(include_str!("data/qp_waist_at_limit.json")).expect("fixture");
    let get = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .expect("array")
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let p = Problem {
        n: 17,
        h: get("h"),
        c: get("c"),
        lower: get("l"),
        upper: get("u"),
    };
    let mut x = vec![0.0; 17];
    let stats = BoxQpSolver::new(17)
        .solve(&p.qp(), &mut x)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_kkt(&p, &x, 1e-9);
    assert_eq!(x[2], p.upper[2], "waist pitch stays on its limit");
    assert_eq!(stats.active, 1);
    assert!(stats.iterations <= 3, "{stats:?}");
}

#[test]
fn degenerate_boxes() {
    let mut rng = Rng::new(14);
    let mut p = random_problem(&mut rng, 8, 10, 1e-2, 1.0);
    // Fixed variables (l = u), a box not containing 0, an all-infinite variable.
    p.lower[0] = 0.25;
    p.upper[0] = 0.25;
    p.lower[3] = -0.7;
    p.upper[3] = -0.7;
    p.lower[5] = 0.3;
    p.upper[5] = 0.4;
    p.lower[6] = f64::NEG_INFINITY;
    p.upper[6] = f64::INFINITY;
    let mut x = vec![f64::NAN; 8]; // a non-finite warm start is ignored
    BoxQpSolver::new(8)
        .solve(&p.qp(), &mut x)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(x[0], 0.25);
    assert_eq!(x[3], -0.7);
    assert!(x[5] >= 0.3 && x[5] <= 0.4);
    assert_kkt(&p, &x, 1e-9);
    let exact = brute_force(&p);
    for i in 0..8 {
        assert!((x[i] - exact[i]).abs() < 1e-7, "{x:?} vs {exact:?}");
    }
    // Zero variables.
    let empty = BoxQp {
        h: &[],
        c: &[],
        lower: &[],
        upper: &[],
    };
    assert!(BoxQpSolver::new(0).solve(&empty, &mut []).is_ok());
}

fn qp<'a>(h: &'a [f64], c: &'a [f64], lower: &'a [f64], upper: &'a [f64]) -> BoxQp<'a> {
    BoxQp { h, c, lower, upper }
}

#[test]
fn bad_problems_are_typed_errors_never_nan() {
    let mut solver = BoxQpSolver::new(3);
    let h = [2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0];
    let c = [1.0, -1.0, 0.5];
    let lo = [-1.0; 3];
    let up = [1.0; 3];
    let mut x = [0.0; 3];
    // Infeasible box.
    let err = solver
        .solve(&qp(&h, &c, &[-1.0, 0.5, -1.0], &[1.0, 0.2, 1.0]), &mut x)
        .unwrap_err();
    assert!(
        matches!(err, QpError::InfeasibleBounds { index: 1, .. }),
        "{err}"
    );
    // Non-finite data.
    let err = solver
        .solve(&qp(&h, &[1.0, f64::NAN, 0.0], &lo, &up), &mut x)
        .unwrap_err();
    assert!(
        matches!(
            err,
            QpError::NonFinite {
                what: "c",
                index: 1,
                ..
            }
        ),
        "{err}"
    );
    let err = solver
        .solve(&qp(&h, &c, &[-1.0, -1.0, f64::NAN], &up), &mut x)
        .unwrap_err();
    assert!(
        matches!(
            err,
            QpError::NonFinite {
                what: "lower",
                index: 2,
                ..
            }
        ),
        "{err}"
    );
    let err = solver
        .solve(
            &qp(
                &[2.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0, 2.0],
                &c,
                &lo,
                &up,
            ),
            &mut x,
        )
        .unwrap_err();
    assert!(matches!(err, QpError::NonFinite { what: "h", .. }), "{err}");
    // Indefinite, singular and zero Hessians.
    for bad in [
        &[2.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 2.0][..],
        &[1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0][..],
        &[0.0; 9][..],
    ] {
        let err = solver.solve(&qp(bad, &c, &lo, &up), &mut x).unwrap_err();
        assert!(matches!(err, QpError::IllConditioned { .. }), "{err}");
    }
    // Dimension mismatches.
    let err = solver
        .solve(&qp(&h[..8], &c, &lo, &up), &mut x)
        .unwrap_err();
    assert!(matches!(err, QpError::Dimension { what: "h", .. }), "{err}");
    let err = solver
        .solve(&qp(&h, &c, &lo, &up), &mut [0.0; 2])
        .unwrap_err();
    assert!(matches!(err, QpError::Dimension { what: "x", .. }), "{err}");
    // And the solver still works afterwards.
    let stats = solver.solve(&qp(&h, &c, &lo, &up), &mut x).unwrap();
    for (a, b) in x.iter().zip([-0.5, 0.5, -0.25]) {
        assert!((a - b).abs() < 1e-15, "{x:?}");
    }
    assert_eq!(stats.active, 0);
    // Messages name what went wrong.
    let msg = QpError::IllConditioned {
        index: 4,
        pivot: -1.0,
        max_diagonal: 2.0,
    }
    .to_string();
    assert!(
        msg.contains("variable 4") && msg.contains("damping"),
        "{msg}"
    );
}
