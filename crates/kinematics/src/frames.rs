//! Frames and small rotations used everywhere outside the IK: yaw and tilt of a body, the
//! heading frame (x forward, y left, z up, yaw only), quaternion products, rotations about z,
//! 3×3 products and rotation interpolation. Quaternions are `[w, x, y, z]` like MuJoCo's;
//! matrices are row-major like MuJoCo's `xmat`.
//!
//! Every other crate takes these from here, so a yaw or a heading transform is computed one way
//! (and rounds one way) wherever it is needed.

use nalgebra::{Rotation3, Unit, Vector3};

/// Yaw (rad) of an orientation quaternion: the heading of its x axis in the world's x–y plane.
pub fn yaw_of_quat(q: [f64; 4]) -> f64 {
    (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
}

/// Yaw (rad) of a row-major rotation matrix (the direction of its x column).
pub fn yaw_of_mat(r: &[f64; 9]) -> f64 {
    r[3].atan2(r[0])
}

/// Tilt (degrees) of an orientation's z axis from the world's vertical.
pub fn tilt_deg(q: [f64; 4]) -> f64 {
    let zz = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    zz.clamp(-1.0, 1.0).acos().to_degrees()
}

/// An angle in (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI { r - t } else { r }
}

/// A vector rotated about +z by `yaw` (rad).
pub fn rotate_yaw(yaw: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

/// A world vector in a frame turned `yaw` (rad) about +z: the inverse of [`rotate_yaw`].
pub fn unrotate_yaw(yaw: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
}

/// A heading frame: an origin and a yaw (x forward, y left, z up; no roll or pitch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    pub origin: [f64; 3],
    pub yaw: f64,
}

impl Heading {
    /// The heading frame of a body at `pos` with orientation `quat`.
    pub fn of_body(pos: [f64; 3], quat: [f64; 4]) -> Heading {
        Heading {
            origin: pos,
            yaw: yaw_of_quat(quat),
        }
    }

    /// A point given in this frame, in world coordinates.
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let o = self.origin;
        let (s, c) = self.yaw.sin_cos();
        [
            o[0] + c * p[0] - s * p[1],
            o[1] + s * p[0] + c * p[1],
            o[2] + p[2],
        ]
    }

    /// A world point in this frame (the inverse of [`Heading::to_world`]).
    pub fn from_world(&self, p: [f64; 3]) -> [f64; 3] {
        let o = self.origin;
        unrotate_yaw(self.yaw, [p[0] - o[0], p[1] - o[1], p[2] - o[2]])
    }
}

/// The quaternion product a·b.
pub fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// The x axis of the frame a unit quaternion `[w, x, y, z]` rotates to (the rotation matrix's
/// first column).
pub fn quat_x_axis(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + w * z),
        2.0 * (x * z - w * y),
    ]
}

