//! The run loop, the only one: a [`Driver`] decides before every tick, the robot ticks,
//! observers watch after it. Tasks drive it with their sequencer; experiments with drivers of
//! their own; the MCAP log is an observer, so every loop runs the same with or without one.
use crate::drift::Drift;
use crate::error::{RunError, StopReason};
use crate::mcap::McapLog;
use crate::observer::{Observed, Observer};
use wbhold_log::{Event, EventSink, Level, LogError, LogStats};
use wbhold_robot::{Robot, RobotError};
use wbhold_sim::SimError;

/// What a driver says after its update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Tick on.
    Running,
    /// It is done: the run completes (unless told to keep going).
    Finished,
    /// It failed: the run stops.
    Failed,
}

/// What commands the robot, tick by tick.
pub trait Driver {
    /// Before every tick: check progress, command the robot, report events.
    fn update(&mut self, robot: &mut Robot, events: &mut dyn EventSink) -> Result<Flow, RunError>;

    /// After every tick (the robot's state is the new one): measure what the driver needs.
    fn observe(&mut self, _robot: &Robot, _tick: u64) -> Result<(), RunError> {
        Ok(())
    }

    /// The run stops from outside the driver (a fall, a stop request, an unstable simulation):
    /// end what runs.
    fn abort(
        &mut self,
        robot: &mut Robot,
        events: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError>;
}

/// Events the driver reports during an update, kept until the observers have seen them.
#[derive(Default)]
struct EventBuffer(Vec<Event>);

impl EventSink for EventBuffer {
    fn event(&mut self, ev: Event) -> Result<(), LogError> {
        self.0.push(ev);
        Ok(())
    }
}

/// A run: the robot, its driver, the observers.
pub struct Runner<D> {
    robot: Robot,
    driver: D,
    log: Option<McapLog>,
    drift: Drift,
    events: EventBuffer,
    /// Every event of the run, if asked for ([`Runner::recording_events`]).
    recorded: Option<Vec<Event>>,
    tick: u64,
    fell: bool,
}

/// What a finished [`Runner`] leaves behind.
pub struct RunEnd<D> {
    pub robot: Robot,
    pub driver: D,
    /// What the MCAP log holds, if there was one.
    pub stats: Option<LogStats>,
    pub drift: Drift,
    pub fell: bool,
    /// Every event of the run, if it recorded them.
    pub events: Vec<Event>,
}

impl<D: Driver> Runner<D> {
    /// A run of `driver` on `robot`, observed by nothing but its drift watch.
    pub fn new(robot: Robot, driver: D) -> Runner<D> {
        Runner {
            drift: Drift::new(&robot),
            robot,
            driver,
            log: None,
            events: EventBuffer(Vec::with_capacity(16)),
            recorded: None,
            tick: 0,
            fell: false,
        }
    }

    /// The same run, logged to MCAP.
    pub fn with_log(mut self, log: McapLog) -> Runner<D> {
        self.log = Some(log);
        self
    }

    /// The same run, keeping every event (tests read them; a log has them too).
    pub fn recording_events(mut self) -> Runner<D> {
        self.recorded = Some(Vec::new());
        self
    }

