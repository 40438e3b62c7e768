//! wbhold's learned lower body (paper §II-B): HOMIE and AMO locomotion policies through
//! tract-onnx.
//!
//! - [`Manifest`]: a policy's TOML manifest (`policies/homie.toml`, `policies/amo.toml`):
//!   weights + sha256, joints by name, observation terms, history, action mapping, PD gains,
//!   torque limits, rate, commands;
//! - [`Policy`]: observation → action at the policy rate, history and other state inside;
//!   [`OnnxPolicy`] implements it for any manifest;
//! - [`PolicyLegs`]: the policy in the 1 kHz loop — observation from the simulation, the policy
//!   every `decimation` ticks, PD torques for the policy's joints every tick;
//! - [`standin`]: random-weight ONNX networks written from Rust (AMO's main network is not
//!   public in a form we can fetch; its pipeline is tested against a stand-in).
//!
//! ```no_run
//! use wbhold_policy::{Command, Manifest, OnnxPolicy, PolicyDir, PolicyLegs};
//! # fn demo(sim: &wbhold_sim::Sim) -> Result<(), wbhold_policy::PolicyError> {
//! let manifest = Manifest::homie()?;
//! let policy = OnnxPolicy::load(&manifest, &PolicyDir::locate())?;
//! let mut legs = PolicyLegs::new(sim, policy)?;
//! legs.set_command(Command { vx: 0.5, ..manifest.default_command() })?;
//! let mut cmd = vec![0.0; sim.nu()];
//! legs.compute(sim, &mut cmd)?; // every tick, between Sim::step1 and Sim::step2
//! # Ok(()) }
//! ```
mod error;
mod legs;
pub mod manifest;
pub mod math;
mod net;
mod policy;
pub mod standin;

pub use error::{ManifestError, PolicyError, WEIGHTS_HINT, WeightsFile};
pub use legs::{ActuatedJoint, PolicyLegs};
pub use manifest::{CommandName, Manifest};
pub use net::{OnnxNet, PolicyDir, sha256_hex};
pub use policy::{Command, OnnxPolicy, Policy, PolicyInput, load_policy};
