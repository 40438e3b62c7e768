//! wbhold's simulation binding: the only crate that touches `mujoco-rs` (MuJoCo 3.17.0).
//!
//! - [`assets`]: locating the robot models and checking them against `models/assets.sha256`;
//! - [`desc`]: what a scene is made of ([`SceneDesc`]: robot variant, objects, props), the
//!   simulation's own description (the task format converts its files into it);
//! - [`scene`]: composing a G1 body + an end-effector per arm ([`variant`]) + objects and props
//!   with MjSpec, exporting MJCF;
//! - [`Sim`]: the running simulation, with name lookups done once at start-up.
pub mod assets;
pub mod desc;
mod error;
pub mod g1;
mod kinematics;
mod messages;
mod model;
pub mod scene;
mod sim;
pub mod variant;

pub use assets::Assets;
pub use desc::{EndEffector, ObjectSpec, PropKind, PropSpec, RobotBody, SceneDesc, Shape, Side};
pub use error::SimError;
pub use kinematics::Kinematics;
pub use messages::take_warnings;
pub use model::{GeomInfo, GeomKind, JointRef, Model, SensorRef};
pub use sim::{ContactDetail, ContactInfo, MUJOCO_VERSION, Sim, check_mujoco_version};

/// Composes and compiles a scene, ready to step.
pub fn build(assets: &Assets, desc: &SceneDesc) -> Result<Sim, SimError> {
    build_with(assets, desc, scene::SceneOptions::default())
}

/// [`build`] with composition options.
pub fn build_with(
    assets: &Assets,
    desc: &SceneDesc,
    opts: scene::SceneOptions,
) -> Result<Sim, SimError> {
    check_mujoco_version()?;
    let mut spec = scene::compose_with(assets, desc, opts)?;
    let model = scene::compile(&mut spec)?;
    Ok(Sim::new(model)?.with_robot(variant::Robot::of(desc.body, desc.end_effectors)))
}
