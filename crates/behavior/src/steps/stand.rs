//! `stand`: the standing controller takes the legs for a while.
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_robot::Robot;

pub struct Stand {
    duration: f64,
    clock: Clock,
}

impl Stand {
    pub fn new(duration: f64) -> Stand {
        Stand {
            duration,
            clock: Clock::default(),
        }
    }
}

impl Behavior for Stand {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        robot.stand();
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.clock.done_after(robot, self.duration)
    }
}
