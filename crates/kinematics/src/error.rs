use wbhold_sim::SimError;

/// Errors of the box-QP solver ([`crate::QpSolver`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    #[error("QP dimensions do not match: {what} has length {found}, expected {expected}")]
    Dimension {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("QP input {what}[{index}] is not finite ({value})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("QP bounds are infeasible for variable {index}: lower {lower} > upper {upper}")]
    InfeasibleBounds {
        index: usize,
        lower: f64,
        upper: f64,
    },
    #[error(
        "QP Hessian is not positive definite or too ill-conditioned: pivot {pivot:e} of variable \
         {index} (largest diagonal {max_diagonal:e}); add a damping or posture task"
    )]
    IllConditioned {
        index: usize,
        pivot: f64,
        max_diagonal: f64,
    },
    #[error(
        "QP solver did not converge in {iterations} iterations (projected gradient {residual:e})"
    )]
    NoConvergence { iterations: usize, residual: f64 },
}

/// Errors of the differential IK.
#[derive(Debug, thiserror::Error)]
pub enum IkError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Qp(#[from] QpError),
    #[error("joint `{0}` is listed twice in the IK joint set")]
    DuplicateJoint(String),
    #[error("joint `{0}` is not a scalar (hinge/slide) joint, it cannot be an IK variable")]
    NotScalarJoint(String),
    #[error("joint `{0}` is not one of the IK joints")]
    NotAnIkJoint(String),
    #[error("the IK joint set is empty")]
    EmptyJointSet,
    #[error("{what} has length {found}, expected {expected}")]
    Dimension {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("{what} is not finite (index {index}: {value})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("invalid parameter {name} = {value}: {reason}")]
    Parameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("quaternion {0:?} cannot be normalised")]
    BadQuaternion([f64; 4]),
    #[error("the frame was not registered with this configuration (Configuration::site/body)")]
    UnknownFrame,
    #[error("the frame task on {0} has no target")]
    NoTarget(String),
    #[error(
        "joint limits are infeasible for `{joint}` at this step: Δq must lie in [{lower}, {upper}]"
    )]
    InfeasibleLimits {
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("joint `{joint}` has an empty range after the margin {margin}: [{lower}, {upper}]")]
    EmptyRange {
        joint: String,
        margin: f64,
        lower: f64,
        upper: f64,
    },
    #[error("the IK produced a non-finite {0}")]
    NonFiniteResult(&'static str),
}
