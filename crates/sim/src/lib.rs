//! wbhold's simulation binding: the only crate that touches `mujoco-rs` (MuJoCo 3.17.0).
//!
//! - [`assets`]: locating the robot models and checking them against `models/assets.sha256`;
//! - [`scene`]: composing a G1 body + an end-effector per arm ([`variant`]) + task objects with
//!   MjSpec, exporting MJCF;
//! - [`Sim`]: the running simulation, with name lookups done once at start-up.
pub mod assets;
mod error;
pub mod g1;
mod kinematics;
mod model;
pub mod scene;
mod sim;
pub mod variant;

pub use assets::Assets;
pub use error::SimError;
pub use kinematics::Kinematics;
pub use model::{GeomInfo, GeomKind, JointRef, Model, SensorRef};
pub use sim::{ContactInfo, MUJOCO_VERSION, Sim, check_mujoco_version};

use wbhold_task::TaskFile;

/// Composes and compiles the scene of a task, ready to step.
pub fn build(assets: &Assets, task: &TaskFile) -> Result<Sim, SimError> {
    build_with(assets, task, scene::SceneOptions::default())
}

/// [`build`] with composition options.
pub fn build_with(
    assets: &Assets,
    task: &TaskFile,
    opts: scene::SceneOptions,
) -> Result<Sim, SimError> {
    check_mujoco_version()?;
    let mut spec = scene::compose_with(assets, task, opts)?;
    let model = scene::compile(&mut spec)?;
    Ok(Sim::new(model)?.with_robot(variant::Robot::of(&task.robot)))
}