/// The z axis of the frame a unit quaternion `[w, x, y, z]` rotates to (the rotation matrix's
/// third column).
pub fn quat_z_axis(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    [
        2.0 * (x * z + w * y),
        2.0 * (y * z - w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]
}

/// The conjugate (the inverse of a unit quaternion).
pub fn quat_conj(q: [f64; 4]) -> [f64; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// The unit quaternion of a rotation about +z by `yaw` (rad).
pub fn quat_of_yaw(yaw: f64) -> [f64; 4] {
    let h = 0.5 * yaw;
    [h.cos(), 0.0, 0.0, h.sin()]
}

/// Row-major rotation about +z by `yaw` (rad).
pub fn rot_z(yaw: f64) -> [f64; 9] {
    let (s, c) = yaw.sin_cos();
    [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]
}

/// Row-major rotation about +y by `pitch` (rad; positive tips +x down).
pub fn rot_y(pitch: f64) -> [f64; 9] {
    let (s, c) = pitch.sin_cos();
    [c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c]
}

/// Row-major product a·b.
/// The smallest rotation (row-major matrix) that turns direction `a` into direction `b`
/// (both non-zero; anti-parallel directions turn about an axis perpendicular to `a`).
pub fn rotation_between(a: [f64; 3], b: [f64; 3]) -> [f64; 9] {
    let (a, b) = (Vector3::from(a), Vector3::from(b));
    let r = Rotation3::rotation_between(&a, &b).unwrap_or_else(|| {
        let perp = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        Rotation3::from_axis_angle(&Unit::new_normalize(a.cross(&perp)), std::f64::consts::PI)
    });
    let m = r.matrix();
    std::array::from_fn(|k| m[(k / 3, k % 3)])
}

/// `m · v` for a row-major 3 × 3 matrix.
pub fn mat_vec(m: &[f64; 9], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| m[3 * i] * v[0] + m[3 * i + 1] * v[1] + m[3 * i + 2] * v[2])
}

/// `mᵀ · v` for a row-major 3 × 3 matrix: a world vector in the frame whose axes are `m`'s
/// columns.
pub fn mat_t_vec(m: &[f64; 9], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| m[i] * v[0] + m[3 + i] * v[1] + m[6 + i] * v[2])
}

pub fn mat_mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    std::array::from_fn(|i| {
        let (r, c) = (i / 3, i % 3);
        (0..3).map(|k| a[3 * r + k] * b[3 * k + c]).sum()
    })
}

