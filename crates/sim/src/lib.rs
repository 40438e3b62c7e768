//! wbhold's simulation binding: the only crate that touches `mujoco-rs` (MuJoCo 3.17.0).
//!
//! - [`assets`]: locating the robot models and checking them against `models/assets.sha256`;
//! - [`desc`]: what a scene is made of ([`SceneDesc`]: robot variant, objects, props), the
//!   simulation's own description (the task format converts its files into it);
//! - [`scene`]: composing a G1 body + an end-effector per arm ([`variant`]) + objects and props
//!   with MjSpec, exporting MJCF;
//! - [`Sim`]: the running simulation, with name lookups done once at start-up.
pub mod assets;
pub mod cache;
mod cache_dir;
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
pub use cache::{ModelCache, ModelOrigin};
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

/// [`build`] with composition options (composed and compiled; [`build_cached`] can skip both).
pub fn build_with(
    assets: &Assets,
    desc: &SceneDesc,
    opts: scene::SceneOptions,
) -> Result<Sim, SimError> {
    build_cached(assets, desc, opts, &ModelCache::off())
}

/// [`build_with`] through `cache`: a scene built before loads its compiled model from there
/// (the assets are still checked against the manifest); otherwise it is composed, compiled
/// and stored. [`Model::origin`] says which.
pub fn build_cached(
    assets: &Assets,
    desc: &SceneDesc,
    opts: scene::SceneOptions,
    cache: &ModelCache,
) -> Result<Sim, SimError> {
    check_mujoco_version()?;
    let robot = variant::Robot::of(desc.body, desc.end_effectors);
    for dir in std::iter::once(robot.body.dir).chain(robot.hands.iter().filter_map(|h| h.dir)) {
        assets.verified_dir(dir)?;
    }
    let key = ModelCache::key(assets.root(), desc, &opts);
    let (model, origin) = match cache.load(&key) {
        Some(model) => (model, ModelOrigin::Cached),
        None => {
            let mut spec = scene::compose_with(assets, desc, opts)?;
            let model = scene::compile(&mut spec)?;
            let origin = match (cache.dir(), cache.store(&key, &model)) {
                (None, _) => ModelOrigin::Compiled,
                (Some(_), Ok(())) => ModelOrigin::CompiledAndCached,
                (Some(_), Err(e)) => ModelOrigin::CompiledNotCached(e.to_string()),
            };
            (model, origin)
        }
    };
    Ok(Sim::new(model)?.with_robot(robot).with_origin(origin))
}
