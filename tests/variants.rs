//! Robot variants (issue #9): every body × end-effector composes, exports MJCF that MuJoCo loads,
//! stands, and grasps a nominal bottle; the 23-DoF's placeholder joints stay out of control and
//! HOMIE walks it on its leg joints. Physics: run in release.
mod common;
use std::path::Path;
use wbhold_behavior::steps::grasp::{GraspParams, gripper_grasp};
use wbhold_behavior::{StageMachine, Status};
use wbhold_robot::Robot;
use wbhold_sim::Side;
use wbhold_sim::variant::Robot as Variant;
use wbhold_task::{Strategy, TaskFile};

/// Every body with every end-effector, plus mixed hands.
const VARIANTS: [(&str, &str, &str); 7] = [
    ("g1_29dof", "robotiq_2f85", "robotiq_2f85"),
    ("g1_23dof", "robotiq_2f85", "robotiq_2f85"),
    ("g1_29dof", "allegro", "allegro"),
    ("g1_23dof", "allegro", "allegro"),
    ("g1_29dof", "none", "none"),
    ("g1_23dof", "none", "none"),
    ("g1_29dof", "allegro", "robotiq_2f85"),
];

/// A table and a bottle where the variant's left hand reaches it (the Allegro reaches 8 cm less
/// far than the 2F-85: a higher table, the bottle nearer), mirrored for `side` 1.
fn scene(body: &str, left: &str, right: &str, side: usize) -> TaskFile {
    let hand = if side == 0 { left } else { right };
    let (table_z, x) = if hand == "allegro" {
        (0.75, 0.36)
    } else {
        (0.66, 0.42)
    };
    let y = if side == 0 { 0.2 } else { -0.2 };
    let src = format!(
        r#"
[task]
name = "variant"
[robot]
body = "{body}"
left_end_effector = "{left}"
right_end_effector = "{right}"
[[props]]
name = "table"
kind = "table"
size = [0.3, 0.5, 0.02]
pos = [0.55, 0.0, {table_z}]
[[objects]]
name = "bottle"
shape = "bottle"
size = [0.03, 0.08]
mass = 0.5
pos = [{x}, {y}, {z}]
[[steps]]
kind = "stand"
duration = 1.0
"#,
        z = table_z + 0.08
    );
    wbhold_task::parse_task_str(&src, Path::new("variant.toml")).expect("variant scene parses")
}

fn name(v: (&str, &str, &str)) -> String {
    format!("{}_{}_{}", v.0, v.1, v.2)
}

