//! `tasks/four.toml` (paper Fig. 8a): four objects held at once, carried 2 m and dropped into a
//! bin (physics; run in release).
mod common;
use wbhold::holds::HoldKind;
use wbhold::sequencer::SeqState;

const OBJECTS: [&str; 4] = ["box_l", "box_r", "bottle_l", "bottle_r"];

#[test]
fn four_objects_are_carried_two_metres_and_dropped_into_the_bin() {
    let s = common::run_task_cli("four.toml", "four_task");
    assert_eq!(s["success"], serde_json::Value::Bool(true), "{s}");
    let num = common::numbers;
    let pelvis = num(&s["pelvis_end"]);
    let start = num(&s["pelvis_start"]);
    assert!(
        pelvis[0] - start[0] > 1.9,
        "walked {pelvis:?} from {start:?}"
    );
    // Every criterion held, and every object lies in the bin (outer x 2.11…2.71, |y| < 0.45,
    // its floor's top at 0.07 m, rim at 0.17 m): not on the floor outside or under the bin's
    // overhang, not caught on a wall.
    let criteria = s["criteria"].as_array().expect("criteria");
    assert_eq!(criteria.len(), 4);
    assert!(criteria.iter().all(|c| c["ok"] == true), "{criteria:?}");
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
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results);
    let p = world.sim.xpos(world.pelvis);
    assert!(p[0] > 1.9, "pelvis {p:?}");
    for (name, kind) in OBJECTS.iter().zip([
        HoldKind::WristTorso,
        HoldKind::WristTorso,
        HoldKind::Gripper,
        HoldKind::Gripper,
    ]) {
        let h = seq
            .holds
            .get(name)
            .unwrap_or_else(|| panic!("`{name}` held"));
        assert_eq!(h.kind, kind, "{name}");
        // Carried: beside the robot, up at the torso, and no helper holds it any more.
        let o = world.sim.xpos(h.body);
        assert!(
            (o[0] - p[0]).hypot(o[1] - p[1]) < 0.4 && o[2] > 0.8,
            "{name} at {o:?}, pelvis {p:?}"
        );
        assert!(!world.is_presented(name), "{name} still handed");
    }
    assert_eq!(
        events.iter().filter(|e| e.name == "hold_start").count(),
        4,
        "{events:?}"
    );
    assert!(!events.iter().any(|e| e.name == "hold_broken"));
}
