//! The under-arm hold while walking (`tasks/under_arm_walk.toml`'s scene, HOMIE walking):
//! under force control the box is still under the arm after 10 m; under position control the
//! hold monitor reports it when the box works loose (physics; run in release).
mod common;
use wbhold_behavior::holds::distance_from_axis;
use wbhold_behavior::{HoldKind, SeqState};
use wbhold_robot::ArmFrame;
use wbhold_sim::Side;
use wbhold_task::{Step, Strategy, TaskFile, WalkUntil};

/// `tasks/under_arm_walk.toml` (hold, HOMIE takes over, turn round, walk forward at 0.5 m/s)
/// with the hold's strategy set and the forward walk `metres` long.
fn walk_task(strategy: Strategy, metres: f64) -> TaskFile {
    let mut task = common::load_task("under_arm_walk.toml");
    for step in &mut task.steps {
        match step {
            Step::UnderArmHold(h) => h.strategy = strategy,
            Step::Walk(w) if matches!(w.until, WalkUntil::Distance(_)) => {
                w.until = WalkUntil::Distance(metres)
            }
            _ => {}
        }
    }
    task
}

#[test]
fn under_force_control_the_box_is_still_under_the_arm_after_walking_ten_metres() {
    let (state, seq, robot, events) = common::run_steps(&walk_task(Strategy::Force, 10.0), 90.0);
    let broken: Vec<_> = events.iter().filter(|e| e.name == "hold_broken").collect();
    assert!(broken.is_empty(), "{broken:?}");
    assert_eq!(state, SeqState::Finished, "{:?}", seq.results());
    let h = seq.holds().get("box").expect("the box is held");
    assert_eq!((h.kind, h.side), (HoldKind::UnderArm, Side::Right));
    let p = robot.sim().xpos(robot.pelvis());
    assert!(p[0].hypot(p[1]) > 9.5, "the pelvis ended at {p:?}");
    // The box's long axis still runs under the upper arm, beside the torso, at chest height.
    let body = robot.object("box").expect("the box").body;
    let d = distance_from_axis(&robot, Side::Right, ArmFrame::UpperArm, body);
    assert!(
        d < 0.06,
        "the box's axis is {:.0} mm from the upper arm",
        d * 1e3
    );
    let c = robot.sim().xpos(body);
    let rel = robot.world_to_pelvis(c);
    assert!(
        rel[1] < -0.08 && rel[0].abs() < 0.2 && c[2] > 0.85,
        "the box is at {rel:?} from the pelvis, {:.2} m high",
        c[2]
    );
    // The upper arm still presses it.
    assert!(robot.arm(Side::Right).pressing());
    let f = robot.arm(Side::Right).press_force_filtered();
    assert!(f > 20.0, "the upper arm presses with {f:.1} N");
}

#[test]
fn under_position_control_the_hold_monitor_reports_the_box_working_loose() {
    let (state, seq, robot, events) =
        common::run_steps(&walk_task(Strategy::Position, 50.0), 140.0);
    // The hold formed under position control ...
    let hold = seq
        .results()
        .iter()
        .find(|r| r.kind == "under_arm_hold")
        .expect("the hold ran");
    assert!(hold.ok, "{}", hold.message);
    // ... and the monitor reports it breaking on the walk, once, naming the hold; the walk
    // fails as dropped.
    assert_eq!(state, SeqState::Failed, "{:?}", seq.results());
    let broken: Vec<_> = events.iter().filter(|e| e.name == "hold_broken").collect();
    assert_eq!(broken.len(), 1, "{broken:?}");
    assert!(
        broken[0]
            .message
            .contains("`box` in the right under-arm hold"),
        "{}",
        broken[0].message
    );
    let last = seq.results().last().expect("a result");
    assert_eq!(last.kind, "walk", "{:?}", seq.results());
    assert!(last.message.contains("dropped"), "{}", last.message);
    // It broke after some walking, and the box is no longer under the arm.
    let p = robot.sim().xpos(robot.pelvis());
    assert!(p[0].hypot(p[1]) > 2.0, "the pelvis ended at {p:?}");
    assert!(seq.holds().get("box").is_none());
}
