//! The differential IK on the real composed model: random reachable targets, joint limits,
//! an unreachable target, local (pelvis-relative) and global (world) tracking while the pelvis
//! moves, and the typed errors.
mod common;
use common::{Rng, sample_joints};
use wbhold_kin::*;

/// Settings of the reachability runs (see the crate README for how they were chosen).
const POSITION_COST: f64 = 1.0;
const ORIENTATION_COST: f64 = 1.0;
const LM_DAMPING: f64 = 0.1;
const POSTURE_COST: f64 = 1e-4;
const DAMPING_COST: f64 = 1e-2;
const DT: f64 = 0.01;

struct Setup {
    cfg: Configuration,
    left: FrameTask,
    right: FrameTask,
    posture: PostureTask,
    damping: DampingTask,
    position: ConfigurationLimit,
    velocity: VelocityLimit,
    solver: IkSolver,
    start: Vec<f64>,
}

fn setup() -> Setup {
    let (model, q0) = common::model_and_start();
    let mut cfg = Configuration::new(&model, &q0).unwrap_or_else(|e| panic!("{e}"));
    let l = cfg.site("left_pinch").unwrap();
    let r = cfg.site("right_pinch").unwrap();
    let frame_task = |cfg: &Configuration, f| {
        FrameTask::new(cfg, f)
            .and_then(|t| t.with_costs(POSITION_COST, ORIENTATION_COST))
            .and_then(|t| t.with_lm_damping(LM_DAMPING))
            .unwrap_or_else(|e| panic!("{e}"))
    };
    Setup {
        left: frame_task(&cfg, l),
        right: frame_task(&cfg, r),
        posture: PostureTask::new(&cfg).with_cost(POSTURE_COST).unwrap(),
        damping: DampingTask::new(&cfg, DAMPING_COST).unwrap(),
        position: ConfigurationLimit::new(&cfg),
        velocity: VelocityLimit::g1(&cfg),
        solver: IkSolver::new(&cfg),
        start: cfg.joint_positions_vec(),
        cfg,
    }
}

fn within_limits(cfg: &Configuration) -> Result<(), String> {
    for j in cfg.joints() {
        let q = cfg.qpos()[j.qpos];
        let [lo, hi] = j.range.expect("limited");
        if !(q.is_finite() && q >= lo && q <= hi) {
            return Err(format!("{} = {q} outside [{lo}, {hi}]", j.name));
        }
    }
    Ok(())
}

fn median(v: &mut [usize]) -> usize {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(0)
}

/// 100 targets for both pinch sites at once: forward kinematics of random in-limit
/// configurations of all 17 joints (5 % of each range kept clear of the limits), each solved
/// from the standing start pose.
fn reachable_targets(s: &mut Setup, opts: &ConvergeOptions) -> (usize, Vec<usize>, f64, f64) {
    let mut rng = Rng::new(2024);
    let (mut ok, mut iters) = (0, Vec::new());
    let (mut max_pos, mut max_rot) = (0.0f64, 0.0f64);
    for i in 0..100 {
        let qt = sample_joints(&s.cfg, &mut rng, 0.05);
        s.cfg.set_joint_positions(&qt).unwrap();
        s.left.set_target_from_configuration(&s.cfg);

        s.right.set_target_from_configuration(&s.cfg);
        s.cfg.set_joint_positions(&s.start).unwrap();
        let mut violation = None;
        let report = s
            .solver
            .converge_with(
                &mut s.cfg,
                &mut [&mut s.left, &mut s.right, &mut s.posture, &mut s.damping],
                &[&s.position, &s.velocity],
                opts,
                |cfg, _| {
                    if violation.is_none() {
                        violation = within_limits(cfg).err();
                    }
                },
            )
            .unwrap_or_else(|e| panic!("target {i}: {e}"));
        assert_eq!(
            violation, None,
            "target {i}: joint limit violated along the way"
        );
        within_limits(&s.cfg).unwrap();
        assert!(report.position_error.is_finite() && report.orientation_error.is_finite());
        let el = s.left.frame_error().expect("evaluated");
        let er = s.right.frame_error().expect("evaluated");
        let pos = el.position.unwrap().max(er.position.unwrap());
        let rot = el.orientation.unwrap().max(er.orientation.unwrap());
        assert!((pos - report.position_error).abs() < 1e-12);
        if report.converged() {
            ok += 1;
            iters.push(report.iterations);
            max_pos = max_pos.max(pos);
            max_rot = max_rot.max(rot);
            assert!(pos < 0.5e-3 && rot < 0.5f64.to_radians(), "target {i}");
            assert!(report.iterations <= opts.max_iterations);
        } else {
            println!(
                "  target {i}: {} after {} iterations ({} restarts): {:.1} mm, {:.2}°",
                report.status,
                report.iterations,
                report.restarts,
                pos * 1e3,
                rot.to_degrees()
            );
            assert_ne!(report.status, IkStatus::Converged);
        }
    }
    (ok, iters, max_pos, max_rot)
}

