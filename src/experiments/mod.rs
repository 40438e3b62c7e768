//! `wbhold experiment …`: the paper's experiments, each a driver of the run loop
//! ([`wbhold_runtime::Runner`]) on fresh robots, run in parallel and reported as
//! `results.json`, `results.md`, `results.csv` and PNG plots.
//!
//! - [`arm`]: Table I (reach) and Fig. 6 (circle), the upper-body controller standing;
//! - [`velocity`]: Table II, velocity tracking under load;
//! - [`grasp_place`]: Table III, grasp and place success;
//! - [`hold_walk`]: Table IV and Fig. 7, body holds while walking;
//! - [`common`]: what grasp-place and hold-walk share (trial poses, task fingerprints, shard
//!   results), [`shard`] the `--shard K/N` split and the merge, [`report`] the report folder.
pub mod arm;
pub mod common;
pub mod grasp_place;
pub mod hold_walk;
pub mod report;
pub mod shard;
pub mod velocity;

use std::path::PathBuf;
use wbhold_runtime::RunError;

/// Errors of an experiment (the CLI wraps them with anyhow).
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Run(#[from] RunError),
    /// Options the experiment cannot run with.
    #[error("{0}")]
    Options(String),
    /// The task file lacks what the experiment needs.
    #[error("{0}")]
    Task(String),
    /// A trial failed outside the robot's control (the first such job names itself).
    #[error("{0}")]
    Job(String),
    /// Shard results that cannot be joined.
    #[error("{0}")]
    Merge(String),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{what}: {source}")]
    Json {
        what: String,
        #[source]
        source: serde_json::Error,
    },
    /// A plot could not be drawn.
    #[error("{0}")]
    Plot(String),
}

impl ExperimentError {
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> ExperimentError {
        let path = path.to_path_buf();
        move |source| ExperimentError::Io { path, source }
    }
}
