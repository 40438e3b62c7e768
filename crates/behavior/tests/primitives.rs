//! The grasp and place primitives on a small scene (physics; run in release).
mod common;
use wbhold_behavior::holds::check_gripper_hold;
use wbhold_behavior::steps::grasp::{GraspParams, gripper_grasp};
use wbhold_behavior::steps::place::{PlaceParams, gripper_place};
use wbhold_behavior::{FailureKind, Stage, StageMachine, Status};
use wbhold_kin::frames::{mat_mul, tilt_deg, yaw_of_quat};
use wbhold_robot::Robot;
use wbhold_robot::{ArmFrame, Keypoint};
use wbhold_sim::Side;
use wbhold_task::Strategy;

const SCENE: &str = common::BOTTLE_SCENE;

#[test]
fn gripper_place_moves_a_bottle_in_front_of_the_torso() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    for strategy in [Strategy::Force, Strategy::Position] {
        let mut world = common::settled(&task, 500);
        let p = PlaceParams {
            grasp: GraspParams::new("bottle", Side::Left, strategy),
            target: [0.36, 0.10, 0.74],
            tolerance: 0.03,
            level: false,
            home: true,
            retract: None,
        };
        let stages = gripper_place(&mut world, &p).unwrap();
        let mut place = StageMachine::new(stages);
        let r = common::drive(&mut world, &mut place, 20.0);
        eprintln!("{strategy:?}: {r:?}");
        assert_eq!(r, Status::Done, "{strategy:?}");
    }
}

#[test]
fn a_place_without_home_leaves_the_arm_where_it_retracted() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    for home in [true, false] {
        let mut world = common::settled(&task, 500);
        let start = world.arm_reference(Side::Left);
        let p = PlaceParams {
            grasp: GraspParams::new("bottle", Side::Left, Strategy::Force),
            target: [0.36, 0.10, 0.74],
            tolerance: 0.03,
            level: false,
            home,
            retract: None,
        };
        let mut place = StageMachine::new(gripper_place(&mut world, &p).unwrap());
        let r = common::drive(&mut world, &mut place, 20.0);
        // Placed either way (the place's own check: upright, on target, released).
        assert_eq!(r, Status::Done, "home {home}");
        let end = world.arm_reference(Side::Left);
        let moved = start
            .iter()
            .zip(&end)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if home {
            assert!(
                moved < 1e-3,
                "home: the arm ends {moved:.3} rad from its start pose"
            );
        } else {
            assert!(
                moved > 0.2,
                "no home: the arm ends {moved:.3} rad from its start pose"
            );
            // The pinch point stays above the placed bottle's side of the table, not at home.
            let pinch = world
                .sim()
                .site_xpos(world.zone_site(Side::Left, ArmFrame::Pinch));
            let rel = world.world_to_pelvis(pinch);
            assert!(
                rel[0] > 0.2,
                "the pinch point is at {rel:?} from the pelvis"
            );
        }
    }
}

#[test]
fn a_place_retracts_as_far_as_asked() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    let mut ends = Vec::new();
    for retract in [None, Some([0.08, 0.06])] {
        let mut world = common::settled(&task, 500);
        let body = world.objects()[0].body;
        let p = PlaceParams {
            grasp: GraspParams::new("bottle", Side::Left, Strategy::Force),
            target: [0.36, 0.10, 0.74],
            tolerance: 0.03,
            level: false,
            home: false,
            retract,
        };
        let mut place = StageMachine::new(gripper_place(&mut world, &p).unwrap());
        let r = common::drive(&mut world, &mut place, 20.0);
        // Placed either way (the place's own check: upright, on target, released).
        assert_eq!(r, Status::Done, "retract {retract:?}");
        let pinch = world
            .sim()
            .site_xpos(world.zone_site(Side::Left, ArmFrame::Pinch));
        let c = world.sim().xpos(body);
        let rel = world.world_to_pelvis(pinch);
        eprintln!("retract {retract:?}: pinch at {rel:?} from the pelvis, bottle at {c:?}");
        ends.push((rel, pinch[2] - c[2]));
    }
    // 8 cm back instead of the 2F-85's 4 cm: the pinch ends 2–6 cm further back (the pelvis
    // barely moves; the retract's own tolerance is 2 cm), and no lower above the bottle.
    let back = ends[0].0[0] - ends[1].0[0];
    assert!(
        (0.02..0.06).contains(&back),
        "the pinch ends {back:.3} m further back"
    );
    assert!(
        ends[1].1 > ends[0].1 - 0.005,
        "heights above the bottle {:.3} (default) and {:.3} m",
        ends[0].1,
        ends[1].1
    );
}

