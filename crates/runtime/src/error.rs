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
    /// The log failed earlier in the run ([`StopReason::LogFailed`]), for loops that cannot
    /// go on without it.
    #[error("the MCAP log stopped: {0}")]
    LogFailed(String),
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
    /// The MCAP log could not be written (e.g. the disk is full): the run stops at once.
    LogFailed(String),
}

impl StopReason {
    pub fn label(&self) -> String {
        match self {
            StopReason::Completed => "completed".into(),
            StopReason::StepFailed => "step failed".into(),
            StopReason::Fell => "fell".into(),
            StopReason::Interrupted => "interrupted".into(),
            StopReason::Unstable(why) => format!("unstable: {why}"),
            StopReason::LogFailed(_) => "log failed".into(),
        }
    }
}

/// `e` and its sources on one line, `a: b: c`, leaving out a source whose text the line already
/// holds (library errors often print their source themselves; the OS error under an MCAP write
/// error says which: full disk, file too large, …).
pub fn with_causes(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let more = s.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        source = s.source();
    }
    text
}
