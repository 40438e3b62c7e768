//! The 1 kHz tick of the standing scene: controller + physics, and physics alone, side by side.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};
use wbhold_behavior::Sequencer;
use wbhold_robot::Robot;
use wbhold_runtime::Runner;

fn world() -> Robot {
    world_of(wbhold_task::RobotOptions::default())
}

/// The standing scene with a robot variant, settled.
fn world_of(robot: wbhold_task::RobotOptions) -> Robot {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/stand.toml");
    let mut task = wbhold_task::parse_task_file(&path).expect("tasks/stand.toml");
    task.robot.body = robot.body;
    task.robot.end_effectors = robot.end_effectors;
    let assets = wbhold_sim::Assets::locate().expect("assets (WBHOLD_ASSETS)");
    let mut w = Robot::new(&assets, &task).expect("world");
    // Settle for a second so the bench measures steady standing, not the first contact.
    for _ in 0..1000 {
        w.tick().expect("stable");
    }
    w
}

fn bench_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("stand");
    let mut w = world();
    g.bench_function("tick (controller + mj_step)", |b| {
        b.iter(|| black_box(&mut w).tick().expect("stable"))
    });
    // Physics alone from the same standing state every iteration (without the controller the
    // robot would fall and the contact set would change): restore qpos/qvel, keep the last ctrl.
    let mut w = world();
    let (q0, v0) = (w.sim().qpos().to_vec(), w.sim().qvel().to_vec());
    g.bench_function("mj_step alone", |b| {
        b.iter(|| {
            let sim = w.sim_mut();
            sim.qpos_mut().copy_from_slice(&q0);
            sim.qvel_mut().copy_from_slice(&v0);
            sim.step().expect("stable")
        })
    });
    let mut w = world();
    w.sim_mut().step1();
    let mut control = w.control().clone();
    let mut cmd = vec![0.0; w.sim().nu()];
    g.bench_function("controller alone", |b| {
        b.iter(|| control.compute(w.sim(), black_box(&mut cmd)))
    });
    g.bench_function("upper-body controller (PID + inverse dynamics)", |b| {
        b.iter(|| control.upper.compute(w.sim(), black_box(&mut cmd)))
    });
    g.bench_function("standing controller (legs)", |b| {
        b.iter(|| control.legs.compute(w.sim(), black_box(&mut cmd)))
    });
    g.finish();
}

/// The standing tick of each robot variant, side by side (the Allegro adds 16 joints per hand).
fn bench_variants(c: &mut Criterion) {
    use wbhold_task::{EndEffector, RobotBody, RobotOptions};
    let mut g = c.benchmark_group("variants");
    for (body, hand) in [
        (RobotBody::G1_29dof, EndEffector::Robotiq2f85),
        (RobotBody::G1_23dof, EndEffector::Robotiq2f85),
        (RobotBody::G1_29dof, EndEffector::Allegro),
        (RobotBody::G1_23dof, EndEffector::Allegro),
        (RobotBody::G1_29dof, EndEffector::None),
    ] {
        let robot = RobotOptions {
            body,
            end_effectors: [hand; 2],
            ..RobotOptions::default()
        };
        let mut w = world_of(robot);
        g.bench_function(
            format!("stand tick {} + {}", body.as_str(), hand.as_str()),
            |b| b.iter(|| black_box(&mut w).tick().expect("stable")),
        );
    }
    g.finish();
}

/// A task run up to `at` s with its last walk made endless, every object in `held` held.
fn mid_task(file: &str, at: f64, held: &[&str]) -> Runner<Sequencer> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let mut task = wbhold_task::parse_task_file(&path).expect(file);
    // The last walk long enough that the bench never reaches its end.
    if let Some(wbhold_task::Step::Walk(walk)) = task
        .steps
        .iter_mut()
        .rfind(|s| matches!(s, wbhold_task::Step::Walk(_)))
    {
        walk.until = wbhold_task::WalkUntil::Distance(100.0);
        walk.timeout = None;
    }
    let assets = wbhold_sim::Assets::locate().expect("assets (WBHOLD_ASSETS)");
    let robot = Robot::new(&assets, &task).expect("world");
    let mut runner = Runner::new(robot, Sequencer::new(&task.steps));
    while runner.robot().time() < at {
        assert_eq!(
            runner.step(false, false).expect("step"),
            None,
            "the run ended"
        );
    }
    for o in held {
        let held = runner.driver().holds().get(o).is_some();
        assert!(held, "`{o}` is held while walking");
    }
    runner
}

