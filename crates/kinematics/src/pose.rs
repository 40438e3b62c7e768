//! Rigid poses and the SO(3) helpers the frame tasks need (log map, inverse left Jacobian).
use crate::IkError;
use nalgebra::{Matrix3, Vector3};

/// A rigid pose: position and rotation (frame → parent). Rotations are stored as matrices;
/// quaternions are `[w, x, y, z]` like MuJoCo's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub pos: [f64; 3],
    /// Row-major rotation matrix (MuJoCo's `xmat` layout).
    pub rot: [f64; 9],
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        pos: [0.0; 3],
        rot: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    };

    /// From a position and a `[w, x, y, z]` quaternion, normalised here. A zero or non-finite
    /// quaternion (or a non-finite position) is an error.
    pub fn from_pos_quat(pos: [f64; 3], quat: [f64; 4]) -> Result<Pose, IkError> {
        if let Some((i, v)) = pos.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IkError::NonFinite {
                what: "position",
                index: i,
                value: *v,
            });
        }
        let rot = mat_from_quat(normalize_quat(quat)?);
        Ok(Pose { pos, rot })
    }

    /// A pure translation.
    pub fn from_pos(pos: [f64; 3]) -> Pose {
        Pose {
            pos,
            ..Pose::IDENTITY
        }
    }

    /// The rotation as a unit quaternion `[w, x, y, z]` with w ≥ 0.
    pub fn quat(&self) -> [f64; 4] {
        quat_from_mat(&self.rot)
    }

    pub(crate) fn r(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.rot)
    }
    pub(crate) fn p(&self) -> Vector3<f64> {
        Vector3::from(self.pos)
    }
    pub(crate) fn from_na(p: &Vector3<f64>, r: &Matrix3<f64>) -> Pose {
        let mut rot = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                rot[3 * i + j] = r[(i, j)];
            }
        }
        Pose {
            pos: [p.x, p.y, p.z],
            rot,
        }
    }

    /// `self ∘ other` (other expressed in self's frame, result in self's parent).
    pub fn compose(&self, other: &Pose) -> Pose {
        let r = self.r();
        Pose::from_na(&(self.p() + r * other.p()), &(r * other.r()))
    }

    pub fn inverse(&self) -> Pose {
        let rt = self.r().transpose();
        Pose::from_na(&(-(rt * self.p())), &rt)
    }

    /// This pose (in the world) expressed in `root`'s frame (also in the world): root⁻¹ ∘ self.
    pub fn relative_to(&self, root: &Pose) -> Pose {
        root.inverse().compose(self)
    }

    /// Distance between the positions (m) and angle between the rotations (rad).
    pub fn distance(&self, other: &Pose) -> (f64, f64) {
        let dp = (self.p() - other.p()).norm();
        let angle = log_so3(&(self.r() * other.r().transpose())).norm();
        (dp, angle)
    }
}

/// Unit quaternion from any non-zero finite quaternion.
pub fn normalize_quat(q: [f64; 4]) -> Result<[f64; 4], IkError> {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !n.is_finite() || n < 1e-9 {
        return Err(IkError::BadQuaternion(q));
    }
    Ok([q[0] / n, q[1] / n, q[2] / n, q[3] / n])
}

/// Row-major rotation matrix of a unit quaternion `[w, x, y, z]`.
pub fn mat_from_quat(q: [f64; 4]) -> [f64; 9] {
    let [w, x, y, z] = q;
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]
}

