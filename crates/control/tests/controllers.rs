//! The control loops on the composed robot (physics; run in release): who writes which
//! actuator, standing balance, the hands' position mode, the upper body holding a pose.
use wbhold_control::{GripMode, StandConfig, WholeBody, place_robot};
use wbhold_sim::{Assets, SceneDesc, Side, Sim};

fn assets() -> Assets {
    Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}

/// The default robot on an open floor, placed in the standing pose, with its controllers.
fn standing() -> (Sim, WholeBody) {
    let mut sim = wbhold_sim::build(&assets(), &SceneDesc::default()).expect("scene");
    let mut control = WholeBody::new(&sim, StandConfig::default()).expect("controllers");
    let pose = control.legs.pose_by_name();
    place_robot(&mut sim, &pose, [0.0, 0.0], 0.0).expect("placed");
    control.upper.target_measured(&sim);
    (sim, control)
}

/// One tick of the whole-body controllers and physics.
fn tick(sim: &mut Sim, control: &mut WholeBody, cmd: &mut [f64]) {
    sim.step1();
    control.compute(sim, cmd);
    sim.ctrl_mut().copy_from_slice(cmd);
    sim.step2().expect("stable");
}

/// The actuators a controller writes: those it changed from NaN.
fn written(f: impl FnOnce(&mut [f64]), nu: usize) -> Vec<usize> {
    let mut cmd = vec![f64::NAN; nu];
    f(&mut cmd);
    (0..nu).filter(|&a| !cmd[a].is_nan()).collect()
}

#[test]
fn each_controller_writes_only_its_own_actuators_and_together_they_write_all() {
    let (mut sim, mut control) = standing();
    sim.step1();
    let nu = sim.nu();
    let legs = written(|c| control.legs.compute(&sim, c), nu);
    let upper = written(|c| control.upper.compute(&sim, c), nu);
    let hands = written(|c| control.grippers.compute(&sim, c), nu);
    let owned = |g: &wbhold_control::JointGroup| {
        let mut a: Vec<usize> = g.joints.iter().map(|j| j.actuator).collect();
        a.sort_unstable();
        a
    };
    let mut legs_sorted = legs.clone();
    legs_sorted.sort_unstable();
    assert_eq!(
        upper,
        owned(&control.upper.group),
        "the upper body's actuators"
    );
    assert_eq!(legs.len(), 12, "{legs:?}");
    let mut hand_actuators: Vec<usize> = Side::BOTH
        .iter()
        .flat_map(|s| control.grippers.actuators(*s).to_vec())
        .collect();
    hand_actuators.sort_unstable();
    assert_eq!(hands, hand_actuators, "the hands' actuators");
    // Disjoint, and every actuator has an owner.
    let mut all: Vec<usize> = legs_sorted
        .iter()
        .chain(&upper)
        .chain(&hands)
        .copied()
        .collect();
    all.sort_unstable();
    let n = all.len();
    all.dedup();
    assert_eq!(all.len(), n, "two controllers write the same actuator");
    assert_eq!(
        all,
        (0..nu).collect::<Vec<_>>(),
        "an actuator nobody writes"
    );
}

#[test]
fn the_standing_controller_keeps_the_robot_up_and_in_place() {
    let (mut sim, mut control) = standing();
    let pelvis = sim.body_id("pelvis").unwrap();
    let mut cmd = vec![0.0; sim.nu()];
    for _ in 0..1000 {
        tick(&mut sim, &mut control, &mut cmd);
    }
    let p1 = sim.xpos(pelvis);
    for _ in 0..4000 {
        tick(&mut sim, &mut control, &mut cmd);
    }
    let p = sim.xpos(pelvis);
    let drift = (p[0] - p1[0]).hypot(p[1] - p1[1]);
    assert!(p[2] > 0.7, "the pelvis sank to {:.3} m", p[2]);
    assert!(drift < 0.02, "drifted {:.1} mm in 4 s", drift * 1e3);
}

#[test]
fn a_hand_in_position_mode_closes_at_its_rate_limit() {
    let (mut sim, mut control) = standing();
    let mut cmd = vec![0.0; sim.nu()];
    control.grippers.set_rate(2.0);
    control
        .grippers
        .set_mode(Side::Left, GripMode::Position(1.0));
    // 0.25 s at 2 /s: half closed; the other hand stays open.
    for _ in 0..250 {
        tick(&mut sim, &mut control, &mut cmd);
    }
    let half = control.grippers.closure(Side::Left);
    assert!((half - 0.5).abs() < 0.003, "closure {half}");
    assert_eq!(control.grippers.closure(Side::Right), 0.0);
    for _ in 0..500 {
        tick(&mut sim, &mut control, &mut cmd);
    }
    assert_eq!(control.grippers.closure(Side::Left), 1.0);
    // The 2F-85's actuator is commanded fully closed (255).
    let a = control.grippers.actuators(Side::Left)[0];
    assert!((cmd[a] - 255.0).abs() < 1e-9, "command {}", cmd[a]);
}

#[test]
fn the_upper_body_holds_its_start_pose_while_standing() {
    let (mut sim, mut control) = standing();
    let mut cmd = vec![0.0; sim.nu()];
    let want = control.upper.target().to_vec();
    for _ in 0..2000 {
        tick(&mut sim, &mut control, &mut cmd);
    }
    let worst = control
        .upper
        .group
        .joints
        .iter()
        .zip(&want)
        .map(|(j, q)| (sim.qpos()[j.qpos] - q).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.01, "an upper-body joint is {worst:.4} rad off");
}