#[test]
fn an_unreachable_bottle_fails_the_grasp_with_the_reason() {
    let src = SCENE.replace("pos = [0.42, 0.2, 0.74]", "pos = [0.80, 0.2, 0.74]");
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("far.toml")).unwrap();
    let mut world = Robot::new(&common::assets(), &task).unwrap();
    let err = match gripper_grasp(
        &mut world,
        &GraspParams::new("bottle", Side::Left, Strategy::Force),
    ) {
        Ok(_) => panic!("a bottle 0.8 m ahead was planned as reachable"),
        Err(e) => e,
    };
    assert_eq!(err.kind, FailureKind::Unreachable, "{err}");
}

fn yaw(world: &Robot) -> f64 {
    yaw_of_quat(world.sim().xquat(world.pelvis()))
}

/// Walks under HOMIE with a velocity command until `until` holds (true) or `max_s` passes or
/// the robot falls (false).
fn walk_until(
    world: &mut Robot,
    cmd3: [f64; 3],
    max_s: f64,
    mut until: impl FnMut(&Robot) -> bool,
) -> bool {
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, cmd3[0], cmd3[1], cmd3[2])
        .expect("policy");
    let end = world.sim().time() + max_s;
    while world.sim().time() < end {
        if until(world) {
            return true;
        }
        world.tick().expect("tick");
        if world.fallen() {
            return false;
        }
    }
    false
}

#[test]
fn a_grasped_bottle_is_still_held_after_turning_and_walking_five_metres() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    let mut world = common::settled(&task, 500);
    // Lifted well clear of the table: when HOMIE takes the legs from the standing controller
    // the body drops ≈ 5 cm, and a bottle lifted the default 6 cm then drags over the table
    // top as the robot turns beside it.
    let mut params = GraspParams::new("bottle", Side::Left, Strategy::Force);
    params.lift = 0.15;
    let stages = gripper_grasp(&mut world, &params).unwrap();
    let mut grasp = StageMachine::new(stages);
    assert_eq!(common::drive(&mut world, &mut grasp, 10.0), Status::Done);
    let body = world.objects()[0].body;
    let table_top = 0.66;
    let bottom = world.sim().xpos(body)[2] - 0.08;
    assert!(bottom > table_top + 0.1, "lifted to {bottom:.3} m");
    assert!(
        walk_until(&mut world, [0.0, 0.0, 0.6], 10.0, |w| yaw(w).abs() > 3.0),
        "turn"
    );
    let p0 = world.sim().xpos(world.pelvis());
    assert!(
        walk_until(&mut world, [0.5, 0.0, 0.0], 20.0, |w| {
            let p = w.sim().xpos(w.pelvis());
            (p[0] - p0[0]).hypot(p[1] - p0[1]) > 5.0
        }),
        "walk 5 m"
    );
    check_gripper_hold(&world, Side::Left, body).expect("still in the gripper");
    assert!(world.sim().xpos(body)[2] > 0.6, "carried, not dragged");
}

/// Grasps the scene's bottle with the left gripper, then turns the gripper `tilt` rad about the
/// world's x axis (along its approach) at the pinch point: the bottle tilts with it, in the
/// jaws.
/// The bottle grasped by the left gripper and lifted 10 cm.
fn grasped(task: &wbhold_task::TaskFile) -> Robot {
    let mut world = common::settled(task, 500);
    let mut params = GraspParams::new("bottle", Side::Left, Strategy::Force);
    params.lift = 0.1;
    let stages = gripper_grasp(&mut world, &params).unwrap();
    let mut grasp = StageMachine::new(stages);
    assert_eq!(common::drive(&mut world, &mut grasp, 10.0), Status::Done);
    world
}

/// Turns the left pinch frame in place to `turn(its world rotation)` (row-major) and settles.
fn turn_pinch(world: &mut Robot, turn: fn(&[f64; 9]) -> [f64; 9]) {
    let stage = Stage::Move {
        name: "turn",
        follow: None,
        side: Side::Left,
        keypoint: Box::new(move |r: &Robot| {
            let site = r.zone_site(Side::Left, ArmFrame::Pinch);
            Ok(Keypoint {
                frame: ArmFrame::Pinch,
                pose: wbhold_kin::Pose {
                    pos: r.sim().site_xpos(site),
                    rot: turn(&r.sim().site_xmat(site)),
                },
                orientation_cost: 1.0,
                duration: 1.0,
            })
        }),
        tolerance: 0.01,
        settle: 0.3,
        stop_when: None,
    };
    let mut m = StageMachine::new(vec![stage]);
    assert_eq!(common::drive(world, &mut m, 5.0), Status::Done);
}

