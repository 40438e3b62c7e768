//! Errors of a run, and why a run ends.
use std::path::PathBuf;
use wbhold_behavior::SeqError;
use wbhold_log::LogError;
use wbhold_robot::RobotError;
use wbhold_sim::SimError;

/// Errors that stop a run (the CLI wraps them with anyhow). A step's own failure is not one:
/// it ends the run with [`StopReason::StepFailed`].
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error("MCAP log: {0}")]
    Log(#[from] LogError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl From<SeqError> for RunError {
    fn from(e: SeqError) -> RunError {
        match e {
            SeqError::Robot(e) => RunError::Robot(e),
            SeqError::Log(e) => RunError::Log(e),
        }
    }
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    Completed,
    /// A step failed; its result says why.
    StepFailed,
    Fell,
    Interrupted,
    Unstable(String),
}

impl StopReason {
    pub fn label(&self) -> String {
        match self {
            StopReason::Completed => "completed".into(),
            StopReason::StepFailed => "step failed".into(),
            StopReason::Fell => "fell".into(),
            StopReason::Interrupted => "interrupted".into(),
            StopReason::Unstable(why) => format!("unstable: {why}"),
        }
    }
}
