//! The two hands: position mode (a closure in [0, 1], rate-limited) and force mode (close until
//! the touch sensors of both grasp sides read a target force, then hold it), for any hand the
//! model was composed with ([`wbhold_sim::variant`]).
//!
//! menagerie's 2F-85 actuator takes ctrl 0 (open) … 255 (closed); its force is limited by the
//! actuator's own force range, so "closed" in position mode means squeezing at that limit. The
//! Allegro's 16 position actuators go from the open posture to the power or pinch posture.
use crate::ControlError;
use wbhold_sim::variant::{HandDesc, touch_sensor};
use wbhold_sim::{Side, Sim};

/// What one gripper is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripMode {
    /// Go to this closure (0 open … 1 closed) at [`Grippers::rate`].
    Position(f64),
    /// Close at [`Grippers::rate`] until the mean pad force reaches `newtons`, then regulate
    /// it (integral action on the closure command).
    Force { newtons: f64 },
}

/// Which grasp posture a hand closes to (a parallel gripper has one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Synergy {
    /// All fingers wrap the object, the thumb opposes them.
    #[default]
    Power,
    /// Thumb and index fingertips meet.
    Pinch,
}

/// Most actuators a hand has (the Allegro's 16).
const MAX_ACTUATORS: usize = 16;
/// Most touch zones on one side of a grasp (the Allegro's three fingertips).
const MAX_SIDE_ZONES: usize = 3;

/// One hand, resolved from its [`HandDesc`] once: actuators and the touch sensors of the two
/// opposing sides of a grasp.
#[derive(Debug, Clone)]
struct Hand {
    desc: &'static HandDesc,
    actuators: [usize; MAX_ACTUATORS],
    /// sensordata addresses of each grasp side's zones, and how many there are.
    sides: [[usize; MAX_SIDE_ZONES]; 2],
    n_side: [usize; 2],
}

impl Hand {
    fn new(sim: &Sim, side: &str, desc: &'static HandDesc) -> Result<Hand, ControlError> {
        let mut actuators = [0; MAX_ACTUATORS];
        if desc.actuators.len() > MAX_ACTUATORS {
            return Err(ControlError::Config(format!(
                "{} has {} actuators, at most {MAX_ACTUATORS} are supported",
                desc.effector.as_str(),
                desc.actuators.len()
            )));
        }
        for (a, name) in actuators.iter_mut().zip(desc.actuators) {
            *a = sim.actuator_id(&desc.name(side, name))?;
        }
        let mut sides = [[0; MAX_SIDE_ZONES]; 2];
        let mut n_side = [0; 2];
        for (g, zones) in desc.grasp_sides.iter().enumerate() {
            n_side[g] = zones.len().min(MAX_SIDE_ZONES);
            for (adr, zone) in sides[g].iter_mut().zip(zones.iter()) {
                *adr = sim.sensor(&touch_sensor(side, zone))?.adr;
            }
        }
        Ok(Hand {
            desc,
            actuators,
            sides,
            n_side,
        })
    }

    /// Normal force on each grasp side (N): the sum over its zones.
    fn side_forces(&self, sim: &Sim) -> [f64; 2] {
        let s = sim.sensordata();
        std::array::from_fn(|g| self.sides[g][..self.n_side[g]].iter().map(|&a| s[a]).sum())
    }

    /// Writes the actuator commands for a closure in [0, 1] towards a posture.
    fn write(&self, closure: f64, synergy: Synergy, cmd: &mut [f64]) {
        let closed = match synergy {
            Synergy::Power => self.desc.power,
            Synergy::Pinch => self.desc.pinch_posture,
        };
        for (i, &a) in self.actuators[..self.desc.actuators.len()]
            .iter()
            .enumerate()
        {
            let open = self.desc.open[i];
            cmd[a] = open + closure * (closed[i] - open);
        }
    }
}

