//! The waist's reference generator: minimum-jerk moves between torso poses (yaw, roll, pitch).
use crate::RobotError;
use wbhold_control::UpperBodyController;
use wbhold_control::traj::MinJerk;
use wbhold_sim::Sim;

pub const WAIST_JOINTS: [&str; 3] = ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"];

/// The waist's references.
pub struct WaistDriver {
    map: [usize; 3],
    segment: Option<(MinJerk, f64)>,
    q: [f64; 3],
    qd: [f64; 3],
    qdd: [f64; 3],
}

impl WaistDriver {
    pub fn new(upper: &UpperBodyController) -> Result<WaistDriver, RobotError> {
        let mut map = [0; 3];
        for (m, n) in map.iter_mut().zip(WAIST_JOINTS) {
            *m = upper
                .group
                .index_of(n)
                .ok_or_else(|| RobotError::NotControlled { joint: n.into() })?;
        }
        Ok(WaistDriver {
            map,
            segment: None,
            q: [0.0; 3],
            qd: [0.0; 3],
            qdd: [0.0; 3],
        })
    }

    /// The controller indices of the waist joints: the references this driver writes.
    pub fn joints(&self) -> &[usize; 3] {
        &self.map
    }

    /// Waist (yaw, roll, pitch) reference now.
    pub fn reference(&self, upper: &UpperBodyController) -> [f64; 3] {
        std::array::from_fn(|i| upper.target()[self.map[i]])
    }

    /// Moves to (yaw, roll, pitch) in radians over `duration` from time `t`.
    pub fn move_to(&mut self, upper: &UpperBodyController, q: [f64; 3], duration: f64, t: f64) {
        let from = self.reference(upper);
        self.segment = Some((MinJerk::new(&from, &q, duration.max(0.05)), t));
    }

    pub fn moving(&self, t: f64) -> bool {
        self.segment
            .as_ref()
            .is_some_and(|(m, t0)| t < t0 + m.duration)
    }

    /// Writes this tick's waist references into the upper-body controller (and no others).
    pub fn apply(&mut self, sim: &Sim, upper: &mut UpperBodyController) {
        let Some((m, t0)) = &self.segment else {
            return;
        };
        let t = sim.time() - t0;
        m.eval(t, &mut self.q, &mut self.qd, &mut self.qdd);
        if t >= m.duration {
            self.segment = None;
        }
        for (i, &c) in self.map.iter().enumerate() {
            upper.set_reference(c, self.q[i], self.qd[i], self.qdd[i]);
        }
    }
}
