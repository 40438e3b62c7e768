//! Limits: each tightens a box lower ≤ Δq ≤ upper on the next displacement of the IK variables
//! (every limit of this crate is a box, so the IK's QP is a box QP).
use crate::configuration::check_len;
use crate::{Configuration, IkError};

/// Joint velocity limits of the Unitree G1 (rad/s), from the `velocity` attribute of Unitree's
/// `g1_29dof` URDF (the MJCF has no velocity limits). Upper body only.
pub const G1_UPPER_BODY_VELOCITY_LIMITS: [(&str, f64); 17] = [
    ("waist_yaw_joint", 32.0),
    ("waist_roll_joint", 37.0),
    ("waist_pitch_joint", 37.0),
    ("left_shoulder_pitch_joint", 37.0),
    ("left_shoulder_roll_joint", 37.0),
    ("left_shoulder_yaw_joint", 37.0),
    ("left_elbow_joint", 37.0),
    ("left_wrist_roll_joint", 37.0),
    ("left_wrist_pitch_joint", 22.0),
    ("left_wrist_yaw_joint", 22.0),
    ("right_shoulder_pitch_joint", 37.0),
    ("right_shoulder_roll_joint", 37.0),
    ("right_shoulder_yaw_joint", 37.0),
    ("right_elbow_joint", 37.0),
    ("right_wrist_roll_joint", 37.0),
    ("right_wrist_pitch_joint", 22.0),
    ("right_wrist_yaw_joint", 22.0),
];

/// A box constraint on Δq.
pub trait Limit {
    /// Tightens `lower`/`upper` (length n) for a step of `dt` seconds from `cfg`:
    /// lower ← max(lower, ·), upper ← min(upper, ·).
    fn constrain(
        &self,
        cfg: &Configuration,
        dt: f64,
        lower: &mut [f64],
        upper: &mut [f64],
    ) -> Result<(), IkError>;
}

/// Joint position limits: Δq ∈ [gain·(q_min + margin − q), gain·(q_max − margin − q)], so with a
/// gain ≤ 1 a step never crosses a limit (it covers at most `gain` of the remaining distance).
/// From outside the range the box pulls the joint back in. Unlimited joints are unconstrained.
///
/// Defaults: gain 0.95, margin 0.
#[derive(Debug, Clone)]
pub struct ConfigurationLimit {
    gain: f64,
    margin: f64,
    range: Vec<[f64; 2]>,
    names: Vec<String>,
}

impl ConfigurationLimit {
    pub fn new(cfg: &Configuration) -> ConfigurationLimit {
        ConfigurationLimit {
            gain: 0.95,
            margin: 0.0,
            range: cfg
                .joints()
                .iter()
                .map(|j| j.range.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]))
                .collect(),
            names: cfg.joints().iter().map(|j| j.name.clone()).collect(),
        }
    }

    /// Builder: gain in (0, 1].
    pub fn with_gain(mut self, gain: f64) -> Result<ConfigurationLimit, IkError> {
        if !(gain.is_finite() && gain > 0.0 && gain <= 1.0) {
            return Err(IkError::Parameter {
                name: "limit gain",
                value: gain,
                reason: "must be in (0, 1]",
            });
        }
        self.gain = gain;
        Ok(self)
    }

    /// Builder: keep `margin` (rad or m) away from every limit. The range must stay non-empty.
    pub fn with_margin(mut self, margin: f64) -> Result<ConfigurationLimit, IkError> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(IkError::Parameter {
                name: "limit margin",
                value: margin,
                reason: "must be finite and ≥ 0",
            });
        }
        for (r, name) in self.range.iter().zip(&self.names) {
            if r[0] + margin > r[1] - margin {
                return Err(IkError::EmptyRange {
                    joint: name.clone(),
                    margin,
                    lower: r[0],
                    upper: r[1],
                });
            }
        }
        self.margin = margin;
        Ok(self)
    }

    /// Builder: narrows one joint's range to its intersection with `[lower, upper]` (e.g. to
    /// keep an arm clear of the torso, which the IK has no collision model for).
    pub fn with_range(
        mut self,
        joint: &str,
        lower: f64,
        upper: f64,
    ) -> Result<ConfigurationLimit, IkError> {
        let Some(k) = self.names.iter().position(|n| n == joint) else {
            return Err(IkError::NotAnIkJoint(joint.to_string()));
        };
        let r = self.range[k];
        let (lo, hi) = (r[0].max(lower), r[1].min(upper));
        if lo + self.margin > hi - self.margin || lo.is_nan() || hi.is_nan() {
            return Err(IkError::EmptyRange {
                joint: joint.to_string(),
                margin: self.margin,
                lower: lo,
                upper: hi,
            });
        }
        self.range[k] = [lo, hi];
        Ok(self)
    }

    pub fn gain(&self) -> f64 {
        self.gain
    }
    pub fn margin(&self) -> f64 {
        self.margin
    }
}