#[test]
fn random_reachable_targets_converge() {
    let mut s = setup();
    // The plain local method (what a real-time loop does, plus step control).
    let local = ConvergeOptions {
        dt: DT,
        max_iterations: 100,
        ..ConvergeOptions::default()
    };
    println!("local descent:");
    let (ok_local, mut it_local, ..) = reachable_targets(&mut s, &local);
    // With random restarts of the joints of the frames still off target.
    let restarts = ConvergeOptions {
        restarts: 30,
        ..local.clone()
    };
    println!("with restarts:");
    let (ok, mut iters, max_pos, max_rot) = reachable_targets(&mut s, &restarts);
    println!(
        "random reachable targets (both pinch sites, 17 joints, ≤ 100 iterations, tolerance \
         0.1 mm / 0.057°):\n  local: {ok_local}/100 converged, median {} iterations\n  \
         restarts: {ok}/100 converged, median {} iterations, max {}, worst converged error \
         {:.3} mm / {:.3}°",
        median(&mut it_local),
        median(&mut iters),
        iters.last().copied().unwrap_or(0),
        max_pos * 1e3,
        max_rot.to_degrees()
    );
    // Measured 76/100 (local) and 94/100 (restarts); the failures are local optima against
    // joint limits, different IK branches than the sampled configuration (see the README).
    // These bounds catch regressions.
    assert!(ok_local >= 70, "local {ok_local}/100");
    assert!(ok >= 90, "with restarts {ok}/100");
    assert!(median(&mut iters) <= 15);
}

/// 100 single-site targets (50 per pinch site, alternating): the site pose of a random in-limit
/// configuration, solved for that site alone (6-D task on its arm + waist), from the start pose,
/// with the tolerances (0.5 mm, 0.5°) and at most 100 iterations.
#[test]
fn random_reachable_single_site_targets_all_converge() {
    let mut s = setup();
    let opts = ConvergeOptions {
        dt: DT,
        max_iterations: 100,
        position_tolerance: 0.5e-3,
        orientation_tolerance: 0.5f64.to_radians(),
        restarts: 30,
        ..ConvergeOptions::default()
    };
    let mut rng = Rng::new(7);
    let (mut ok, mut iters) = (0, Vec::new());
    let mut worst: (f64, f64) = (0.0, 0.0);
    for i in 0..100 {
        let qt = sample_joints(&s.cfg, &mut rng, 0.05);
        s.cfg.set_joint_positions(&qt).unwrap();
        let task = if i % 2 == 0 {
            &mut s.left
        } else {
            &mut s.right
        };
        task.set_target_from_configuration(&s.cfg);
        s.cfg.set_joint_positions(&s.start).unwrap();
        let mut violation = None;
        let report = s
            .solver
            .converge_with(
                &mut s.cfg,
                &mut [task, &mut s.posture, &mut s.damping],
                &[&s.position, &s.velocity],
                &opts,
                |cfg, _| {
                    if violation.is_none() {
                        violation = within_limits(cfg).err();
                    }
                },
            )
            .unwrap_or_else(|e| panic!("target {i}: {e}"));
        assert_eq!(
            violation, None,
            "target {i}: joint limit violated along the way"
        );
        if report.converged() {
            ok += 1;
            iters.push(report.iterations);
            worst.0 = worst.0.max(report.position_error);
            worst.1 = worst.1.max(report.orientation_error);
        } else {
            println!(
                "  target {i}: {} ({:.2} mm)",
                report.status,
                report.position_error * 1e3
            );
        }
    }
    println!(
        "single-site targets: {ok}/100 converged, median {} iterations, worst {:.3} mm / {:.3}°",
        median(&mut iters),
        worst.0 * 1e3,
        worst.1.to_degrees()
    );
    assert_eq!(ok, 100);
    assert!(worst.0 < 0.5e-3 && worst.1 < 0.5f64.to_radians());
}