/// The bottle grasped, lifted and tilted 0.35 rad about the world's x axis.
fn grasp_and_tilt(task: &wbhold_task::TaskFile) -> Robot {
    let mut world = grasped(task);
    turn_pinch(&mut world, |m| {
        let (sn, cs) = 0.35f64.sin_cos();
        let about_x = [1.0, 0.0, 0.0, 0.0, cs, -sn, 0.0, sn, cs];
        mat_mul(&about_x, m)
    });
    world
}

#[test]
fn a_bottle_tilted_in_the_jaws_is_set_down_upright_when_the_place_levels_it() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    let mut ends = Vec::new();
    for level in [false, true] {
        let mut world = grasp_and_tilt(&task);
        let body = world.objects()[0].body;
        let held = tilt_deg(world.sim().xquat(body));
        assert!(held > 12.0, "the bottle tilts {held:.1}° in the jaws");
        let p = PlaceParams {
            grasp: GraspParams::new("bottle", Side::Left, Strategy::Force),
            target: [0.36, 0.10, 0.74],
            tolerance: 0.03,
            level,
            home: true,
            retract: None,
        };
        let mut place = StageMachine::new(gripper_place(&mut world, &p).unwrap());
        let r = common::drive(&mut world, &mut place, 20.0);
        let tilt = tilt_deg(world.sim().xquat(body));
        let c = world.sim().xpos(body);
        let off = (c[0] - p.target[0]).hypot(c[1] - p.target[1]);
        eprintln!("level {level}: held at {held:.1}°, {r:?}, ends at {tilt:.1}°, {off:.3} m off");
        ends.push((r, tilt, off));
    }
    let (plain, levelled) = (&ends[0], &ends[1]);
    // Levelled first, it is set down standing, where it was meant to go: the place's own check
    // (upright within 10°, within 3 cm) passes.
    assert_eq!(levelled.0, Status::Done, "levelled: {levelled:?}");
    assert!(
        levelled.1 < 5.0,
        "levelled, it ends {:.1}° from upright",
        levelled.1
    );
    // Set down as held, it lands on its edge and topples or slides: further off.
    assert!(
        plain.2 > levelled.2 + 0.01,
        "set down tilted it ends {:.3} m off, levelled {:.3} m",
        plain.2,
        levelled.2
    );
}

/// The bottle's z axis in the left pinch frame.
fn axis_in_pinch(r: &Robot, body: usize) -> [f64; 3] {
    let m = r.sim().site_xmat(r.zone_site(Side::Left, ArmFrame::Pinch));
    let up = wbhold_kin::frames::quat_z_axis(r.sim().xquat(body));
    wbhold_kin::frames::mat_t_vec(&m, up)
}

#[test]
fn a_gripped_bottle_turns_with_the_gripper_about_the_pads_axis() {
    // Between two flat pads a bottle could pivot like a hinge about the axis through them:
    // the pads' contacts resist it with torsional friction (`wbhold_sim::GRIP_CONDIM`).
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    let mut world = grasped(&task);
    let body = world.objects()[0].body;
    let before = axis_in_pinch(&world, body);
    // 0.3 rad about the axis the fingers close along (the pinch frame's y; the quaternion holds
    // half the angle).
    turn_pinch(&mut world, |m| {
        let (s, c) = 0.15f64.sin_cos();
        let about_y = wbhold_kin::mat_from_quat([c, m[1] * s, m[4] * s, m[7] * s]);
        mat_mul(&about_y, m)
    });
    assert!(
        check_gripper_hold(&world, Side::Left, body).is_ok(),
        "still held"
    );
    let after = axis_in_pinch(&world, body);
    let dot: f64 = (0..3).map(|k| before[k] * after[k]).sum();
    let pivot = dot.clamp(-1.0, 1.0).acos().to_degrees();
    eprintln!("pivot in the jaws {pivot:.1}° as the gripper turned 17.2°");
    assert!(
        pivot < 3.0,
        "the bottle pivoted {pivot:.1}° in the jaws as the gripper turned 17.2°"
    );
}
