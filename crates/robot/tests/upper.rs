//! The upper-body controller: feedforward alone, and each variant reaching a target.
mod common;
use wbhold_control::Variant;
use wbhold_control::traj::MinJerk;
use wbhold_kin::frames::distance as dist;
use wbhold_robot::Robot;
use wbhold_sim::scene::{SceneOptions, quat_rotate};

/// A raised, bent left-arm pose (and a slightly turned waist), within the joint limits.
const POSE: [(&str, f64); 6] = [
    ("waist_yaw_joint", 0.15),
    ("left_shoulder_pitch_joint", -0.6),
    ("left_shoulder_roll_joint", 0.3),
    ("left_shoulder_yaw_joint", 0.2),
    ("left_elbow_joint", 0.5),
    ("left_wrist_pitch_joint", 0.3),
];

fn world(weld: bool) -> Robot {
    let task = common::load_task("stand.toml");
    let opts = SceneOptions {
        weld_pelvis: weld.then_some([0.0; 3]),
        ..SceneOptions::default()
    };
    Robot::with_options(&common::assets(), &task, opts).expect("world")
}

fn target(w: &Robot) -> Vec<f64> {
    let mut q = w.upper().target().to_vec();
    for (name, v) in POSE {
        q[w.upper().group.index_of(name).unwrap()] = v;
    }
    q
}

/// The left pinch point in the pelvis frame.
fn pinch_in_pelvis(w: &Robot) -> [f64; 3] {
    let p = w.sim().site_xpos(w.sim().site_id("left_pinch").unwrap());
    let b = w.sim().xpos(w.pelvis());
    let q = w.sim().xquat(w.pelvis());
    let inv = [q[0], -q[1], -q[2], -q[3]];
    quat_rotate(inv, [p[0] - b[0], p[1] - b[1], p[2] - b[2]])
}

fn zero_arm_gains(w: &mut Robot) {
    let upper = w.upper_mut();
    for (i, j) in upper.group.joints.clone().iter().enumerate() {
        if !j.name.starts_with("waist") {
            upper.gains[i] = wbhold_control::CascadeGains {
                pos_kp: 0.0,
                pos_ki: 0.0,
                vel_kp: 0.0,
                vel_ki: 0.0,
            };
        }
    }
}

#[test]
fn feedforward_alone_holds_a_static_arm_pose_with_the_pelvis_welded() {
    let mut w = world(true);
    let q = target(&w);
    // Start exactly at the pose, at rest.
    for (i, j) in w.upper().group.joints.clone().iter().enumerate() {
        w.sim_mut().qpos_mut()[j.qpos] = q[i];
    }
    w.sim_mut().qvel_mut().iter_mut().for_each(|v| *v = 0.0);
    w.sim_mut().forward();
    w.upper_mut().hold(&q);
    // Feedforward only on the arms. The waist keeps its PID: the torso on the waist is an
    // inverted pendulum, which no open-loop torque holds.
    zero_arm_gains(&mut w);
    // Let the weld take the pelvis (it starts a few mm from the weld's reference).
    for _ in 0..200 {
        w.tick().unwrap();
    }
    let start = pinch_in_pelvis(&w);
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        w.tick().unwrap();
        worst = worst.max(dist(pinch_in_pelvis(&w), start));
    }
    assert!(
        worst < 0.001,
        "feedforward alone: the pinch point moved {:.3} mm",
        worst * 1e3
    );
    // Without the feedforward (and without feedback) the arm falls: the test can fail.
    let mut w2 = world(true);
    for (i, j) in w2.upper().group.joints.clone().iter().enumerate() {
        w2.sim_mut().qpos_mut()[j.qpos] = q[i];
    }
    w2.sim_mut().forward();
    w2.upper_mut().hold(&q);
    zero_arm_gains(&mut w2);
    w2.upper_mut().feedforward = false;
    for _ in 0..200 {
        w2.tick().unwrap();
    }
    let s2 = pinch_in_pelvis(&w2);
    for _ in 0..2000 {
        w2.tick().unwrap();
    }
    assert!(
        dist(pinch_in_pelvis(&w2), s2) > 0.01,
        "without feedforward the arm should sag"
    );
}

/// Moves the left arm to POSE with a 1 s minimum-jerk reference, standing, and returns the
/// final pinch error (m) against the pose's forward kinematics.
fn reach(variant: Variant) -> f64 {
    let mut w = world(false);
    w.upper_mut().variant = variant;
    let from = w.upper().target().to_vec();
    let to = target(&w);
    let mj = MinJerk::new(&from, &to, 1.0);
    let n = from.len();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..3000 {
        mj.eval(k as f64 * 0.001, &mut q, &mut qd, &mut qdd);
        for i in 0..n {
            w.upper_mut().set_reference(i, q[i], qd[i], qdd[i]);
        }
        w.tick().unwrap();
        assert!(!w.fallen());
    }
    // Forward kinematics of the target configuration at the current base and legs.
    let mut kin = w.sim().kinematics();
    for (i, j) in w.upper().group.joints.iter().enumerate() {
        kin.qpos_mut()[j.qpos] = to[i];
    }
    kin.update();
    let site = w.sim().site_id("left_pinch").unwrap();
    dist(kin.site_pos(site), w.sim().site_xpos(site))
}

#[test]
fn every_variant_reaches_a_nominal_target() {
    let full = reach(Variant::Full);
    let no_vel = reach(Variant::NoVelPid);
    let pd = reach(Variant::Pd);
    eprintln!(
        "final pinch error: full {:.2} mm, no_vel_pid {:.2} mm, pd {:.2} mm",
        full * 1e3,
        no_vel * 1e3,
        pd * 1e3
    );
    assert!(full < 0.002, "full: {:.2} mm", full * 1e3);
    assert!(no_vel < 0.002, "no_vel_pid: {:.2} mm", no_vel * 1e3);
    assert!(
        pd < 0.08,
        "pd reaches the neighbourhood: {:.2} mm",
        pd * 1e3
    );
    assert!(
        pd > full,
        "without feedforward gravity pulls the arm off the target"
    );
}

#[test]
fn task_file_selects_the_upper_body_variant() {
    let src = std::fs::read_to_string(common::task_path("stand.toml"))
        .unwrap()
        .replace("[robot]\n", "[robot]\nupper_controller = \"no_vel_pid\"\n");
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("stand.toml")).unwrap();
    let w = Robot::new(&common::assets(), &task).unwrap();
    assert_eq!(w.upper().variant, Variant::NoVelPid);
    let w = Robot::new(&common::assets(), &common::load_task("stand.toml")).unwrap();
    assert_eq!(w.upper().variant, Variant::Full);
}