#[test]
fn every_variant_composes_with_its_named_elements_and_its_mjcf_loads_in_mujoco() {
    let assets = common::assets();
    let dir = common::scratch("variants_mjcf");
    let mut expected = Vec::new();
    let mut files = Vec::new();
    for v in VARIANTS {
        let task = scene(v.0, v.1, v.2, 0);
        let sim = wbhold_sim::build(&assets, &task.scene()).expect("composes");
        let robot = *sim.robot();
        assert_eq!(
            robot,
            Variant::of(task.robot.body, task.robot.end_effectors)
        );
        // 29 body motors (the 23-DoF keeps its 6 placeholders' motors) + each hand's actuators.
        let hand_actuators: usize = robot.hands.iter().map(|h| h.actuators.len()).sum();
        assert_eq!(sim.nu(), 29 + hand_actuators, "{}", name(v));
        for (s, side) in ["left", "right"].iter().enumerate() {
            sim.site_id(&format!("{side}_pinch")).expect("pinch site");
            sim.sensor(&format!("{side}_wrist_force"))
                .expect("wrist force sensor");
            for a in robot.hands[s].actuators {
                sim.actuator_id(&robot.hands[s].name(side, a))
                    .expect("hand actuator");
            }
        }
        let sensors = sim.sensor_names();
        for z in wbhold_sim::scene::touch_zones(&robot) {
            assert!(sensors.contains(&z.sensor), "{}: {}", name(v), z.sensor);
            sim.site_id(&format!("{}_site", z.sensor))
                .expect("touch site");
        }
        // The placeholders are exactly the joints the body lacks.
        let placeholders: Vec<&str> = wbhold_sim::g1::G1_UPPER_JOINTS
            .iter()
            .chain(&wbhold_sim::g1::G1_LEG_JOINTS)
            .copied()
            .filter(|j| sim.is_placeholder_joint(j).expect("joint exists"))
            .collect();
        let lacks = wbhold_task::missing_joints(task.robot.body);
        assert_eq!(
            placeholders.len(),
            if lacks.is_empty() { 0 } else { 6 },
            "{}: {placeholders:?}",
            name(v)
        );
        for j in &placeholders {
            assert!(lacks.iter().any(|k| j.contains(k)), "{j}");
        }
        // A mounted hand replaces the body's own rubber hand; "none" keeps it.
        let rubber = sim
            .mesh_names()
            .iter()
            .filter(|m| m.contains("rubber_hand"))
            .count();
        let bare = robot.hands.iter().filter(|h| h.dir.is_none()).count();
        assert_eq!(rubber, bare, "{}: {rubber} rubber-hand meshes", name(v));

        let xml = dir.join(format!("{}.xml", name(v)));
        let mut spec = wbhold_sim::scene::compose(&assets, &task.scene()).unwrap();
        wbhold_sim::scene::save_xml(&mut spec, &xml).expect("exports");
        expected.push(format!("{} {} {}", sim.nq(), sim.nu(), sensors.len()));
        files.push(xml.to_string_lossy().into_owned());
    }
    let script = "import mujoco,sys\nfor f in sys.argv[1:]:\n    m=mujoco.MjModel.from_xml_path(f)\n    \
                  d=mujoco.MjData(m); mujoco.mj_step(m,d)\n    print(m.nq, m.nu, m.nsensor)";
    let py = std::process::Command::new(common::venv_python())
        .arg("-c")
        .arg(script)
        .args(&files)
        .output()
        .expect("python");
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let got: Vec<String> = String::from_utf8_lossy(&py.stdout)
        .lines()
        .map(str::to_owned)
        .collect();
    assert_eq!(got, expected);
}

#[test]
fn every_variant_stands_and_its_placeholders_get_no_torque() {
    for v in VARIANTS {
        let task = scene(v.0, v.1, v.2, 0);
        let mut world = Robot::new(&common::assets(), &task).unwrap();
        let placeholders: Vec<_> = world
            .upper()
            .group
            .joints
            .iter()
            .filter(|j| j.placeholder)
            .cloned()
            .collect();
        let pelvis = world.sim().body_id("pelvis").unwrap();
        let mut p0 = world.sim().xpos(pelvis);
        for i in 0..3000 {
            // Drift is measured from the settled stance, after 1 s (as the run summary does).
            if i == 1000 {
                p0 = world.sim().xpos(pelvis);
            }
            world.tick().unwrap();
            for j in &placeholders {
                assert_eq!(
                    world.sim().ctrl()[j.actuator],
                    0.0,
                    "{}: {}",
                    name(v),
                    j.name
                );
            }
        }
        let p = world.sim().xpos(pelvis);
        let drift = (p[0] - p0[0]).hypot(p[1] - p0[1]);
        eprintln!(
            "{}: pelvis z {:.3}, drift {:.1} mm",
            name(v),
            p[2],
            drift * 1e3
        );
        assert!(p[2] > 0.7, "{}: fell (pelvis z {:.3})", name(v), p[2]);
        assert!(drift < 0.01, "{}: drifted {drift:.3} m", name(v));
        for j in &placeholders {
            assert_eq!(world.sim().qpos()[j.qpos], 0.0, "{}", j.name);
        }
    }
}

