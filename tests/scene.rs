//! The composed scene: names, actuator model, touch sensors, MJCF export.
mod common;
use wbhold_control::{G1_LEG_JOINTS, G1_UPPER_JOINTS};
use wbhold_robot::Robot;

#[test]
fn composed_scene_has_every_named_element() {
    let task = common::load_task("stand.toml");
    let sim = wbhold_sim::build(&common::assets(), &task.scene()).expect("scene builds");
    let joints = sim.scalar_joint_names();
    for j in G1_LEG_JOINTS.iter().chain(G1_UPPER_JOINTS.iter()) {
        assert!(joints.iter().any(|n| n == j), "joint {j} missing");
        // Every G1 joint is driven by a torque motor limited to the joint's torque limit.
        let a = sim.actuator_for_joint(j).expect("actuator");
        let jr = sim.joint(j).expect("joint");
        assert_eq!(
            sim.ctrl_range(a),
            Some(jr.force_range),
            "{j}: ctrl range is the torque limit"
        );
    }
    for side in ["left", "right"] {
        sim.site_id(&format!("{side}_pinch")).expect("pinch site");
        sim.actuator_id(&format!("{side}_gripper_fingers_actuator"))
            .expect("gripper actuator");
        sim.body_id(&format!("{side}_gripper_base"))
            .expect("gripper attached");
    }
    assert_eq!(sim.nu(), 31, "29 G1 motors + 2 gripper actuators");
    let sensors = sim.sensor_names();
    let zones = wbhold_sim::scene::touch_zones(sim.robot());
    // Per arm: upper arm, forearm, three wrist links, the gripper's mount, base and two pads.
    assert_eq!(zones.len(), 20, "torso 2 + 9 per arm");
    for s in zones {
        assert!(
            sensors.contains(&s.sensor),
            "touch sensor {} missing",
            s.sensor
        );
        sim.site_id(&format!("{}_site", s.sensor))
            .expect("touch site");
    }
    // The rubber hands are gone, the crate and table are in.
    assert!(sim.geometry().iter().all(|g| !g.name.contains("rubber")));
    sim.body_id("crate").expect("task object");
    sim.geom_id("table_top").expect("table prop");
    assert!((sim.timestep() - 0.001).abs() < 1e-12);
}

#[test]
fn pinch_sites_sit_between_the_gripper_pads() {
    let task = common::load_task("stand.toml");
    let sim = wbhold_sim::build(&common::assets(), &task.scene()).expect("scene builds");
    for side in ["left", "right"] {
        let p = sim.site_xpos(sim.site_id(&format!("{side}_pinch")).unwrap());
        let wrist = sim.xpos(sim.body_id(&format!("{side}_wrist_yaw_link")).unwrap());
        let d = ((p[0] - wrist[0]).powi(2) + (p[1] - wrist[1]).powi(2) + (p[2] - wrist[2]).powi(2))
            .sqrt();
        assert!(
            (d - 0.197).abs() < 0.002,
            "{side}: pinch {d:.4} m from the wrist"
        );
        // The two pads straddle the pinch point.
        let a = sim.xpos(sim.body_id(&format!("{side}_gripper_left_pad")).unwrap());
        let b = sim.xpos(sim.body_id(&format!("{side}_gripper_right_pad")).unwrap());
        let mid = [
            (a[0] + b[0]) / 2.0,
            (a[1] + b[1]) / 2.0,
            (a[2] + b[2]) / 2.0,
        ];
        assert!(
            (mid[1] - p[1]).abs() < 0.005 && (mid[2] - p[2]).abs() < 0.005,
            "{side}: {mid:?} vs {p:?}"
        );
    }
}

const TOUCH_TASK: &str = r#"
[task]
name = "touch"

[[objects]]
name = "block"
shape = "box"
size = [0.04, 0.04, 0.04]
mass = 0.3
pos = [3.0, 3.0, 0.04]

[[steps]]
kind = "hold"
duration = 5.0
"#;

