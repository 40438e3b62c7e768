//! The `wbhold` application: running tasks (the simulation loop, logging, summary).
//! The command line lives in `main.rs`; everything it does is here so tests can call it.
pub mod arm;
pub mod criteria;
pub mod exp_grasp;
pub mod exp_hold;

pub mod experiments;
pub mod holds;
pub mod ik_cmd;
pub mod manip;
pub mod primitive;
pub mod report;
pub mod run;
pub mod seeds;
pub mod sequencer;
pub mod serve;
pub mod shard;
pub mod summary;

pub use run::{RunError, RunOptions, StopReason, World, run_task};
pub use summary::Summary;
