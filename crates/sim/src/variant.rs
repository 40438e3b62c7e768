//! The robot variants, described declaratively: which model file a body comes from, where a hand
//! mounts and what its touch zones, pads, actuators and postures are. Composition
//! ([`crate::scene`]) and every controller read these descriptions; nothing downstream branches
//! on the variant itself.
use crate::desc::{EndEffector, RobotBody};

/// The touch sensor of an arm's zone: `touch_<side>_<zone>` (its site `<sensor>_site`).
pub fn touch_sensor(side: &str, zone: &str) -> String {
    format!("touch_{side}_{zone}")
}

/// A touch zone on a robot body: the sensor is [`touch_sensor`]`(side, zone)` on the body
/// `<side>_<body>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    pub zone: &'static str,
    pub body: &'static str,
}

/// A G1 body variant.
#[derive(Debug, PartialEq)]
pub struct BodyDesc {
    pub body: RobotBody,
    /// Asset folder (verified against the manifest) and the model file inside it.
    pub dir: &'static str,
    pub file: &'static str,
    /// The last arm link, `<side>_<hand_link>`: where an end-effector mounts.
    pub hand_link: &'static str,
    /// The hand mount on the hand link (+x, m).
    pub mount_x: f64,
    /// Geoms whose mesh name ends with this are the model's own (passive) hand, removed when an
    /// end-effector is mounted.
    pub own_hand_mesh: &'static str,
    /// A collision capsule (radius, length along +x from the link origin) that stands in for
    /// the wrist when the own-hand mesh also carried the wrist (the 23-DoF's one-piece
    /// wrist-and-hand link); `None` when the wrist has its own geometry.
    pub wrist_capsule: Option<(f64, f64)>,
    /// Touch zones between the forearm and the hand (wrist–torso holds press with these).
    pub wrist_zones: &'static [Zone],
    /// Arm IK: the weight of a keypoint's orientation relative to the task's (an arm without
    /// wrist pitch/yaw cannot point its hand anywhere: position comes first), and the
    /// orientation error (rad) a reached keypoint may keep.
    pub orientation_weight: f64,
    pub orientation_tolerance: f64,
    /// Sites the policies name that this body's file lacks: (site, body, position).
    pub extra_sites: &'static [(&'static str, &'static str, [f64; 3])],
}

/// Contact dimension of a hand's [`HandDesc::pad_geoms`]: sliding and torsional friction.
/// menagerie's 2F-85 pads are boxes with `priority="1"`, so a pad contact takes the pad's
/// dimension, 3 (no torsional friction), whatever the object's: a bottle held between the two
/// flat pads then pivots about their axis like a hinge (on `tasks/three.toml`'s seed 12 the
/// gripper turned 7.7° to level it and the bottle stayed at 7.5°, at 20 N and at 48 N alike),
/// where silicone pads pressed on a bottle resist the turn. With 4 the pad's own friction
/// applies, its torsional coefficient MuJoCo's default (0.005 m, a 5 mm contact patch).
pub const GRIP_CONDIM: i32 = 4;

/// An end-effector.
#[derive(Debug, PartialEq)]
pub struct HandDesc {
    pub effector: EndEffector,
    /// Asset folder and the model file per side (left, right); `None` for the bare wrist.
    pub dir: Option<&'static str>,
    pub files: [&'static str; 2],
    /// Name prefix after `<side>_` of everything attached (`left_gripper_…`).
    pub prefix: &'static str,
    /// Pose of the hand's root frame on the hand link, after the mount offset (per side; quat
    /// w, x, y, z).
    pub mount_pos: [[f64; 3]; 2],
    pub mount_quat: [[f64; 4]; 2],
    /// The grasp point (`<side>_pinch` site) beyond the mount, in the hand link's frame.
    pub pinch: [[f64; 3]; 2],
    /// The hand body the wrist force/torque site sits on (`None`: on the hand link).
    pub ft_body: Option<&'static str>,
    /// Touch zones on the hand (`body` without the side and prefix).
    pub zones: &'static [Zone],
    /// The zones on the hand's base, counted as part of the wrist in holds.
    pub mount_zones: &'static [&'static str],
    /// The two opposing sides of a grasp, as zone names: a grasp holds when both touch.
    pub grasp_sides: [&'static [&'static str]; 2],
    /// Actuators (without side and prefix) and their commands: open, power grasp, pinch.
    pub actuators: &'static [&'static str],
    pub open: &'static [f64],
    pub power: &'static [f64],
    pub pinch_posture: &'static [f64],
    /// How long a gentle release (opening at 0.6/s) runs before the hand retracts (s): long
    /// enough for the fingers to clear the object.
    pub release_time: f64,
    /// After a release the hand backs off this far along its approach and up (m), before the
    /// arm goes home.
    pub retract: [f64; 2],
    /// The geoms (without side and prefix) that a gripped object rests on and whose contacts
    /// the hand's file gives a higher priority than the object's, so that theirs decide the
    /// contact's dimension: composition sets them to [`GRIP_CONDIM`] (see there).
    pub pad_geoms: &'static [&'static str],
}