#[test]
fn unreachable_target_ends_at_the_closest_reachable_pose() {
    let mut s = setup();
    let l = s.left.frame();
    let pelvis = s.cfg.body("pelvis").unwrap();
    // 2 m in front of the pelvis at chest height: far out of reach. Position only.
    let p = s.cfg.pose(pelvis);
    let target = [p.pos[0] + 2.0, p.pos[1] + 0.3, p.pos[2] + 0.3];
    let mut task = FrameTask::new(&s.cfg, l)
        .unwrap()
        .with_costs(1.0, 0.0)
        .unwrap();
    task.set_target(Pose::from_pos(target)).unwrap();
    let opts = ConvergeOptions {
        dt: DT,
        max_iterations: 200,
        ..ConvergeOptions::default()
    };
    let mut violation = None;
    let report = s
        .solver
        .converge_with(
            &mut s.cfg,
            &mut [&mut task, &mut s.posture, &mut s.damping],
            &[&s.position, &s.velocity],
            &opts,
            |cfg, _| {
                if violation.is_none() {
                    violation = within_limits(cfg).err();
                }
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
    println!(
        "unreachable: {} after {} iterations, {:.1} mm short",
        report.status,
        report.iterations,
        report.position_error * 1e3
    );
    assert_eq!(violation, None);
    assert_eq!(report.status, IkStatus::Stalled);
    assert!(report.iterations < 200);
    assert!(report.position_error.is_finite() && report.position_error > 1.0);
    assert!(s.cfg.qpos().iter().all(|v| v.is_finite()));
    assert_eq!(task.frame_error().unwrap().orientation, None);
    // Closest reachable: no random in-limit configuration (of 20 000) gets closer.
    let reached = s.cfg.joint_positions_vec();
    let dist = |cfg: &Configuration| {
        let q = cfg.pose(l).pos;
        ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2) + (q[2] - target[2]).powi(2))
            .sqrt()
    };
    let final_dist = dist(&s.cfg);
    let mut rng = Rng::new(31);
    let mut best = f64::INFINITY;
    for _ in 0..20_000 {
        let q = sample_joints(&s.cfg, &mut rng, 0.0);
        s.cfg.set_joint_positions(&q).unwrap();
        best = best.min(dist(&s.cfg));
    }
    println!("  final distance {final_dist:.4} m, best of 20000 samples {best:.4} m");
    assert!(final_dist <= best + 1e-4, "{final_dist} vs {best}");
    // And it is a stationary point: small joint moves within the limits do not get closer.
    s.cfg.set_joint_positions(&reached).unwrap();
    for k in 0..reached.len() {
        for d in [-1e-3, 1e-3] {
            let mut q = reached.clone();
            let [lo, hi] = s.cfg.joints()[k].range.unwrap();
            q[k] = (q[k] + d).clamp(lo, hi);
            s.cfg.set_joint_positions(&q).unwrap();
            assert!(dist(&s.cfg) >= final_dist - 1e-5, "joint {k} {d}");
        }
    }
}

