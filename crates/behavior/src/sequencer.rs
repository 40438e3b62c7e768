//! The task sequencer: runs `[[steps]]` in order, one behaviour at a time; watches the holds
//! between steps; logs what starts, ends, begins and breaks.
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::Holds;
use crate::result::StepResult;
use crate::stage::Status;
use crate::steps;
use wbhold_log::{Event, EventSink, Level, LogError};
use wbhold_robot::{Robot, RobotError};
use wbhold_task::Step;

/// Where the sequence stands after an update.
#[derive(Debug, Clone, PartialEq)]
pub enum SeqState {
    Running,
    /// Every step succeeded.
    Finished,
    /// A step failed (its result carries the reason); later steps do not run.
    Failed,
}

/// Errors that stop a run (a step's own failure is not one: it ends the step).
#[derive(Debug, thiserror::Error)]
pub enum SeqError {
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error("MCAP log: {0}")]
    Log(#[from] LogError),
}

/// Why the next step did not start.
enum StepStart {
    /// It cannot run here: it fails.
    Failed(Failure),
    /// The run stops.
    Fatal(SeqError),
}

/// The running step.
struct Active {
    index: usize,
    behavior: Box<dyn Behavior>,
}

/// Runs the steps of a task.
pub struct Sequencer {
    steps: Vec<Step>,
    next: usize,
    active: Option<Active>,
    results: Vec<StepResult>,
    /// The objects held now (holds persist across steps).
    holds: Holds,
}

impl Sequencer {
    pub fn new(steps: &[Step]) -> Sequencer {
        Sequencer {
            steps: steps.to_vec(),
            next: 0,
            active: None,
            results: Vec::with_capacity(steps.len()),
            holds: Holds::new(),
        }
    }

    /// Index of the running step.
    pub fn current(&self) -> Option<usize> {
        self.active.as_ref().map(|a| a.index)
    }

    /// The results of the steps started so far.
    pub fn results(&self) -> &[StepResult] {
        &self.results
    }

    /// The objects held now.
    pub fn holds(&self) -> &Holds {
        &self.holds
    }

    /// The results, once the run is over.
    pub fn into_results(self) -> Vec<StepResult> {
        self.results
    }

    /// Checks the running step and starts the next one; call before every tick.
    pub fn update(
        &mut self,
        robot: &mut Robot,
        log: &mut dyn EventSink,
    ) -> Result<SeqState, SeqError> {
        loop {
            let Some(active) = self.active.as_mut() else {
                if self.next >= self.steps.len() {
                    return Ok(SeqState::Finished);
                }
                match self.start(robot, log) {
                    Ok(()) => continue,
                    Err(StepStart::Failed(why)) => {
                        self.end(robot, log, Err(why))?;
                        return Ok(SeqState::Failed);
                    }
                    Err(StepStart::Fatal(e)) => return Err(e),
                }
            };
            let busy = self.steps[active.index].object();
            if let Some(why) = check_holds(&mut self.holds, robot, busy, log)? {
                self.end(robot, log, Err(why))?;
                return Ok(SeqState::Failed);
            }
            match active.behavior.update(robot) {
                Status::Running => return Ok(SeqState::Running),
                Status::Done => {
                    let change = active.behavior.on_success();
                    self.change_holds(robot, log, change)?;
                    self.end(robot, log, Ok(None))?;
                }
                Status::Failed(why) => {
                    self.end(robot, log, Err(why))?;
                    return Ok(SeqState::Failed);
                }
            }
        }
    }

    /// After a step succeeded: the hold it began or ended.
    fn change_holds(
        &mut self,
        robot: &mut Robot,
        log: &mut dyn EventSink,
        change: HoldChange,
    ) -> Result<(), SeqError> {
        let time = robot.time();
        match change {
            HoldChange::Keep => {}
            HoldChange::End { object } => {
                if let Some(h) = self.holds.remove(&object) {
                    log.event(Event {
                        time,
                        level: Level::Info,
                        name: "hold_end".into(),
                        message: format!("{} ended: released", h.describe()),
                    })?;
                }
            }
            HoldChange::Begin { object, side, kind } => {
                let Some(body) = robot.object(&object).map(|o| o.body) else {
                    return Ok(());
                };
                // The robot holds it now: a helper holding it still (`handover`) lets go.
                robot.let_go(&object);
                // A hold it replaces (an under-arm hold the other gripper took over) ends.
                if let Some(h) = self.holds.remove(&object) {
                    log.event(Event {
                        time,
                        level: Level::Info,
                        name: "hold_end".into(),
                        message: format!(
                            "{} ended: taken by the {} gripper",
                            h.describe(),
                            side.as_str()
                        ),
                    })?;
                }
                self.holds.add(&object, body, side, kind, time);
                if let Some(h) = self.holds.get(&object) {
                    log.event(Event {
                        time,
                        level: Level::Info,
                        name: "hold_start".into(),
                        message: format!("{} began", h.describe()),
                    })?;
                }
            }
        }
        Ok(())
    }

