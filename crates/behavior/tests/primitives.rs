//! The grasp and place primitives on a small scene (physics; run in release).
mod common;
use wbhold_behavior::holds::check_gripper_hold;
use wbhold_behavior::steps::grasp::{GraspParams, gripper_grasp};
use wbhold_behavior::steps::place::{PlaceParams, gripper_place};
use wbhold_behavior::{FailureKind, StageMachine, Status};
use wbhold_kin::frames::yaw_of_quat;
use wbhold_robot::Robot;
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
        };
        let stages = gripper_place(&mut world, &p).unwrap();
        let mut place = StageMachine::new(stages);
        let r = common::drive(&mut world, &mut place, 20.0);
        eprintln!("{strategy:?}: {r:?}");
        assert_eq!(r, Status::Done, "{strategy:?}");
    }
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
