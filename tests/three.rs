//! `tasks/three.toml` (paper Fig. 8b): the robot takes a bottle in each gripper and a long box
//! under the right arm from a shelf, carries them to a table and sets them down one by one —
//! the box taken back out from under the arm by the left gripper (physics; run in release).
mod common;
use wbhold_behavior::{HoldKind, SeqState};
use wbhold_sim::Side;

#[test]
fn three_objects_taken_held_and_carried_are_set_down_on_the_table() {
    let s = common::run_task_cli("three.toml", "three_task");
    assert_eq!(s["success"], serde_json::Value::Bool(true), "{s}");
    let c = s["criteria"].as_array().expect("criteria");
    assert_eq!(c.len(), 5);
    assert!(c.iter().all(|c| c["ok"] == true), "{c:?}");
    let num = common::numbers;
    // It turned round and walked 2 m back to the table.
    let (start, end) = (num(&s["pelvis_start"]), num(&s["pelvis_end"]));
    assert!(end[0] - start[0] < -1.8, "walked {end:?} from {start:?}");
    // The robot turned round and walked to the table (x −2.74…−2.14, top 0.76 m): each object
    // lies on it, the bottles standing (centre 8 cm up), the box on a face (1.5–2.5 cm up).
    for o in s["objects"].as_array().expect("objects") {
        let p = num(&o["pos"]);
        let name = o["name"].as_str().expect("a name");
        let up = if name.starts_with("bottle") {
            0.83..0.85
        } else {
            0.775..0.795
        };
        assert!(
            (-2.74..-2.14).contains(&p[0]) && p[1].abs() < 0.5 && up.contains(&p[2]),
            "{name} at {p:?}"
        );
    }
}

#[test]
fn the_box_stays_under_the_arm_until_the_left_gripper_takes_it_out() {
    let mut task = common::load_task("three.toml");
    // Up to the end of the retrieval.
    let retrieve = common::step_on(&task, "under_arm_retrieve", "box");
    task.steps.truncate(retrieve + 1);
    let (state, seq, world, events) = common::run_steps(&task, 90.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    // No hold broke on the way: the box left the under-arm hold for the left gripper.
    let broken: Vec<_> = events.iter().filter(|e| e.name == "hold_broken").collect();
    assert!(broken.is_empty(), "{broken:?}");
    assert!(
        events
            .iter()
            .any(|e| e.name == "hold_end" && e.message.contains("`box` in the right under-arm")),
        "{events:?}"
    );
    let h = seq.holds().get("box").expect("the box is held");
    assert_eq!((h.kind, h.side), (HoldKind::Gripper, Side::Left));
    let b = seq
        .holds()
        .get("bottle_r")
        .expect("the right bottle is held");
    assert_eq!(b.kind, HoldKind::Gripper);
    // The left bottle already stands on the table.
    assert!(seq.holds().get("bottle_l").is_none());
    let body = world.object("bottle_l").expect("bottle_l").body;
    let tilt = wbhold_kin::frames::tilt_deg(world.sim().xquat(body));
    assert!(tilt < 10.0, "the left bottle leans {tilt:.1}°");
}
