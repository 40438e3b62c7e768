//! `hold`: keep still for a while — the walking policy balances in place with a zero command
//! (at a base height, if given), or the standing controller keeps the legs.
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_robot::Robot;
use wbhold_task::PolicyName;

pub struct Still {
    duration: f64,
    height: Option<f64>,
    clock: Clock,
}

impl Still {
    pub fn new(duration: f64, height: Option<f64>) -> Still {
        Still {
            duration,
            height,
            clock: Clock::default(),
        }
    }
}

impl Behavior for Still {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        if let Some(h) = self.height {
            robot.set_height(Some(h))?;
            let policy = robot.walking().unwrap_or(PolicyName::Homie);
            robot.set_walk_command(policy, 0.0, 0.0, 0.0)?;
        } else {
            robot.keep_still()?;
        }
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.clock.done_after(robot, self.duration)
    }
}
