//! IK benchmarks on the real composed model (tasks/stand.toml, robot standing):
//!
//! - `iteration/*`: one IK iteration (solve + integrate) with two frame tasks (both pinch
//!   sites), posture and damping tasks, position and velocity limits on the 17 upper-body
//!   joints, dt = 1 ms:
//!   - `tracking`: targets moving 0.25 mm and 0.5 mrad per iteration (0.25 m/s at 1 kHz), the
//!     1 kHz controller's case; no limit binds;
//!   - `tracking_mjdata`: the same with [`Backend::MjData`] (MuJoCo's kinematics of the whole
//!     model on every update);
//!   - `far_target_cold` / `far_target_warm`: targets 5 cm and 0.2 rad away, so that most
//!     velocity limits bind (solve only, same problem each time), without / with the QP's
//!     warm start;
//! - `converge/reachable_target`: a full solve to convergence from the start pose, cycling
//!   through 10 random reachable targets (local descent, no restarts).
//!
//! Run: `cargo bench -p wbhold-kin --bench ik` (add `-- --quick` for a short run).
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;
use wbhold_control::{StandConfig, StandingController, place_robot};
use wbhold_kin::*;
use wbhold_sim::{Assets, Model};

fn model_and_start() -> (Model, Vec<f64>) {
    let task = wbhold_task::parse_task_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/stand.toml"),
    )
    .expect("tasks/stand.toml");
    let assets = Assets::locate().expect("assets (set WBHOLD_ASSETS)");
    let mut sim = wbhold_sim::build(&assets, &task.scene()).expect("scene");
    let legs = StandingController::new(&sim, StandConfig::default()).expect("legs");
    let pose = legs.pose_by_name();
    place_robot(&mut sim, &pose, [0.0, 0.0], 0.0).expect("place");
    let q = sim.qpos().to_vec();
    (sim.model().clone(), q)
}

struct Problem {
    cfg: Configuration,
    left: FrameTask,
    right: FrameTask,
    posture: PostureTask,
    damping: DampingTask,
    position: ConfigurationLimit,
    velocity: VelocityLimit,
    solver: IkSolver,
    base: [Pose; 2],
}

fn problem(model: &Model, q0: &[f64], backend: Backend) -> Problem {
    let mut cfg = Configuration::new(model, q0).expect("configuration");
    cfg.set_backend(backend);
    // Start with the arms a little bent (not the zero pose's straight elbows).
    let mut q = cfg.joint_positions_vec();
    for (name, v) in [
        ("left_shoulder_pitch_joint", -0.4),
        ("right_shoulder_pitch_joint", -0.4),
        ("left_elbow_joint", 0.6),
        ("right_elbow_joint", 0.6),
    ] {
        q[cfg.joint_index(name).expect("joint")] = v;
    }
    cfg.set_joint_positions(&q).expect("q");
    let l = cfg.site("left_pinch").expect("site");
    let r = cfg.site("right_pinch").expect("site");
    let mut left = FrameTask::new(&cfg, l)
        .and_then(|t| t.with_lm_damping(0.1))
        .expect("task");
    let mut right = FrameTask::new(&cfg, r)
        .and_then(|t| t.with_lm_damping(0.1))
        .expect("task");
    left.set_target_from_configuration(&cfg);
    right.set_target_from_configuration(&cfg);
    Problem {
        base: [cfg.pose(l), cfg.pose(r)],
        posture: PostureTask::new(&cfg).with_cost(1e-4).expect("posture"),
        damping: DampingTask::new(&cfg, 1e-2).expect("damping"),
        position: ConfigurationLimit::new(&cfg),
        velocity: VelocityLimit::g1(&cfg),
        solver: IkSolver::new(&cfg),
        left,
        right,
        cfg,
    }
}

/// `base` moved by `d` (m) along x/z and rotated by `a` (rad) about z.
fn offset(base: &Pose, d: [f64; 2], a: f64) -> Pose {
    let (s, c) = (0.5 * a).sin_cos();
    let rot = Pose::from_pos_quat([0.0; 3], [c, 0.0, 0.0, s]).expect("quat");
    let mut p = base.compose(&rot);
    p.pos[0] += d[0];
    p.pos[2] += d[1];
    p
}