/// Runs the standing robot for `secs` with a small box pushed against the left torso side by
/// a constant lateral force (or left lying far away); returns the mean touch readings (left
/// torso, right torso) over the last half.
fn torso_touch(with_box: bool, secs: f64) -> (f64, f64) {
    let task = wbhold_task::parse_task_str(TOUCH_TASK, std::path::Path::new("touch.toml")).unwrap();
    let mut world = Robot::new(&common::assets(), &task).expect("world");
    let block = world.sim().body_id("block").unwrap();
    let free = world.sim().free_joint_qpos("block_free").unwrap();
    let left = world.sim().sensor("touch_torso_left").unwrap().adr;
    let right = world.sim().sensor("touch_torso_right").unwrap().adr;
    // Open the left arm sideways so the box fits between arm and torso.
    let roll = world
        .upper()
        .group
        .index_of("left_shoulder_roll_joint")
        .unwrap();
    world.upper_mut().set_reference(roll, 1.0, 0.0, 0.0);
    for _ in 0..1000 {
        world.tick().unwrap();
    }
    let torso = world.sim().body_id("torso_link").unwrap();
    let tq = world.sim().xquat(torso);
    let tp = world.sim().xpos(torso);
    if with_box {
        // Start 2 cm outside the torso's side (half width ≈ 0.11 m) at chest height; a 10 N
        // push toward the torso (weight carried) brings it into contact.
        let at = wbhold_sim::scene::quat_rotate(tq, [0.0, 0.11 + 0.04 + 0.02, 0.08]);
        let q = world.sim_mut().qpos_mut();
        for k in 0..3 {
            q[free + k] = tp[k] + at[k];
        }
        q[free + 3..free + 7].copy_from_slice(&tq);
        let push = wbhold_sim::scene::quat_rotate(tq, [0.0, -10.0, 0.0]);
        world.sim_mut().set_external_wrench(
            block,
            [push[0], push[1], push[2] + 0.3 * 9.81],
            [0.0; 3],
        );
    }
    let n = (secs / 0.001) as usize;
    let (mut sl, mut sr, mut k) = (0.0, 0.0, 0);
    for i in 0..n {
        world.tick().unwrap();
        if i >= n / 2 {
            let s = world.sim().sensordata();
            sl += s[left];
            sr += s[right];
            k += 1;
        }
    }
    if with_box {
        for c in world.sim().contacts() {
            let names: Vec<String> = c.geoms.iter().map(|&g| world.sim().geom_name(g)).collect();
            if names.iter().any(|n| n.contains("block")) {
                eprintln!(
                    "contact {names:?} at {:?} force {:.2}",
                    c.pos, c.normal_force
                );
            }
        }
    }
    assert!(!world.fallen());
    (sl / k as f64, sr / k as f64)
}

#[test]
fn torso_touch_sensor_reads_a_pressed_box() {
    let (l, r) = torso_touch(true, 1.5);
    assert!(
        (l - 10.0).abs() < 2.0,
        "left torso touch reads {l:.2} N with a 10 N push"
    );
    assert!(r < 1e-6, "right torso touch reads {r} N with nothing there");
    let (l0, r0) = torso_touch(false, 1.0);
    assert!(l0 < 1e-6 && r0 < 1e-6, "no box: {l0} / {r0} N");
}

/// The model quantities the export must carry over, as MuJoCo's Python bindings read them
/// from the exported file (one JSON object).
const MODEL_SCRIPT: &str = r#"
import json, sys, mujoco
m = mujoco.MjModel.from_xml_path(sys.argv[1])
names = lambda kind, n: [mujoco.mj_id2name(m, kind, i) or "" for i in range(n)]
flat = lambda a: [float(x) for x in a.flatten()]
print(json.dumps({
    "version": mujoco.mj_versionString(),
    "counts": [m.nq, m.nv, m.nu, m.nbody, m.njnt, m.ngeom, m.nsensor, m.nsite],
    "timestep": m.opt.timestep,
    "body_names": names(mujoco.mjtObj.mjOBJ_BODY, m.nbody),
    "body_mass": flat(m.body_mass),
    "body_inertia": flat(m.body_inertia),
    "jnt_limited": [bool(x) for x in m.jnt_limited],
    "jnt_range": flat(m.jnt_range),
    "jnt_actfrcrange": flat(m.jnt_actfrcrange),
    "dof_damping": flat(m.dof_damping),
    "dof_armature": flat(m.dof_armature),
    "geom_friction": flat(m.geom_friction),
    "actuator_names": names(mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
    "actuator_gainprm": flat(m.actuator_gainprm),
    "actuator_biasprm": flat(m.actuator_biasprm),
    "actuator_ctrllimited": [bool(x) for x in m.actuator_ctrllimited],
    "actuator_ctrlrange": flat(m.actuator_ctrlrange),
    "actuator_forcerange": flat(m.actuator_forcerange),
}))
"#;

/// `got` equals `want` element by element, to the export's precision: MuJoCo's XML writer
/// prints 6 significant digits (a joint limit of -0.29670597283 rad is written -0.296706), so
/// a value may move by at most half a unit of its 6th digit (5e-6 relative; 1e-5 allowed).
fn assert_same(what: &str, got: &serde_json::Value, want: &[f64]) {
    let got: Vec<f64> = got
        .as_array()
        .unwrap_or_else(|| panic!("{what}: not an array"))
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect();
    assert_eq!(got.len(), want.len(), "{what}: length");
    let mut worst = 0.0f64;
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        let dev = (a - b).abs();
        assert!(
            dev <= 1e-5 * b.abs() + 1e-300,
            "{what}[{i}]: {a} in the exported MJCF, {b} in the composed model"
        );
        if *b != 0.0 {
            worst = worst.max(dev / b.abs());
        }
    }
    eprintln!(
        "{what}: {} values, largest relative deviation {worst:.1e}",
        want.len()
    );
}

