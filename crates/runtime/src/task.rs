//! A task's run: its robot driven by its sequencer, logged to MCAP.
use crate::error::{RunError, StopReason};
use crate::mcap::McapLog;
use crate::runner::{Driver, Flow, Runner};
use std::path::Path;
use wbhold_behavior::{SeqState, Sequencer};
use wbhold_log::{EventSink, Tap};
use wbhold_robot::Robot;
use wbhold_sim::{Assets, ModelCache};
use wbhold_task::TaskFile;

impl Driver for Sequencer {
    fn update(&mut self, robot: &mut Robot, events: &mut dyn EventSink) -> Result<Flow, RunError> {
        Ok(match Sequencer::update(self, robot, events)? {
            SeqState::Running => Flow::Running,
            SeqState::Finished => Flow::Finished,
            SeqState::Failed => Flow::Failed,
        })
    }

    fn abort(
        &mut self,
        robot: &mut Robot,
        events: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError> {
        let why = match why {
            StopReason::Fell => "the robot fell".to_string(),
            other => other.label(),
        };
        Ok(Sequencer::abort(self, robot, events, &why)?)
    }
}

impl Runner<Sequencer> {
    /// Builds the robot of `task` (its compiled model from wbhold's cache when this scene ran
    /// before, [`ModelCache::from_env`]) and readies its steps; with `log`, the run is written
    /// to that MCAP file (and `tap`, if any, sees every message).
    pub fn for_task(
        task: &TaskFile,
        seed: u64,
        log: Option<(&Path, Option<Box<dyn Tap>>)>,
    ) -> Result<Runner<Sequencer>, RunError> {
        let assets = Assets::locate()?;
        let mut robot = Robot::cached(&assets, task, &ModelCache::from_env())?;
        // Before the log exists: a task whose policy weights are missing leaves no log.
        robot.load_policies(&task.policies())?;
        let log = match log {
            Some((path, tap)) => Some(McapLog::create(
                path,
                &robot,
                &task.task.name,
                seed,
                task.sim.log_rate_hz,
                tap,
            )?),
            None => None,
        };
        let runner = Runner::new(robot, Sequencer::new(&task.steps));
        Ok(match log {
            Some(log) => runner.with_log(log),
            None => runner,
        })
    }

    /// Ends the running step successfully where the run was cut short on purpose.
    pub fn cut(&mut self) -> Result<(), RunError> {
        let mut events = Vec::new();
        let (robot, seq) = self.parts();
        seq.cut(robot, &mut events)?;
        for e in events {
            self.event(e)?;
        }
        Ok(())
    }
}

impl Runner<Sequencer> {
    /// Replaces the robot with a fresh one of `task` (the same scene as the log's) and its
    /// steps; the log goes on, its times continuing from `offset_s`.
    pub fn reset(&mut self, task: &TaskFile, offset_s: f64) -> Result<(), RunError> {
        let assets = Assets::locate()?;
        let mut robot = Robot::cached(&assets, task, &ModelCache::from_env())?;
        robot.load_policies(&task.policies())?;
        if let Some(log) = self.log_mut() {
            log.restart(&robot, &task.task.name, offset_s)?;
        }
        self.replace(robot, Sequencer::new(&task.steps));
        Ok(())
    }
}
