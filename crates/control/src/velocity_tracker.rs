//! Closed-loop velocity tracking: an outer loop on the measured base velocity that trims a
//! walking policy's velocity command, so the robot's mean speed is the speed asked for.
//!
//! A learned policy maps a command to a gait; under a load it walks faster or slower than told
//! (HOMIE at 1 m/s with 2 kg at the pinch points: 1.27 m/s). The tracker low-passes the
//! measured heading-frame velocity over about a stride (which removes the gait's own sway) and
//! integrates the error of that mean into a trim added to the command. The loop is a second-order
//! one: natural frequency `sqrt(ki / tau)`, damping `1 / (2 sqrt(ki tau))` — 1.4 rad/s and 0.71
//! with [`TRACKER_GAINS`]. It waits `delay_s` after the walk starts (the policy's own
//! acceleration is not an error) and bounds the trim; the command it gives is clamped to the
//! policy's trained range.
//!
//! No allocation: a few numbers of state, updated at the policy's rate by its caller.

/// Gains and bounds of a [`VelocityTracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerGains {
    /// Time constant of the velocity's low-pass filter (s).
    pub tau_s: f64,
    /// Integral gain on the filtered error (1/s: m/s of trim per m of accumulated error).
    pub ki: f64,
    /// Largest trim of each axis (m/s).
    pub max_trim: f64,
    /// The loop integrates only after this long since the start (s).
    pub delay_s: f64,
}

/// The gains the `walk` step's `track_velocity` and Table II's closed-loop column use.
pub const TRACKER_GAINS: TrackerGains = TrackerGains {
    tau_s: 0.5,
    ki: 1.0,
    max_trim: 0.5,
    delay_s: 1.0,
};

/// The outer velocity loop of one walk (vx and vy, heading frame).
#[derive(Debug, Clone)]
pub struct VelocityTracker {
    gains: TrackerGains,
    /// Bounds of the command per axis (m/s): the policy's trained range.
    limits: [[f64; 2]; 2],
    filtered: [f64; 2],
    trim: [f64; 2],
    elapsed: f64,
}

impl VelocityTracker {
    /// A tracker whose commands stay within `limits` (`[[vx_lo, vx_hi], [vy_lo, vy_hi]]`).
    pub fn new(gains: TrackerGains, limits: [[f64; 2]; 2]) -> VelocityTracker {
        VelocityTracker {
            gains,
            limits,
            filtered: [0.0; 2],
            trim: [0.0; 2],
            elapsed: 0.0,
        }
    }

    /// Starts a walk: the filter at the velocity measured now, no trim.
    pub fn start(&mut self, measured: [f64; 2]) {
        self.filtered = measured;
        self.trim = [0.0; 2];
        self.elapsed = 0.0;
    }

    /// One update `dt` seconds after the last: the command (heading frame, m/s) that brings
    /// the mean of `measured` to `target`.
    pub fn command(&mut self, target: [f64; 2], measured: [f64; 2], dt: f64) -> [f64; 2] {
        let g = &self.gains;
        let a = (dt / g.tau_s).clamp(0.0, 1.0);
        self.elapsed += dt;
        let integrate = self.elapsed >= g.delay_s;
        std::array::from_fn(|i| {
            self.filtered[i] += a * (measured[i] - self.filtered[i]);
            if integrate {
                self.trim[i] = (self.trim[i] + g.ki * (target[i] - self.filtered[i]) * dt)
                    .clamp(-g.max_trim, g.max_trim);
            }
            let [lo, hi] = self.limits[i];
            (target[i] + self.trim[i]).clamp(lo, hi)
        })
    }

    /// The trim now added to the command (m/s).
    pub fn trim(&self) -> [f64; 2] {
        self.trim
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: [[f64; 2]; 2] = [[-0.5, 1.5], [-0.5, 0.5]];

    /// A plant that walks `gain · command + bias`, reaching it with a 0.3 s lag.
    fn simulate(bias: [f64; 2], gain: f64, seconds: f64) -> (VelocityTracker, [f64; 2]) {
        let mut t = VelocityTracker::new(TRACKER_GAINS, LIMITS);
        t.start([0.0; 2]);
        let mut v = [0.0; 2];
        let dt = 0.02;
        for _ in 0..(seconds / dt) as usize {
            let cmd = t.command([1.0, 0.0], v, dt);
            for i in 0..2 {
                v[i] += (dt / 0.3) * (gain * cmd[i] + bias[i] - v[i]);
            }
        }
        (t, v)
    }

    #[test]
    fn removes_a_steady_bias() {
        let (t, v) = simulate([0.27, -0.03], 1.0, 10.0);
        assert!((v[0] - 1.0).abs() < 0.01, "vx {:.4}", v[0]);
        assert!(v[1].abs() < 0.01, "vy {:.4}", v[1]);
        assert!((t.trim()[0] + 0.27).abs() < 0.01, "trim {:?}", t.trim());
    }

    #[test]
    fn removes_a_gain_error_too() {
        let (_, v) = simulate([0.0; 2], 0.8, 10.0);
        assert!((v[0] - 1.0).abs() < 0.01, "vx {:.4}", v[0]);
    }

    #[test]
    fn trim_and_command_stay_bounded() {
        // A plant that cannot reach the target: the trim saturates, the command keeps its range.
        let mut t = VelocityTracker::new(TRACKER_GAINS, LIMITS);
        t.start([0.0; 2]);
        let mut cmd = [0.0; 2];
        for _ in 0..2000 {
            cmd = t.command([1.2, 0.0], [0.0, 0.0], 0.02);
        }
        assert_eq!(t.trim()[0], TRACKER_GAINS.max_trim);
        assert_eq!(cmd[0], LIMITS[0][1]);
    }

    #[test]
    fn waits_before_integrating() {
        let mut t = VelocityTracker::new(TRACKER_GAINS, LIMITS);
        t.start([0.0; 2]);
        // The first second of acceleration is not integrated.
        for _ in 0..49 {
            assert_eq!(t.command([1.0, 0.0], [0.0, 0.0], 0.02), [1.0, 0.0]);
        }
        t.command([1.0, 0.0], [0.0, 0.0], 0.02);
        assert!(t.trim()[0] > 0.0);
    }
}