/// Unit quaternion `[w, x, y, z]` (w ≥ 0) of a row-major rotation matrix (Shepperd's method:
/// accurate for every angle, including π).
pub fn quat_from_mat(m: &[f64; 9]) -> [f64; 4] {
    let (m00, m01, m02) = (m[0], m[1], m[2]);
    let (m10, m11, m12) = (m[3], m[4], m[5]);
    let (m20, m21, m22) = (m[6], m[7], m[8]);
    let tr = m00 + m11 + m22;
    let q = if tr > m00 && tr > m11 && tr > m22 {
        let s = 2.0 * (1.0 + tr).sqrt();
        [0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s]
    } else if m00 > m11 && m00 > m22 {
        let s = 2.0 * (1.0 + m00 - m11 - m22).max(0.0).sqrt();
        [(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s]
    } else if m11 > m22 {
        let s = 2.0 * (1.0 + m11 - m00 - m22).max(0.0).sqrt();
        [(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s]
    } else {
        let s = 2.0 * (1.0 + m22 - m00 - m11).max(0.0).sqrt();
        [(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s]
    };
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    let n = sign / q.iter().map(|v| v * v).sum::<f64>().sqrt();
    [q[0] * n, q[1] * n, q[2] * n, q[3] * n]
}

/// Rotation vector φ (axis · angle, angle in [0, π]) with exp([φ]×) = r.
pub(crate) fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let m = [
        r[(0, 0)],
        r[(0, 1)],
        r[(0, 2)],
        r[(1, 0)],
        r[(1, 1)],
        r[(1, 2)],
        r[(2, 0)],
        r[(2, 1)],
        r[(2, 2)],
    ];
    let [w, x, y, z] = quat_from_mat(&m);
    let v = Vector3::new(x, y, z);
    let s = v.norm();
    // θ = 2 atan2(s, w); φ = θ/s · v, with the series of θ/s for tiny s (w ≈ 1 there).
    let k = if s < 1e-8 {
        2.0 / w
    } else {
        2.0 * s.atan2(w) / s
    };
    v * k
}

/// [φ]×, the cross-product matrix.
pub(crate) fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Inverse of SO(3)'s left Jacobian: log(exp([δ]×)·exp([φ]×)) ≈ φ + J_l⁻¹(φ)·δ.
pub(crate) fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = skew(phi);
    // β = 1/θ² − (1 + cos θ)/(2θ sin θ) = (1 − (θ/2)·cot(θ/2))/θ²; finite up to θ = π.
    let beta = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        let h = 0.5 * theta;
        (1.0 - h * h.cos() / h.sin()) / (theta * theta)
    };
    Matrix3::identity() - 0.5 * k + beta * k * k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
        nalgebra::Rotation3::new(*phi).into_inner()
    }

    #[test]
    fn quaternion_round_trip_and_pi() {
        for q in [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.5, 0.5, -0.5, 0.5],
            [0.1, -0.7, 0.2, 0.3],
        ] {
            let q = normalize_quat(q).unwrap();
            let back = quat_from_mat(&mat_from_quat(q));
            let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
            for i in 0..4 {
                assert!((back[i] - sign * q[i]).abs() < 1e-12, "{q:?} -> {back:?}");
            }
        }
        assert!(normalize_quat([0.0; 4]).is_err());
        assert!(normalize_quat([f64::NAN, 1.0, 0.0, 0.0]).is_err());
    }

    #[test]
    fn log_inverts_exp_up_to_pi() {
        for (axis, angle) in [
            (Vector3::new(1.0, 0.0, 0.0), 0.0),
            (Vector3::new(1.0, 2.0, 3.0), 1e-9),
            (Vector3::new(0.3, -1.0, 0.2), 0.7),
            (Vector3::new(0.0, 0.0, 1.0), 3.0),
            (Vector3::new(1.0, 1.0, 0.0), std::f64::consts::PI - 1e-7),
        ] {
            let phi = axis.normalize() * angle;
            let back = log_so3(&exp_so3(&phi));
            assert!((back - phi).norm() < 1e-9, "{phi} -> {back}");
        }
        // Exactly π: the axis is recovered up to sign.
        let phi = Vector3::new(0.0, 1.0, 0.0) * std::f64::consts::PI;
        let back = log_so3(&exp_so3(&phi));
        assert!((back.norm() - std::f64::consts::PI).abs() < 1e-9);
        assert!(back.normalize().dot(&phi.normalize()).abs() > 1.0 - 1e-9);
    }

    #[test]
    fn left_jacobian_inverse_matches_finite_differences() {
        let h = 1e-6;
        for phi in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-5, 0.0, -2e-5),
            Vector3::new(0.4, -0.2, 0.9),
            Vector3::new(-2.0, 1.0, 1.5),
        ] {
            let r = exp_so3(&phi);
            let jinv = left_jacobian_inverse(&phi);
            for k in 0..3 {
                let mut d = Vector3::zeros();
                d[k] = h;
                let plus = log_so3(&(exp_so3(&d) * r));
                let minus = log_so3(&(exp_so3(&-d) * r));
                let fd = (plus - minus) / (2.0 * h);
                assert!(
                    (fd - jinv.column(k)).norm() < 1e-6,
                    "{phi}: {fd} vs {}",
                    jinv.column(k)
                );
            }
        }
    }

    #[test]
    fn pose_algebra() {
        let a = Pose::from_pos_quat([0.1, 0.2, 0.3], [0.9, 0.1, -0.3, 0.2]).unwrap();
        let b = Pose::from_pos_quat([-0.5, 0.0, 1.0], [0.2, 0.7, 0.1, -0.4]).unwrap();
        let rel = b.relative_to(&a);
        let back = a.compose(&rel);
        let (dp, da) = back.distance(&b);
        assert!(dp < 1e-12 && da < 1e-9);
        let (dp, da) = a.compose(&a.inverse()).distance(&Pose::IDENTITY);
        assert!(dp < 1e-12 && da < 1e-9);
        assert!(Pose::from_pos_quat([f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]).is_err());
    }
}
