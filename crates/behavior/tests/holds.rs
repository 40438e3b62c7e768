//! The wrist–torso hold and the hold monitor, on a small scene and on `tasks/hold_walk.toml`
//! (physics; run in release).
mod common;
use wbhold_behavior::holds::check_body_hold;
use wbhold_behavior::steps::wrist_torso::{HoldParams, wrist_torso_hold};
use wbhold_behavior::{FailureKind, HoldKind, SeqState, StageMachine, Status};
use wbhold_robot::{ArmFrame, Robot};
use wbhold_sim::Side;
use wbhold_task::Strategy;

/// The box scene with one hold step.
fn wrist_scene() -> String {
    format!(
        "{}[[steps]]\nkind = \"hold\"\nduration = 1.0\n",
        common::WRIST_BOX_SCENE
    )
}

fn hold_world(src: &str) -> Robot {
    common::settled(&common::parse(src), 300)
}

#[test]
fn wrist_torso_hold_admittance_settles_at_five_newtons_on_a_static_contact() {
    let mut world = hold_world(&wrist_scene());
    let stages = wrist_torso_hold(
        &mut world,
        &HoldParams::new("box", Side::Left, Strategy::Force),
    )
    .unwrap();
    let mut hold = StageMachine::new(stages);
    assert_eq!(common::drive(&mut world, &mut hold, 15.0), Status::Done);
    // Keep holding: the wrist's contact force over 2 s, after 6 s to settle (the press creeps
    // to its equilibrium at B / (K + the arm's contact stiffness), seconds here).
    let (mut sum, mut n) = (0.0, 0);
    for i in 0..8000 {
        world.tick().unwrap();
        if i >= 6000 {
            sum += world.zone_force(Side::Left, ArmFrame::Wrist);
            n += 1;
        }
    }
    let mean = sum / n as f64;
    let arm = world.arm(Side::Left);
    let settle = arm.press_equilibrium().expect("pressing");
    eprintln!("mean wrist force {mean:.2} N; the admittance's equilibrium F + K·x {settle:.2} N");
    assert!((mean - 5.0).abs() <= 1.0, "mean wrist force {mean:.2} N");
    assert!(
        (mean - settle).abs() <= 0.3,
        "mean {mean:.2} N, equilibrium {settle:.2} N"
    );
    let body = world.objects()[0].body;
    check_body_hold(&world, Side::Left, body, ArmFrame::Wrist).expect("still held");
    // Pressed against the torso, not pushed off its stand.
    assert!(world.sim().xpos(body)[2] > 0.9);
}

#[test]
fn a_hold_on_an_object_far_from_the_torso_fails_with_the_reason() {
    let src = wrist_scene().replace("pos = [0.125, 0.05, 0.92]", "pos = [0.40, 0.05, 0.92]");
    let mut world = hold_world(&src);
    let err = match wrist_torso_hold(
        &mut world,
        &HoldParams::new("box", Side::Left, Strategy::Force),
    ) {
        Ok(_) => panic!("a box 0.4 m ahead was accepted for a wrist-torso hold"),
        Err(e) => e,
    };
    assert_eq!(err.kind, FailureKind::Unreachable);
    assert!(err.to_string().contains("torso"), "{err}");
}

#[test]
fn a_hold_persists_across_steps_and_a_broken_hold_fails_the_step_naming_the_object() {
    let mut task = common::load_task("hold_walk.toml");
    // Up to and including the turn: the hold begins in step 4 and must last through 5 and 6.
    task.steps.truncate(7);
    let (state, seq, world, events) = common::run_steps(&task, 60.0);
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let held = seq
        .holds()
        .get("box")
        .expect("the box is still held after the turn");
    assert_eq!(held.kind, HoldKind::WristTorso);
    assert!(events.iter().any(|e| e.name == "hold_start"));
    let bx = world.sim().xpos(held.body);
    assert!(bx[2] > 0.75, "box {bx:?}");

    // The position strategy: the box stays on the table when the robot stands up.
    if let Some(wbhold_task::Step::WristTorsoHold(h)) = task.steps.get_mut(4) {
        h.strategy = Strategy::Position;
    }
    let (state, seq, _, events) = common::run_steps(&task, 60.0);
    assert_eq!(state, SeqState::Failed);
    let failed = seq.results().iter().find(|r| !r.ok).expect("a failed step");
    assert!(failed.index > 4, "{failed:?}");
    assert!(
        failed.message.contains("dropped") && failed.message.contains("`box`"),
        "{}",
        failed.message
    );
    assert!(events.iter().any(|e| e.name == "hold_broken"));
    assert!(seq.holds().get("box").is_none());
}
