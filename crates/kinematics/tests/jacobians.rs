//! Jacobians on the real composed model (stand task scene, robot standing): the product-of-
//! exponentials backend against MuJoCo's, both against finite differences of MuJoCo's forward
//! kinematics, and the tasks' Jacobians against finite differences of their errors.
mod common;
use common::{Rng, mul_transpose, sample_joints, small_rotation_vector};
use wbhold_kin::*;
use wbhold_sim::Kinematics;

const FRAMES: [(&str, bool); 4] = [
    ("left_pinch", true),
    ("right_pinch", true),
    ("torso_link", false),
    ("pelvis", false),
];

fn register(cfg: &mut Configuration) -> Vec<Frame> {
    FRAMES
        .iter()
        .map(|(name, site)| {
            if *site {
                cfg.site(name)
            } else {
                cfg.body(name)
            }
            .unwrap_or_else(|e| panic!("{e}"))
        })
        .collect()
}

fn jac(cfg: &Configuration, frame: Frame) -> (Vec<f64>, Vec<f64>) {
    let n = cfg.dim();
    let mut s = JacobianScratch::new(cfg.nv());
    let (mut lin, mut ang) = (vec![0.0; 3 * n], vec![0.0; 3 * n]);
    cfg.frame_jacobian(frame, &mut s, &mut lin, &mut ang);
    (lin, ang)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Moves the floating base (free joint at qpos[0..7]) by a translation and a yaw/roll.
fn moved_base(q: &[f64], dx: [f64; 3], yaw: f64, roll: f64) -> Vec<f64> {
    let mut q = q.to_vec();
    for k in 0..3 {
        q[k] += dx[k];
    }
    let (sy, cy) = (0.5 * yaw).sin_cos();
    let (sr, cr) = (0.5 * roll).sin_cos();
    // yaw about z then roll about x: q = q_yaw ⊗ q_roll
    q[3..7].copy_from_slice(&[cy * cr, cy * sr, sy * sr, sy * cr]);
    q
}

#[test]
fn chain_backend_matches_mujoco_kinematics() {
    let (model, q0) = common::model_and_start();
    let mut chain = Configuration::new(&model, &q0).unwrap_or_else(|e| panic!("{e}"));
    let frames = register(&mut chain);
    let mut mj = chain.clone();
    mj.set_backend(Backend::MjData);
    let mut rng = Rng::new(21);
    let mut worst = (0.0f64, 0.0f64);
    for trial in 0..30 {
        // Every few trials the held dofs move too (base pose), which re-references the chain.
        if trial % 5 == 4 {
            let q = moved_base(&q0, [0.3, -0.2, 0.05], 0.3 * trial as f64, 0.05);
            chain.set_held(&q).unwrap();
            mj.set_held(&q).unwrap();
        }
        let q = sample_joints(&chain, &mut rng, 0.0);
        chain.set_joint_positions(&q).unwrap();
        mj.set_joint_positions(&q).unwrap();
        for &f in &frames {
            let (a, b) = (chain.pose(f), mj.pose(f));
            worst.0 = worst
                .0
                .max(max_diff(&a.pos, &b.pos))
                .max(max_diff(&a.rot, &b.rot));
            let (la, aa) = jac(&chain, f);
            let (lb, ab) = jac(&mj, f);
            worst.1 = worst.1.max(max_diff(&la, &lb)).max(max_diff(&aa, &ab));
        }
    }
    println!(
        "chain vs MjData: pose {:.1e}, Jacobian {:.1e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
    // The frames' IK joints: 10 for each pinch site (waist + arm), 3 for the torso, 0 for the
    // pelvis.
    let counts: Vec<usize> = frames
        .iter()
        .map(|&f| chain.frame_joints(f).len())
        .collect();
    assert_eq!(counts, [10, 10, 3, 0]);
}

#[test]
fn frame_jacobians_match_finite_differences_of_mujoco() {
    let (model, q0) = common::model_and_start();
    let mut cfg = Configuration::new(&model, &q0).unwrap_or_else(|e| panic!("{e}"));
    let frames = register(&mut cfg);
    let mut mjcfg = cfg.clone();
    mjcfg.set_backend(Backend::MjData);
    // Plain MuJoCo forward kinematics for the differences.
    let mut kin = Kinematics::new(&model);
    let ids: Vec<(bool, usize)> = FRAMES
        .iter()
        .map(|(name, site)| {
            (
                *site,
                if *site {
                    model.site_id(name).unwrap()
                } else {
                    model.body_id(name).unwrap()
                },
            )
        })
        .collect();
    let pose_of = |kin: &Kinematics, (site, id): (bool, usize)| {
        if site {
            (kin.site_pos(id), kin.site_mat(id))
        } else {
            (kin.body_pos(id), kin.body_mat(id))
        }
    };
    let n = cfg.dim();
    let h = 1e-6;
    let mut rng = Rng::new(22);
    let mut worst = 0.0f64;
    for _ in 0..5 {
        let q = sample_joints(&cfg, &mut rng, 0.02);
        cfg.set_joint_positions(&q).unwrap();
        mjcfg.set_joint_positions(&q).unwrap();
        let mut qpos = cfg.qpos().to_vec();
        for (fi, &f) in frames.iter().enumerate() {
            let (lin, ang) = jac(&cfg, f);
            let (lin_mj, ang_mj) = jac(&mjcfg, f);
            for (k, j) in cfg.joints().iter().enumerate() {
                let q0 = qpos[j.qpos];
                qpos[j.qpos] = q0 + h;
                kin.qpos_mut().copy_from_slice(&qpos);
                kin.update();
                let (pp, rp) = pose_of(&kin, ids[fi]);
                qpos[j.qpos] = q0 - h;
                kin.qpos_mut().copy_from_slice(&qpos);
                kin.update();
                let (pm, rm) = pose_of(&kin, ids[fi]);
                qpos[j.qpos] = q0;
                let w = small_rotation_vector(&mul_transpose(&rp, &rm));
                for r in 0..3 {
                    let fd_lin = (pp[r] - pm[r]) / (2.0 * h);
                    let fd_ang = w[r] / (2.0 * h);
                    for (l, a) in [(&lin, &ang), (&lin_mj, &ang_mj)] {
                        let e = (l[r * n + k] - fd_lin)
                            .abs()
                            .max((a[r * n + k] - fd_ang).abs());
                        assert!(
                            e < 1e-6,
                            "{} d/d{}: row {r} error {e:e}",
                            FRAMES[fi].0,
                            j.name
                        );
                        worst = worst.max(e);
                    }
                }
            }
        }
    }
    println!("frame Jacobians vs finite differences: max error {worst:.1e}");
}

#[test]
fn task_jacobians_match_finite_differences_of_task_errors() {
    let (model, q0) = common::model_and_start();
    let mut cfg = Configuration::new(&model, &q0).unwrap_or_else(|e| panic!("{e}"));
    let l = cfg.site("left_pinch").unwrap();
    let r = cfg.site("right_pinch").unwrap();
    let pelvis = cfg.body("pelvis").unwrap();
    let torso = cfg.body("torso_link").unwrap();
    let n = cfg.dim();
    let mut rng = Rng::new(23);
    // Targets: poses of random configurations (large position and orientation errors).
    let targets: Vec<Vec<f64>> = (0..4)
        .map(|_| sample_joints(&cfg, &mut rng, 0.05))
        .collect();
    let mut tasks: Vec<(String, Box<dyn Task>)> = Vec::new();
    for (i, qt) in targets.iter().enumerate() {
        cfg.set_joint_positions(qt).unwrap();
        let frame = if i % 2 == 0 { l } else { r };
        let mut world = FrameTask::new(&cfg, frame).unwrap();
        world.set_target_from_configuration(&cfg);
        let mut local = RelativeFrameTask::new(&cfg, frame, pelvis).unwrap();
        local.set_target_from_configuration(&cfg);
        let mut torso_rel = RelativeFrameTask::new(&cfg, frame, torso).unwrap();
        torso_rel.set_target_from_configuration(&cfg);
        tasks.push((format!("world {i}"), Box::new(world)));
        tasks.push((format!("pelvis {i}"), Box::new(local)));
        tasks.push((format!("torso {i}"), Box::new(torso_rel)));
    }
    let mut posture = PostureTask::new(&cfg);
    posture.set_target(&targets[0]).unwrap();
    tasks.push(("posture".into(), Box::new(posture)));
    let h = 1e-6;
    let mut worst = 0.0f64;
    let mut max_angle = 0.0f64;
    for _ in 0..4 {
        let q = sample_joints(&cfg, &mut rng, 0.05);
        for (name, task) in tasks.iter_mut() {
            let m = task.dim();
            let (mut e, mut j) = (vec![0.0; m], vec![0.0; m * n]);
            cfg.set_joint_positions(&q).unwrap();
            task.compute(&cfg, &mut e, &mut j)
                .unwrap_or_else(|err| panic!("{err}"));
            if m == 6 {
                max_angle = max_angle.max((e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt());
            }
            let (mut ep, mut em, mut jj) = (vec![0.0; m], vec![0.0; m], vec![0.0; m * n]);
            for k in 0..n {
                let mut qk = q.clone();
                qk[k] += h;
                cfg.set_joint_positions(&qk).unwrap();
                task.compute(&cfg, &mut ep, &mut jj).unwrap();
                qk[k] -= 2.0 * h;
                cfg.set_joint_positions(&qk).unwrap();
                task.compute(&cfg, &mut em, &mut jj).unwrap();
                for row in 0..m {
                    let fd = (ep[row] - em[row]) / (2.0 * h);
                    let err = (fd - j[row * n + k]).abs();
                    assert!(
                        err < 1e-5,
                        "{name}: row {row}, joint {k}: {} vs fd {fd}",
                        j[row * n + k]
                    );
                    worst = worst.max(err);
                }
            }
        }
    }
    println!(
        "task Jacobians vs finite differences: max error {worst:.1e} (orientation errors up to {:.0}°)",
        max_angle.to_degrees()
    );
    // The orientation rows were checked far from the target, where log's Jacobian matters.
    assert!(max_angle > 1.5, "max orientation error {max_angle}");
}

#[test]
fn held_dofs_move_frames_rigidly_with_the_base() {
    let (model, q0) = common::model_and_start();
    let mut cfg = Configuration::new(&model, &q0).unwrap_or_else(|e| panic!("{e}"));
    let l = cfg.site("left_pinch").unwrap();
    let pelvis = cfg.body("pelvis").unwrap();
    let mut rng = Rng::new(24);
    let q = sample_joints(&cfg, &mut rng, 0.05);
    cfg.set_joint_positions(&q).unwrap();
    let rel = cfg.pose(l).relative_to(&cfg.pose(pelvis));
    let world = cfg.pose(l);
    cfg.set_held(&moved_base(&q0, [0.4, 0.1, -0.05], 0.7, 0.1))
        .unwrap();
    // The IK joints are kept, so the pelvis-relative pose is too; the world pose moved.
    assert_eq!(cfg.joint_positions_vec(), q);
    let (dp, da) = cfg.pose(l).relative_to(&cfg.pose(pelvis)).distance(&rel);
    assert!(dp < 1e-12 && da < 1e-9, "{dp} {da}");
    let (dp, _) = cfg.pose(l).distance(&world);
    assert!(dp > 0.1, "{dp}");
}