impl HandDesc {
    /// `<side>_<prefix><name>`.
    pub fn name(&self, side: &str, name: &str) -> String {
        format!("{side}_{}{name}", self.prefix)
    }
}

/// A composed robot: the body and each arm's end-effector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    pub body: &'static BodyDesc,
    pub hands: [&'static HandDesc; 2],
}

impl Default for Robot {
    fn default() -> Self {
        Robot::of(RobotBody::default(), [EndEffector::default(); 2])
    }
}

impl Robot {
    pub fn of(body: RobotBody, end_effectors: [EndEffector; 2]) -> Robot {
        Robot {
            body: body_desc(body),
            hands: end_effectors.map(hand_desc),
        }
    }
}

pub fn body_desc(body: RobotBody) -> &'static BodyDesc {
    match body {
        RobotBody::G1_29dof => &G1_29DOF,
        RobotBody::G1_23dof => &G1_23DOF,
    }
}

pub fn hand_desc(e: EndEffector) -> &'static HandDesc {
    match e {
        EndEffector::Robotiq2f85 => &ROBOTIQ_2F85,
        EndEffector::Allegro => &ALLEGRO,
        EndEffector::None => &NO_HAND,
    }
}

/// menagerie G1, 29 DoF: the rubber hand on `*_wrist_yaw_link` (0.0415 m out) is replaced.
pub static G1_29DOF: BodyDesc = BodyDesc {
    body: RobotBody::G1_29dof,
    dir: "unitree_g1/",
    file: "g1.xml",
    hand_link: "wrist_yaw_link",
    mount_x: 0.0415,
    own_hand_mesh: "_rubber_hand",
    wrist_capsule: None,
    wrist_zones: &[
        Zone {
            zone: "wrist_roll",
            body: "wrist_roll_link",
        },
        Zone {
            zone: "wrist_pitch",
            body: "wrist_pitch_link",
        },
        Zone {
            zone: "wrist",
            body: "wrist_yaw_link",
        },
    ],
    orientation_weight: 1.0,
    orientation_tolerance: 0.087,
    extra_sites: &[],
};

/// Unitree's 23-DoF G1: the wrist roll link carries wrist and rubber hand in one mesh; with an
/// end-effector it becomes a 3 cm capsule 10 cm long, and the hand mounts where the 29-DoF's
/// does (0.038 + 0.046 + 0.0415 m beyond the wrist roll joint).
pub static G1_23DOF: BodyDesc = BodyDesc {
    body: RobotBody::G1_23dof,
    dir: "unitree_g1/",
    file: "g1_23dof_unitree/g1_23dof.xml",
    hand_link: "wrist_roll_rubber_hand",
    mount_x: 0.038 + 0.046 + 0.0415,
    own_hand_mesh: "_wrist_roll_rubber_hand",
    wrist_capsule: Some((0.03, 0.1)),
    wrist_zones: &[Zone {
        zone: "wrist",
        body: "wrist_roll_rubber_hand",
    }],
    orientation_weight: 0.05,
    orientation_tolerance: 0.6,
    // HOMIE and AMO read the pelvis IMU as menagerie names and places it (Unitree's own `imu`
    // sits at the pelvis origin with the same orientation).
    extra_sites: &[("imu_in_pelvis", "pelvis", [0.04525, 0.0, -0.08339])],
};

/// Robotiq 2F-85: approach along the link's +x, fingers closing along its y.
pub static ROBOTIQ_2F85: HandDesc = HandDesc {
    effector: EndEffector::Robotiq2f85,
    dir: Some("robotiq_2f85/"),
    files: ["2f85.xml", "2f85.xml"],
    prefix: "gripper_",
    mount_pos: [[0.0; 3]; 2],
    mount_quat: [[0.5, 0.5, 0.5, 0.5]; 2],
    // base_mount → pinch: 0.007 + 0.0038 + 0.145.
    pinch: [[0.007 + 0.0038 + 0.145, 0.0, 0.0]; 2],
    ft_body: Some("base_mount"),
    zones: &[
        Zone {
            zone: "gripper_mount",
            body: "base_mount",
        },
        Zone {
            zone: "gripper_base",
            body: "base",
        },
        Zone {
            zone: "gripper_left_pad",
            body: "left_pad",
        },
        Zone {
            zone: "gripper_right_pad",
            body: "right_pad",
        },
    ],
    // The base is wider than the mount: a box pressed beside the wrist with the gripper
    // pointing forward meets the base first (side holds), so it is part of the wrist's press.
    mount_zones: &["gripper_mount", "gripper_base"],
    grasp_sides: [&["gripper_left_pad"], &["gripper_right_pad"]],
    actuators: &["fingers_actuator"],
    // menagerie's actuator: 0 open … 255 closed.
    open: &[0.0],
    power: &[255.0],
    pinch_posture: &[255.0],
    // The jaws clear the object well before they are fully open.
    release_time: 1.2,
    retract: [0.04, 0.06],
    pad_geoms: &["left_pad1", "left_pad2", "right_pad1", "right_pad2"],
};

