//! The under-arm hold and its retrieval on `tasks/under_arm_walk.toml`'s scene: a long box on a
//! riser in front of the chest, taken by the left gripper and held under the right arm
//! (physics; run in release). Walking with it is tested in the workspace's `tests/under_arm.rs`,
//! which has the locomotion policy.
mod common;
use wbhold_behavior::{FailureKind, HoldKind, SeqState};
use wbhold_sim::Side;
use wbhold_task::{Step, TaskFile};

/// `tasks/under_arm_walk.toml` with the steps after the hold replaced by `after`, and the hold
/// step changed by `hold`.
fn task_with(hold: impl Fn(&mut wbhold_task::UnderArmHold), after: &str) -> TaskFile {
    let mut task = common::load_task("under_arm_walk.toml");
    let i = task
        .steps
        .iter()
        .position(|s| matches!(s, Step::UnderArmHold(_)))
        .expect("the task holds the box under the arm");
    if let Step::UnderArmHold(h) = &mut task.steps[i] {
        hold(h);
    }
    task.steps.truncate(i + 1);
    if after.is_empty() {
        return task;
    }
    let extra = common::parse(&format!(
        "[task]\nname = \"x\"\n[[objects]]\nname = \"box\"\nshape = \"box\"\nsize = [0.12, 0.015, 0.025]\nmass = 0.5\npos = [0.2, 0.0, 0.93]\n{after}"
    ));
    task.steps.extend(extra.steps);
    task
}

fn box_body(r: &wbhold_robot::Robot) -> usize {
    r.object("box").expect("the box").body
}

#[test]
fn the_retrieval_hands_the_box_to_the_left_gripper_without_a_broken_hold() {
    let task = task_with(
        |_| {},
        "[[steps]]\nkind = \"hold\"\nduration = 1.0\n\
         [[steps]]\nkind = \"under_arm_retrieve\"\nobject = \"box\"\narm = \"left\"\n\
         [[steps]]\nkind = \"hold\"\nduration = 1.5\n",
    );
    let (state, seq, robot, events) = common::run_steps(&task, 80.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let broken: Vec<_> = events.iter().filter(|e| e.name == "hold_broken").collect();
    assert!(broken.is_empty(), "{broken:?}");
    // The under-arm hold ended as a hand-over, and the left gripper holds the box now.
    assert!(
        events
            .iter()
            .any(|e| e.name == "hold_end" && e.message.contains("under-arm")),
        "{events:?}"
    );
    let h = seq.holds().get("box").expect("the box is held");
    assert_eq!((h.kind, h.side), (HoldKind::Gripper, Side::Left));
    let body = box_body(&robot);
    wbhold_behavior::holds::check_gripper_hold(&robot, Side::Left, body).expect("in the gripper");
    // Out of the arm: ahead of the torso, not beside it any more.
    let rel = robot.world_to_pelvis(robot.sim().xpos(body));
    assert!(rel[0] > 0.2, "the box is at {rel:?} from the pelvis");
}

#[test]
fn a_pre_insert_pose_out_of_reach_fails_at_that_stage_and_names_it() {
    let task = task_with(|h| h.insert = 0.6, "");
    let (state, seq, robot, _) = common::run_steps(&task, 30.0);
    assert_eq!(state, SeqState::Failed);
    let r = seq.results().last().expect("a result");
    assert_eq!(r.kind, "under_arm_hold");
    let f = r.failure.as_ref().expect("a failure");
    assert_eq!(f.kind, FailureKind::Unreachable, "{f}");
    assert_eq!(f.stage, Some("pre-insert"), "{f}");
    assert!(
        r.message.starts_with("pre-insert: unreachable"),
        "{}",
        r.message
    );
    // It failed while planning: the box is still on its riser.
    let c = robot.sim().xpos(box_body(&robot));
    assert!((c[2] - 0.93).abs() < 0.01, "the box moved to {c:?}");
}

/// The yaw of the box's long axis from the pelvis' heading (rad, the axis taken forward).
fn box_yaw_from_heading(robot: &wbhold_robot::Robot) -> f64 {
    let q = robot.sim().xquat(box_body(robot));
    let h = robot.heading().yaw;
    let yaw = wbhold_kin::frames::yaw_of_quat(q);
    let d = wbhold_kin::frames::wrap_angle(yaw - h);
    // The long axis either way round.
    wbhold_kin::frames::wrap_angle(if d.cos() < 0.0 {
        d + std::f64::consts::PI
    } else {
        d
    })
}

#[test]
fn a_box_turned_away_from_the_inserting_arm_is_taken_with_the_torso_turned_and_held_straight() {
    // Turned 8° clockwise (its front end toward the holding arm), no gripper yaw both reaches
    // the box's pre-grasp and keeps the inserting forearm out of the chest with the torso
    // straight; the torso turns toward the box for the grasp and back with it in the gripper.
    let mut task = task_with(|_| {}, "");
    task.objects[0].yaw_deg = -8.0;
    let (state, seq, robot, _) = common::run_steps(&task, 40.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let h = seq.holds().get("box").expect("the box is held");
    assert_eq!((h.kind, h.side), (HoldKind::UnderArm, Side::Right));
    // Under the right arm, beside the torso, lying along the heading again.
    let c = robot.sim().xpos(box_body(&robot));
    let rel = robot.world_to_pelvis(c);
    assert!(
        rel[1] < -0.08 && rel[0].abs() < 0.2 && c[2] > 0.85,
        "the box is at {rel:?} from the pelvis, {:.2} m high",
        c[2]
    );
    let yaw = box_yaw_from_heading(&robot);
    assert!(
        yaw.abs() < 0.08,
        "the box lies {:.1}° from the heading",
        yaw.to_degrees()
    );
    // The torso is straight again.
    assert!(robot.waist_reference()[0].abs() < 1e-9);
}