    /// Ends the running step as failed (e.g. the robot fell, the run was stopped).
    pub fn abort(
        &mut self,
        robot: &mut Robot,
        log: &mut dyn EventSink,
        why: &str,
    ) -> Result<(), SeqError> {
        if self.active.is_some() {
            self.end(robot, log, Err(Failure::aborted(why)))?;
        }
        Ok(())
    }

    /// Ends the running step successfully where the run was cut short on purpose (`--duration`).
    pub fn cut(&mut self, robot: &mut Robot, log: &mut dyn EventSink) -> Result<(), SeqError> {
        if self.active.is_some() {
            self.end(robot, log, Ok(Some("cut by --duration")))?;
        }
        Ok(())
    }

    /// Starts the next step. A step that cannot start (e.g. an unreachable keypoint) is
    /// logged as started, then failed.
    fn start(&mut self, robot: &mut Robot, log: &mut dyn EventSink) -> Result<(), StepStart> {
        let index = self.next;
        self.next += 1;
        let step = &self.steps[index];
        let time = robot.time();
        log.event(Event {
            time,
            level: Level::Info,
            name: "step_start".into(),
            message: format!("step {index} ({}) starts", step.kind_name()),
        })
        .map_err(|e| StepStart::Fatal(e.into()))?;
        self.results.push(StepResult::started(index, step, time));
        let mut behavior = steps::behavior(step);
        let started = behavior.start(robot, &self.holds);
        self.active = Some(Active { index, behavior });
        started.map_err(|e| match e {
            StartError::Failed(why) => StepStart::Failed(why),
            StartError::Robot(e) => StepStart::Fatal(e.into()),
        })
    }

    /// Ends the running step: done (with an optional note) or failed.
    fn end(
        &mut self,
        robot: &mut Robot,
        log: &mut dyn EventSink,
        outcome: Result<Option<&str>, Failure>,
    ) -> Result<(), SeqError> {
        let Some(mut a) = self.active.take() else {
            return Ok(());
        };
        a.behavior.end(robot)?;
        let time = robot.time();
        let kind = self.steps[a.index].kind_name();
        let ok = outcome.is_ok();
        let message = match &outcome {
            Ok(note) => note.unwrap_or_default().to_string(),
            Err(why) => why.to_string(),
        };
        log.event(Event {
            time,
            level: if ok { Level::Info } else { Level::Error },
            name: if ok { "step_end" } else { "step_failed" }.into(),
            message: if ok {
                format!("step {} ({kind}) done", a.index)
            } else {
                format!("step {} ({kind}) failed: {message}", a.index)
            },
        })?;
        if let Some(r) = self.results.iter_mut().rev().find(|r| r.index == a.index) {
            r.end_s = Some(time);
            r.ok = ok;
            r.message = message;
            r.failure = outcome.err();
        }
        Ok(())
    }
}

/// A hold other than the running step's object broke: the reason the step fails.
fn check_holds(
    holds: &mut Holds,
    robot: &Robot,
    busy: Option<&str>,
    log: &mut dyn EventSink,
) -> Result<Option<Failure>, SeqError> {
    if holds.is_empty() {
        return Ok(None);
    }
    let Some(b) = holds.check(robot, busy) else {
        return Ok(None);
    };
    let why = Failure::new(
        FailureKind::Dropped,
        format!("{} broke: {}", b.held.describe(), b.why),
    );
    log.event(Event {
        time: robot.time(),
        level: Level::Error,
        name: "hold_broken".into(),
        message: why.to_string(),
    })?;
    Ok(Some(why))
}