fn iteration(c: &mut Criterion) {
    let (model, q0) = model_and_start();
    let dt = 0.001;
    let mut group = c.benchmark_group("iteration");
    for (name, backend) in [
        ("tracking", Backend::Chain),
        ("tracking_mjdata", Backend::MjData),
    ] {
        let mut p = problem(&model, &q0, backend);
        let mut v = vec![0.0; p.cfg.dim()];
        let mut k = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                // Targets on a circle of 2 cm radius, 0.25 mm and 0.5 mrad per iteration.
                k += 1;
                let t = k as f64 * 0.0125;
                let d = [0.02 * t.cos() - 0.02, 0.02 * t.sin()];
                let a = 0.05 * (0.5 * t).sin();
                p.left.set_target(offset(&p.base[0], d, a)).expect("target");
                p.right
                    .set_target(offset(&p.base[1], d, -a))
                    .expect("target");
                p.solver
                    .solve(
                        &p.cfg,
                        &mut [&mut p.left, &mut p.right, &mut p.posture, &mut p.damping],
                        &[&p.position, &p.velocity],
                        dt,
                        &mut v,
                    )
                    .expect("solve");
                p.cfg.integrate(black_box(&v), dt).expect("integrate");
            })
        });
        let stats = p.solver.last_qp_stats();
        eprintln!("  {name}: last QP {stats:?}");
    }
    for (name, warm) in [("far_target_cold", false), ("far_target_warm", true)] {
        let mut p = problem(&model, &q0, Backend::Chain);
        p.solver.qp.warm_start = warm;
        p.left
            .set_target(offset(&p.base[0], [0.05, 0.03], 0.2))
            .expect("target");
        p.right
            .set_target(offset(&p.base[1], [0.05, -0.03], -0.2))
            .expect("target");
        let mut v = vec![0.0; p.cfg.dim()];
        group.bench_function(name, |b| {
            b.iter(|| {
                p.solver
                    .solve(
                        &p.cfg,
                        &mut [&mut p.left, &mut p.right, &mut p.posture, &mut p.damping],
                        &[&p.position, &p.velocity],
                        dt,
                        &mut v,
                    )
                    .expect("solve");
                black_box(&v);
            })
        });
        eprintln!("  {name}: QP {:?}", p.solver.last_qp_stats());
    }
    group.finish();
}

fn converge(c: &mut Criterion) {
    let (model, q0) = model_and_start();
    let mut p = problem(&model, &q0, Backend::Chain);
    let start = p.cfg.joint_positions_vec();
    // 10 reachable targets: FK of random in-limit configurations (fixed seed).
    let mut seed = 7u64;
    let mut uniform = move || {
        seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (l, r) = (p.left.frame(), p.right.frame());
    let mut targets = Vec::new();
    let opts = ConvergeOptions {
        dt: 0.01,
        ..ConvergeOptions::default()
    };
    while targets.len() < 10 {
        let q: Vec<f64> = p
            .cfg
            .joints()
            .iter()
            .map(|j| {
                let [lo, hi] = j.range.expect("limited");
                let m = 0.05 * (hi - lo);
                lo + m + (hi - lo - 2.0 * m) * uniform()
            })
            .collect();
        p.cfg.set_joint_positions(&q).expect("q");
        let t = (p.cfg.pose(l), p.cfg.pose(r));
        // Keep the ones the local descent reaches (the bench times convergence).
        p.cfg.set_joint_positions(&start).expect("q");
        p.left.set_target(t.0).expect("target");
        p.right.set_target(t.1).expect("target");
        let rep = p
            .solver
            .converge(
                &mut p.cfg,
                &mut [&mut p.left, &mut p.right, &mut p.posture, &mut p.damping],
                &[&p.position, &p.velocity],
                &opts,
            )
            .expect("converge");
        if rep.converged() {
            targets.push((t, rep.iterations));
        }
    }
    let mean_iters = targets.iter().map(|t| t.1).sum::<usize>() as f64 / targets.len() as f64;
    eprintln!("  converge: {mean_iters:.1} iterations on average over the 10 targets");
    let mut k = 0;
    c.bench_function("converge/reachable_target", |b| {
        b.iter(|| {
            let (t, _) = targets[k % targets.len()];
            k += 1;
            p.cfg.set_joint_positions(&start).expect("q");
            p.left.set_target(t.0).expect("target");
            p.right.set_target(t.1).expect("target");
            black_box(
                p.solver
                    .converge(
                        &mut p.cfg,
                        &mut [&mut p.left, &mut p.right, &mut p.posture, &mut p.damping],
                        &[&p.position, &p.velocity],
                        &opts,
                    )
                    .expect("converge"),
            );
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = iteration, converge
}
criterion_main!(benches);
