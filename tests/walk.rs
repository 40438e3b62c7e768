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
fn velocity_experiment_tracks_one_metre_per_second_unloaded() {
    let task = common::load_task("stand.toml");
    let out = common::scratch("exp_velocity");
    let rows = wbhold::experiments::velocity::velocity(
        &task,
        wbhold_task::PolicyName::Homie,
        wbhold_control::Variant::Full,
        &[0.0],
        1,
        &out,
    )
    .expect("velocity experiment");
    let r = &rows[0];
    eprintln!(
        "unloaded: mean vx {:.3}, dvx {:.4}, dvy {:.4}",
        r.mean_vx, r.dvx, r.dvy
    );
    assert!(!r.fell);
    assert!((r.mean_vx - 1.0).abs() < 0.1, "mean vx {:.3}", r.mean_vx);
    assert!(r.dvx < 0.06, "dvx {:.4}", r.dvx);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["policy"], "homie");
    assert_eq!(json["loads"][0]["kg"], 0.0);
    assert!(out.join("velocity.png").exists());
}
