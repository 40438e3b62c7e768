//! Small rotation helpers (row-major 3×3 matrices, (w, x, y, z) quaternions).

/// ZYX Euler angles (roll, pitch, yaw) of a row-major rotation matrix, the same as the
/// quaternion formulas roll = atan2(2(wx+yz), 1−2(x²+y²)), pitch = asin(2(wy−zx)),
/// yaw = atan2(2(wz+xy), 1−2(y²+z²)) (AMO's `quatToEuler`; pitch saturates at ±π/2).
pub fn rpy_of_mat(r: &[f64; 9]) -> (f64, f64, f64) {
    let roll = r[7].atan2(r[8]);
    let pitch = (-r[6]).clamp(-1.0, 1.0).asin();
    let yaw = r[3].atan2(r[0]);
    (roll, pitch, yaw)
}

/// Wraps an angle to [−π, π) (numpy's `remainder(a + π, 2π) − π`).
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

/// Rotates `v` by the unit quaternion `q` (w, x, y, z).
pub use wbhold_sim::scene::quat_rotate;

/// `R^T · v` for a row-major `R`.
pub fn mat_t_vec(r: &[f64; 9], v: [f64; 3]) -> [f64; 3] {
    [
        r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
        r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
        r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_angles_of_a_zyx_rotation_come_back() {
        // R = Rz(yaw) Ry(pitch) Rx(roll), built by hand.
        let (r0, p0, y0) = (0.3_f64, -0.2_f64, 2.5_f64);
        let (cr, sr, cp, sp, cy, sy) = (r0.cos(), r0.sin(), p0.cos(), p0.sin(), y0.cos(), y0.sin());
        let r = [
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        ];
        let (roll, pitch, yaw) = rpy_of_mat(&r);
        assert!((roll - r0).abs() < 1e-12 && (pitch - p0).abs() < 1e-12);
        assert!((yaw - y0).abs() < 1e-12);
    }

    #[test]
    fn wrap_is_half_open() {
        use std::f64::consts::PI;
        assert!((wrap_pi(PI) + PI).abs() < 1e-12);
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_pi(-0.2) + 0.2).abs() < 1e-12);
    }

    #[test]
    fn quaternion_rotation_matches_a_matrix() {
        // 90° about z takes x to y.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let v = quat_rotate([h, 0.0, 0.0, h], [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12 && v[2].abs() < 1e-12);
        let r = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let back = mat_t_vec(&r, v);
        assert!((back[0] - 1.0).abs() < 1e-12 && back[1].abs() < 1e-12);
    }
}
