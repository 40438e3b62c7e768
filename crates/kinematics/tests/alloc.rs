//! The per-iteration path allocates nothing: a counting global allocator around solve +
//! integrate (two frame tasks, posture, damping, position and velocity limits, both backends)
//! and around whole converge runs. One test only, so no other test thread allocates meanwhile.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use wbhold_kin::*;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn ik_iterations_and_converge_runs_do_not_allocate() {
    // The counter does count.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 10]))) > 0);
    let (model, q0) = common::model_and_start();
    for backend in [Backend::Chain, Backend::MjData] {
        let mut cfg = Configuration::new(&model, &q0).unwrap();
        cfg.set_backend(backend);
        let l = cfg.site("left_pinch").unwrap();
        let r = cfg.site("right_pinch").unwrap();
        let pelvis = cfg.body("pelvis").unwrap();
        let mut left = FrameTask::new(&cfg, l).unwrap();
        let mut right = RelativeFrameTask::new(&cfg, r, pelvis).unwrap();
        let mut rng = common::Rng::new(5);
        let qt = common::sample_joints(&cfg, &mut rng, 0.2);
        let start = cfg.joint_positions_vec();
        cfg.set_joint_positions(&qt).unwrap();
        left.set_target_from_configuration(&cfg);
        right.set_target_from_configuration(&cfg);
        cfg.set_joint_positions(&start).unwrap();
        let mut posture = PostureTask::new(&cfg).with_cost(1e-4).unwrap();
        let mut damping = DampingTask::new(&cfg, 1e-2).unwrap();
        let position = ConfigurationLimit::new(&cfg);
        let velocity = VelocityLimit::g1(&cfg);
        let mut solver = IkSolver::new(&cfg);
        let mut v = vec![0.0; cfg.dim()];
        let dt = 0.001;
        let mut step = |cfg: &mut Configuration, solver: &mut IkSolver, v: &mut [f64]| {
            solver
                .solve(
                    cfg,
                    &mut [&mut left, &mut right, &mut posture, &mut damping],
                    &[&position, &velocity],
                    dt,
                    v,
                )
                .unwrap();
            cfg.integrate(v, dt).unwrap();
        };
        step(&mut cfg, &mut solver, &mut v); // warm-up
        let n = allocations_during(|| {
            for _ in 0..500 {
                step(&mut cfg, &mut solver, &mut v);
            }
        });
        assert_eq!(n, 0, "{backend:?}: {n} allocations in 500 IK iterations");
        let opts = ConvergeOptions {
            restarts: 3,
            ..ConvergeOptions::default()
        };
        cfg.set_joint_positions(&start).unwrap();
        let mut tasks: [&mut dyn Task; 4] = [&mut left, &mut right, &mut posture, &mut damping];
        solver
            .converge(&mut cfg, &mut tasks, &[&position, &velocity], &opts)
            .unwrap();
        cfg.set_joint_positions(&start).unwrap();
        let mut report = None;
        let n = allocations_during(|| {
            report = Some(
                solver
                    .converge(&mut cfg, &mut tasks, &[&position, &velocity], &opts)
                    .unwrap(),
            );
        });
        assert_eq!(
            n, 0,
            "{backend:?}: {n} allocations in a converge run {report:?}"
        );
        assert!(report.is_some_and(|r| r.iterations > 3));
    }
}
