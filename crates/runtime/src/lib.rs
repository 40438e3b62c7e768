//! wbhold's run loop.
//!
//! - [`Runner`]: the only 1 kHz loop — a [`Driver`] updates before every tick (a task's
//!   sequencer, or an experiment's own driver), the robot ticks, [`Observer`]s watch after it
//!   (the [`McapLog`], the pelvis [`Drift`]); a fall, an unstable simulation or a stop request
//!   ends it cleanly;
//! - [`run_task`]: a task file's run to its [`Summary`], with its success criteria.
mod drift;
mod error;
mod mcap;
mod observer;
mod run;
mod runner;
mod summary;
mod task;

pub use drift::Drift;
pub use error::{RunError, StopReason, with_causes};
pub use mcap::McapLog;
pub use observer::{Observed, Observer};
pub use run::{RunOptions, default_mcap_path, run_task, utc_stamp};
pub use runner::{Driver, Flow, RunEnd, Runner};
pub use summary::{ObjectPose, Summary};
