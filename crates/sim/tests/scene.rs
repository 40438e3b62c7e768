//! The simulation binding on its own scene descriptions (no task file): composition, names
//! looked up once, contacts, and instability reported as an error.
use wbhold_sim::{
    Assets, EndEffector, ObjectSpec, PropKind, PropSpec, RobotBody, SceneDesc, Shape, SimError,
};

fn assets() -> Assets {
    Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}

fn cube(name: &str, pos: [f64; 3]) -> ObjectSpec {
    ObjectSpec {
        name: name.into(),
        shape: Shape::Box {
            half_size: [0.03; 3],
        },
        mass: 0.2,
        friction: ObjectSpec::DEFAULT_FRICTION,
        pos,
        yaw_deg: 0.0,
        rgba: ObjectSpec::DEFAULT_RGBA,
    }
}

fn table(pos: [f64; 3]) -> PropSpec {
    PropSpec {
        name: "desk".into(),
        kind: PropKind::Table {
            half_size: [0.2, 0.3, 0.02],
        },
        pos,
        yaw_deg: 30.0,
        rgba: PropSpec::DEFAULT_RGBA,
    }
}

#[test]
fn a_description_composes_into_named_objects_props_and_the_robot() {
    let desc = SceneDesc {
        timestep: 0.002,
        objects: vec![cube("cube", [1.0, 0.0, 0.73])],
        props: vec![table([1.0, 0.0, 0.7])],
        ..SceneDesc::default()
    };
    let sim = wbhold_sim::build(&assets(), &desc).expect("composes");
    assert!((sim.timestep() - 0.002).abs() < 1e-15);
    sim.body_id("cube").expect("the object's body");
    sim.joint("cube_free").expect("its free joint");
    sim.geom_id("desk_top").expect("the table top");
    for i in 0..4 {
        sim.geom_id(&format!("desk_leg{i}")).expect("a table leg");
    }
    // The default robot: a 2F-85 on each arm.
    assert_eq!(sim.robot().hands[0].effector, EndEffector::Robotiq2f85);
    assert_eq!(sim.robot().body.body, RobotBody::G1_29dof);
    sim.site_id("left_pinch").expect("pinch site");
    assert!(matches!(
        sim.body_id("no_such_body"),
        Err(SimError::MissingName { .. })
    ));
}

#[test]
fn an_object_dropped_on_the_table_comes_to_rest_on_it() {
    let desc = SceneDesc {
        objects: vec![cube("cube", [1.0, 0.0, 0.85])],
        props: vec![table([1.0, 0.0, 0.7])],
        ..SceneDesc::default()
    };
    let mut sim = wbhold_sim::build(&assets(), &desc).unwrap();
    let cube = sim.body_id("cube").unwrap();
    let top = sim.geom_id("desk_top").unwrap();
    let mut touched = false;
    for _ in 0..1500 {
        sim.step().expect("stable");
        touched |= (0..sim.ncon()).any(|i| {
            let g = sim.contact_geoms(i);
            (g[0] == top || g[1] == top)
                && (sim.geom_body(g[0]) == cube || sim.geom_body(g[1]) == cube)
        });
    }
    // The robot falls without a controller, but the cube lies on the 0.7 m top: its centre
    // half its size above it.
    let c = sim.xpos(cube);
    assert!(touched, "the cube never touched the table top");
    assert!((c[2] - 0.73).abs() < 0.005, "cube at {c:?}");
}

#[test]
fn an_exploding_state_is_reported_as_unstable() {
    let mut sim = wbhold_sim::build(&assets(), &SceneDesc::default()).unwrap();
    let base = sim.joint("floating_base_joint").unwrap();
    sim.qvel_mut()[base.dof] = f64::NAN;
    match sim.step() {
        Err(SimError::Unstable { reason, .. }) => {
            assert!(
                reason.contains("non-finite") || reason.contains("MuJoCo"),
                "{reason}"
            );
        }
        other => panic!("a NaN velocity stepped as {other:?}"),
    }
}

#[test]
fn the_23dof_body_composes_with_an_allegro_and_a_bare_wrist() {
    let desc = SceneDesc {
        body: RobotBody::G1_23dof,
        end_effectors: [EndEffector::Allegro, EndEffector::None],
        ..SceneDesc::default()
    };
    let sim = wbhold_sim::build(&assets(), &desc).expect("composes");
    assert_eq!(sim.robot().hands[0].effector, EndEffector::Allegro);
    assert_eq!(sim.robot().hands[1].effector, EndEffector::None);
    sim.actuator_id("left_hand_ffa0")
        .expect("an Allegro actuator");
    assert!(sim.actuator_id("right_gripper_fingers_actuator").is_err());
}

#[test]
fn a_mujoco_warning_reaches_the_caller_and_no_file_in_the_working_directory() {
    let stray = std::env::current_dir().expect("cwd").join("MUJOCO_LOG.TXT");
    let _ = std::fs::remove_file(&stray);
    let mut sim = wbhold_sim::build(&assets(), &SceneDesc::default()).unwrap();
    let _ = wbhold_sim::take_warnings();
    // A velocity past MuJoCo's limit (1e10): it warns (and resets the state).
    let base = sim.joint("floating_base_joint").unwrap();
    sim.qvel_mut()[base.dof] = 1e12;
    let stepped = sim.step();
    assert!(
        matches!(stepped, Err(SimError::Unstable { .. })),
        "{stepped:?}"
    );
    let warnings = wbhold_sim::take_warnings();
    assert!(
        warnings.iter().any(|w| w.contains("QVEL")),
        "MuJoCo's warning handed over: {warnings:?}"
    );
    assert!(wbhold_sim::take_warnings().is_empty(), "taken once");
    assert!(!stray.exists(), "MuJoCo wrote {}", stray.display());
}

#[test]
fn a_restored_state_steps_exactly_as_the_original() {
    let desc = SceneDesc {
        objects: vec![cube("cube", [1.0, 0.0, 0.85])],
        props: vec![table([1.0, 0.0, 0.7])],
        ..SceneDesc::default()
    };
    let mut sim = wbhold_sim::build(&assets(), &desc).unwrap();
    // Mid-fall, mid-contact: the cube lands on the table and the robot falls.
    for _ in 0..120 {
        sim.step().expect("stable");
    }
    let saved = sim.state();
    let run = |sim: &mut wbhold_sim::Sim| {
        for _ in 0..300 {
            sim.step().expect("stable");
        }
        (sim.time(), sim.qpos().to_vec(), sim.qvel().to_vec())
    };
    let first = run(&mut sim);
    sim.set_state(&saved).expect("restore");
    assert_eq!(sim.state(), saved, "the state reads back as saved");
    let again = run(&mut sim);
    assert!(
        first.1 != sim_qpos_at(&saved, &sim),
        "the state moved in 300 steps"
    );
    assert_eq!(
        first, again,
        "300 steps from a restored state differ from the original's"
    );
    assert!(
        sim.set_state(&saved[..saved.len() - 1]).is_err(),
        "a short state is refused"
    );
}

/// The qpos held in a saved state (after its time entry).
fn sim_qpos_at(state: &[f64], sim: &wbhold_sim::Sim) -> Vec<f64> {
    state[1..1 + sim.qpos().len()].to_vec()
}
