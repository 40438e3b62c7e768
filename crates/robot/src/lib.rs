//! wbhold's robot: a Unitree G1 with its hands in one simulation, and everything that commands
//! it at 1 kHz.
//!
//! - [`Robot`]: the simulation (the only MjData, owned here), the [`ModelIndex`] of every body,
//!   site and sensor the layers above read (looked up by name once), the whole-body controllers
//!   (upper body, standing legs, hands), [`Locomotion`] (the walking policies and their
//!   command), an [`ArmDriver`] per arm and the [`WaistDriver`] (reference generators), and the
//!   [`Helper`]'s hands (the environment holding objects out to the robot). [`Robot::tick`]
//!   runs them in order; each writes only what it owns.
//! - [`ArmFrame`]: the pinch point, wrist and forearm — the frames that touch what is held.
//! - [`ArmReference`]: a Cartesian path of the pinch point tracked with online IK (the
//!   upper-body controller experiments).
//!
//! Behaviours (`wbhold-behavior`) command the robot through its methods; the run loop
//! (`wbhold-runtime`) ticks it.
mod arm;
mod error;
mod frame;
pub mod helper;
mod index;
mod locomotion;
mod reference;
mod robot;
mod waist;

pub use arm::{
    ArmDriver, Contact, Follow, Keypoint, PRESS_FILTER_S, PlanError, SHOULDER_ROLL_CLEARANCE,
    arm_joints,
};
pub use error::RobotError;
pub use frame::{ArmFrame, SensorSum};
pub use helper::Helper;
pub use index::{ModelIndex, Object, Zone};
pub use locomotion::{Locomotion, shipped_manifest};
pub use reference::{ArmReference, Circle, Line, Path};
pub use robot::{FALL_HEIGHT, FALL_TILT_DEG, Robot};
pub use waist::{WAIST_JOINTS, WaistDriver};
