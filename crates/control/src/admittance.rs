//! Admittance control along one contact normal (paper Eq. 2): M·ẍ + B·ẋ + K·x = F_ext.
//!
//! x is an offset of a body point's IK target along the contact normal, positive *away* from
//! the contact. F_ext is the measured contact force minus the commanded one, so a contact that
//! presses harder than commanded pushes the point back and a light one draws it in; with a
//! small K the force settles near the command (exactly at it for K = 0).
//! Integrated semi-implicitly (velocity first) at the control rate; the offset is clamped to a
//! range so a lost contact cannot drive the point away without bound.
//!
//! The measured force is low-passed (`input_filter_s`, by default [`INPUT_FILTER_S`]) before it
//! enters F_ext. Fed raw, a press alternated every 1 ms tick: the admittance's acceleration
//! goes into the upper body's feedforward (M(q)·q̈ of the reference), so a contact force spike
//! became a torque that released the contact on the next tick and pressed it again on the one
//! after (a box between wrist and torso read 40 N and 1 N on alternate ticks, the shoulder pitch torque +9/−15 N·m),
//! and a held box rattled loose. Five milliseconds cut that two-tick alternation about tenfold
//! and leave the press's response (tens of ms) as it was.

/// Default time constant of the low-pass on the measured force (s).
pub const INPUT_FILTER_S: f64 = 0.005;

/// Parameters of the admittance (per contact normal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdmittanceParams {
    /// Virtual mass (kg).
    pub m: f64,
    /// Virtual damping (N·s/m).
    pub b: f64,
    /// Virtual stiffness (N/m).
    pub k: f64,
    /// Commanded contact force (N).
    pub force: f64,
    /// Offset range [min, max] (m); min < 0 is how far the point may push in.
    pub range: [f64; 2],
    /// Time constant of the low-pass on the measured force (s; 0: the raw force).
    pub input_filter_s: f64,
}

impl Default for AdmittanceParams {
    fn default() -> Self {
        AdmittanceParams {
            m: 1.0,
            b: 120.0,
            k: 20.0,
            force: 5.0,
            range: [-0.06, 0.03],
            input_filter_s: INPUT_FILTER_S,
        }
    }
}

/// The admittance state: offset x, velocity ẋ, acceleration ẍ along the normal, and the
/// low-passed measured force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admittance {
    pub params: AdmittanceParams,
    pub x: f64,
    pub v: f64,
    pub a: f64,
    /// The measured force low-passed over `params.input_filter_s` (N).
    pub force: f64,
}

impl Admittance {
    pub fn new(params: AdmittanceParams) -> Admittance {
        Admittance {
            params,
            x: 0.0,
            v: 0.0,
            a: 0.0,
            force: 0.0,
        }
    }

    /// One step of `dt` seconds with the measured contact force `measured` (N, ≥ 0).
    pub fn update(&mut self, measured: f64, dt: f64) -> f64 {
        let p = &self.params;
        let blend = if p.input_filter_s > 0.0 {
            (dt / p.input_filter_s).min(1.0)
        } else {
            1.0
        };
        self.force += blend * (measured - self.force);
        let f_ext = self.force - p.force;
        self.a = (f_ext - p.b * self.v - p.k * self.x) / p.m;
        self.v += self.a * dt;
        let x = self.x + self.v * dt;
        let clamped = x.clamp(p.range[0], p.range[1]);
        if clamped != x {
            self.v = 0.0;
            self.a = 0.0;
        }
        self.x = clamped;
        self.x
    }

    pub fn reset(&mut self) {
        self.x = 0.0;
        self.v = 0.0;
        self.a = 0.0;
        self.force = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point pressing on a spring wall at x_wall (force = k_c · penetration).
    fn settle(k_contact: f64, params: AdmittanceParams, wall: f64, seconds: f64) -> (f64, f64) {
        let mut a = Admittance::new(params);
        let dt = 0.001;
        let mut f = 0.0;
        for _ in 0..(seconds / dt) as usize {
            // The point sits at -x (x > 0 is away from the contact).
            let penetration = (-a.x - wall).max(0.0);
            f = k_contact * penetration;
            a.update(f, dt);
        }
        (f, a.x)
    }

    #[test]
    fn settles_near_the_commanded_force_on_a_stiff_contact() {
        let p = AdmittanceParams::default();
        let (f, _) = settle(3000.0, p, 0.01, 5.0);
        // Steady state: f - F = K x with x ≈ -(wall + f/k_c): |error| ≤ K·(wall + f/k_c).
        assert!((f - 5.0).abs() < 0.5, "force {f}");
    }

    #[test]
    fn zero_stiffness_is_exact() {
        let p = AdmittanceParams {
            k: 0.0,
            ..AdmittanceParams::default()
        };
        let (f, _) = settle(3000.0, p, 0.02, 8.0);
        assert!((f - 5.0).abs() < 1e-3, "force {f}");
    }

    #[test]
    fn no_contact_pushes_in_until_the_range_and_stops() {
        let p = AdmittanceParams::default();
        let (f, x) = settle(3000.0, p, 1.0, 10.0);
        assert_eq!(f, 0.0);
        assert_eq!(x, p.range[0]);
    }

    #[test]
    fn a_force_alternating_every_tick_barely_moves_the_acceleration() {
        // 40 N and 0 N on alternate ticks around a 20 N mean: the acceleration follows the
        // mean, its tick-to-tick swing is a small part of the raw 40 N / M.
        let p = AdmittanceParams {
            force: 20.0,
            ..AdmittanceParams::default()
        };
        let swing = |p: AdmittanceParams| {
            let mut a = Admittance::new(p);
            let (mut last, mut swing) = (0.0, 0.0f64);
            for k in 0..400 {
                a.update(if k % 2 == 0 { 40.0 } else { 0.0 }, 0.001);
                if k > 200 {
                    swing = swing.max((a.a - last).abs());
                }
                last = a.a;
            }
            (swing, a.force)
        };
        let (filtered, mean) = swing(p);
        assert!(
            filtered < 0.15 * 40.0 / p.m,
            "tick-to-tick swing {filtered:.2} m/s²"
        );
        assert!((mean - 20.0).abs() < 4.0, "filtered {mean:.2} N");
        // Raw (no filter), the acceleration swings by the whole 40 N / M every tick.
        let (raw, _) = swing(AdmittanceParams {
            input_filter_s: 0.0,
            ..p
        });
        assert!(raw > 0.9 * 40.0 / p.m, "raw swing {raw:.2} m/s²");
    }

    #[test]
    fn a_hard_push_backs_off() {
        let mut a = Admittance::new(AdmittanceParams::default());
        for _ in 0..500 {
            a.update(50.0, 0.001);
        }
        assert!(a.x > 0.0 && a.v >= 0.0);
    }
}