/// The two hands (any [`HandDesc`]: 2F-85, Allegro, none), looked up by name once.
///
/// A closure c in [0, 1] commands every actuator to open + c·(closed − open), towards the
/// selected [`Synergy`]'s posture; force mode regulates c until the two grasp sides press with
/// the target force.
#[derive(Debug, Clone)]
pub struct Grippers {
    hands: [Hand; 2],
    mode: [GripMode; 2],
    synergy: [Synergy; 2],
    /// The closure command being sent, per side, in [0, 1].
    closure: [f64; 2],
    /// Closure rate limit (1/s): 0 → 1 in `1/rate` seconds.
    rate: f64,
    /// Force mode: closure per newton-second of force error.
    force_ki: f64,
    dt: f64,
}

impl Grippers {
    pub fn new(sim: &Sim) -> Result<Grippers, ControlError> {
        let robot = sim.robot();
        Ok(Grippers {
            hands: [
                Hand::new(sim, Side::Left.as_str(), robot.hands[0])?,
                Hand::new(sim, Side::Right.as_str(), robot.hands[1])?,
            ],
            mode: [GripMode::Position(0.0); 2],
            synergy: [Synergy::Power; 2],
            closure: [0.0; 2],
            rate: 2.0,
            force_ki: 0.02,
            dt: sim.timestep(),
        })
    }

    /// The hand on a side.
    pub fn hand(&self, side: Side) -> &'static HandDesc {
        self.hands[side.index()].desc
    }

    /// The hand's actuators (model ids): what this controller writes for that side.
    pub fn actuators(&self, side: Side) -> &[usize] {
        let h = &self.hands[side.index()];
        &h.actuators[..h.desc.actuators.len()]
    }

    /// What a hand is asked to do now.
    pub fn mode(&self, side: Side) -> GripMode {
        self.mode[side.index()]
    }

    /// Asks a hand to go to a closure or to grip with a force.
    pub fn set_mode(&mut self, side: Side, mode: GripMode) {
        self.mode[side.index()] = mode;
    }

    /// The posture a hand closes to.
    pub fn set_synergy(&mut self, side: Side, synergy: Synergy) {
        self.synergy[side.index()] = synergy;
    }

    /// The closure command being sent to a hand, in [0, 1].
    pub fn closure(&self, side: Side) -> f64 {
        self.closure[side.index()]
    }

    /// Sets the closure rate limit of both hands (1/s: 0 → 1 in `1/rate` seconds).
    pub fn set_rate(&mut self, rate: f64) {
        self.rate = rate;
    }

    /// Mean normal force of the two grasp sides of a hand (N).
    pub fn grip_force(&self, sim: &Sim, side: Side) -> f64 {
        let [a, b] = self.hands[side.index()].side_forces(sim);
        0.5 * (a + b)
    }

    /// Smaller of the two grasp sides' forces (N): both sides touching means a grasp (0 for a
    /// hand with nothing to grasp with).
    pub fn min_pad_force(&self, sim: &Sim, side: Side) -> f64 {
        let [a, b] = self.hands[side.index()].side_forces(sim);
        a.min(b)
    }

    /// One control tick: updates the closure commands and writes the hands' actuators (and
    /// no others).
    pub fn compute(&mut self, sim: &Sim, cmd: &mut [f64]) {
        let step = self.rate * self.dt;
        for hand in Side::BOTH {
            let side = hand.index();
            let c = self.closure[side];
            self.closure[side] = match self.mode[side] {
                GripMode::Position(target) => c + (target.clamp(0.0, 1.0) - c).clamp(-step, step),
                GripMode::Force { newtons } => {
                    let f = self.grip_force(sim, hand);
                    if self.min_pad_force(sim, hand) < 0.05 * newtons.max(0.1) {
                        // Not yet touching on both sides: close at the rate limit.
                        c + step
                    } else {
                        c + (self.force_ki * (newtons - f) * self.dt).clamp(-step, step)
                    }
                }
            }
            .clamp(0.0, 1.0);
            self.hands[side].write(self.closure[side], self.synergy[side], cmd);
        }
    }
}
