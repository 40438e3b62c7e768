//! Body holds on nominal scenes (physics; run in release).
mod common;
use wbhold::World;
use wbhold::holds::HoldKind;
use wbhold::manip::ArmFrame;
use wbhold::primitive::{HoldParams, Primitive, Progress, Strategy, wrist_torso_hold};
use wbhold::sequencer::SeqState;

/// The box scene with one hold step.
fn wrist_scene() -> String {
    format!(
        "{}[[steps]]\nkind = \"hold\"\nduration = 1.0\n",
        common::WRIST_BOX_SCENE
    )
}

fn hold_world(src: &str) -> World {
    let task = wbhold_task::parse_task_str(src, std::path::Path::new("w.toml")).unwrap();
    let mut world = World::new(&common::assets(), &task).unwrap();
    let mut cmd = vec![0.0; world.sim.nu()];
    for _ in 0..300 {
        world.tick(&mut cmd).unwrap();
    }
    world
}

#[test]
fn wrist_torso_hold_admittance_settles_at_five_newtons_on_a_static_contact() {
    let mut world = hold_world(&wrist_scene());
    let stages = wrist_torso_hold(&mut world, &HoldParams::new("box", 0, Strategy::Force)).unwrap();
    let mut prim = Primitive::new("wrist_torso_hold", stages);
    assert_eq!(common::drive(&mut world, &mut prim, 15.0), Progress::Done);
    // Keep holding: the wrist's contact force over 2 s, after 1 s to settle.
    let mut cmd = vec![0.0; world.sim.nu()];
    let (mut sum, mut n) = (0.0, 0);
    for i in 0..3000 {
        world.tick(&mut cmd).unwrap();
        if i >= 1000 {
            sum += world.zone_force(0, ArmFrame::Wrist);
            n += 1;
        }
    }
    let mean = sum / n as f64;
    eprintln!("mean wrist force {mean:.2} N");
    assert!((mean - 5.0).abs() <= 1.0, "mean wrist force {mean:.2} N");
    wbhold::primitive::body_hold_check(&world, 0, world.objects[0].1, ArmFrame::Wrist)
        .expect("still held");
    // Pressed against the torso, not pushed off its stand.
    assert!(world.sim.xpos(world.objects[0].1)[2] > 0.9);
}

#[test]
fn a_hold_on_an_object_far_from_the_torso_fails_with_the_reason() {
    let src = wrist_scene().replace("pos = [0.125, 0.05, 0.92]", "pos = [0.40, 0.05, 0.92]");
    let mut world = hold_world(&src);
    let err = match wrist_torso_hold(&mut world, &HoldParams::new("box", 0, Strategy::Force)) {
        Ok(_) => panic!("a box 0.4 m ahead was accepted for a wrist-torso hold"),
        Err(e) => e,
    };
    assert!(
        err.contains("unreachable") && err.contains("torso"),
        "{err}"
    );
}

#[test]
fn a_wrist_torso_hold_carries_the_box_five_metres_from_the_task_file() {
    let s = common::run_task_cli("hold_walk.toml", "hold_walk_task");
    let num = common::numbers;
    let pelvis = num(&s["pelvis_end"]);
    let start = num(&s["pelvis_start"]);
    let bx = num(&s["objects"][0]["pos"]);
    // Walked (turned around, then 5 m) and the box came along, up at the torso.
    assert!(
        (pelvis[0] - start[0]).hypot(pelvis[1] - start[1]) > 4.5,
        "{pelvis:?}"
    );
    assert!(
        (bx[0] - pelvis[0]).hypot(bx[1] - pelvis[1]) < 0.25,
        "box {bx:?} pelvis {pelvis:?}"
    );
    assert!(bx[2] > 0.75, "box {bx:?}");
}

#[test]
fn a_hold_persists_across_steps_and_a_broken_hold_fails_the_step_naming_the_object() {
    let mut task = common::load_task("hold_walk.toml");
    // Up to and including the turn: the hold begins in step 4 and must last through 5 and 6.
    task.steps.truncate(7);
    let (state, seq, world, events) = common::run_steps(&task, 60.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results);
    let held = seq
        .holds
        .get("box")
        .expect("the box is still held after the turn");
    assert_eq!(held.kind, HoldKind::WristTorso);
    assert!(events.iter().any(|e| e.name == "hold_start"));
    let bx = world.sim.xpos(held.body);
    assert!(bx[2] > 0.75, "box {bx:?}");

    // The position strategy: the box stays on the table when the robot stands up.
    if let Some(wbhold_task::Step::WristTorsoHold(h)) = task.steps.get_mut(4) {
        h.strategy = Strategy::Position;
    }
    let (state, seq, _, events) = common::run_steps(&task, 60.0);
    assert_eq!(state, SeqState::Failed);
    let failed = seq.results.iter().find(|r| !r.ok).expect("a failed step");
    assert!(failed.index > 4, "{failed:?}");
    assert!(
        failed.message.contains("dropped") && failed.message.contains("`box`"),
        "{}",
        failed.message
    );
    assert!(events.iter().any(|e| e.name == "hold_broken"));
    assert!(seq.holds.get("box").is_none());
}

#[test]
fn a_side_hold_keeps_the_box_against_the_torso_side_while_walking_two_metres() {
    let s = common::run_task_cli("side_hold.toml", "side_hold_task");
    let num = common::numbers;
    let pelvis = num(&s["pelvis_end"]);
    let start = num(&s["pelvis_start"]);
    let bx = num(&s["objects"][0]["pos"]);
    // Walked in and on (0.22 m + 2 m, less the settling) with the box beside the torso's left
    // side — off its shelf (0.2 m ahead of the start), up at the chest.
    assert!(pelvis[0] - start[0] > 2.0, "{pelvis:?}");
    let rel_y = bx[1] - pelvis[1];
    assert!(
        (0.08..0.25).contains(&rel_y) && (bx[0] - pelvis[0]).abs() < 0.15,
        "box {bx:?} pelvis {pelvis:?}"
    );
    assert!(bx[0] > 1.5 && bx[2] > 0.8, "box {bx:?}");
    assert!(
        s["held"]
            .as_array()
            .is_some_and(|h| h.iter().any(|x| x.to_string().contains("box"))),
        "{}",
        s["held"]
    );
}
