//! Watches how far the pelvis wanders: its start, and its largest horizontal displacement from
//! where it was one second in (after the first contact has settled).
use crate::error::RunError;
use crate::observer::{Observed, Observer};
use wbhold_robot::Robot;

#[derive(Debug, Clone)]
pub struct Drift {
    /// The pelvis when the run began.
    pub pelvis0: [f64; 3],
    /// Ticks in one second.
    one_second: u64,
    pelvis_at_1s: Option<[f64; 3]>,
    /// Largest horizontal pelvis displacement from its position at t = 1 s (m).
    pub max_drift: f64,
}

impl Drift {
    pub fn new(robot: &Robot) -> Drift {
        Drift {
            pelvis0: robot.sim().xpos(robot.pelvis()),
            one_second: (1.0 / robot.sim().timestep()).round() as u64,
            pelvis_at_1s: None,
            max_drift: 0.0,
        }
    }
}

impl Observer for Drift {
    fn after_tick(&mut self, view: &mut Observed<'_>, tick: u64) -> Result<(), RunError> {
        let robot = view.robot();
        let p = robot.sim().xpos(robot.pelvis());
        if tick == self.one_second {
            self.pelvis_at_1s = Some(p);
        }
        if let Some(p1) = self.pelvis_at_1s {
            self.max_drift = self.max_drift.max((p[0] - p1[0]).hypot(p[1] - p1[1]));
        }
        Ok(())
    }
}
