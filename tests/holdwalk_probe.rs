mod common;
use wbhold::World;
use wbhold::manip::ArmFrame;
use wbhold::primitive::{HoldParams, Primitive, Progress, Strategy, wrist_torso_hold};

fn ticks(world: &mut World, n: usize) -> bool {
    let mut cmd = vec![0.0; world.sim.nu()];
    for _ in 0..n {
        world.tick(&mut cmd).unwrap();
        if world.fallen() {
            return false;
        }
    }
    true
}

#[test]
fn probe() {
    let g = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let (stop_x, h, edge) = (g("STOPX", -0.05), g("H", 0.66), g("EDGE", 0.05));
    let src = format!(
        r#"
[task]
name = "probe"
[robot]
base_pos = [-0.25, 0.0, 0.793]
[[props]]
name = "table"
kind = "table"
size = [0.2, 0.4, 0.01]
pos = [{}, 0.0, 0.66]
[[objects]]
name = "box"
shape = "box"
size = [0.03, 0.035, 0.06]
mass = 0.5
pos = [{}, 0.035, 0.72]
[[steps]]
kind = "hold"
duration = 1.0
"#,
        edge + 0.2,
        edge + 0.035
    );
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("p.toml")).unwrap();
    let mut world = World::new(&common::assets(), &task).unwrap();
    let body = world.objects[0].1;
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, 0.0, 0.0, 0.0)
        .unwrap();
    assert!(ticks(&mut world, 2000));
    eprintln!("settled: pelvis {:?}", world.sim.xpos(world.pelvis));
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, 0.3, 0.0, 0.0)
        .unwrap();
    let mut cmd = vec![0.0; world.sim.nu()];
    while world.sim.xpos(world.pelvis)[0] < stop_x && world.sim.time() < 10.0 {
        world.tick(&mut cmd).unwrap();
    }
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, 0.0, 0.0, 0.0)
        .unwrap();
    assert!(ticks(&mut world, 1500), "fell approaching");
    eprintln!(
        "approached: pelvis {:?} box {:?}",
        world.sim.xpos(world.pelvis),
        world.sim.xpos(body)
    );
    world.set_height(Some(h)).unwrap();
    assert!(ticks(&mut world, 3000), "fell squatting");
    eprintln!(
        "squatted: pelvis {:?} box {:?}",
        world.sim.xpos(world.pelvis),
        world.sim.xpos(body)
    );
    let mut hp = HoldParams::new("box", 0, Strategy::Force);
    hp.admittance.force = g("F", 5.0);
    let stages = match wrist_torso_hold(&mut world, &hp) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let mut prim = Primitive::new("hold", stages);
    let r = loop {
        let p = prim.update(&mut world);
        if p != Progress::Running {
            break p;
        }
        world.tick(&mut cmd).unwrap();
        if world.sim.time() > 40.0 {
            break Progress::Failed("timeout".into());
        }
    };
    eprintln!(
        "hold: {r:?} box {:?} wrist {:.1}",
        world.sim.xpos(body),
        world.zone_force(0, ArmFrame::Wrist)
    );
    world.set_height(None).unwrap();
    let ok = ticks(&mut world, 3000);
    eprintln!(
        "stood ({ok}): pelvis {:?} box {:?} wrist {:.1}",
        world.sim.xpos(world.pelvis),
        world.sim.xpos(body),
        world.zone_force(0, ArmFrame::Wrist)
    );
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, 0.0, 0.0, 0.6)
        .unwrap();
    let ok = ticks(&mut world, 5500);
    eprintln!(
        "turned ({ok}): pelvis {:?} box {:?} wrist {:.1}",
        world.sim.xpos(world.pelvis),
        world.sim.xpos(body),
        world.zone_force(0, ArmFrame::Wrist)
    );
    world
        .set_walk_command(wbhold_task::PolicyName::Homie, 0.5, 0.0, 0.0)
        .unwrap();
    for i in 0..12 {
        let ok = ticks(&mut world, 1000);
        eprintln!(
            "walk {i} ({ok}): pelvis {:?} box {:?} wrist {:.1}",
            world.sim.xpos(world.pelvis),
            world.sim.xpos(body),
            world.zone_force(0, ArmFrame::Wrist)
        );
    }
}
