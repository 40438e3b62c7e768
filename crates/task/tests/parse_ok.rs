//! Valid task files: the shipped examples, defaults and accepted spellings.

use std::path::{Path, PathBuf};

use wbhold_task::{
    EndEffector, ObjectSpec, PropKind, PropSpec, RobotBody, RobotOptions, Shape, SimOptions, Step,
    TaskFile, parse_task_file, parse_task_str,
};

fn ok(src: &str) -> TaskFile {
    parse_task_str(src, Path::new("t.toml"))
        .unwrap_or_else(|e| panic!("{e}\n--- source ---\n{src}"))
}

#[test]
fn stand_example_parses() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tasks/stand.toml");
    let t = parse_task_file(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(t.task.name, "stand");
    assert!(t.task.description.is_some());
    assert_eq!(t.robot, RobotOptions::default());
    assert_eq!(t.sim, SimOptions::default());
    assert_eq!(
        t.steps,
        vec![Step::Hold {
            duration: 20.0,
            height: None
        }]
    );
    assert_eq!(t.total_duration(), 20.0);

    let [table] = t.props.as_slice() else {
        panic!("expected one prop: {:?}", t.props)
    };
    let PropKind::Table { half_size } = table.kind else {
        panic!("expected a table: {table:?}")
    };
    let [crate_] = t.objects.as_slice() else {
        panic!("expected one object: {:?}", t.objects)
    };
    assert_eq!(crate_.name, "crate");
    assert_eq!(
        crate_.shape,
        Shape::Box {
            half_size: [0.1; 3]
        }
    );
    assert_eq!(crate_.mass, 0.5);
    // In front of the robot (+x), out of the arms' reach while standing (about 0.8 m away).
    assert!((table.pos[0] - 0.8).abs() < 0.1, "{table:?}");
    assert!((table.pos[2] - 0.75).abs() < 0.05, "{table:?}");
    // The crate rests on the table top, within its footprint.
    assert!((crate_.pos[2] - (table.pos[2] + crate_.shape.half_height())).abs() < 1e-9);
    assert!((crate_.pos[0] - table.pos[0]).abs() + 0.1 <= half_size[0]);
    assert!((crate_.pos[1] - table.pos[1]).abs() + 0.1 <= half_size[1]);
}

#[test]
fn minimal_file_gets_defaults() {
    let t = ok("[task]\nname = \"m\"\n[[steps]]\nkind = \"hold\"\nduration = 3\n");
    assert_eq!(t.task.description, None);
    assert_eq!(t.robot.body, RobotBody::G1_29dof);
    assert_eq!(t.robot.end_effectors, [EndEffector::Robotiq2f85; 2]);
    assert_eq!(t.robot.base_pos, [0.0, 0.0, 0.793]);
    assert_eq!(t.robot.base_yaw_deg, 0.0);
    assert_eq!(t.sim.timestep, 0.001);
    assert_eq!(t.sim.seed, 0);
    assert_eq!(t.sim.log_rate_hz, 100.0);
    assert!(t.objects.is_empty() && t.props.is_empty());
    assert_eq!(t.steps[0].kind_name(), "hold");
    assert_eq!(t.steps[0].duration(), Some(3.0));
}

