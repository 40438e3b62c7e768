//! Behaviours one at a time on small scenes (physics; run in release): each ends when it
//! should, does what it says, and fails with a typed reason.
mod common;
use wbhold_behavior::{FailureKind, HoldKind, SeqState};
use wbhold_kin::frames::distance;
use wbhold_robot::ArmFrame;
use wbhold_sim::Side;

/// A bottle beside the robot, out of the way, for the handovers.
const BOTTLE_ASIDE: &str = r#"
[task]
name = "handover"
[[objects]]
name = "bottle"
shape = "bottle"
size = [0.03, 0.08]
mass = 0.3
pos = [0.5, -0.8, 0.08]
"#;

#[test]
fn timed_steps_end_on_their_tick() {
    let src = r#"
[task]
name = "timed"
[[steps]]
kind = "stand"
duration = 0.25
[[steps]]
kind = "hold"
duration = 0.5
[[steps]]
kind = "torso"
yaw = 0.1
duration = 0.4
[[steps]]
kind = "wait"
duration = 0.3
"#;
    let (state, seq, robot, events) = common::run_src(src, 5.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let r = seq.results();
    let ends = [0.25, 0.75, 1.15, 1.45];
    for (res, want) in r.iter().zip(ends) {
        let end = res.end_s.expect("ended");
        assert!(
            (end - want).abs() < 0.0011,
            "{} ended at {end}, not {want}",
            res.kind
        );
        assert!(res.ok && res.message.is_empty(), "{res:?}");
    }
    // Each start and end logged, in order.
    let names: Vec<&str> = events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names.iter().filter(|n| **n == "step_start").count(), 4);
    assert_eq!(names.iter().filter(|n| **n == "step_end").count(), 4);
    // The torso step turned the waist's reference.
    assert!((robot.waist_reference()[0] - 0.1).abs() < 1e-9);
}

#[test]
fn a_handover_beside_the_robot_holds_the_object_still_for_a_body_hold() {
    let src = format!(
        "{BOTTLE_ASIDE}[[steps]]\nkind = \"handover\"\nobject = \"bottle\"\npos = [0.35, 0.0, 1.0]\n[[steps]]\nkind = \"wait\"\nduration = 1.0\n"
    );
    // Where the pelvis's heading frame puts it when the step starts (the first tick).
    let task = common::parse(&src);
    let want = common::settled(&task, 0)
        .target_in_world(wbhold_task::TargetFrame::Heading, [0.35, 0.0, 1.0]);
    let (state, seq, robot, _) = common::run_steps(&task, 5.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    // Held there through the wait, by the helper (no hold of the robot's: a body hold would take
    // it), though the robot's own sway moved the pelvis.
    assert!(robot.is_presented("bottle"));
    assert!(seq.holds().get("bottle").is_none());
    let b = robot.sim().xpos(robot.object("bottle").unwrap().body);
    assert!(
        distance(b, want) < 0.002,
        "bottle at {b:?}, put at {want:?}"
    );
}

#[test]
fn a_handover_into_a_gripper_ends_with_the_bottle_gripped_and_the_helper_gone() {
    let src = format!(
        "{BOTTLE_ASIDE}[[steps]]\nkind = \"handover\"\nobject = \"bottle\"\narm = \"right\"\n[[steps]]\nkind = \"wait\"\nduration = 1.0\n"
    );
    let (state, seq, robot, events) = common::run_src(&src, 8.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let h = seq.holds().get("bottle").expect("gripped");
    assert_eq!((h.kind, h.side), (HoldKind::Gripper, Side::Right));
    assert!(!robot.is_presented("bottle"), "the helper still holds it");
    assert!(events.iter().any(|e| e.name == "hold_start"));
    let pinch = robot
        .sim()
        .site_xpos(robot.zone_site(Side::Right, ArmFrame::Pinch));
    let b = robot.sim().xpos(h.body);
    assert!(
        distance(pinch, b) < 0.03,
        "the bottle is {:.3} m from the pinch point",
        distance(pinch, b)
    );
    assert!(robot.min_pad_force(Side::Right) > 1.0);
}

#[test]
fn failures_carry_their_kind() {
    // Releasing what is not held.
    let src = format!("{BOTTLE_ASIDE}[[steps]]\nkind = \"release\"\nobject = \"bottle\"\n");
    let (state, seq, _, _) = common::run_src(&src, 2.0);
    assert_eq!(state, SeqState::Failed);
    let f = seq.results()[0].failure.as_ref().expect("typed");
    assert_eq!(f.kind, FailureKind::NotHeld);
    assert_eq!(f.to_string(), seq.results()[0].message);
    // A walk that cannot make its distance in its time.
    let src = r#"
[task]
name = "slow"
[[steps]]
kind = "walk"
vx = 0.2
distance = 5.0
timeout = 1.0
"#;
    let (state, seq, _, _) = common::run_src(src, 5.0);
    assert_eq!(state, SeqState::Failed);
    let f = seq.results()[0].failure.as_ref().expect("typed");
    assert_eq!(f.kind, FailureKind::Timeout);
    assert!(f.to_string().starts_with("timeout: walked "), "{f}");
}
