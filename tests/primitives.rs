//! Primitive actions on nominal scenes (physics; run in release).
mod common;
use wbhold::World;
use wbhold::primitive::{GraspParams, PlaceParams, Primitive, Progress, Strategy, gripper_place};

const SCENE: &str = r#"
[task]
name = "grasp"
[[props]]
name = "table"
kind = "table"
size = [0.3, 0.5, 0.02]
pos = [0.55, 0.0, 0.66]
[[objects]]
name = "bottle"
shape = "bottle"
size = [0.03, 0.08]
mass = 0.5
pos = [0.42, 0.2, 0.74]
[[steps]]
kind = "hold"
duration = 1.0
"#;

#[test]
fn gripper_place_moves_a_bottle_in_front_of_the_torso() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    for strategy in [Strategy::Force, Strategy::Position] {
        let mut world = World::new(&common::assets(), &task).unwrap();
        let mut cmd = vec![0.0; world.sim.nu()];
        for _ in 0..500 {
            world.tick(&mut cmd).unwrap();
        }
        let p = PlaceParams {
            grasp: GraspParams::new("bottle", 0, strategy),
            target: [0.36, 0.10, 0.74],
            tolerance: 0.03,
        };
        let stages = gripper_place(&mut world, &p).unwrap();
        let mut prim = Primitive::new("place", stages);
        let r = common::drive(&mut world, &mut prim, 20.0);
        eprintln!("{strategy:?}: {r:?}");
        assert_eq!(r, Progress::Done, "{strategy:?}");
    }
}

#[test]
fn place_task_runs_from_the_task_file_and_leaves_the_bottle_upright_on_target() {
    let s = common::run_task_cli("place.toml", "place_task");
    let bottle = &s["objects"][0];
    let pos = common::numbers(&bottle["pos"]);
    // On the table (centre 8 cm above the 0.66 m top) within 3 cm of the target.
    assert!((pos[0] - 0.36).hypot(pos[1] - 0.10) < 0.03, "{pos:?}");
    assert!((pos[2] - 0.74).abs() < 0.01, "{pos:?}");
}

#[test]
fn an_unreachable_bottle_fails_the_grasp_with_the_reason() {
    let src = SCENE.replace("pos = [0.42, 0.2, 0.74]", "pos = [0.80, 0.2, 0.74]");
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("far.toml")).unwrap();
    let mut world = World::new(&common::assets(), &task).unwrap();
    let err = match wbhold::primitive::gripper_grasp(
        &mut world,
        &GraspParams::new("bottle", 0, Strategy::Force),
    ) {
        Ok(_) => panic!("a bottle 0.8 m ahead was planned as reachable"),
        Err(e) => e,
    };
    assert!(err.contains("unreachable"), "{err}");
}

fn yaw(world: &World) -> f64 {
    let q = world.sim.xquat(world.pelvis);
    (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
}

/// Walks under HOMIE with a velocity command until `until` holds (true) or `max_s` passes or
/// the robot falls (false).
fn walk_until(
    world: &mut World,
    cmd3: [f64; 3],
    max_s: f64,
    mut until: impl FnMut(&World) -> bool,
) -> bool {
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, cmd3[0], cmd3[1], cmd3[2])
        .expect("policy");
    let mut cmd = vec![0.0; world.sim.nu()];
    let end = world.sim.time() + max_s;
    while world.sim.time() < end {
        if until(world) {
            return true;
        }
        world.tick(&mut cmd).expect("tick");
        if world.fallen() {
            return false;
        }
    }
    false
}

#[test]
fn a_grasped_bottle_is_still_held_after_turning_and_walking_five_metres() {
    let task = wbhold_task::parse_task_str(SCENE, std::path::Path::new("grasp.toml")).unwrap();
    let mut world = World::new(&common::assets(), &task).unwrap();
    let mut cmd = vec![0.0; world.sim.nu()];
    for _ in 0..500 {
        world.tick(&mut cmd).unwrap();
    }
    let stages = wbhold::primitive::gripper_grasp(
        &mut world,
        &GraspParams::new("bottle", 0, Strategy::Force),
    )
    .unwrap();
    let mut prim = Primitive::new("grasp", stages);
    assert_eq!(common::drive(&mut world, &mut prim, 10.0), Progress::Done);
    let body = world.objects[0].1;
    assert!(
        walk_until(&mut world, [0.0, 0.0, 0.6], 10.0, |w| yaw(w).abs() > 3.0),
        "turn"
    );
    let p0 = world.sim.xpos(world.pelvis);
    assert!(
        walk_until(&mut world, [0.5, 0.0, 0.0], 20.0, |w| {
            let p = w.sim.xpos(w.pelvis);
            (p[0] - p0[0]).hypot(p[1] - p0[1]) > 5.0
        }),
        "walk 5 m"
    );
    wbhold::primitive::held_check(&world, 0, body).expect("still in the gripper");
    assert!(world.sim.xpos(body)[2] > 0.6, "carried, not dragged");
}