#[test]
fn object_defaults_aliases_and_friction_scalar() {
    let t = ok(r#"
[task]
name = "o"

[[objects]]
name = "bottle-1"
shape = "bottle"
size = [0.03, 0.1]
mass = 1            # integer accepted for a float field
friction = 0.7
pos = [0.5, 0.1, 0.9]

[[objects]]
name = "ball_2"
shape = "sphere"
size = [0.05]
mass = 0.2
pos = [0.5, -0.1, 0.85]
yaw_deg = 45
rgba = [0, 0.5, 1, 1]

[[steps]]
kind = "hold"
duration = 1.5

[[steps]]
kind = "hold"
duration = 2
"#);
    let [bottle, ball] = t.objects.as_slice() else {
        panic!("{:?}", t.objects)
    };
    assert_eq!(
        bottle,
        &ObjectSpec {
            name: "bottle-1".into(),
            shape: Shape::Cylinder {
                radius: 0.03,
                half_height: 0.1
            },
            mass: 1.0,
            friction: [0.7, 0.005, 0.0001],
            pos: [0.5, 0.1, 0.9],
            yaw_deg: 0.0,
            rgba: ObjectSpec::DEFAULT_RGBA,
        }
    );
    assert_eq!(ball.shape, Shape::Sphere { radius: 0.05 });
    assert_eq!(ball.friction, ObjectSpec::DEFAULT_FRICTION);
    assert_eq!(ball.yaw_deg, 45.0);
    assert_eq!(ball.rgba, [0.0, 0.5, 1.0, 1.0]);
    assert_eq!(t.total_duration(), 3.5);
}

#[test]
fn props_of_every_kind() {
    let t = ok(r#"
[task]
name = "p"
[[props]]
name = "table"
kind = "table"
size = [0.3, 0.5, 0.02]
pos = [0.6, 0, 0.75]
[[props]]
name = "bin"
kind = "container"
size = [0.2, 0.15, 0.1]
pos = [0.6, 0.3, 0.75]
yaw_deg = 90
[[props]]
name = "shelf"
kind = "container"
size = [0.2, 0.15, 0.1]
wall = 0.02
pos = [0.6, -0.3, 0.75]
[[props]]
name = "step"
kind = "block"
size = [0.2, 0.2, 0.05]
pos = [1.0, 0, 0.05]
rgba = [0.1, 0.1, 0.1, 1]
[[steps]]
kind = "hold"
duration = 1
"#);
    let kinds: Vec<&PropKind> = t.props.iter().map(|p| &p.kind).collect();
    assert_eq!(
        kinds,
        vec![
            &PropKind::Table {
                half_size: [0.3, 0.5, 0.02]
            },
            &PropKind::Container {
                half_size: [0.2, 0.15, 0.1],
                wall: PropSpec::DEFAULT_CONTAINER_WALL
            },
            &PropKind::Container {
                half_size: [0.2, 0.15, 0.1],
                wall: 0.02
            },
            &PropKind::Block {
                half_size: [0.2, 0.2, 0.05]
            },
        ]
    );
    assert_eq!(t.props[0].rgba, PropSpec::DEFAULT_RGBA);
    assert_eq!(t.props[1].yaw_deg, 90.0);
    assert_eq!(t.props[3].rgba, [0.1, 0.1, 0.1, 1.0]);
}

#[test]
fn inline_tables_and_dotted_keys_are_equivalent() {
    let a =
        ok("task = { name = \"x\" }\nsim.seed = 7\nsteps = [{ kind = \"hold\", duration = 1 }]\n");
    let b = ok("[task]\nname = \"x\"\n[sim]\nseed = 7\n[[steps]]\nkind = \"hold\"\nduration = 1\n");
    assert_eq!(a, b);
    assert_eq!(a.sim.seed, 7);
}

#[test]
fn every_shipped_task_parses() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tasks");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        panic!("cannot read {}", dir.display())
    };
    let mut n = 0;
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "toml") {
            parse_task_file(&p).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 1);
}

#[test]
fn serializes_with_toml_spellings() {
    let t = ok(
        "[task]\nname = \"s\"\n[[objects]]\nname = \"b\"\nshape = \"bottle\"\nsize = [0.03, 0.1]\nmass = 0.3\npos = [0, 0, 1]\n[[steps]]\nkind = \"hold\"\nduration = 1\n",
    );
    let v = serde_json::to_value(&t).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v["robot"]["body"], "g1_29dof");
    assert_eq!(v["robot"]["end_effectors"][1], "robotiq_2f85");
    assert_eq!(v["objects"][0]["shape"]["shape"], "cylinder");
    assert_eq!(v["objects"][0]["shape"]["radius"], 0.03);
    assert_eq!(v["steps"][0]["kind"], "hold");
    assert_eq!(v["steps"][0]["duration"], 1.0);
}

