//! What the robot holds, the one check of whether a hold holds, and the monitor that notices
//! when a hold breaks.
//!
//! A primitive that ends holding an object (a grasp, a body hold) registers the hold; the hold
//! persists across later steps (the arm keeps pressing, the gripper keeps its grip) until a step
//! releases the object. Between ticks the sequencer asks the monitor whether every held object
//! is still where its hold keeps it: an object that stays away from its holding point for
//! [`BREAK_AFTER_S`], or reaches the floor, has dropped, and the running step fails naming it.
use crate::failure::{Failure, FailureKind};
use serde::Serialize;
use wbhold_kin::frames::distance;
use wbhold_robot::{ArmFrame, Robot};
use wbhold_sim::Side;

/// How far (m) an object's centre may be from its holding point (pinch point, wrist or forearm
/// touch zone) while held. Objects held against the torso sit up to ≈ 10 cm from the zone's site.
pub const MAX_HOLD_DISTANCE: f64 = 0.15;
/// How long (s) an object must be out of its hold before it counts as dropped (contacts chatter,
/// objects shift in a hold while walking).
pub const BREAK_AFTER_S: f64 = 0.2;
/// An object whose centre is this low (m) lies on the floor, whoever holds it.
pub const FLOOR_HEIGHT: f64 = 0.15;

/// The kinds of hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldKind {
    Gripper,
    WristTorso,
    UnderArm,
}

impl HoldKind {
    /// The arm frame whose point the object stays near.
    pub fn frame(self) -> ArmFrame {
        match self {
            HoldKind::Gripper => ArmFrame::Pinch,
            HoldKind::WristTorso => ArmFrame::Wrist,
            HoldKind::UnderArm => ArmFrame::UpperArm,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            HoldKind::Gripper => "gripper",
            HoldKind::WristTorso => "wrist–torso",
            HoldKind::UnderArm => "under-arm",
        }
    }

    /// The command-line and file name (`wrist_torso`).
    pub fn name(self) -> &'static str {
        match self {
            HoldKind::Gripper => "gripper",
            HoldKind::WristTorso => "wrist_torso",
            HoldKind::UnderArm => "under_arm",
        }
    }
}

/// How far (m) an object's centre is from an arm frame's holding point.
pub fn distance_from_hold(robot: &Robot, side: Side, frame: ArmFrame, body: usize) -> f64 {
    let c = robot.sim().xpos(body);
    let z = robot.sim().site_xpos(robot.zone_site(side, frame));
    distance(c, z)
}

/// How far (m) a long box held under the arm is from the arm's holding point: to the nearest
/// point of its long axis (the segment between its end faces' centres), not to its centre,
/// which lies well ahead of the upper arm when the box is held near its rear.
pub fn distance_from_axis(robot: &Robot, side: Side, frame: ArmFrame, body: usize) -> f64 {
    let half = robot
        .objects()
        .iter()
        .find(|o| o.body == body)
        .map_or(0.0, |o| match o.spec.shape {
            wbhold_sim::Shape::Box { half_size } => half_size[0],
            _ => 0.0,
        });
    let c = robot.sim().xpos(body);
    let a = wbhold_kin::frames::quat_x_axis(robot.sim().xquat(body));
    let z = robot.sim().site_xpos(robot.zone_site(side, frame));
    let d = [z[0] - c[0], z[1] - c[1], z[2] - c[2]];
    let t = (d[0] * a[0] + d[1] * a[1] + d[2] * a[2]).clamp(-half, half);
    distance(z, [c[0] + a[0] * t, c[1] + a[1] * t, c[2] + a[2] * t])
}

/// How far (m) a held object is from its hold: [`distance_from_axis`] for an under-arm hold,
/// [`distance_from_hold`] otherwise.
pub fn distance_from(robot: &Robot, side: Side, kind: HoldKind, body: usize) -> f64 {
    match kind {
        HoldKind::UnderArm => distance_from_axis(robot, side, kind.frame(), body),
        _ => distance_from_hold(robot, side, kind.frame(), body),
    }
}

/// The object is between the pads of `side`: both pads touch and it is near the pinch point.
pub fn check_gripper_hold(robot: &Robot, side: Side, body: usize) -> Result<(), Failure> {
    let f = robot.min_pad_force(side);
    if f < 0.3 {
        return Err(Failure::new(
            FailureKind::Slipped,
            format!("a pad reads {f:.2} N"),
        ));
    }
    let d = distance_from_hold(robot, side, ArmFrame::Pinch, body);
    if d > MAX_HOLD_DISTANCE {
        return Err(Failure::new(
            FailureKind::Slipped,
            format!("the object is {:.0} mm from the pinch point", d * 1e3),
        ));
    }
    Ok(())
}

