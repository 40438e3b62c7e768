//! The robot as a whole (physics; run in release): each driver moves only its own joints'
//! references, a helper's hand holds an object until it lets go, the legs change hands between
//! the standing controller and the walking policy.
mod common;
use wbhold_kin::frames::{distance, rot_z};
use wbhold_robot::{ArmFrame, Follow, Keypoint, Robot, arm_joints};
use wbhold_sim::Side;
use wbhold_task::PolicyName;

const CUBE_SCENE: &str = r#"
[task]
name = "cube"
[[objects]]
name = "cube"
shape = "box"
size = [0.03, 0.03, 0.03]
mass = 0.3
pos = [0.6, -0.6, 0.03]
[[steps]]
kind = "hold"
duration = 1.0
"#;

fn robot(src: &str) -> Robot {
    Robot::new(&common::assets(), &common::parse(src)).expect("the robot builds")
}

/// The references of the upper-body joints whose names start with any of `prefixes`.
fn references(r: &Robot, keep: impl Fn(&str) -> bool) -> Vec<f64> {
    r.upper()
        .group
        .joints
        .iter()
        .zip(r.upper().target())
        .filter(|(j, _)| keep(&j.name))
        .map(|(_, q)| *q)
        .collect()
}

/// The robot after 1 s standing, its left pinch point, and a keypoint for it 5 cm up, out and
/// forward (a move of `duration` s).
fn standing_with_a_keypoint_5_cm_away(duration: f64) -> (Robot, [f64; 3], Keypoint) {
    let mut r = robot(CUBE_SCENE);
    for _ in 0..1000 {
        r.tick().unwrap();
    }
    let p0 = r.sim().site_xpos(r.zone_site(Side::Left, ArmFrame::Pinch));
    let kp = Keypoint {
        frame: ArmFrame::Pinch,
        pose: wbhold_kin::Pose {
            pos: [p0[0] + 0.05, p0[1] + 0.05, p0[2] + 0.05],
            rot: rot_z(0.0),
        },
        orientation_cost: 0.0,
        duration,
    };
    (r, p0, kp)
}

#[test]
fn an_arm_move_changes_only_that_arms_references() {
    let (mut r, p0, kp) = standing_with_a_keypoint_5_cm_away(0.5);
    let left = arm_joints(Side::Left);
    let is_left = |n: &str| left.contains(&n);
    let others0 = references(&r, |n| !is_left(n));
    let left0 = references(&r, is_left);
    r.move_arm(Side::Left, &kp, 0.01).expect("reachable");
    for _ in 0..800 {
        r.tick().unwrap();
    }
    assert_eq!(
        references(&r, |n| !is_left(n)),
        others0,
        "another joint's reference moved"
    );
    let moved = references(&r, is_left)
        .iter()
        .zip(&left0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 0.05,
        "the left arm's references did not move ({moved:.3} rad)"
    );
    // The move went the keypoint's way (8.7 cm; it lives in the torso's frame, which sways a
    // little), and the arm follows its reference.
    let p = r.sim().site_xpos(r.zone_site(Side::Left, ArmFrame::Pinch));
    let (off, moved) = (distance(p, kp.pose.pos), distance(p, p0));
    assert!(
        off < 0.02,
        "the pinch point is {off:.3} m from the keypoint"
    );
    assert!((moved - 0.0866).abs() < 0.02, "moved {moved:.3} m");
    let lag = r.tracking_error(Side::Left, ArmFrame::Pinch).unwrap();
    assert!(lag < 0.01, "{lag:.3} m behind its reference");
}

/// Where the left pinch point ends (world) after a 5 cm move up, out and forward while the
/// waist turns 0.2 rad: plain (`None`) or keeping the target still in the world.
fn move_while_the_torso_turns(follow: Option<Follow>) -> ([f64; 3], [f64; 3]) {
    let (mut r, _, kp) = standing_with_a_keypoint_5_cm_away(0.8);
    r.move_arm_with(Side::Left, &kp, 0.01, follow)
        .expect("reachable");
    r.move_waist([0.2, 0.0, 0.0], 0.6);
    for _ in 0..1500 {
        r.tick().unwrap();
    }
    let p = r.sim().site_xpos(r.zone_site(Side::Left, ArmFrame::Pinch));
    (p, kp.pose.pos)
}

