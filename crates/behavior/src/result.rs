//! The record of one step of a run.
use serde::Serialize;
use wbhold_task::Step;

/// Result of one `[[steps]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepResult {
    pub index: usize,
    pub kind: String,
    pub start_s: f64,
    /// `None` when the run stopped before the step ended.
    pub end_s: Option<f64>,
    pub ok: bool,
    /// Failure reason (empty on success).
    pub message: String,
    /// The failure, typed (what `message` prints).
    #[serde(skip)]
    pub failure: Option<crate::Failure>,
}

impl StepResult {
    pub fn started(index: usize, step: &Step, time: f64) -> StepResult {
        StepResult {
            index,
            kind: step.kind_name().to_string(),
            start_s: time,
            end_s: None,
            ok: false,
            message: String::new(),
            failure: None,
        }
    }
}
