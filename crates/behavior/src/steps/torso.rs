//! `torso`: the waist moves to (yaw, roll, pitch) in minimum jerk, then holds there.
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_robot::Robot;

pub struct Torso {
    q: [f64; 3],
    duration: f64,
    clock: Clock,
}

impl Torso {
    pub fn new(q: [f64; 3], duration: f64) -> Torso {
        Torso {
            q,
            duration,
            clock: Clock::default(),
        }
    }
}

impl Behavior for Torso {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        robot.move_waist(self.q, self.duration);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.clock.done_after(robot, self.duration)
    }
}
