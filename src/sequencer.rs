//! The task sequencer: runs `[[steps]]` in order, one at a time, each a small stage machine that
//! starts, is checked before every tick, and ends done or failed with a reason.
use crate::run::{RunError, World};
use crate::summary::StepResult;
use wbhold_log::{Event, Level, McapLogger};
use wbhold_task::{Step, WalkUntil};

/// Where the sequence stands after an update.
#[derive(Debug, Clone, PartialEq)]
pub enum SeqState {
    Running,
    /// Every step succeeded.
    Finished,
    /// A step failed (its result carries the reason); later steps do not run.
    Failed,
}

#[derive(Debug, Clone, Copy)]
struct Active {
    index: usize,
    start_time: f64,
    start_xy: [f64; 2],
}

/// Runs the steps of a task.
#[derive(Debug)]
pub struct Sequencer {
    steps: Vec<Step>,
    next: usize,
    active: Option<Active>,
    pub results: Vec<StepResult>,
}

impl Sequencer {
    pub fn new(steps: &[Step]) -> Sequencer {
        Sequencer {
            steps: steps.to_vec(),
            next: 0,
            active: None,
            results: Vec::with_capacity(steps.len()),
        }
    }

    /// Index of the running step.
    pub fn current(&self) -> Option<usize> {
        self.active.map(|a| a.index)
    }

    /// Checks the running step and starts the next one; call before every tick.
    pub fn update(
        &mut self,
        world: &mut World,
        log: &mut McapLogger,
    ) -> Result<SeqState, RunError> {
        loop {
            let Some(a) = self.active else {
                if self.next >= self.steps.len() {
                    return Ok(SeqState::Finished);
                }
                self.start(world, log)?;
                continue;
            };
            match self.check(world, a) {
                None => return Ok(SeqState::Running),
                Some(Ok(())) => {
                    self.end(world, log, true, String::new())?;
                }
                Some(Err(why)) => {
                    self.end(world, log, false, why)?;
                    return Ok(SeqState::Failed);
                }
            }
        }
    }

    /// Ends the running step as failed (e.g. the robot fell, the run was stopped).
    pub fn abort(
        &mut self,
        world: &World,
        log: &mut McapLogger,
        why: &str,
    ) -> Result<(), RunError> {
        if self.active.is_some() {
            self.end(world, log, false, why.to_string())?;
        }
        Ok(())
    }

    /// Ends the running step successfully where the run was cut short on purpose (`--duration`).
    pub fn cut(&mut self, world: &World, log: &mut McapLogger) -> Result<(), RunError> {
        if self.active.is_some() {
            self.end(world, log, true, "cut by --duration".into())?;
        }
        Ok(())
    }

    fn start(&mut self, world: &mut World, log: &mut McapLogger) -> Result<(), RunError> {
        let index = self.next;
        self.next += 1;
        let step = &self.steps[index];
        let time = world.sim.time();
        match step {
            Step::Hold { .. } => world.hold_still()?,
            Step::Stand { .. } => world.stand(),
            Step::Walk(w) => world.walk(w)?,
        }
        let p = world.sim.xpos(world.pelvis);
        self.active = Some(Active {
            index,
            start_time: time,
            start_xy: [p[0], p[1]],
        });
        log.event(Event {
            time,
            level: Level::Info,
            name: "step_start".into(),
            message: format!("step {index} ({}) starts", step.kind_name()),
        })?;
        self.results.push(StepResult::started(index, step, time));
        Ok(())
    }

    /// `None` while the step runs; `Some(Ok)` when done; `Some(Err(reason))` when it failed.
    fn check(&self, world: &World, a: Active) -> Option<Result<(), String>> {
        let elapsed = world.sim.time() - a.start_time;
        // Half a tick of slack so float time reaches exact durations.
        let half_tick = world.sim.timestep() * 0.5;
        match &self.steps[a.index] {
            Step::Hold { duration } | Step::Stand { duration } => {
                (elapsed + half_tick >= *duration).then_some(Ok(()))
            }
            Step::Walk(w) => {
                let p = world.sim.xpos(world.pelvis);
                let walked = (p[0] - a.start_xy[0]).hypot(p[1] - a.start_xy[1]);
                let expected = self.steps[a.index].expected_duration();
                let timeout = w.timeout.unwrap_or(2.0 * expected + 5.0);
                match w.until {
                    WalkUntil::Duration(d) if elapsed + half_tick >= d => Some(Ok(())),
                    WalkUntil::Distance(d) if walked >= d => Some(Ok(())),
                    WalkUntil::Distance(d) if elapsed >= timeout => Some(Err(format!(
                        "timeout: walked {walked:.2} of {d:.2} m in {elapsed:.1} s"
                    ))),
                    _ => None,
                }
            }
        }
    }

    fn end(
        &mut self,
        world: &World,
        log: &mut McapLogger,
        ok: bool,
        message: String,
    ) -> Result<(), RunError> {
        let Some(a) = self.active.take() else {
            return Ok(());
        };
        let time = world.sim.time();
        let kind = self.steps[a.index].kind_name();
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
        }
        Ok(())
    }
}
