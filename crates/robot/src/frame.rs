//! The frames of an arm that touch what the robot holds, and the touch sensors that feel it.
use wbhold_sim::variant::{Robot as Variant, touch_sensor};
use wbhold_sim::{Side, Sim, SimError};

/// Which frame of the arm a keypoint, a press or a hold is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmFrame {
    /// The pinch point between the gripper pads.
    Pinch,
    /// The wrist's touch zone (wrist–torso holds).
    Wrist,
    /// The forearm's touch zone.
    Forearm,
    /// The upper arm's touch zone (under-arm holds press with it).
    UpperArm,
}

impl ArmFrame {
    /// Every frame, in the order of the per-frame arrays.
    pub const ALL: [ArmFrame; 4] = [
        ArmFrame::Pinch,
        ArmFrame::Wrist,
        ArmFrame::Forearm,
        ArmFrame::UpperArm,
    ];

    /// The frame's site in the composed model.
    pub fn site(self, side: Side) -> String {
        let s = side.as_str();
        match self {
            ArmFrame::Pinch => format!("{s}_pinch"),
            ArmFrame::Wrist => format!("touch_{s}_wrist_site"),
            ArmFrame::Forearm => format!("touch_{s}_forearm_site"),
            ArmFrame::UpperArm => format!("touch_{s}_upper_arm_site"),
        }
    }

    /// The touch sensors whose sum is this frame's contact force (the links a contact on it
    /// can land on), for the robot the model was composed as.
    pub fn sensors(self, robot: &Variant, side: Side) -> Vec<String> {
        let s = side.as_str();
        let hand = robot.hands[side.index()];
        let wrist = robot.body.wrist_zones.iter().map(|z| z.zone);
        let zones: Vec<&str> = match self {
            ArmFrame::Pinch => hand
                .grasp_sides
                .iter()
                .flat_map(|g| g.iter().copied())
                .collect(),
            ArmFrame::Wrist => wrist.chain(hand.mount_zones.iter().copied()).collect(),
            ArmFrame::Forearm => std::iter::once("forearm").chain(wrist.take(1)).collect(),
            // An object under the arm touches the upper arm and, near the elbow, the forearm.
            ArmFrame::UpperArm => vec!["upper_arm"],
        };
        zones.iter().map(|z| touch_sensor(s, z)).collect()
    }
}

/// A sum of scalar sensors (e.g. the touch zones of one arm frame), resolved once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSum {
    adr: [usize; SensorSum::MAX],
    n: usize,
}

impl SensorSum {
    /// The most sensors one sum holds (a 29-DoF wrist: three links and the gripper's mount and
    /// base).
    pub const MAX: usize = 6;

    pub fn new(sim: &Sim, names: &[String]) -> Result<SensorSum, SimError> {
        let mut adr = [0; SensorSum::MAX];
        let n = names.len().min(SensorSum::MAX);
        for (a, name) in adr.iter_mut().zip(names) {
            *a = sim.sensor(name)?.adr;
        }
        Ok(SensorSum { adr, n })
    }

    /// The sum now (N for touch sensors). Allocation-free.
    pub fn read(&self, sim: &Sim) -> f64 {
        let s = sim.sensordata();
        self.adr[..self.n].iter().map(|&a| s[a]).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wbhold_sim::{EndEffector, RobotBody};

    #[test]
    fn the_wrist_frame_feels_the_gripper_base() {
        // A box pressed beside the torso with the gripper pointing forward meets the 2F-85's
        // base (wider than its mount) first: with the base outside the sum the press read 0 N
        // while the base pushed the box with 40 N.
        let robot = Variant::of(RobotBody::G1_29dof, [EndEffector::Robotiq2f85; 2]);
        for side in Side::BOTH {
            let s = ArmFrame::Wrist.sensors(&robot, side);
            let base = touch_sensor(side.as_str(), "gripper_base");
            assert!(s.contains(&base), "{side:?}: {s:?}");
        }
    }

    #[test]
    fn every_frame_of_every_variant_fits_one_sensor_sum() {
        for body in [RobotBody::G1_29dof, RobotBody::G1_23dof] {
            for hand in [
                EndEffector::Robotiq2f85,
                EndEffector::Allegro,
                EndEffector::None,
            ] {
                let robot = Variant::of(body, [hand; 2]);
                for frame in ArmFrame::ALL {
                    for side in Side::BOTH {
                        let n = frame.sensors(&robot, side).len();
                        assert!(
                            n <= SensorSum::MAX,
                            "{body:?} {hand:?} {frame:?}: {n} sensors"
                        );
                    }
                }
            }
        }
    }
}
