//! `release`: let go of a held object — a gripper opens; a body hold's wrist backs off the
//! torso — then the arm goes home unless it still holds something else.
use super::grasp::object_info;
use super::under_arm::PreHold;
use crate::behavior::{Behavior, HoldChange, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::{HoldKind, Holds};
use crate::stage::{GripWait, Stage, StageMachine, Status};
use wbhold_control::GripMode;
use wbhold_kin::Pose;
use wbhold_robot::{ArmFrame, Keypoint, Robot};

/// How far a body hold's wrist backs away from the torso when it releases (m).
pub const RELEASE_OPEN: f64 = 0.04;

/// Stages of `release`: a gripper opens (then the arm goes home); a body hold's wrist backs
/// off the torso, then the arm goes home. An arm that still holds something else — a gripper
/// that opens on an arm pressing a box, a body hold let go by an arm whose gripper still holds
/// an object — stays where it is: home would swing the other object round. Fails if the
/// object is not held.
pub fn release(robot: &mut Robot, object: &str, holds: &Holds) -> Result<Vec<Stage>, Failure> {
    object_info(robot, object)?;
    let h = holds.get(object).ok_or_else(|| {
        Failure::new(
            FailureKind::NotHeld,
            format!("`{object}` is in no grasp or hold (grasp or hold it first)"),
        )
    })?;
    let side = h.side;
    // The same arm still holds something else (a box it presses, a bottle in its gripper): it
    // stays where it is, since home would swing that object round.
    let keeps_holding = holds
        .list()
        .iter()
        .any(|o| o.side == side && o.object != object);
    let mut stages = Vec::new();
    if h.kind == HoldKind::Gripper {
        stages.push(Stage::Grip {
            side,
            mode: GripMode::Position(0.0),
            rate: Some(2.0),
            wait: GripWait::Time(0.8),
        });
    } else if h.kind == HoldKind::UnderArm {
        // The arm opens: it abducts and the forearm drops away; the object falls free.
        let open = PreHold::DEFAULT.joints(side);
        stages.push(Stage::Joints {
            name: "open the arm",
            side,
            q: Box::new(move |r: &Robot| {
                let mut q = r.arm_reference(side);
                q[1] = open[1];
                q[3] = open[3];
                q
            }),
            duration: 0.8,
            stop_when: None,
        });
        stages.push(Stage::Wait(0.5));
    } else {
        // A body hold opens first: the wrist backs away from the torso (horizontally), so the
        // object drops free instead of being swept along by the arm on its way home (with the
        // torso turned, home lies across the object).
        stages.push(Stage::Move {
            name: "open the hold",
            follow: None,
            side,
            keypoint: Box::new(move |r: &Robot| {
                let site = r.zone_site(side, ArmFrame::Wrist);
                let s = r.sim().site_xpos(site);
                let c = r.sim().site_xpos(r.index().torso_zone(side).1);
                let d = [s[0] - c[0], s[1] - c[1]];
                let len = d[0].hypot(d[1]).max(1e-9);
                Ok(Keypoint {
                    frame: ArmFrame::Wrist,
                    pose: Pose {
                        pos: [
                            s[0] + RELEASE_OPEN * d[0] / len,
                            s[1] + RELEASE_OPEN * d[1] / len,
                            s[2],
                        ],
                        rot: r.sim().site_xmat(site),
                    },
                    orientation_cost: 0.3,
                    duration: 0.6,
                })
            }),
            tolerance: 0.03,
            settle: 0.3,
            stop_when: None,
        });
    }
    if !keeps_holding {
        stages.push(Stage::Home {
            side,
            duration: 1.2,
        });
    }
    Ok(stages)
}

/// The `release` step.
pub struct Release {
    object: String,
    machine: StageMachine,
}

impl Release {
    pub fn new(object: &str) -> Release {
        Release {
            object: object.to_string(),
            machine: StageMachine::new(Vec::new()),
        }
    }
}

impl Behavior for Release {
    fn start(&mut self, robot: &mut Robot, holds: &Holds) -> Result<(), StartError> {
        self.machine = StageMachine::new(release(robot, &self.object, holds)?);
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        self.machine.update(robot)
    }

    fn on_success(&self) -> HoldChange {
        HoldChange::End {
            object: self.object.clone(),
        }
    }
}
