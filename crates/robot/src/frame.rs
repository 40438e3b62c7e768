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
            ArmFrame::Wrist => wrist.chain(hand.mount_zone).collect(),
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
    adr: [usize; 4],
    n: usize,
}

impl SensorSum {
    pub fn new(sim: &Sim, names: &[String]) -> Result<SensorSum, SimError> {
        let mut adr = [0; 4];
        let n = names.len().min(4);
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
