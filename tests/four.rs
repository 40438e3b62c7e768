//! `tasks/four.toml` (paper Fig. 8a): four objects held at once, carried 2 m and dropped into a
//! bin (physics; run in release).
mod common;
use wbhold_behavior::HoldKind;
use wbhold_behavior::SeqState;

const OBJECTS: [&str; 4] = ["box_l", "box_r", "bottle_l", "bottle_r"];

#[test]
fn four_objects_are_carried_two_metres_and_dropped_into_the_bin() {
    let s = common::run_carry_task("four.toml", "four_task", 4, 1.9);
    let num = common::numbers;
    // Every object lies in the bin (outer x 2.11…2.71, |y| < 0.45, its floor's top at 0.07 m,
    // rim at 0.17 m): not on the floor outside or under the bin's overhang, not caught on a
    // wall.
    for o in s["objects"].as_array().expect("objects") {
        let p = num(&o["pos"]);
        assert!(
            (2.13..2.69).contains(&p[0]) && p[1].abs() < 0.43 && (0.07..0.17).contains(&p[2]),
            "{} at {p:?}",
            o["name"]
        );
    }
}

#[test]
fn all_four_holds_persist_through_the_walk() {
    let mut task = common::load_task("four.toml");
    // Up to the stop after the walk.
    let walk = task
        .steps
        .iter()
        .position(|s| matches!(s, wbhold_task::Step::Walk(_)))
        .expect("a walk");
    task.steps.truncate(walk + 2);
    let (state, seq, world, events) = common::run_steps(&task, 60.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let p = world.sim().xpos(world.pelvis());
    assert!(p[0] > 1.9, "pelvis {p:?}");
    // Carried: beside the robot, up at the torso, and no helper holds any of them any more.
    let held: Vec<_> = OBJECTS
        .into_iter()
        .zip([
            HoldKind::WristTorso,
            HoldKind::WristTorso,
            HoldKind::Gripper,
            HoldKind::Gripper,
        ])
        .collect();
    common::assert_carried(&seq, &world, &held);
    for name in OBJECTS {
        assert!(!world.is_presented(name), "{name} still handed");
    }
    assert_eq!(
        events.iter().filter(|e| e.name == "hold_start").count(),
        4,
        "{events:?}"
    );
    assert!(!events.iter().any(|e| e.name == "hold_broken"));
}
