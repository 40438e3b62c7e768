//! The two 2F-85 grippers: position mode (a closure in [0, 1], rate-limited) and force mode
//! (close until the pad touch sensors read a target grip force, then hold it).
//!
//! menagerie's 2F-85 actuator takes ctrl 0 (open) … 255 (closed); its force is limited by the
//! actuator's own force range, so "closed" in position mode means squeezing at that limit.
use crate::ControlError;
use wbhold_sim::Sim;

/// Left = 0, right = 1.
pub const SIDES: [&str; 2] = ["left", "right"];

/// What one gripper is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripMode {
    /// Go to this closure (0 open … 1 closed) at [`Grippers::rate`].
    Position(f64),
    /// Close at [`Grippers::rate`] until the mean pad force reaches `newtons`, then regulate
    /// it (integral action on the closure command).
    Force { newtons: f64 },
}

/// The pair of grippers, looked up by name once.
#[derive(Debug, Clone)]
pub struct Grippers {
    pub actuators: [usize; 2],
    /// sensordata addresses of the two pad touch sensors of each gripper.
    pub pads: [[usize; 2]; 2],
    pub mode: [GripMode; 2],
    /// The closure command being sent, per side, in [0, 1].
    pub closure: [f64; 2],
    /// Closure rate limit (1/s): 0 → 1 in `1/rate` seconds.
    pub rate: f64,
    /// Force mode: closure per newton-second of force error.
    pub force_ki: f64,
    dt: f64,
}

impl Grippers {
    pub fn new(sim: &Sim) -> Result<Grippers, ControlError> {
        let mut pads = [[0; 2]; 2];
        let mut actuators = [0; 2];
        for (s, side) in SIDES.iter().enumerate() {
            actuators[s] = sim.actuator_id(&format!("{side}_gripper_fingers_actuator"))?;
            for (p, pad) in ["left", "right"].iter().enumerate() {
                pads[s][p] = sim.sensor(&format!("touch_{side}_gripper_{pad}_pad"))?.adr;
            }
        }
        Ok(Grippers {
            actuators,
            pads,
            mode: [GripMode::Position(0.0); 2],
            closure: [0.0; 2],
            rate: 2.0,
            force_ki: 0.02,
            dt: sim.timestep(),
        })
    }

    /// Mean normal force on the two pads of a side (N).
    pub fn grip_force(&self, sim: &Sim, side: usize) -> f64 {
        let s = sim.sensordata();
        0.5 * (s[self.pads[side][0]] + s[self.pads[side][1]])
    }

    /// Smallest of the two pad forces of a side (N): both pads touching means a grasp.
    pub fn min_pad_force(&self, sim: &Sim, side: usize) -> f64 {
        let s = sim.sensordata();
        s[self.pads[side][0]].min(s[self.pads[side][1]])
    }

    /// One control tick: updates the closure commands and writes the actuators.
    pub fn compute(&mut self, sim: &Sim, cmd: &mut [f64]) {
        let step = self.rate * self.dt;
        for side in 0..2 {
            let c = self.closure[side];
            self.closure[side] = match self.mode[side] {
                GripMode::Position(target) => c + (target.clamp(0.0, 1.0) - c).clamp(-step, step),
                GripMode::Force { newtons } => {
                    let f = self.grip_force(sim, side);
                    if self.min_pad_force(sim, side) < 0.05 * newtons.max(0.1) {
                        // Not yet touching with both pads: close at the rate limit.
                        c + step
                    } else {
                        c + (self.force_ki * (newtons - f) * self.dt).clamp(-step, step)
                    }
                }
            }
            .clamp(0.0, 1.0);
            cmd[self.actuators[side]] = 255.0 * self.closure[side];
        }
    }
}
