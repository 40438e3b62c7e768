//! The `torso`, `turn`, `wait`, `release` and `arm` steps (physics; run in release).
mod common;
use wbhold_behavior::SeqState;
use wbhold_kin::frames::{distance, wrap_angle, yaw_of_quat};
use wbhold_robot::{ArmFrame, Robot};
use wbhold_sim::Side;

/// The box scene's steps: held, the torso turned, then released.
const STEPS: &str = r#"
[[steps]]
kind = "stand"
duration = 0.3
[[steps]]
kind = "wrist_torso_hold"
object = "box"
arm = "left"
[[steps]]
kind = "torso"
yaw = -0.15
duration = 1.0
[[steps]]
kind = "wait"
duration = 1.0
[[steps]]
kind = "release"
object = "box"
[[steps]]
kind = "wait"
until = "settled"
object = "box"
duration = 5.0
"#;

#[test]
fn the_torso_turns_with_a_hold_then_the_release_lets_the_object_go() {
    let src = format!("{}{STEPS}", common::WRIST_BOX_SCENE);
    let (state, seq, world, events) = common::run_src(&src, 40.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    // The waist turned (torso yaw relative to the pelvis).
    let torso = world.sim().model().body_id("torso_link").unwrap();
    let rel =
        yaw_of_quat(world.sim().xquat(torso)) - yaw_of_quat(world.sim().xquat(world.pelvis()));
    assert!((rel + 0.15).abs() < 0.03, "torso yaw {rel:.3} rad");
    // Released: no longer held, the hold ended by the release step, and the box has come to
    // rest away from the wrist.
    assert!(seq.holds().get("box").is_none());
    assert!(events.iter().any(|e| e.name == "hold_end"));
    assert!(
        !events.iter().any(|e| e.name == "hold_broken"),
        "{events:?}"
    );
    let bx = world
        .sim()
        .xpos(world.object("box").map(|o| o.body).unwrap());
    let wrist = world
        .sim()
        .site_xpos(world.zone_site(Side::Left, ArmFrame::Wrist));
    let d = distance(bx, wrist);
    assert!(d > 0.05, "box {bx:?} still at the wrist {wrist:?}");
}

#[test]
fn releasing_an_object_that_is_not_held_fails_naming_it() {
    let src = format!("{}{STEPS}", common::WRIST_BOX_SCENE).replace(
        "[[steps]]\nkind = \"wrist_torso_hold\"\nobject = \"box\"\narm = \"left\"\n",
        "",
    );
    let (state, seq, _, _) = common::run_src(&src, 20.0);
    assert_eq!(state, SeqState::Failed);
    let failed = seq.results().iter().find(|r| !r.ok).expect("a failed step");
    assert_eq!(failed.kind, "release");
    assert!(
        failed.message.contains("not held") && failed.message.contains("`box`"),
        "{}",
        failed.message
    );
}

#[test]
fn a_turn_step_turns_by_its_angle() {
    let src = r#"
[task]
name = "turn"
[[steps]]
kind = "hold"
height = 0.74
duration = 1.5
[[steps]]
kind = "turn"
angle_deg = 90
yaw_rate = 0.6
[[steps]]
kind = "hold"
duration = 1.5
"#;
    let task = wbhold_task::parse_task_str(src, std::path::Path::new("turn.toml")).unwrap();
    let world = Robot::new(&common::assets(), &task).unwrap();
    let yaw0 = yaw_of_quat(world.sim().xquat(world.pelvis()));
    drop(world);
    let (state, seq, world, _) = common::run_steps(&task, 30.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let turned = wrap_angle(yaw_of_quat(world.sim().xquat(world.pelvis())) - yaw0);
    assert!(
        (turned.to_degrees() - 90.0).abs() < 10.0,
        "turned {:.1}°",
        turned.to_degrees()
    );
}

#[test]
fn an_arm_step_moves_the_named_joints_and_refuses_a_busy_arm_or_an_angle_out_of_range() {
    let steps = r#"
[[steps]]
kind = "stand"
duration = 0.3
[[steps]]
kind = "arm"
arm = "right"
shoulder_roll = -0.6
elbow = 0.5
duration = 1.0
[[steps]]
kind = "wait"
duration = 0.5
[[steps]]
kind = "wrist_torso_hold"
object = "box"
arm = "left"
[[steps]]
kind = "arm"
arm = "left"
shoulder_roll = 0.4
"#;
    let src = format!("{}{steps}", common::WRIST_BOX_SCENE);
    let (state, seq, world, _) = common::run_src(&src, 40.0);
    // The right arm went where the step said (the model's joints, by name; the left hold then
    // moved it a further OTHER_ARM_ASIDE out) ...
    let q = |name: &str| {
        let j = world.sim().model().joint(name).unwrap();
        world.sim().qpos()[j.qpos]
    };
    let aside = wbhold_behavior::steps::wrist_torso::OTHER_ARM_ASIDE;
    assert!(
        (q("right_shoulder_roll_joint") + 0.6 + aside).abs() < 0.05,
        "{}",
        q("right_shoulder_roll_joint")
    );
    assert!((q("right_elbow_joint") - 0.5).abs() < 0.05);
    // ... and the left arm, pressing the box, refuses to move: the step fails, naming why.
    assert_eq!(state, SeqState::Failed, "{:?}", seq.results());
    let last = seq.results().last().unwrap();
    let why = &last.message;
    assert!(why.contains("busy") && why.contains("box"), "{why}");

    // An angle outside the joint's range is unreachable, with the range.
    let bad = "[[steps]]\nkind = \"arm\"\narm = \"left\"\nshoulder_roll = 3.0\n";
    let src = format!("{}{bad}", common::WRIST_BOX_SCENE);
    let (state, seq, _, _) = common::run_src(&src, 5.0);
    assert_eq!(state, SeqState::Failed);
    let why = &seq.results()[0].message;
    assert!(
        why.contains("unreachable") && why.contains("left_shoulder_roll_joint"),
        "{why}"
    );
}

#[test]
fn a_walk_to_an_object_stops_with_it_where_the_step_says() {
    let src = r#"
[task]
name = "walk_to"
[[props]]
name = "post"
kind = "block"
size = [0.05, 0.05, 0.4]
pos = [1.2, 0.15, 0.4]
[[objects]]
name = "cube"
shape = "box"
size = [0.03, 0.03, 0.03]
mass = 0.2
pos = [1.2, 0.15, 0.83]
[[steps]]
kind = "hold"
height = 0.74
duration = 1.0
[[steps]]
kind = "walk"
object = "cube"
object_at = [0.5, 0.05]
tolerance = 0.03
"#;
    let (state, seq, world, _) = common::run_src(src, 40.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    // The cube (1.2, 0.15) now sits 0.5 m ahead and 5 cm to the left of the pelvis, in its
    // heading frame: the robot walked ≈ 0.8 m forward and stepped ≈ 10 cm left.
    let p = world.sim().xpos(world.pelvis());
    let rel = world.world_to_pelvis(
        world
            .sim()
            .xpos(world.object("cube").map(|o| o.body).unwrap()),
    );
    assert!(
        (rel[0] - 0.5).abs() < 0.05 && (rel[1] - 0.05).abs() < 0.05,
        "cube at {rel:?} in the robot's frame"
    );
    assert!(p[0] > 0.5, "pelvis {p:?}");
}

/// Settles HOMIE, walks to `to` with `tolerance` (and `extra` keys), and returns the pelvis at
/// the end; fails unless the walk finished.
fn walk_to_point(to: [f64; 2], tolerance: f64, extra: &str) -> [f64; 3] {
    let src = format!(
        "[task]\nname = \"walk_to_point\"\n[[steps]]\nkind = \"hold\"\nheight = 0.74\n\
         duration = 1.0\n[[steps]]\nkind = \"walk\"\nto = [{}, {}]\ntolerance = {tolerance}\n{extra}",
        to[0], to[1]
    );
    let (state, seq, world, _) = common::run_src(&src, 40.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    assert!(yaw_of_quat(world.sim().xquat(world.pelvis())).abs() < 0.1);
    world.sim().xpos(world.pelvis())
}

#[test]
fn a_walk_to_a_point_brings_the_pelvis_there() {
    // ≈ 0.85 m forward from where HOMIE settled and 12 cm to the left, heading kept.
    let p = walk_to_point([0.8, 0.12], 0.04, "");
    assert!(
        (p[0] - 0.8).hypot(p[1] - 0.12) < 0.06,
        "pelvis {p:?}, the point [0.8, 0.12]"
    );
}

#[test]
fn a_walk_to_a_point_ends_within_a_tolerance_finer_than_the_sway() {
    // The pelvis sways ±2–3 cm at a stand: judged on one sample, a 1.5 cm tolerance flickered
    // in and out, and the walk stood at its edge until the timeout. It ends on the mean over
    // the settle window.
    let p = walk_to_point([0.5, 0.05], 0.015, "timeout = 15.0\n");
    assert!(
        (p[0] - 0.5).hypot(p[1] - 0.05) < 0.04,
        "pelvis {p:?}, the point [0.5, 0.05]"
    );
}

#[test]
fn a_wait_until_contact_ends_when_the_object_touches_what_it_names() {
    // A cube dropped from 10 cm above a small table; a shelf elsewhere it never touches.
    let scene = r#"
[task]
name = "wait_contact"
[[props]]
name = "table"
kind = "table"
size = [0.1, 0.1, 0.02]
pos = [0.8, 0.6, 0.5]          # the top surface's centre
[[props]]
name = "shelf"
kind = "block"
size = [0.05, 0.05, 0.05]
pos = [0.8, -0.6, 0.3]
[[objects]]
name = "cube"
shape = "box"
size = [0.03, 0.03, 0.03]
mass = 0.2
pos = [0.8, 0.6, 0.6]
"#;
    let steps = |with: &str| {
        format!(
            "{scene}[[steps]]\nkind = \"wait\"\nuntil = \"contact\"\nobject = \"cube\"\n{with}duration = 1.0\n"
        )
    };
    let run = |src: String| common::run_src(&src, 5.0);
    let (state, seq, world, _) = run(steps("with = \"table\"\n"));
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    // Free fall of 7 cm takes 0.12 s: it ended then, not at the 1 s timeout, with the cube on
    // the table top (0.5 m) — its centre 3 cm above it.
    let end = seq.results()[0].end_s.expect("ended");
    assert!((0.08..0.4).contains(&end), "ended at {end} s");
    let c = world
        .sim()
        .xpos(world.object("cube").map(|o| o.body).unwrap());
    assert!((c[2] - 0.53).abs() < 0.01, "cube at {c:?}");
    // Anything: the table counts too.
    let (state, seq, _, _) = run(steps(""));
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    // The shelf is never touched: the step fails on its timeout, naming both.
    let (state, seq, _, _) = run(steps("with = \"shelf\"\n"));
    assert_eq!(state, SeqState::Failed);
    let m = &seq.results()[0].message;
    assert!(
        m.contains("timeout") && m.contains("`cube`") && m.contains("`shelf`"),
        "{m}"
    );
}

/// `frame = "heading"`: x, y from the pelvis in its heading frame, z the world height. The robot
/// stands turned 8° clockwise, so the heading-frame target is 5 cm from the same numbers read
/// as world coordinates; as pelvis-frame coordinates z = 0.74 would be 1.5 m up.
#[test]
fn a_place_in_the_heading_frame_lands_ahead_of_the_robot_at_the_given_height() {
    let src = std::fs::read_to_string(common::task_path("place.toml"))
        .unwrap()
        .replace("base_yaw_deg = 0.0", "base_yaw_deg = -8.0")
        .replace(
            "target = [0.36, 0.10, 0.74]",
            "frame = \"heading\"\ntarget = [0.36, 0.10, 0.74]",
        );
    assert!(src.contains("frame = \"heading\""));
    let (state, _, world, events) = common::run_src(&src, 20.0);
    assert_eq!(state, SeqState::Finished, "{events:#?}");
    let b = world
        .sim()
        .xpos(world.object("bottle").map(|o| o.body).unwrap());
    let want = world.target_in_world(wbhold_task::TargetFrame::Heading, [0.36, 0.10, 0.74]);
    let off = (b[0] - want[0]).hypot(b[1] - want[1]);
    let from_world = (want[0] - 0.36).hypot(want[1] - 0.10);
    eprintln!(
        "bottle {b:?}, heading target {want:?}: {off:.3} m off; the world reading is {from_world:.3} m away"
    );
    assert!(
        off < 0.03 && (b[2] - 0.74).abs() < 0.01,
        "bottle at {b:?}, target {want:?}"
    );
    assert!(
        from_world > 0.02,
        "the frame made no difference ({from_world:.3} m)"
    );
}
