//! The 1 kHz tick of the standing scene: controller + physics, and physics alone, side by side.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use wbhold::World;

fn world() -> World {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/stand.toml");
    let task = wbhold_task::parse_task_file(&path).expect("tasks/stand.toml");
    let assets = wbhold_sim::Assets::locate().expect("assets (WBHOLD_ASSETS)");
    let mut w = World::new(&assets, &task).expect("world");
    // Settle for a second so the bench measures steady standing, not the first contact.
    let mut cmd = vec![0.0; w.sim.nu()];
    for _ in 0..1000 {
        w.tick(&mut cmd).expect("stable");
    }
    w
}

fn bench_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("stand");
    let mut w = world();
    let mut cmd = vec![0.0; w.sim.nu()];
    g.bench_function("tick (controller + mj_step)", |b| {
        b.iter(|| w.tick(black_box(&mut cmd)).expect("stable"))
    });
    // Physics alone from the same standing state every iteration (without the controller the
    // robot would fall and the contact set would change): restore qpos/qvel, keep the last ctrl.
    let mut w = world();
    let (q0, v0) = (w.sim.qpos().to_vec(), w.sim.qvel().to_vec());
    g.bench_function("mj_step alone", |b| {
        b.iter(|| {
            w.sim.qpos_mut().copy_from_slice(&q0);
            w.sim.qvel_mut().copy_from_slice(&v0);
            w.sim.step().expect("stable")
        })
    });
    let mut w = world();
    w.sim.step1();
    g.bench_function("controller alone", |b| {
        b.iter(|| w.control.compute(&w.sim, black_box(&mut cmd)))
    });
    g.bench_function("upper-body controller (PID + inverse dynamics)", |b| {
        b.iter(|| w.control.upper.compute(&w.sim, black_box(&mut cmd)))
    });
    g.bench_function("standing controller (legs)", |b| {
        b.iter(|| w.control.legs.compute(&w.sim, black_box(&mut cmd)))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = bench_tick
}
criterion_main!(benches);