impl Limit for ConfigurationLimit {
    fn constrain(
        &self,
        cfg: &Configuration,
        _dt: f64,
        lower: &mut [f64],
        upper: &mut [f64],
    ) -> Result<(), IkError> {
        let n = cfg.dim();
        check_len("position limits", self.range.len(), n)?;
        let q = cfg.qpos();
        for (k, (j, r)) in cfg.joints().iter().zip(&self.range).enumerate() {
            let qk = q[j.qpos];
            let lo = self.gain * (r[0] + self.margin - qk);
            let hi = self.gain * (r[1] - self.margin - qk);
            if lo > lower[k] {
                lower[k] = lo;
            }
            if hi < upper[k] {
                upper[k] = hi;
            }
        }
        Ok(())
    }
}

/// Joint velocity limits: |Δq| ≤ v_max·dt.
#[derive(Debug, Clone)]
pub struct VelocityLimit {
    vmax: Vec<f64>,
}

impl VelocityLimit {
    /// Limits by joint name (rad/s or m/s, > 0). Every name must be an IK variable; IK joints
    /// not listed are unconstrained.
    pub fn new(cfg: &Configuration, limits: &[(&str, f64)]) -> Result<VelocityLimit, IkError> {
        let mut vmax = vec![f64::INFINITY; cfg.dim()];
        for (name, v) in limits {
            let k = cfg
                .joint_index(name)
                .ok_or_else(|| IkError::NotAnIkJoint(name.to_string()))?;
            if !(v.is_finite() && *v > 0.0) {
                return Err(IkError::Parameter {
                    name: "velocity limit",
                    value: *v,
                    reason: "must be finite and > 0",
                });
            }
            vmax[k] = *v;
        }
        Ok(VelocityLimit { vmax })
    }

    /// The G1's upper-body limits ([`G1_UPPER_BODY_VELOCITY_LIMITS`]) for the IK joints among
    /// them (others are unconstrained).
    pub fn g1(cfg: &Configuration) -> VelocityLimit {
        let mut vmax = vec![f64::INFINITY; cfg.dim()];
        for (name, v) in G1_UPPER_BODY_VELOCITY_LIMITS {
            if let Some(k) = cfg.joint_index(name) {
                vmax[k] = v;
            }
        }
        VelocityLimit { vmax }
    }

    /// Per IK variable (∞ when unconstrained).
    pub fn max_velocity(&self) -> &[f64] {
        &self.vmax
    }
}

impl Limit for VelocityLimit {
    fn constrain(
        &self,
        cfg: &Configuration,
        dt: f64,
        lower: &mut [f64],
        upper: &mut [f64],
    ) -> Result<(), IkError> {
        check_len("velocity limits", self.vmax.len(), cfg.dim())?;
        for (k, v) in self.vmax.iter().enumerate() {
            let d = v * dt;
            if -d > lower[k] {
                lower[k] = -d;
            }
            if d < upper[k] {
                upper[k] = d;
            }
        }
        Ok(())
    }
}