    /// The events so far, if the run records them.
    pub fn events(&self) -> &[Event] {
        self.recorded.as_deref().unwrap_or_default()
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The robot, to command it from outside the driver (`wbhold serve`'s teleop).
    pub fn robot_mut(&mut self) -> &mut Robot {
        &mut self.robot
    }

    /// The robot and the driver at once.
    pub fn parts(&mut self) -> (&mut Robot, &mut D) {
        (&mut self.robot, &mut self.driver)
    }

    /// Replaces the robot and its driver (e.g. the same scene, rebuilt); the observers go on.
    pub fn replace(&mut self, robot: Robot, driver: D) {
        self.drift = Drift::new(&robot);
        self.robot = robot;
        self.driver = driver;
        self.tick = 0;
        self.fell = false;
    }

    pub fn driver(&self) -> &D {
        &self.driver
    }

    pub fn driver_mut(&mut self) -> &mut D {
        &mut self.driver
    }

    /// Ticks since the robot was built.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    pub fn fell(&self) -> bool {
        self.fell
    }

    pub fn drift(&self) -> &Drift {
        &self.drift
    }

    pub fn log_mut(&mut self) -> Option<&mut McapLog> {
        self.log.as_mut()
    }

    /// Hands an event to the observers.
    pub fn event(&mut self, event: Event) -> Result<(), RunError> {
        if let Some(log) = &mut self.log {
            log.event(&event)?;
        }
        if let Some(r) = &mut self.recorded {
            r.push(event);
        }
        Ok(())
    }

    /// A message of the run's own (e.g. a command from outside), at the current time.
    pub fn note(&mut self, level: Level, name: &str, message: String) -> Result<(), RunError> {
        let time = self.robot.time();
        self.event(Event {
            time,
            level,
            name: name.into(),
            message,
        })
    }

    fn flush_events(&mut self) -> Result<(), RunError> {
        let mut events = std::mem::take(&mut self.events.0);
        let result = events.drain(..).try_for_each(|e| self.event(e));
        self.events.0 = events;
        result
    }

    /// Ends what the driver runs for `why`, and shows the observers its events.
    pub fn abort(&mut self, why: &StopReason) -> Result<(), RunError> {
        self.driver.abort(&mut self.robot, &mut self.events, why)?;
        self.flush_events()
    }

    /// One pass of the loop: the driver's update, the stop request, one tick, the observers,
    /// the fall check. `Some(reason)` ends the loop (the driver has been aborted for it).
    /// `keep_going`: once the driver is done, keep ticking instead of completing.
    ///
    /// A log that can no longer be written (a full disk) ends the loop with
    /// [`StopReason::LogFailed`]: the log is dropped (what it wrote stays recoverable up to
    /// its last complete chunk) and the run ends without it.
    pub fn step(&mut self, keep_going: bool, stop: bool) -> Result<Option<StopReason>, RunError> {
        match self.step_logged(keep_going, stop) {
            Err(RunError::Log(e)) if self.log.is_some() => {
                self.log = None;
                let reason = StopReason::LogFailed(crate::error::with_causes(&e));
                self.abort(&reason)?;
                Ok(Some(reason))
            }
            other => other,
        }
    }

    fn step_logged(
        &mut self,
        keep_going: bool,
        stop: bool,
    ) -> Result<Option<StopReason>, RunError> {
        let flow = self.driver.update(&mut self.robot, &mut self.events)?;
        self.flush_events()?;
        match flow {
            Flow::Running => {}
            Flow::Failed => return Ok(Some(StopReason::StepFailed)),
            Flow::Finished if keep_going => {}
            Flow::Finished => return Ok(Some(StopReason::Completed)),
        }
        if stop {
            self.abort(&StopReason::Interrupted)?;
            return Ok(Some(StopReason::Interrupted));
        }
        let ticked = self.robot.tick();
        for message in wbhold_sim::take_warnings() {
            self.note(Level::Warning, "mujoco", message)?;
        }
        if let Err(e) = ticked {
            let reason = match e {
                RobotError::Sim(SimError::Unstable { reason, .. }) => StopReason::Unstable(reason),
                other => return Err(other.into()),
            };
            self.abort(&reason)?;
            return Ok(Some(reason));
        }
        self.tick += 1;
        self.driver.observe(&self.robot, self.tick)?;
        let mut view = Observed::new(&mut self.robot);
        if let Some(log) = &mut self.log {
            log.after_tick(&mut view, self.tick)?;
        }
        self.drift.after_tick(&mut view, self.tick)?;
        if self.robot.fallen() {
            self.fell = true;
            self.abort(&StopReason::Fell)?;
            return Ok(Some(StopReason::Fell));
        }
        Ok(None)
    }

    /// Runs [`Runner::step`] until it ends.
    pub fn run(&mut self, stop: &dyn Fn() -> bool) -> Result<StopReason, RunError> {
        loop {
            if let Some(reason) = self.step(false, stop())? {
                return Ok(reason);
            }
        }
    }

    /// Closes the log after the loop: an `error` event for a loop error (returned once the
    /// file is closed), a `failure` event for any end but [`StopReason::Completed`].
    pub fn finish(
        mut self,
        reason: &StopReason,
        loop_result: Result<(), RunError>,
    ) -> Result<RunEnd<D>, RunError> {
        let time = self.robot.time();
        if let Err(e) = loop_result {
            // Still close the log properly before reporting.
            if let Some(mut log) = self.log.take() {
                let _ = log.event(&Event {
                    time,
                    level: Level::Error,
                    name: "error".into(),
                    message: e.to_string(),
                });
                let _ = log.finish();
            }
            return Err(e);
        }
        if *reason != StopReason::Completed {
            self.event(Event {
                time,
                level: Level::Error,
                name: "failure".into(),
                message: format!("run stopped: {}", reason.label()),
            })?;
        }
        let stats = self.log.take().map(McapLog::finish).transpose()?;
        Ok(RunEnd {
            robot: self.robot,
            driver: self.driver,
            stats,
            drift: self.drift,
            fell: self.fell,
            events: self.recorded.unwrap_or_default(),
        })
    }
}