#[test]
fn a_following_move_keeps_its_target_still_in_the_world_while_the_torso_turns() {
    // Planned in the torso's frame, the move turns with the waist.
    let (p, target) = move_while_the_torso_turns(None);
    let miss: [f64; 3] = std::array::from_fn(|k| p[k] - target[k]);
    let plain = distance(p, target);
    assert!(
        plain > 0.04,
        "the plain move ends {plain:.3} m from the target"
    );
    // Following, it ends near the target (the correction is linearised at the end pose: the
    // 0.2 rad turn moves the target ≈ 10 cm in the torso's frame).
    let (p, _) = move_while_the_torso_turns(Some(Follow { across: None }));
    let followed = distance(p, target);
    assert!(
        followed < 0.02 && followed < 0.2 * plain,
        "the following move ends {followed:.3} m from the target (plain: {plain:.3} m)"
    );
    // Not followed along `across`: the miss stays along it and only along it.
    let n: [f64; 3] = std::array::from_fn(|k| miss[k] / plain);
    let (p, _) = move_while_the_torso_turns(Some(Follow { across: Some(n) }));
    let d: [f64; 3] = std::array::from_fn(|k| p[k] - target[k]);
    let along: f64 = (0..3).map(|k| d[k] * n[k]).sum();
    let rest = (0..3)
        .map(|k| (d[k] - along * n[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        along > 0.8 * plain && rest < 0.3 * plain,
        "with the miss's direction not followed: {along:.3} m along it, {rest:.3} m across \
         (plain {plain:.3} m)"
    );
}

#[test]
fn a_helper_holds_an_object_where_it_put_it_until_it_lets_go() {
    let mut r = robot(CUBE_SCENE);
    let at = [0.5, -0.5, 0.9];
    r.present("cube", at, [1.0, 0.0, 0.0, 0.0])
        .expect("a task object");
    assert!(r.is_presented("cube"));
    let body = r.object("cube").unwrap().body;
    for _ in 0..1000 {
        r.tick().unwrap();
    }
    let held = r.sim().xpos(body);
    assert!(
        distance(held, at) < 0.005,
        "held at {held:?}, put at {at:?}"
    );
    r.let_go("cube");
    assert!(!r.is_presented("cube"));
    for _ in 0..800 {
        r.tick().unwrap();
    }
    let z = r.sim().xpos(body)[2];
    assert!(z < 0.05, "let go, the cube stays up at {z:.3} m");
    assert!(
        r.present("no_such_object", at, [1.0, 0.0, 0.0, 0.0])
            .is_err()
    );
}

#[test]
fn the_legs_go_to_the_policy_and_back_to_the_standing_controller() {
    let mut r = robot(CUBE_SCENE);
    assert_eq!(r.walking(), None);
    assert_eq!(r.walk_command(), [0.0; 3]);
    r.set_walk_command(PolicyName::Homie, 0.3, 0.0, 0.0)
        .expect("HOMIE's weights (WBHOLD_POLICIES)");
    assert_eq!(r.walking(), Some(PolicyName::Homie));
    assert_eq!(r.walk_command(), [0.3, 0.0, 0.0]);
    let x0 = r.sim().xpos(r.pelvis())[0];
    for _ in 0..3000 {
        r.tick().unwrap();
    }
    let x1 = r.sim().xpos(r.pelvis())[0];
    assert!(x1 - x0 > 0.4, "walked {:.2} m in 3 s at 0.3 m/s", x1 - x0);
    // Still first (a zero command: the policy stops stepping), then the standing controller.
    r.keep_still().unwrap();
    assert_eq!(r.walk_command(), [0.0; 3]);
    for _ in 0..2000 {
        r.tick().unwrap();
    }
    r.stand();
    assert_eq!(r.walking(), None);
    assert_eq!(r.walk_command(), [0.0; 3]);
    for _ in 0..2000 {
        r.tick().unwrap();
    }
    assert!(
        !r.fallen(),
        "the standing controller took over and the robot fell"
    );
}