#[test]
fn every_hand_grasps_and_lifts_a_nominal_bottle() {
    // Each variant with a hand, grasping with the left arm; the mixed one also with its right
    // (2F-85) arm.
    let cases = VARIANTS
        .iter()
        .filter(|v| v.1 != "none")
        .map(|&v| (v, 0))
        .chain([(VARIANTS[6], 1)]);
    for (v, side) in cases {
        let task = scene(v.0, v.1, v.2, side);
        let mut world = Robot::new(&common::assets(), &task).unwrap();
        for _ in 0..500 {
            world.tick().unwrap();
        }
        let bottle = world.sim().body_id("bottle").unwrap();
        let z0 = world.sim().xpos(bottle)[2];
        let arm = Side::of_index(side);
        let stages = gripper_grasp(
            &mut world,
            &GraspParams::new("bottle", arm, Strategy::Force),
        )
        .unwrap_or_else(|e| panic!("{} side {side}: {e}", name(v)));
        let mut grasp = StageMachine::new(stages);
        let r = common::drive(&mut world, &mut grasp, 15.0);
        let lift = world.sim().xpos(bottle)[2] - z0;
        let grip = world.min_pad_force(arm);
        eprintln!(
            "{} side {side}: {r:?}, lifted {:.1} mm, weaker grasp side {grip:.1} N",
            name(v),
            lift * 1e3
        );
        assert_eq!(r, Status::Done, "{} side {side}", name(v));
        assert!(lift > 0.04, "{}: lifted only {lift:.3} m", name(v));
        assert!(grip > 0.5, "{}: grasp sides at {grip:.2} N", name(v));
    }
}

#[test]
fn homie_walks_the_23dof_on_its_leg_joints_and_reads_its_placeholders_as_zero() {
    let src = r#"
[task]
name = "walk23"
[robot]
body = "g1_23dof"
[[steps]]
kind = "stand"
duration = 0.5
[[steps]]
kind = "walk"
vx = 0.5
distance = 2.0
policy = "homie"
[[steps]]
kind = "hold"
duration = 1.0
"#;
    let task = wbhold_task::parse_task_str(src, Path::new("walk23.toml")).unwrap();
    let (state, _, world, events) = common::run_steps(&task, 15.0);
    assert_eq!(state, wbhold_behavior::SeqState::Finished, "{events:#?}");
    let p = world.sim().xpos(world.sim().body_id("pelvis").unwrap());
    assert!(p[0] > 1.9 && p[2] > 0.7, "pelvis at {p:?}");
    // HOMIE's action joints are the 12 legs, all real joints of this body; the arm joints it
    // observes and this body lacks are placeholders, which stayed at 0.
    let manifest = wbhold_policy::Manifest::load(&common::repo().join("policies/homie.toml"))
        .expect("HOMIE manifest");
    assert_eq!(manifest.action.joints.len(), 12);
    for j in &manifest.action.joints {
        assert!(
            wbhold_sim::g1::G1_LEG_JOINTS.contains(&j.as_str()),
            "{j} is not a leg joint"
        );
        assert!(!world.sim().is_placeholder_joint(j).unwrap(), "{j}");
    }
    let observed_placeholders: Vec<_> = manifest
        .joints
        .iter()
        .filter(|j| world.sim().is_placeholder_joint(&j.name).unwrap())
        .collect();
    assert_eq!(observed_placeholders.len(), 4, "the wrist pitch/yaw joints");
    for j in observed_placeholders {
        let q = world.sim().joint(&j.name).unwrap();
        assert_eq!(world.sim().qpos()[q.qpos], j.default, "{}", j.name);
    }
}