/// A body hold holds: the pressing zone touches and the object is still next to it.
pub fn check_body_hold(
    robot: &Robot,
    side: Side,
    body: usize,
    frame: ArmFrame,
) -> Result<(), Failure> {
    // A pressing arm's low-passed force: contacts chatter tick to tick.
    let arm = robot.arm(side);
    let f = if arm.pressing() {
        arm.press_force_filtered()
    } else {
        robot.zone_force(side, frame)
    };
    // Under the arm the forearm carries the object too (it cradles it from below).
    let f = if frame == HoldKind::UnderArm.frame() {
        f.max(robot.zone_force(side, ArmFrame::Forearm))
    } else {
        f
    };
    if f < 0.2 {
        return Err(Failure::new(
            FailureKind::ContactLost,
            format!("the {frame:?} zone reads {f:.2} N"),
        ));
    }
    let d = if frame == HoldKind::UnderArm.frame() {
        distance_from_axis(robot, side, frame, body)
    } else {
        distance_from_hold(robot, side, frame, body)
    };
    if d > MAX_HOLD_DISTANCE {
        return Err(Failure::new(
            FailureKind::Slipped,
            format!("the object is {:.0} mm from the {frame:?}", d * 1e3),
        ));
    }
    Ok(())
}

fn side_index<S: serde::Serializer>(side: &Side, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_u64(side.index() as u64)
}

/// One object held.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Held {
    pub object: String,
    #[serde(skip)]
    pub body: usize,
    /// Serialized as 0 (left) or 1 (right).
    #[serde(serialize_with = "side_index")]
    pub side: Side,
    pub kind: HoldKind,
    /// Simulation time the hold began (s).
    pub since: f64,
    /// Since when the object has been out of its hold (s), if it is.
    #[serde(skip)]
    away_since: Option<f64>,
}

impl Held {
    pub fn describe(&self) -> String {
        format!(
            "`{}` in the {} {} hold",
            self.object,
            self.side.as_str(),
            self.kind.label()
        )
    }
}

/// A hold that broke.
#[derive(Debug, Clone, PartialEq)]
pub struct Broken {
    pub held: Held,
    pub why: String,
}

/// The objects held now.
#[derive(Debug, Clone, Default)]
pub struct Holds {
    list: Vec<Held>,
}

impl Holds {
    pub fn new() -> Holds {
        Holds {
            list: Vec::with_capacity(8),
        }
    }

    /// Registers a hold (replacing any earlier hold of the same object).
    pub fn add(&mut self, object: &str, body: usize, side: Side, kind: HoldKind, time: f64) {
        self.remove(object);
        self.list.push(Held {
            object: object.to_string(),
            body,
            side,
            kind,
            since: time,
            away_since: None,
        });
    }

    /// Ends the hold of an object (released on purpose).
    pub fn remove(&mut self, object: &str) -> Option<Held> {
        let i = self.list.iter().position(|h| h.object == object)?;
        Some(self.list.remove(i))
    }

    pub fn get(&self, object: &str) -> Option<&Held> {
        self.list.iter().find(|h| h.object == object)
    }

    pub fn list(&self) -> &[Held] {
        &self.list
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Checks every hold except those of `busy` objects (the running step handles them).
    /// Returns the first hold that broke and forgets it. Allocates only on a break.
    pub fn check(&mut self, robot: &Robot, busy: Option<&str>) -> Option<Broken> {
        let t = robot.time();
        let mut broken = None;
        for (i, h) in self.list.iter_mut().enumerate() {
            if busy == Some(h.object.as_str()) {
                h.away_since = None;
                continue;
            }
            let c = robot.sim().xpos(h.body);
            if c[2] < FLOOR_HEIGHT {
                broken = Some((i, format!("it lies on the floor ({:.2} m high)", c[2])));
                break;
            }
            let d = distance_from(robot, h.side, h.kind, h.body);
            if d <= MAX_HOLD_DISTANCE {
                h.away_since = None;
                continue;
            }
            let since = *h.away_since.get_or_insert(t);
            if t - since >= BREAK_AFTER_S {
                broken = Some((
                    i,
                    format!(
                        "it is {:.0} mm from its holding point (more than {:.0} mm for {:.1} s)",
                        d * 1e3,
                        MAX_HOLD_DISTANCE * 1e3,
                        t - since
                    ),
                ));
                break;
            }
        }
        let (i, why) = broken?;
        Some(Broken {
            held: self.list.remove(i),
            why,
        })
    }
}