#[test]
fn randomized_tasks_are_deterministic_bounded_and_differ_by_seed() {
    let base = ok(r#"
[task]
name = "r"
[[objects]]
name = "a"
shape = "sphere"
size = [0.03]
mass = 0.5
pos = [0.4, 0.1, 0.8]
[[objects]]
name = "b"
shape = "sphere"
size = [0.03]
mass = 1.0
pos = [0.3, -0.1, 0.8]
[[steps]]
kind = "stand"
duration = 1.0
"#);
    let a = base.randomized(7);
    assert_eq!(a, base.randomized(7));
    assert_ne!(a, base.randomized(8));
    assert_eq!(a.sim.seed, 7);
    for seed in 0..200 {
        let r = base.randomized(seed);
        for (o, b) in r.objects.iter().zip(&base.objects) {
            assert!((o.pos[0] - b.pos[0]).abs() <= wbhold_task::RANDOM_POS);
            assert!((o.pos[1] - b.pos[1]).abs() <= wbhold_task::RANDOM_POS);
            assert_eq!(o.pos[2], b.pos[2]);
            assert!((o.yaw_deg - b.yaw_deg).abs() <= wbhold_task::RANDOM_YAW_DEG);
            let m = o.mass / b.mass;
            assert!((0.9..=1.1).contains(&m), "{m}");
            let f = o.friction[0] / b.friction[0];
            assert!((0.9..=1.1).contains(&f), "{f}");
        }
        // The two objects get different perturbations.
        assert_ne!(
            r.objects[0].pos[0] - base.objects[0].pos[0],
            r.objects[1].pos[0] - base.objects[1].pos[0]
        );
    }
}

#[test]
fn handover_steps_beside_the_robot_and_into_a_gripper() {
    let t = ok(r#"
[task]
name = "h"

[[objects]]
name = "b"
shape = "box"
size = [0.02, 0.03, 0.03]
mass = 0.4
pos = [1.0, 1.0, 0.03]

[[steps]]
kind = "handover"
object = "b"
pos = [0.02, 0.19, 0.93]
yaw_deg = 5.0

[[steps]]
kind = "handover"
object = "b"
arm = "right"

[[steps]]
kind = "wrist_torso_hold"
object = "b"
arm = "left"
at = "side"
approach = "direct"
"#);
    assert_eq!(
        t.steps[0],
        Step::Handover {
            object: "b".into(),
            arm: None,
            pos: [0.02, 0.19, 0.93],
            yaw_deg: 5.0
        }
    );
    assert_eq!(
        t.steps[1],
        Step::Handover {
            object: "b".into(),
            arm: Some(wbhold_task::Side::Right),
            pos: [0.0; 3],
            yaw_deg: 0.0
        }
    );
    let Step::WristTorsoHold(h) = &t.steps[2] else {
        panic!("{:?}", t.steps[2]);
    };
    assert_eq!(h.approach, wbhold_task::Approach::Direct);
    // Seeds move a handover's pose like an object's start: beside the robot in x and y, in a
    // gripper only along the jaws' height; the yaw either way.
    let r = t.randomized(3);
    let (
        Step::Handover {
            pos: p0,
            yaw_deg: y0,
            ..
        },
        Step::Handover {
            pos: p1,
            yaw_deg: y1,
            ..
        },
    ) = (&r.steps[0], &r.steps[1])
    else {
        panic!("{:?}", r.steps);
    };
    assert!((p0[0] - 0.02).abs() <= 0.02 && (p0[1] - 0.19).abs() <= 0.02);
    assert!((p0[0] - 0.02).abs() + (p0[1] - 0.19).abs() > 0.0);
    assert_eq!(p0[2], 0.93);
    assert_eq!([p1[0], p1[1]], [0.0, 0.0]);
    assert!(p1[2].abs() <= 0.02 && p1[2] != 0.0);
    assert!((y0 - 5.0).abs() <= 10.0 && y1.abs() <= 10.0 && *y1 != 0.0);
    assert_eq!(r, t.randomized(3));
}

#[test]
fn the_lowest_point_follows_the_objects_orientation() {
    let bottle = Shape::Cylinder {
        radius: 0.03,
        half_height: 0.08,
    };
    assert!((bottle.half_height_turned([0.0, 0.0, 1.0]) - 0.08).abs() < 1e-12);
    // On its side: the radius.
    assert!((bottle.half_height_turned([1.0, 0.0, 0.0]) - 0.03).abs() < 1e-12);
    let b = Shape::Box {
        half_size: [0.025, 0.035, 0.045],
    };
    assert!((b.half_height_turned([0.0, -1.0, 0.0]) - 0.035).abs() < 1e-12);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert!((b.half_height_turned([s, 0.0, s]) - s * 0.07).abs() < 1e-12);
}

#[test]
fn the_policies_a_task_walks_with_are_listed_in_order_of_first_use() {
    use wbhold_task::PolicyName::{Amo, Homie};
    let head = "[task]\nname = \"t\"\n";
    let steps = |s: &str| ok(&format!("{head}{s}")).policies();
    let walk = |p: &str| {
        format!("[[steps]]\nkind = \"walk\"\nvx = 0.3\nduration = 1.0\npolicy = \"{p}\"\n")
    };
    let hold = "[[steps]]\nkind = \"hold\"\nduration = 1.0\n";
    let squat = "[[steps]]\nkind = \"hold\"\nduration = 1.0\nheight = 0.6\n";
    let stand = "[[steps]]\nkind = \"stand\"\nduration = 1.0\n";
    let turn = "[[steps]]\nkind = \"turn\"\nangle_deg = 90.0\npolicy = \"amo\"\n";
    assert!(steps(hold).is_empty(), "holding still needs no policy");
    assert_eq!(steps(squat), [Homie], "a squat is HOMIE's when none walks");
    assert_eq!(
        steps(&format!("{}{squat}", walk("amo"))),
        [Amo],
        "the walking one squats"
    );
    assert_eq!(
        steps(&format!("{}{stand}{squat}", walk("amo"))),
        [Amo, Homie],
        "after a stand, HOMIE again"
    );
    assert_eq!(
        steps(&format!("{}{turn}{}", walk("homie"), walk("homie"))),
        [Homie, Amo]
    );
}