/// Ticks of a mid-task sample before the state is put back: 2 s of walking, checked in setup
/// to stand and hold everything.
const WINDOW_TICKS: u64 = 2000;

/// From `snapshot`, the run stays up and holds every object in `held` for [`WINDOW_TICKS`].
fn check_window(runner: &mut Runner<Sequencer>, snapshot: &[f64], held: &[&str], file: &str) {
    runner
        .robot_mut()
        .sim_mut()
        .set_state(snapshot)
        .expect("restore");
    for _ in 0..WINDOW_TICKS {
        assert_eq!(
            runner.step(false, false).expect("step"),
            None,
            "{file}: the run ended inside the bench window"
        );
    }
    assert!(!runner.robot().fallen(), "{file}: fell inside the window");
    for o in held {
        let held = runner.driver().holds().get(o).is_some();
        assert!(held, "{file}: `{o}` dropped inside the bench window");
    }
}

/// `iters` ticks of the run from `snapshot`, put back every [`WINDOW_TICKS`]: their wall time
/// and, of it, the time inside MuJoCo's step.
fn ticks_from(
    runner: &mut Runner<Sequencer>,
    snapshot: &[f64],
    iters: u64,
) -> (Duration, Duration) {
    let (mut all, mut physics) = (Duration::ZERO, Duration::ZERO);
    let mut left = iters;
    while left > 0 {
        let n = left.min(WINDOW_TICKS);
        left -= n;
        runner
            .robot_mut()
            .sim_mut()
            .set_state(snapshot)
            .expect("restore");
        let physics0 = runner.robot().sim().physics_time();
        let t0 = Instant::now();
        for _ in 0..n {
            black_box(&mut *runner).step(false, false).expect("step");
        }
        all += t0.elapsed();
        physics += runner.robot().sim().physics_time() - physics0;
    }
    (all, physics)
}

/// The full tick mid-task, walking — one pass of the run loop: the sequencer with its hold
/// monitor and heading hold, HOMIE (its 50 Hz policy step amortised over the ticks), the wrists
/// pressing under admittance control, physics, the observers (no log: logging runs on its own
/// thread) — beside MuJoCo's step alone from the same state. `tasks/hold_walk.toml` 22 s in (one
/// box against the torso) and `tasks/four.toml` 23 s in (two boxes against the torso's sides, a
/// bottle in each gripper). Every sample starts from the same saved state and runs at most
/// [`WINDOW_TICKS`] before it is put back, so every tick measured is a walking, holding one
/// (without it, criterion's warm-up alone walked `four.toml` into the bin and fell).
fn bench_task_tick(c: &mut Criterion) {
    for (group, file, at, held) in [
        ("hold_walk", "tasks/hold_walk.toml", 22.0, &["box"][..]),
        (
            "four",
            "tasks/four.toml",
            23.0,
            &["box_l", "box_r", "bottle_l", "bottle_r"][..],
        ),
    ] {
        let mut runner = mid_task(file, at, held);
        let snapshot = runner.robot().sim().state();
        check_window(&mut runner, &snapshot, held, file);
        let mut g = c.benchmark_group(group);
        g.warm_up_time(Duration::from_millis(500));
        g.bench_function(
            "full tick mid-task (sequencer + policy + press + mj_step)",
            |b| b.iter_custom(|iters| ticks_from(&mut runner, &snapshot, iters).0),
        );
        // The same ticks with the time inside MuJoCo's step taken out (`Sim::physics_time`):
        // what wbhold's own code costs per tick, on exactly the states the full tick runs.
        g.bench_function(
            "our part of the full tick (the tick minus its mj_step)",
            |b| {
                b.iter_custom(|iters| {
                    let (all, physics) = ticks_from(&mut runner, &snapshot, iters);
                    all.saturating_sub(physics)
                })
            },
        );
        // MuJoCo's step alone from the same state (with the ctrl the last tick left), the state
        // put back before every step: what the physics costs at that moment of the task.
        g.bench_function("mj_step alone, same state", |b| {
            b.iter_custom(|iters| {
                let sim = runner.robot_mut().sim_mut();
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    sim.set_state(&snapshot).expect("restore");
                    let t0 = Instant::now();
                    black_box(&mut *sim).step().expect("stable");
                    spent += t0.elapsed();
                }
                spent
            })
        });
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(Duration::from_secs(4));
    targets = bench_tick, bench_task_tick, bench_variants
}
criterion_main!(benches);
