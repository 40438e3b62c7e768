//! wbhold's differential inverse kinematics, in the style of mink.
//!
//! - [`Configuration`]: a scratch MjData over the composed model restricted to a named joint set
//!   (by default the G1's 17 upper-body joints, [`G1_UPPER_BODY_JOINTS`]); the floating base,
//!   legs and grippers are held at their measured values ([`Configuration::set_held`]). Poses
//!   and Jacobians come from MuJoCo ([`Backend::MjData`]) or, by default, from an exact
//!   product-of-exponentials of the IK joints re-referenced from MuJoCo whenever the held dofs
//!   change ([`Backend::Chain`], ~2× faster per iteration);
//! - [`Task`]s, each an error and a Jacobian and so a weighted least-squares cost:
//!   [`FrameTask`] (world frame: the *global* mode), [`RelativeFrameTask`] (target in another
//!   frame such as `pelvis` or `torso_link`: the *local* mode), [`PostureTask`], [`DampingTask`];
//!   orientation errors use SO(3)'s log map and its exact Jacobian;
//! - [`Limit`]s, each a box on Δq: [`ConfigurationLimit`] (joint positions, with a gain so a
//!   step never crosses a limit, and an optional margin) and [`VelocityLimit`];
//! - [`IkSolver`]: stacks them into a dense box QP solved by a [`QpSolver`] (by default the
//!   active-set [`BoxQpSolver`]) and returns joint velocities ([`IkSolver::solve`], or the
//!   one-shot [`solve`]); [`integrate`] applies them; [`IkSolver::converge`] iterates to a
//!   target with Levenberg–Marquardt step control and optional random restarts, and reports
//!   why it stopped ([`IkStatus`]).
//!
//! - [`frames`]: yaw, tilt and heading-frame transforms, quaternion products and rotations about
//!   z, used by every crate above this one so each is computed one way; [`Side`] names an arm.
//!
//! Ill-conditioned or infeasible problems are typed errors ([`IkError`], [`QpError`]), never
//! NaN. Only `wbhold-sim` touches MuJoCo: this crate uses its [`wbhold_sim::Kinematics`].
//! Nothing allocates per iteration once the configuration, tasks and solver are built.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use wbhold_kin::*;
//! # let (model, qpos): (wbhold_sim::Model, Vec<f64>) = unimplemented!();
//! let mut cfg = Configuration::new(&model, &qpos)?; // 17 upper-body joints
//! let (l, pelvis) = (cfg.site("left_pinch")?, cfg.body("pelvis")?);
//! let mut reach = FrameTask::new(&cfg, l)?.with_lm_damping(0.1)?; // global mode
//! reach.set_target(Pose::from_pos_quat([0.45, 0.2, 0.95], [1.0, 0.0, 0.0, 0.0])?)?;
//! let mut hold = RelativeFrameTask::new(&cfg, cfg.site("right_pinch")?, pelvis)?; // local
//! hold.set_target_from_configuration(&cfg);
//! let mut posture = PostureTask::new(&cfg).with_cost(1e-4)?;
//! let mut damping = DampingTask::new(&cfg, 1e-2)?;
//! let (position, velocity) = (ConfigurationLimit::new(&cfg), VelocityLimit::g1(&cfg));
//! let mut ik = IkSolver::new(&cfg);
//! let mut v = vec![0.0; cfg.dim()];
//! // Each 1 kHz tick: measured base/legs in, one step out.
//! # let measured = qpos.clone();
//! cfg.set_held(&measured)?;
//! ik.solve(&cfg, &mut [&mut reach, &mut hold, &mut posture, &mut damping],
//!          &[&position, &velocity], 0.001, &mut v)?;
//! cfg.integrate(&v, 0.001)?; // joint targets: cfg.joint_positions(...)
//! # Ok(()) }
//! ```
mod configuration;
mod error;
pub mod frames;
mod limits;
mod pose;
pub mod qp;
mod solve;
mod stack;
mod tasks;

pub use configuration::{
    Backend, Configuration, Frame, G1_UPPER_BODY_JOINTS, IkJoint, JacobianScratch,
};
pub use error::{IkError, QpError};
pub use frames::Heading;
pub use limits::{ConfigurationLimit, G1_UPPER_BODY_VELOCITY_LIMITS, Limit, VelocityLimit};
pub use pose::{Pose, mat_from_quat, normalize_quat, quat_from_mat};
pub use qp::{BoxQp, BoxQpSolver, QpSolver, QpStats};
pub use solve::{ConvergeOptions, ConvergeReport, IkSolver, IkStatus, Objective, integrate, solve};
pub use stack::IkStack;
pub use tasks::{DampingTask, FrameError, FrameTask, PostureTask, RelativeFrameTask, Task};
pub use wbhold_sim::Side;
