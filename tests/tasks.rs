//! Shipped tasks run from the command line as a user runs them (physics; run in release): the
//! outcome each is for, read from the run summary.
mod common;

#[test]
fn place_task_runs_from_the_task_file_and_leaves_the_bottle_upright_on_target() {
    let s = common::run_task_cli("place.toml", "place_task");
    let bottle = &s["objects"][0];
    let pos = common::numbers(&bottle["pos"]);
    // On the table (centre 8 cm above the 0.66 m top) within 3 cm of the target.
    assert!((pos[0] - 0.36).hypot(pos[1] - 0.10) < 0.03, "{pos:?}");
    assert!((pos[2] - 0.74).abs() < 0.01, "{pos:?}");
}

#[test]
fn a_wrist_torso_hold_carries_the_box_five_metres_from_the_task_file() {
    let s = common::run_task_cli("hold_walk.toml", "hold_walk_task");
    let num = common::numbers;
    let pelvis = num(&s["pelvis_end"]);
    let start = num(&s["pelvis_start"]);
    let bx = num(&s["objects"][0]["pos"]);
    // Walked (turned around, then 5 m) and the box came along, up at the torso.
    assert!(
        (pelvis[0] - start[0]).hypot(pelvis[1] - start[1]) > 4.5,
        "{pelvis:?}"
    );
    assert!(
        (bx[0] - pelvis[0]).hypot(bx[1] - pelvis[1]) < 0.25,
        "box {bx:?} pelvis {pelvis:?}"
    );
    assert!(bx[2] > 0.75, "box {bx:?}");
}

/// Seeds of `side_hold.toml` that used to fail, each for its own reason: 3, the wrist came down
/// where the box had been before the torso swayed and knocked it off the shelf; 4, the seeds
/// moved the box off the narrower shelf's outer edge before the robot came; 8, the box was still
/// on the shelf when HOMIE's pelvis sank at the walk's start and was driven into it; 9, the box
/// stood too far ahead of the torso's flat side and the push slid it past the chest; 10, the
/// push dragged a box the seeds had moved 1.9 cm back off the shorter shelf's rear edge.
#[test]
fn a_side_hold_holds_at_the_seeds_that_used_to_drop_the_box() {
    let dir = common::scratch("side_hold_seeds");
    let summary = dir.join("summary.json");
    let run = common::wbhold(&[
        "run",
        common::task_path("side_hold.toml").to_str().unwrap(),
        "--seeds",
        "3,4,8,9,10",
        "--threads",
        "2",
        "--quiet",
        "--out",
        dir.join("logs").to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    for r in v["runs"].as_array().expect("runs") {
        assert_eq!(r["success"], true, "seed {}: {r}", r["seed"]);
    }
    assert_eq!(v["successes"], 5, "{v}");
    assert!(run.status.success());
}

#[test]
fn a_side_hold_keeps_the_box_against_the_torso_side_while_walking_two_metres() {
    let s = common::run_task_cli("side_hold.toml", "side_hold_task");
    let num = common::numbers;
    let pelvis = num(&s["pelvis_end"]);
    let start = num(&s["pelvis_start"]);
    let bx = num(&s["objects"][0]["pos"]);
    // Walked in and on (about 0.3 m + 2 m, less the settling) with the box beside the torso's
    // left side — off its shelf (0.35 m ahead of the start), up at the chest.
    assert!(pelvis[0] - start[0] > 2.0, "{pelvis:?}");
    let rel_y = bx[1] - pelvis[1];
    assert!(
        (0.08..0.25).contains(&rel_y) && (bx[0] - pelvis[0]).abs() < 0.15,
        "box {bx:?} pelvis {pelvis:?}"
    );
    assert!(bx[0] > 1.5 && bx[2] > 0.8, "box {bx:?}");
    assert!(
        s["held"]
            .as_array()
            .is_some_and(|h| h.iter().any(|x| x.to_string().contains("box"))),
        "{}",
        s["held"]
    );
}