/// Wonik Allegro (menagerie). In the hand's file the fingers reach along +x and flex toward +z
/// (the palm's face), the thumb at the palm's heel. Mounted with the palm's back on the mount
/// point, facing the link's +x, the fingers reaching outward (the left hand's along +y, the
/// right's along −y), thumb on top: a vertical object in front of the palm is wrapped by the
/// fingers and opposed by the thumb. Mount, grasp point and postures from a MuJoCo study of the
/// two hand files (a 6 cm, 0.5 kg cylinder held in both hands with 2–4 mm of slip).
pub static ALLEGRO: HandDesc = HandDesc {
    effector: EndEffector::Allegro,
    dir: Some("wonik_allegro/"),
    files: ["left_hand.xml", "right_hand.xml"],
    prefix: "hand_",
    mount_pos: [[0.0297, 0.0475, 0.0], [0.0297, -0.0475, 0.0]],
    mount_quat: [[0.5, 0.5, 0.5, 0.5], [0.5, -0.5, 0.5, -0.5]],
    // The axis of a 3 cm-radius cylinder in the closed power grasp, 1.4 mm off the palm.
    pinch: [[0.0722, 0.0315, 0.0], [0.0722, -0.0315, 0.0]],
    ft_body: Some("palm"),
    zones: &[
        Zone {
            zone: "hand_palm",
            body: "palm",
        },
        Zone {
            zone: "hand_th",
            body: "th_tip",
        },
        Zone {
            zone: "hand_ff",
            body: "ff_tip",
        },
        Zone {
            zone: "hand_mf",
            body: "mf_tip",
        },
        Zone {
            zone: "hand_rf",
            body: "rf_tip",
        },
    ],
    mount_zones: &["hand_palm"],
    grasp_sides: [&["hand_th"], &["hand_ff", "hand_mf", "hand_rf"]],
    actuators: &[
        "ffa0", "ffa1", "ffa2", "ffa3", "mfa0", "mfa1", "mfa2", "mfa3", "rfa0", "rfa1", "rfa2",
        "rfa3", "tha0", "tha1", "tha2", "tha3",
    ],
    // Fingers straight, the thumb swung into opposition but open.
    open: &[
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.30, 0.40, 0.0, 0.0,
    ],
    // The posture that touches the 6 cm cylinder, plus 0.3 rad of flexion (clipped to the
    // joint ranges): the position actuators (kp 1) then squeeze.
    power: &[
        0.0, 1.39, 1.34, 1.60, 0.0, 1.28, 1.41, 1.618, 0.0, 1.39, 1.34, 1.60, 1.396, 0.60, 0.94,
        1.48,
    ],
    // Thumb tip meets index tip (about 0.156, ±0.041, 0.043 on the link beyond the mount).
    pinch_posture: &[
        0.0, 1.50, 0.20, 0.16, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.36, 0.06, 0.72, -0.16,
    ],
    // Wrapped fingers must open all the way before the hand moves.
    release_time: 1.8,
    // The fingers reach 10 cm sideways: clear the object before the arm swings home.
    retract: [0.12, 0.06],
    pad_geoms: &[],
};

/// No end-effector: the body's own passive hand stays; the "pinch" point is 5 cm beyond the
/// hand link's mount.
pub static NO_HAND: HandDesc = HandDesc {
    effector: EndEffector::None,
    dir: None,
    files: ["", ""],
    prefix: "",
    mount_pos: [[0.0; 3]; 2],
    mount_quat: [[1.0, 0.0, 0.0, 0.0]; 2],
    pinch: [[0.05, 0.0, 0.0]; 2],
    ft_body: None,
    zones: &[],
    mount_zones: &[],
    grasp_sides: [&[], &[]],
    actuators: &[],
    open: &[],
    power: &[],
    pinch_posture: &[],
    release_time: 0.0,
    retract: [0.04, 0.06],
    pad_geoms: &[],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn postures_match_the_actuators() {
        for h in [&ROBOTIQ_2F85, &ALLEGRO, &NO_HAND] {
            let n = h.actuators.len();
            assert_eq!(h.open.len(), n, "{:?}", h.effector);
            assert_eq!(h.power.len(), n, "{:?}", h.effector);
            assert_eq!(h.pinch_posture.len(), n, "{:?}", h.effector);
            for side in h.grasp_sides {
                for z in side {
                    assert!(h.zones.iter().any(|d| d.zone == *z), "{z}");
                }
            }
        }
    }
}