/// The pinch synergy brings the thumb and index tips together, and opening returns to the open
/// posture. (The power posture squeezes past contact, so in free air its fingers meet each
/// other: it is checked on the bottle above.)
#[test]
fn allegro_pinches_in_free_air_and_opens_again() {
    use wbhold_control::{GripMode, Synergy};
    let task = scene("g1_29dof", "allegro", "allegro", 0);
    let mut world = Robot::new(&common::assets(), &task).unwrap();
    let hand = world.grippers().hand(Side::Left);
    // The fingertip's collision geom (the tip bodies' origins sit at the distal joints).
    let tip = |w: &Robot, b: &str| {
        let body = w.sim().body_id(&hand.name("left", b)).unwrap();
        w.sim().geom_xpos(w.sim().collision_geoms(body)[0])
    };
    let gap = |w: &Robot| {
        let (a, b) = (tip(w, "th_tip"), tip(w, "ff_tip"));
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let joints: Vec<_> = hand
        .actuators
        .iter()
        .map(|a| {
            world
                .sim()
                .joint(&hand.name("left", &a.replace('a', "j")))
                .unwrap()
        })
        .collect();
    let worst_off = |w: &Robot, posture: &[f64]| {
        joints
            .iter()
            .zip(posture)
            .map(|(j, q)| (w.sim().qpos()[j.qpos] - q).abs())
            .fold(0.0, f64::max)
    };
    let run = |w: &mut Robot, ticks: usize| {
        for _ in 0..ticks {
            w.tick().unwrap();
        }
    };
    run(&mut world, 500);
    let open_gap = gap(&world);
    world.grippers_mut().set_synergy(Side::Left, Synergy::Pinch);
    world.grip(Side::Left, GripMode::Position(1.0), None);
    run(&mut world, 1500);
    let pinch_gap = gap(&world);
    let pinch_off = worst_off(&world, hand.pinch_posture);
    world.grip(Side::Left, GripMode::Position(0.0), None);
    run(&mut world, 1500);
    let open_off = worst_off(&world, hand.open);
    eprintln!(
        "thumb–index tips {open_gap:.3} m open, {pinch_gap:.3} m pinched (joints within \
         {pinch_off:.3} rad); reopened within {open_off:.3} rad"
    );
    assert!(open_gap > 0.1, "open: tips {open_gap:.3} m apart");
    // The tip capsules (radius 12 mm, half-length 8–10 mm) touch at a centre distance of
    // 24–42 mm depending on how they are aligned.
    assert!(pinch_gap < 0.035, "pinch: tips {pinch_gap:.3} m apart");
    assert!(pinch_off < 0.15, "pinch: a joint {pinch_off:.3} rad off");
    assert!(open_off < 0.1, "reopened: a joint {open_off:.3} rad off");
}

/// One shipped example per variant runs from the CLI and meets its success criteria.
#[test]
fn the_variant_examples_succeed_from_the_cli() {
    for (task, body) in [
        ("place_23dof.toml", "g1_23dof"),
        ("place_allegro.toml", "g1_29dof"),
        ("place_23dof_allegro.toml", "g1_23dof"),
        ("walk_23dof_bare.toml", "g1_23dof"),
    ] {
        let s = common::run_task_cli(task, &format!("variant_{task}"));
        assert_eq!(s["success"], true, "{task}: {s}");
        assert_eq!(common::load_task(task).robot.body.as_str(), body);
        let criteria = s["criteria"].as_array().expect("criteria");
        assert!(!criteria.is_empty(), "{task} states what success is");
        for c in criteria {
            assert_eq!(c["ok"], true, "{task}: {c}");
        }
    }
    // The bare 23-DoF walk: 2 m forward, then a quarter turn left (its criteria say it left the
    // floor markers where they stood; what the robot did is in the summary and the log).
    let task = "walk_23dof_bare.toml";
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
                .join(format!("variant_{task}/summary.json")),
        )
        .expect("summary"),
    )
    .expect("JSON");
    let (start, end) = (
        common::numbers(&s["pelvis_start"]),
        common::numbers(&s["pelvis_end"]),
    );
    let log = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("variant_{task}/run.mcap"));
    let turned = common::yaw_deg(&common::tf_pose(&log, "pelvis", true))
        - common::yaw_deg(&common::tf_pose(&log, "pelvis", false));
    eprintln!("{task}: pelvis {start:?} -> {end:?}, turned {turned:.1}°");
    assert!(
        (end[0] - start[0] - 2.0).abs() < 0.1 && (end[1] - start[1]).abs() < 0.1,
        "{task}: the pelvis went from {start:?} to {end:?}"
    );
    assert!((turned - 90.0).abs() < 5.0, "{task}: turned {turned:.1}°");
}
