//! Reference generation: smooth joint trajectories that give consistent q_des, q̇_des and q̈_des
//! for the feedforward.
//!
//! - [`MinJerk`]: a minimum-jerk segment between two joint vectors (zero velocity and
//!   acceleration at both ends), for moving between keypoints;
//! - [`JointSpline`]: a C¹ cubic Hermite spline through joint waypoints sampled at a fixed rate
//!   (e.g. IK solutions at 100 Hz along a Cartesian path), with central-difference tangents.

/// Position, velocity and acceleration of a joint vector at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub s: f64,
    pub ds: f64,
    pub dds: f64,
}

/// The minimum-jerk time scaling s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ = t/T, with derivatives in t.
pub fn min_jerk(t: f64, duration: f64) -> Sample {
    if duration <= 0.0 || t >= duration {
        return Sample {
            s: 1.0,
            ds: 0.0,
            dds: 0.0,
        };
    }
    if t <= 0.0 {
        return Sample {
            s: 0.0,
            ds: 0.0,
            dds: 0.0,
        };
    }
    let x = t / duration;
    let (x2, x3) = (x * x, x * x * x);
    Sample {
        s: 10.0 * x3 - 15.0 * x3 * x + 6.0 * x3 * x2,
        ds: (30.0 * x2 - 60.0 * x3 + 30.0 * x3 * x) / duration,
        dds: (60.0 * x - 180.0 * x2 + 120.0 * x3) / (duration * duration),
    }
}

/// A minimum-jerk move from `from` to `to` over `duration` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct MinJerk {
    pub from: Vec<f64>,
    pub to: Vec<f64>,
    pub duration: f64,
}

impl MinJerk {
    pub fn new(from: &[f64], to: &[f64], duration: f64) -> MinJerk {
        MinJerk {
            from: from.to_vec(),
            to: to.to_vec(),
            duration,
        }
    }

    /// Evaluates at time `t` (clamped to the segment) into q, q̇, q̈.
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let s = min_jerk(t, self.duration);
        for i in 0..self.from.len().min(q.len()) {
            let d = self.to[i] - self.from[i];
            q[i] = self.from[i] + d * s.s;
            qd[i] = d * s.ds;
            qdd[i] = d * s.dds;
        }
    }
}

/// A cubic Hermite spline through joint waypoints spaced `step` seconds apart.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpline {
    /// Waypoints, each of `dim` values.
    points: Vec<Vec<f64>>,
    /// Tangents (velocities) at the waypoints.
    tangents: Vec<Vec<f64>>,
    step: f64,
}

impl JointSpline {
    /// Builds the spline. Tangents are central differences (one-sided at the ends, zero if
    /// `rest_ends`).
    ///
    /// # Panics
    /// If there are fewer than two points, if their lengths differ, or `step <= 0`.
    pub fn new(points: Vec<Vec<f64>>, step: f64, rest_ends: bool) -> JointSpline {
        assert!(points.len() >= 2 && step > 0.0);
        let dim = points[0].len();
        assert!(points.iter().all(|p| p.len() == dim));
        let n = points.len();
        let mut tangents = vec![vec![0.0; dim]; n];
        for (i, tangent) in tangents.iter_mut().enumerate() {
            let (a, b, span) = if i == 0 {
                (0, 1, step)
            } else if i == n - 1 {
                (n - 2, n - 1, step)
            } else {
                (i - 1, i + 1, 2.0 * step)
            };
            if rest_ends && (i == 0 || i == n - 1) {
                continue;
            }
            for (k, t) in tangent.iter_mut().enumerate() {
                *t = (points[b][k] - points[a][k]) / span;
            }
        }
        JointSpline {
            points,
            tangents,
            step,
        }
    }

    pub fn duration(&self) -> f64 {
        (self.points.len() - 1) as f64 * self.step
    }

    /// Evaluates at time `t` (clamped) into q, q̇, q̈.
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let t = t.clamp(0.0, self.duration());
        let seg = ((t / self.step) as usize).min(self.points.len() - 2);
        let h = self.step;
        let u = ((t - seg as f64 * h) / h).clamp(0.0, 1.0);
        let (u2, u3) = (u * u, u * u * u);
        // Hermite basis and its derivatives in u.
        let (h00, h10, h01, h11) = (
            2.0 * u3 - 3.0 * u2 + 1.0,
            u3 - 2.0 * u2 + u,
            -2.0 * u3 + 3.0 * u2,
            u3 - u2,
        );
        let (d00, d10, d01, d11) = (
            6.0 * u2 - 6.0 * u,
            3.0 * u2 - 4.0 * u + 1.0,
            -6.0 * u2 + 6.0 * u,
            3.0 * u2 - 2.0 * u,
        );
        let (e00, e10, e01, e11) = (
            12.0 * u - 6.0,
            6.0 * u - 4.0,
            -12.0 * u + 6.0,
            6.0 * u - 2.0,
        );
        let (p0, p1) = (&self.points[seg], &self.points[seg + 1]);
        let (m0, m1) = (&self.tangents[seg], &self.tangents[seg + 1]);
        for k in 0..p0.len().min(q.len()) {
            let (a, b, c, d) = (p0[k], h * m0[k], p1[k], h * m1[k]);
            q[k] = h00 * a + h10 * b + h01 * c + h11 * d;
            qd[k] = (d00 * a + d10 * b + d01 * c + d11 * d) / h;
            qdd[k] = (e00 * a + e10 * b + e01 * c + e11 * d) / (h * h);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_derivatives_match_finite_differences() {
        let (t, dt, dur) = (0.37, 1e-6, 1.3);
        let a = min_jerk(t - dt, dur);
        let b = min_jerk(t + dt, dur);
        let m = min_jerk(t, dur);
        assert!(((b.s - a.s) / (2.0 * dt) - m.ds).abs() < 1e-6);
        assert!(((b.ds - a.ds) / (2.0 * dt) - m.dds).abs() < 1e-4);
        assert_eq!(min_jerk(0.0, dur).s, 0.0);
        assert_eq!(min_jerk(dur, dur).s, 1.0);
        assert!(min_jerk(dur * 0.999, dur).ds.abs() < 1e-3);
    }

    #[test]
    fn spline_interpolates_and_differentiates_a_sine() {
        let step = 0.01;
        let pts: Vec<Vec<f64>> = (0..=200).map(|i| vec![(i as f64 * step).sin()]).collect();
        let sp = JointSpline::new(pts, step, false);
        let (mut q, mut qd, mut qdd) = ([0.0], [0.0], [0.0]);
        for t in [0.333, 0.777, 1.234] {
            sp.eval(t, &mut q, &mut qd, &mut qdd);
            assert!((q[0] - f64::sin(t)).abs() < 1e-5, "q at {t}");
            assert!((qd[0] - f64::cos(t)).abs() < 1e-3, "qd at {t}");
            assert!((qdd[0] + f64::sin(t)).abs() < 0.1, "qdd at {t}");
        }
        // Passes through the waypoints exactly.
        sp.eval(0.5, &mut q, &mut qd, &mut qdd);
        assert!((q[0] - 0.5f64.sin()).abs() < 1e-12);
    }
}