#[test]
fn joint_limits_are_never_crossed_by_raw_steps() {
    // Real-time use: full solve + integrate steps, no step control. A posture target beyond
    // the elbow's and a shoulder's limits pulls them against the limits.
    let mut s = setup();
    let elbow = s.cfg.joint_index("left_elbow_joint").unwrap();
    let roll = s.cfg.joint_index("right_shoulder_roll_joint").unwrap();
    let mut target = s.start.clone();
    target[elbow] = 5.0;
    target[roll] = -5.0;
    let mut posture = PostureTask::new(&s.cfg).with_cost(1.0).unwrap();
    posture.set_target(&target).unwrap();
    let mut v = vec![0.0; s.cfg.dim()];
    let dt = 0.002;
    let vmax = s.velocity.max_velocity().to_vec();
    for step in 0..2000 {
        s.solver
            .solve(
                &s.cfg,
                &mut [&mut posture],
                &[&s.position, &s.velocity],
                dt,
                &mut v,
            )
            .unwrap_or_else(|e| panic!("step {step}: {e}"));
        for k in 0..v.len() {
            assert!(
                v[k].abs() <= vmax[k] * (1.0 + 1e-12),
                "velocity limit, joint {k}"
            );
        }
        s.cfg.integrate(&v, dt).unwrap();
        within_limits(&s.cfg).unwrap_or_else(|e| panic!("step {step}: {e}"));
    }
    let q = s.cfg.joint_positions_vec();
    let [_, elbow_hi] = s.cfg.joints()[elbow].range.unwrap();
    let [roll_lo, _] = s.cfg.joints()[roll].range.unwrap();
    assert!(
        elbow_hi - q[elbow] < 1e-6 && q[elbow] <= elbow_hi,
        "{}",
        q[elbow]
    );
    assert!(
        q[roll] - roll_lo < 1e-6 && q[roll] >= roll_lo,
        "{}",
        q[roll]
    );
    // With a margin the joints stop that far from the limits. (Adding the velocity limit here
    // would be infeasible: the margin wants 0.095 rad back in one step, the elbow may move
    // 0.074; that is the typed error tested in `bad_inputs_are_typed_errors`.)
    let margin = ConfigurationLimit::new(&s.cfg).with_margin(0.1).unwrap();
    for _ in 0..2000 {
        s.solver
            .solve(&s.cfg, &mut [&mut posture], &[&margin], dt, &mut v)
            .unwrap();
        s.cfg.integrate(&v, dt).unwrap();
        within_limits(&s.cfg).unwrap();
    }
    let q = s.cfg.joint_positions_vec();
    assert!((elbow_hi - 0.1 - q[elbow]).abs() < 1e-6, "{}", q[elbow]);
}

/// A pose for the left pinch site reachable from the start, in front of the robot.
fn reachable_left_target(s: &mut Setup) -> Pose {
    let l = s.left.frame();
    let mut q = s.start.clone();
    let k = |name: &str| s.cfg.joint_index(name).unwrap();
    q[k("left_shoulder_pitch_joint")] = -0.6;
    q[k("left_shoulder_roll_joint")] = 0.3;
    q[k("left_elbow_joint")] = 0.2;
    q[k("left_wrist_pitch_joint")] = 0.3;
    s.cfg.set_joint_positions(&q).unwrap();
    let pose = s.cfg.pose(l);
    s.cfg.set_joint_positions(&s.start).unwrap();
    pose
}

fn base_moved(q: &[f64], dx: [f64; 3], yaw: f64) -> Vec<f64> {
    let mut q = q.to_vec();
    for k in 0..3 {
        q[k] += dx[k];
    }
    let (s, c) = (0.5 * yaw).sin_cos();
    q[3..7].copy_from_slice(&[c, 0.0, 0.0, s]);
    q
}