/// Euclidean distance of two points.
pub fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// Rotation interpolation between two row-major matrices (s in [0, 1]), through quaternions.
pub fn slerp_rot(a: &[f64; 9], b: &[f64; 9], s: f64) -> [f64; 9] {
    let qa = crate::quat_from_mat(a);
    let mut qb = crate::quat_from_mat(b);
    let mut dot: f64 = (0..4).map(|k| qa[k] * qb[k]).sum();
    if dot < 0.0 {
        qb = qb.map(|v| -v);
        dot = -dot;
    }
    let q = if dot > 0.9995 {
        std::array::from_fn(|k| qa[k] + s * (qb[k] - qa[k]))
    } else {
        let th = dot.clamp(-1.0, 1.0).acos();
        let (wa, wb) = (((1.0 - s) * th).sin() / th.sin(), (s * th).sin() / th.sin());
        std::array::from_fn(|k| wa * qa[k] + wb * qb[k])
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    crate::mat_from_quat(q.map(|v| v / n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{mat_from_quat, quat_from_mat};

    const EPS: f64 = 1e-12;

    fn close(a: &[f64], b: &[f64], eps: f64) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < eps)
    }

    #[test]
    fn yaw_from_quaternion_and_matrix_agree() {
        for yaw in [-3.0, -1.2, 0.0, 0.4, 2.9] {
            let q = quat_of_yaw(yaw);
            assert!((yaw_of_quat(q) - yaw).abs() < EPS, "{yaw}");
            // The same number, not only the same angle: both read the same matrix entries.
            assert_eq!(yaw_of_quat(q), yaw_of_mat(&mat_from_quat(q)));
        }
    }

    #[test]
    fn tilt_of_a_tipped_body() {
        assert!(tilt_deg([1.0, 0.0, 0.0, 0.0]).abs() < EPS);
        let h = 0.5 * 30f64.to_radians();
        let about_x = [h.cos(), h.sin(), 0.0, 0.0];
        assert!((tilt_deg(about_x) - 30.0).abs() < 1e-9);
        // Yaw does not tilt.
        assert!(tilt_deg(quat_of_yaw(1.0)).abs() < 1e-9);
    }

    #[test]
    fn wrap_angle_lands_in_the_half_open_interval() {
        let pi = std::f64::consts::PI;
        assert!((wrap_angle(3.0 * pi) - pi).abs() < 1e-9);
        assert!((wrap_angle(-pi) - pi).abs() < 1e-9);
        assert!((wrap_angle(0.5) - 0.5).abs() < EPS);
        assert!((wrap_angle(-7.0) - (-7.0 + 2.0 * pi)).abs() < 1e-9);
    }

    #[test]
    fn heading_round_trip() {
        let h = Heading {
            origin: [1.0, -2.0, 0.8],
            yaw: 0.7,
        };
        let p = [0.3, -0.2, 0.15];
        let w = h.to_world(p);
        assert!(close(&h.from_world(w), &p, 1e-12));
        // x forward: a point ahead lies along the yaw.
        let ahead = h.to_world([1.0, 0.0, 0.0]);
        assert!((ahead[0] - (1.0 + 0.7f64.cos())).abs() < EPS);
        assert!((ahead[1] - (-2.0 + 0.7f64.sin())).abs() < EPS);
        assert!(close(&unrotate_yaw(0.7, rotate_yaw(0.7, p)), &p, 1e-12));
    }

    #[test]
    fn quaternion_product_matches_matrices() {
        let a = quat_from_mat(&mat_mul(&rot_z(0.3), &rot_y(0.5)));
        let b = quat_of_yaw(-1.1);
        let ab = mat_from_quat(quat_mul(a, b));
        let m = mat_mul(&mat_from_quat(a), &mat_from_quat(b));
        assert!(close(&ab, &m, 1e-12));
        let id = quat_mul(a, quat_conj(a));
        assert!(close(&id, &[1.0, 0.0, 0.0, 0.0], 1e-12));
    }

    #[test]
    fn slerp_ends_and_middle() {
        let a = rot_z(0.0);
        let b = rot_z(1.0);
        assert!(close(&slerp_rot(&a, &b, 0.5), &rot_z(0.5), 1e-9));
        assert!(close(&slerp_rot(&a, &b, 1.0), &b, 1e-9));
        assert!(close(&slerp_rot(&a, &b, 0.0), &a, 1e-9));
    }

    #[test]
    fn distance_is_euclidean() {
        assert!((distance([0.0; 3], [3.0, 4.0, 12.0]) - 13.0).abs() < EPS);
    }

    #[test]
    fn quaternion_axes_are_the_matrix_columns() {
        let q = quat_from_mat(&mat_mul(&rot_z(0.7), &rot_y(-0.4)));
        let m = mat_from_quat(q);
        assert!(close(&quat_x_axis(q), &[m[0], m[3], m[6]], 1e-12));
        assert!(close(&quat_z_axis(q), &[m[2], m[5], m[8]], 1e-12));
    }

    #[test]
    fn rotation_between_turns_one_direction_into_the_other() {
        let up = [0.0, 0.0, 1.0];
        let dirs: [[f64; 3]; 5] = [
            [0.3, -0.2, 0.9],
            [1.0, 0.0, 0.0],
            [0.0, 0.1, -1.0],
            [0.0, 0.0, -1.0],
            up,
        ];
        for a in dirs {
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            let a = a.map(|v| v / n);
            let r = rotation_between(a, up);
            assert!(close(&mat_vec(&r, a), &up, 1e-9), "{a:?}");
            // A rotation: orthonormal, determinant 1.
            let rt: [f64; 9] = std::array::from_fn(|k| r[3 * (k % 3) + k / 3]);
            assert!(close(&mat_mul(&r, &rt), &rot_z(0.0), 1e-9));
            let det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6])
                + r[2] * (r[3] * r[7] - r[4] * r[6]);
            assert!((det - 1.0).abs() < 1e-9);
        }
        // The smallest rotation: a tilt of 0.3 rad about x is undone by 0.3 rad about x.
        let tilted = [0.0, -(0.3f64).sin(), 0.3f64.cos()];
        let r = rotation_between(tilted, up);
        assert!(close(&mat_vec(&r, [1.0, 0.0, 0.0]), &[1.0, 0.0, 0.0], 1e-9));
    }
}
