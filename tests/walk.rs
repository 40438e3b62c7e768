//! Walking through the task sequencer: stand → HOMIE walks a distance → hold → stand.
mod common;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wbhold_runtime::{RunOptions, run_task};

#[test]
fn homie_walks_five_metres_and_hands_back_to_the_standing_controller() {
    let task = common::load_task("walk.toml");
    let dir = common::scratch("walk_task");
    let opts = RunOptions {
        task_path: common::task_path("walk.toml"),
        mcap: Some(dir.join("walk.mcap")),
        seed: None,
        duration: None,
        progress: false,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let s = run_task(&task, &opts).expect("walk task runs");
    assert!(s.success && !s.fell, "{}", s.render());
    let walk = &s.steps[1];
    assert_eq!(walk.kind, "walk");
    let walked = (s.pelvis_end[0] - s.pelvis_start[0]).hypot(s.pelvis_end[1] - s.pelvis_start[1]);
    assert!(walked > 5.0, "walked {walked:.2} m");
    // 5 m at 0.5 m/s: about 10 s (a generous band: the policy tracks within ~0.05 m/s).
    let t = walk.end_s.unwrap() - walk.start_s;
    assert!((8.0..13.0).contains(&t), "5 m took {t:.1} s");
    // Straight ahead: little lateral drift.
    assert!(
        (s.pelvis_end[1] - s.pelvis_start[1]).abs() < 0.5,
        "lateral drift {:.2} m",
        s.pelvis_end[1]
    );
    // The last step is the standing controller again, and it stands.
    assert_eq!(s.steps[3].kind, "stand");
    assert!(s.steps[3].ok);
    common::validate_mcap_py(&dir.join("walk.mcap"));
}

#[test]
fn velocity_experiment_walks_on_a_bare_floor_and_the_tracker_removes_the_loads_bias() {
    use wbhold::experiments::velocity::{VelocityOptions, velocity};
    // stand.toml has a table 0.55 m ahead: the experiment must leave it out (with it, 2 kg
    // stalled against its edge after 0.6 m).
    let task = common::load_task("stand.toml");
    let out = common::scratch("exp_velocity");
    let opts = VelocityOptions {
        loads: vec![0.0, 2.0],
        threads: 2,
        ..VelocityOptions::default()
    };
    let rows = velocity(&task, &opts, &out).expect("velocity experiment");
    assert_eq!(rows.len(), 4, "open and tracked per load");
    for r in &rows {
        eprintln!(
            "{} kg tracked {}: mean vx {:.3}, Δvx {:.4}, per-sample {:.4}, pitch {:.3}, {:.1} m",
            r.kg, r.tracked, r.mean_vx, r.mean_dvx, r.dvx, r.pitch, r.distance
        );
        assert!(!r.fell, "{} kg fell", r.kg);
        assert!(
            r.distance >= 8.0,
            "{} kg walked {:.1} m in 10 s",
            r.kg,
            r.distance
        );
        if r.tracked {
            assert!(
                r.mean_dvx <= 0.03,
                "tracked {} kg: Δvx {:.4}",
                r.kg,
                r.mean_dvx
            );
        }
    }
    let open = |kg: f64| rows.iter().find(|r| r.kg == kg && !r.tracked).unwrap();
    assert!(
        (open(0.0).mean_vx - 1.0).abs() < 0.05,
        "unloaded {:.3}",
        open(0.0).mean_vx
    );
    assert!(open(0.0).dvx < 0.06, "per-sample Δvx {:.4}", open(0.0).dvx);
    // Open loop, the load speeds the robot up (the paper's trend) as the pelvis pitches forward.
    assert!(open(2.0).mean_vx > open(0.0).mean_vx + 0.1);
    assert!(open(2.0).pitch > open(0.0).pitch + 0.05);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["policy"], "homie");
    assert_eq!(json["walks"][0]["kg"], 0.0);
    assert_eq!(json["walks"][1]["tracked"], true);
    assert!(out.join("velocity.png").exists());
}

#[test]
fn a_walk_started_from_standing_with_load_in_the_grippers_does_not_fall() {
    use wbhold::experiments::velocity::{VelocityOptions, velocity};
    let task = common::load_task("walk.toml");
    let out = common::scratch("exp_velocity_stand");
    let opts = VelocityOptions {
        loads: vec![0.5, 1.0, 2.0],
        stand_s: 2.0,
        tracked: false,
        threads: 2,
        ..VelocityOptions::default()
    };
    let rows = velocity(&task, &opts, &out).expect("velocity experiment");
    for r in &rows {
        eprintln!(
            "{} kg after standing: {:.1} m, mean vx {:.3}",
            r.kg, r.distance, r.mean_vx
        );
        assert!(!r.fell, "{} kg: the walk start fell", r.kg);
        assert!(r.distance >= 5.0, "{} kg walked {:.1} m", r.kg, r.distance);
    }
}

/// Runs a walk step and returns the mean forward velocity over its last 4 s.
fn mean_walk_velocity(track: bool) -> f64 {
    use wbhold_runtime::{Runner, StopReason};
    let src = format!(
        "[task]\nname = \"tracked\"\n[[steps]]\nkind = \"walk\"\nvx = 0.5\nduration = 10.0\n\
         track_velocity = {track}\n"
    );
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("t.toml")).unwrap();
    let robot = wbhold_robot::Robot::new(&common::assets(), &task).unwrap();
    let mut runner = Runner::new(robot, wbhold_behavior::Sequencer::new(&task.steps));
    let (mut sum, mut n) = (0.0, 0);
    loop {
        match runner.step(false, false).unwrap() {
            None => {}
            Some(StopReason::Completed) => break,
            Some(other) => panic!("the walk stopped: {other:?}"),
        }
        let r = runner.robot();
        if r.time() > 6.0 {
            sum += r.planar_velocity()[0];
            n += 1;
        }
    }
    sum / n as f64
}

#[test]
fn a_walk_step_with_track_velocity_walks_at_the_commanded_mean_speed() {
    let open = mean_walk_velocity(false);
    let tracked = mean_walk_velocity(true);
    eprintln!("vx 0.5: open loop {open:.4}, tracked {tracked:.4}");
    assert!((tracked - 0.5).abs() < 0.01, "tracked {tracked:.4}");
    assert!((tracked - 0.5).abs() < (open - 0.5).abs(), "open {open:.4}");
}