#[test]
fn local_mode_keeps_the_target_fixed_to_the_pelvis() {
    let mut s = setup();
    let l = s.left.frame();
    let pelvis = s.cfg.body("pelvis").unwrap();
    let world_target = reachable_left_target(&mut s);
    let start_pelvis = s.cfg.pose(pelvis);
    let rel_target = world_target.relative_to(&start_pelvis);
    let mut task = RelativeFrameTask::new(&s.cfg, l, pelvis)
        .and_then(|t| t.with_lm_damping(LM_DAMPING))
        .unwrap();
    task.set_target(rel_target).unwrap();
    let opts = ConvergeOptions {
        dt: DT,
        ..ConvergeOptions::default()
    };
    let full_q = s.cfg.qpos().to_vec();
    let solve = |s: &mut Setup, task: &mut RelativeFrameTask| {
        s.solver
            .converge(
                &mut s.cfg,
                &mut [task, &mut s.posture, &mut s.damping],
                &[&s.position, &s.velocity],
                &opts,
            )
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let first = solve(&mut s, &mut task);
    assert!(first.converged(), "{first:?}");
    let joints = s.cfg.joint_positions_vec();
    for (i, (dx, yaw)) in [
        ([0.2, -0.1, 0.0], 0.5),
        ([-0.5, 0.4, -0.05], -1.2),
        ([1.0, 1.0, 0.02], 3.0),
    ]
    .into_iter()
    .enumerate()
    {
        // The pelvis moves (the measured floating base); the IK re-solves.
        s.cfg.set_held(&base_moved(&full_q, dx, yaw)).unwrap();
        let report = solve(&mut s, &mut task);
        assert!(report.converged(), "move {i}: {report:?}");
        // Already there: the target moved with the pelvis, nothing to do.
        assert_eq!(report.iterations, 0, "move {i}");
        let rel = s.cfg.pose(l).relative_to(&s.cfg.pose(pelvis));
        let (dp, da) = rel.distance(&rel_target);
        assert!(
            dp < 0.5e-3 && da < 0.5f64.to_radians(),
            "move {i}: {dp} {da}"
        );
        let (world_dp, _) = s.cfg.pose(l).distance(&world_target);
        assert!(
            world_dp > 0.1,
            "move {i}: the world pose moved with the pelvis"
        );
        assert_eq!(s.cfg.joint_positions_vec(), joints);
    }
}

#[test]
fn global_mode_keeps_a_world_fixed_target() {
    let mut s = setup();
    let l = s.left.frame();
    let world_target = reachable_left_target(&mut s);
    let mut task = FrameTask::new(&s.cfg, l)
        .and_then(|t| t.with_lm_damping(LM_DAMPING))
        .unwrap();
    task.set_target(world_target).unwrap();
    let opts = ConvergeOptions {
        dt: DT,
        ..ConvergeOptions::default()
    };
    let full_q = s.cfg.qpos().to_vec();
    let mut previous = None;
    for (i, (dx, yaw)) in [
        ([0.0; 3], 0.0),
        ([0.03, -0.02, 0.0], 0.1),
        ([-0.05, 0.05, -0.02], -0.15),
    ]
    .into_iter()
    .enumerate()
    {
        s.cfg.set_held(&base_moved(&full_q, dx, yaw)).unwrap();
        let report = s
            .solver
            .converge(
                &mut s.cfg,
                &mut [&mut task, &mut s.posture, &mut s.damping],
                &[&s.position, &s.velocity],
                &opts,
            )
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(report.converged(), "move {i}: {report:?}");
        let (dp, da) = s.cfg.pose(l).distance(&world_target);
        assert!(
            dp < 0.5e-3 && da < 0.5f64.to_radians(),
            "move {i}: {dp} {da}"
        );
        // The pelvis did move, so the joints had to change to hold the world pose.
        let joints = s.cfg.joint_positions_vec();
        if let Some(prev) = previous.replace(joints.clone()) {
            let change = prev
                .iter()
                .zip(&joints)
                .fold(0.0f64, |a, (x, y): (&f64, &f64)| a.max((x - y).abs()));
            assert!(change > 0.01, "move {i}: joints changed by {change}");
            assert!(report.iterations > 0);
        }
    }
}

#[test]
fn torso_relative_task_converges_through_the_waist() {
    // Local mode relative to torso_link: the root moves with the waist, an IK variable.
    let mut s = setup();
    let r = s.right.frame();
    let torso = s.cfg.body("torso_link").unwrap();
    let mut rng = Rng::new(41);
    let qt = sample_joints(&s.cfg, &mut rng, 0.2);
    s.cfg.set_joint_positions(&qt).unwrap();
    let mut task = RelativeFrameTask::new(&s.cfg, r, torso)
        .and_then(|t| t.with_lm_damping(LM_DAMPING))
        .unwrap();
    task.set_target_from_configuration(&s.cfg);
    let target = *task.target().unwrap();
    s.cfg.set_joint_positions(&s.start).unwrap();
    let report = s
        .solver
        .converge(
            &mut s.cfg,
            &mut [&mut task, &mut s.posture, &mut s.damping],
            &[&s.position, &s.velocity],
            &ConvergeOptions {
                dt: DT,
                ..ConvergeOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(report.converged(), "{report:?}");
    let (dp, da) = s
        .cfg
        .pose(r)
        .relative_to(&s.cfg.pose(torso))
        .distance(&target);
    assert!(dp < 0.5e-3 && da < 0.5f64.to_radians());
}

#[test]
fn one_shot_solve_and_integrate_reduce_the_error() {
    let mut s = setup();
    let target = reachable_left_target(&mut s);
    s.left.set_target(target).unwrap();
    let l = s.left.frame();
    let dt = 0.01;
    let mut errors = Vec::new();
    for _ in 0..5 {
        let v = solve(
            &s.cfg,
            &mut [&mut s.left, &mut s.posture, &mut s.damping],
            &[&s.position, &s.velocity],
            dt,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(v.len(), 17);
        errors.push(s.cfg.pose(l).distance(&target).0);
        integrate(&mut s.cfg, &v, dt).unwrap();
    }
    errors.push(s.cfg.pose(l).distance(&target).0);
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    // The right arm has no task: only the posture holds it, so it does not move.
    let k = s.cfg.joint_index("right_elbow_joint").unwrap();
    assert!((s.cfg.joint_positions_vec()[k] - s.start[k]).abs() < 1e-6);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut s = setup();
    let l = s.left.frame();
    let (model, q0) = common::model_and_start();
    // A task without a target.
    let mut untargeted = FrameTask::new(&s.cfg, l).unwrap();
    let mut v = vec![0.0; 17];
    let err = s
        .solver
        .solve(&s.cfg, &mut [&mut untargeted], &[], 0.01, &mut v)
        .unwrap_err();
    assert!(
        matches!(err, IkError::NoTarget(ref f) if f.contains("left_pinch")),
        "{err}"
    );
    // Only a 6-row task and no regularisation: the QP is singular.
    s.left.set_target(s.cfg.pose(l)).unwrap();
    s.solver.regularization = 0.0;
    let err = s
        .solver
        .solve(&s.cfg, &mut [&mut s.left], &[], 0.01, &mut v)
        .unwrap_err();
    assert!(
        matches!(err, IkError::Qp(QpError::IllConditioned { .. })),
        "{err}"
    );
    s.solver.regularization = 1e-10;
    // A joint far outside its range with a tight velocity limit: no step satisfies both.
    let elbow = s.cfg.joint_index("left_elbow_joint").unwrap();
    let mut q = s.start.clone();
    q[elbow] = 3.0;
    s.cfg.set_joint_positions(&q).unwrap();
    let slow = VelocityLimit::new(&s.cfg, &[("left_elbow_joint", 1.0)]).unwrap();
    let err = s
        .solver
        .solve(
            &s.cfg,
            &mut [&mut s.posture],
            &[&s.position, &slow],
            0.01,
            &mut v,
        )
        .unwrap_err();
    assert!(
        matches!(err, IkError::InfeasibleLimits { ref joint, .. } if joint == "left_elbow_joint"),
        "{err}"
    );
    // …while the position limit alone pulls it back in.
    s.solver
        .solve(&s.cfg, &mut [&mut s.posture], &[&s.position], 0.01, &mut v)
        .unwrap();
    assert!(v[elbow] < 0.0);
    // Bad values are refused where they enter.
    assert!(matches!(
        s.left.set_target(Pose::from_pos([f64::NAN, 0.0, 0.0])),
        Err(IkError::NonFinite { .. })
    ));
    assert!(matches!(
        Pose::from_pos_quat([0.0; 3], [0.0; 4]),
        Err(IkError::BadQuaternion(_))
    ));
    assert!(matches!(
        s.cfg.integrate(&[f64::NAN; 17], 0.01),
        Err(IkError::NonFinite { .. })
    ));
    assert!(matches!(
        s.cfg.set_qpos(&q0[..10]),
        Err(IkError::Dimension { .. })
    ));
    assert!(matches!(
        s.left.set_gain(1.5),
        Err(IkError::Parameter { .. })
    ));
    assert!(matches!(
        s.solver
            .solve(&s.cfg, &mut [&mut s.posture], &[], 0.0, &mut v),
        Err(IkError::Parameter { name: "dt", .. })
    ));
    assert!(matches!(s.cfg.site("no_such_site"), Err(IkError::Sim(_))));
    assert!(matches!(
        Configuration::with_joints(&model, &q0, &["left_elbow_joint", "left_elbow_joint"]),
        Err(IkError::DuplicateJoint(_))
    ));
    assert!(matches!(
        Configuration::with_joints(&model, &q0, &["floating_base_joint"]),
        Err(IkError::NotScalarJoint(_))
    ));
    assert!(matches!(
        Configuration::with_joints(&model, &q0, &[]),
        Err(IkError::EmptyJointSet)
    ));
    assert!(matches!(
        VelocityLimit::new(&s.cfg, &[("left_knee_joint", 1.0)]),
        Err(IkError::NotAnIkJoint(_))
    ));
    assert!(matches!(
        ConfigurationLimit::new(&s.cfg).with_margin(0.6),
        Err(IkError::EmptyRange { .. })
    ));
    // A frame of another configuration (with more frames registered) is refused.
    let mut other = Configuration::new(&model, &q0).unwrap();
    for name in ["left_pinch", "right_pinch"] {
        other.site(name).unwrap();
    }
    let extra = other.body("torso_link").unwrap();
    let fresh = Configuration::new(&model, &q0).unwrap();
    assert!(matches!(
        FrameTask::new(&fresh, extra),
        Err(IkError::UnknownFrame)
    ));
}

#[test]
fn both_backends_converge_to_the_same_solution() {
    let mut s = setup();
    let target = reachable_left_target(&mut s);
    let mut results = Vec::new();
    for backend in [Backend::Chain, Backend::MjData] {
        let mut cfg = s.cfg.clone();
        cfg.set_backend(backend);
        cfg.set_joint_positions(&s.start).unwrap();
        let mut task = FrameTask::new(&cfg, s.left.frame()).unwrap();
        task.set_target(target).unwrap();
        let mut posture = PostureTask::new(&cfg).with_cost(POSTURE_COST).unwrap();
        let report = IkSolver::new(&cfg)
            .converge(
                &mut cfg,
                &mut [&mut task, &mut posture],
                &[&s.position, &s.velocity],
                &ConvergeOptions::default(),
            )
            .unwrap();
        assert!(report.converged());
        results.push((report.iterations, cfg.joint_positions_vec()));
    }
    assert_eq!(results[0].0, results[1].0);
    for (a, b) in results[0].1.iter().zip(&results[1].1) {
        assert!((a - b).abs() < 1e-9);
    }
}
