//! One policy step (observation from the simulation state + inference + joint targets) for
//! each policy, and one PD-only tick. Goal: ≤ 100 µs per policy step.
//!
//! `cargo bench -p wbhold-policy` with WBHOLD_ASSETS and WBHOLD_POLICIES set.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;
use wbhold_control::{StandConfig, StandingController};
use wbhold_policy::standin::{MlpSpec, write_mlp};
use wbhold_policy::{Command, Manifest, OnnxPolicy, PolicyDir, PolicyLegs};
use wbhold_sim::Sim;

const FLAT_TASK: &str = "[task]\nname = \"bench\"\n[[steps]]\nkind = \"hold\"\nduration = 1.0\n";

fn placed_sim() -> Sim {
    let assets = wbhold_sim::Assets::locate().expect("assets: set WBHOLD_ASSETS");
    let task = wbhold_task::parse_task_str(FLAT_TASK, Path::new("bench.toml")).expect("task");
    let mut sim = wbhold_sim::build(&assets, &task.scene()).expect("scene");
    let stand = StandingController::new(&sim, StandConfig::default()).expect("standing");
    let pose = stand.pose_by_name();
    wbhold_control::place_robot(&mut sim, &pose, [0.0, 0.0], 0.0).expect("place");
    sim.step1();
    sim
}

fn amo_with(spec: &MlpSpec, name: &str) -> OnnxPolicy {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("policy-bench")
        .join(name);
    let sha = write_mlp(spec, &path).expect("stand-in");
    let mut m = Manifest::amo().expect("amo.toml");
    m.network.file = path;
    m.network.sha256 = Some(sha);
    OnnxPolicy::load(&m, &PolicyDir::locate()).expect("AMO stand-in: set WBHOLD_POLICIES")
}

fn bench_step(c: &mut Criterion, name: &str, sim: &Sim, policy: OnnxPolicy, cmd: Command) {
    let mut legs = PolicyLegs::new(sim, policy).expect("legs");
    legs.set_command(cmd).expect("command");
    // Fill the history first (steady state).
    for _ in 0..30 {
        legs.step_policy(sim).expect("step");
    }
    c.bench_function(name, |b| {
        b.iter(|| legs.step_policy(black_box(sim)).expect("step"))
    });
}

fn benches(c: &mut Criterion) {
    let sim = placed_sim();
    let homie = OnnxPolicy::load(
        &Manifest::homie().expect("homie.toml"),
        &PolicyDir::locate(),
    )
    .expect("HOMIE: set WBHOLD_POLICIES");
    let walk = Command {
        vx: 0.5,
        height: 0.74,
        ..Command::ZERO
    };
    bench_step(c, "homie_policy_step", &sim, homie, walk);

    let amo_cmd = Command {
        vx: 0.3,
        height: 0.75,
        ..Command::ZERO
    };
    // The real amo_jit.pt is ~17.8 MB: this stand-in has about its size (5.0 M parameters).
    let full = MlpSpec::amo(1);
    eprintln!("AMO-size stand-in: {} parameters", full.parameters());
    bench_step(
        c,
        "amo_policy_step_standin_5M",
        &sim,
        amo_with(&full, "amo_5m.onnx"),
        amo_cmd,
    );
    // A small stand-in: the observation, the adapter and the plumbing without a big network.
    let small = MlpSpec {
        hidden: vec![256, 256],
        ..MlpSpec::amo(2)
    };
    eprintln!("small stand-in: {} parameters", small.parameters());
    bench_step(
        c,
        "amo_policy_step_standin_small",
        &sim,
        amo_with(&small, "amo_small.onnx"),
        amo_cmd,
    );

    // One policy period in the 1 kHz loop: a policy step and 19 PD-only ticks.
    let homie = OnnxPolicy::load(
        &Manifest::homie().expect("homie.toml"),
        &PolicyDir::locate(),
    )
    .expect("HOMIE");
    let mut legs = PolicyLegs::new(&sim, homie).expect("legs");
    legs.set_command(walk).expect("command");
    let mut cmd = vec![0.0; sim.nu()];
    let period = legs.decimation();
    c.bench_function("homie_one_policy_period_of_ticks", |b| {
        b.iter(|| {
            for _ in 0..period {
                legs.compute(black_box(&sim), &mut cmd).expect("tick");
            }
        })
    });
}

criterion_group! {
    name = policy;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = benches
}
criterion_main!(policy);
