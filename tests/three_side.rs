//! `tasks/three_side.toml` (after paper Fig. 8b, with a side hold standing in for the under-arm
//! hold): three objects held at once, carried 2 m to a table and set down one by one (physics;
//! run in release).
mod common;
use wbhold_behavior::HoldKind;
use wbhold_behavior::SeqState;
use wbhold_robot::ArmFrame;

#[test]
fn three_objects_are_carried_two_metres_and_set_down_on_the_table() {
    let s = common::run_carry_task("three_side.toml", "three_side_task", 5, 1.9);
    let num = common::numbers;
    // Each lies on the table top (x 2.14…2.74, |y| < 0.5, top at 0.72 m): the bottles stand
    // (centre 8 cm up), the box rests on a face (centre 2.5–3.5 cm up), none on the floor.
    for o in s["objects"].as_array().expect("objects") {
        let p = num(&o["pos"]);
        let name = o["name"].as_str().expect("a name");
        let up = if name.starts_with("bottle") {
            0.79..0.81
        } else {
            0.74..0.76
        };
        assert!(
            (2.14..2.74).contains(&p[0]) && p[1].abs() < 0.5 && up.contains(&p[2]),
            "{name} at {p:?}"
        );
    }
}

#[test]
fn the_side_box_and_the_right_bottle_stay_held_while_the_left_bottle_is_placed() {
    let mut task = common::load_task("three_side.toml");
    // Up to the end of the left gripper's place.
    let place = common::step_on(&task, "gripper_place", "bottle_l");
    task.steps.truncate(place + 1);
    let (state, seq, world, events) = common::run_steps(&task, 60.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let p = world.sim().xpos(world.pelvis());
    assert!(p[0] > 1.9, "pelvis {p:?}");
    common::assert_carried(
        &seq,
        &world,
        &[
            ("box_r", HoldKind::WristTorso),
            ("bottle_r", HoldKind::Gripper),
        ],
    );
    assert!(seq.holds().get("bottle_l").is_none());
    assert!(!events.iter().any(|e| e.name == "hold_broken"));
}

#[test]
fn letting_go_of_the_side_box_leaves_the_arm_that_still_grips_in_place() {
    let task = common::load_task("three_side.toml");
    let release = common::step_on(&task, "release", "box_r");
    // The right wrist from the pelvis just before the side box's release and just after it
    // (deterministic: the same run cut at two places).
    let wrist_from_pelvis = |steps: usize| {
        let mut t = task.clone();
        t.steps.truncate(steps);
        let (state, seq, world, _) = common::run_steps(&t, 60.0);
        assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
        let w = world
            .sim()
            .site_xpos(world.zone_site(wbhold_sim::Side::Right, ArmFrame::Wrist));
        let p = world.sim().xpos(world.pelvis());
        ([w[0] - p[0], w[1] - p[1], w[2] - p[2]], seq, world)
    };
    let (before, _, _) = wrist_from_pelvis(release);
    let (after, seq, world) = wrist_from_pelvis(release + 1);
    // The wrist backed off the torso (4 cm) and stayed: home would swing the gripped bottle
    // round, across the box just set down.
    let moved = wbhold_kin::frames::distance(after, before);
    assert!(
        moved < 0.08,
        "the wrist moved {moved:.3} m: {before:?} → {after:?}"
    );
    assert!(seq.holds().get("box_r").is_none());
    let h = seq
        .holds()
        .get("bottle_r")
        .expect("the bottle still gripped");
    assert_eq!(h.kind, HoldKind::Gripper);
    // The box dropped onto the table top (0.72 m) and lies there.
    let b = world
        .sim()
        .xpos(world.object("box_r").map(|o| o.body).expect("box_r"));
    assert!((0.74..0.76).contains(&b[2]) && b[0] > 2.14, "box at {b:?}");
}