#[test]
fn exported_mjcf_loads_in_mujoco_python_unchanged() {
    let dir = common::scratch("scene_export");
    let xml = dir.join("scene.xml");
    let out = common::wbhold(&["scene", "tasks/stand.toml", "--out", xml.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let task = common::load_task("stand.toml");
    let sim = wbhold_sim::build(&common::assets(), &task.scene()).unwrap();
    let py = std::process::Command::new(common::venv_python())
        .args(["-c", MODEL_SCRIPT, xml.to_str().unwrap()])
        .output()
        .expect("python");
    assert!(
        py.status.success(),
        "python failed: {}",
        String::from_utf8_lossy(&py.stderr)
    );
    let got: serde_json::Value = serde_json::from_slice(&py.stdout).expect("the script's JSON");
    assert_eq!(got["version"], "3.17.0");
    let m = sim.raw();
    let ffi = m.ffi();
    assert_eq!(
        got["counts"],
        serde_json::json!([
            sim.nq(),
            sim.nv(),
            sim.nu(),
            sim.nbody(),
            ffi.njnt,
            sim.ngeom(),
            sim.sensor_names().len(),
            sim.site_names().len()
        ]),
        "nq nv nu nbody njnt ngeom nsensor nsite"
    );
    assert_eq!(got["timestep"], sim.timestep());
    assert_eq!(got["body_names"], serde_json::json!(sim.body_names()));
    assert_eq!(
        got["actuator_names"],
        serde_json::json!(sim.actuator_names())
    );
    // Masses and inertias, joint limits and damping, friction, and each actuator's gains,
    // biases and ranges: the dynamics, not only the element counts.
    assert!(
        sim.total_mass() > 30.0,
        "the G1 weighs {} kg",
        sim.total_mass()
    );
    assert_same("body_mass", &got["body_mass"], m.body_mass());
    assert_same(
        "body_inertia",
        &got["body_inertia"],
        &m.body_inertia().concat(),
    );
    assert_eq!(
        got["jnt_limited"],
        serde_json::json!(m.jnt_limited()),
        "jnt_limited"
    );
    assert_same("jnt_range", &got["jnt_range"], &m.jnt_range().concat());
    assert_same(
        "jnt_actfrcrange",
        &got["jnt_actfrcrange"],
        &m.jnt_actfrcrange().concat(),
    );
    assert_same("dof_damping", &got["dof_damping"], m.dof_damping());
    assert_same("dof_armature", &got["dof_armature"], m.dof_armature());
    assert_same(
        "geom_friction",
        &got["geom_friction"],
        &m.geom_friction().concat(),
    );
    assert_same(
        "actuator_gainprm",
        &got["actuator_gainprm"],
        &m.actuator_gainprm().concat(),
    );
    assert_same(
        "actuator_biasprm",
        &got["actuator_biasprm"],
        &m.actuator_biasprm().concat(),
    );
    assert_eq!(
        got["actuator_ctrllimited"],
        serde_json::json!(m.actuator_ctrllimited()),
        "actuator_ctrllimited"
    );
    assert_same(
        "actuator_ctrlrange",
        &got["actuator_ctrlrange"],
        &m.actuator_ctrlrange().concat(),
    );
    assert_same(
        "actuator_forcerange",
        &got["actuator_forcerange"],
        &m.actuator_forcerange().concat(),
    );
}
