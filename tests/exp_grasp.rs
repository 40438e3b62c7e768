//! `experiment grasp-place` (Table III) on a tiny sweep: sharding + merging, merge refusals, and
//! the physical outcome (physics; run in release).
mod common;
use std::path::PathBuf;
use std::sync::OnceLock;
use wbhold::experiments::grasp_place::{GraspPlaceOptions, GraspPlaceResults, grasp_place, merge};
use wbhold::experiments::shard::Shard;
use wbhold_task::Strategy;

/// 2 trials × 500 g × force: run whole (2 threads) and as 2 shards (1 thread each), merged.
struct Sweep {
    whole: GraspPlaceResults,
    whole_dir: PathBuf,
    shard_dirs: [PathBuf; 2],
    merged: GraspPlaceResults,
    merged_dir: PathBuf,
}

fn sweep() -> &'static Sweep {
    static SWEEP: OnceLock<Sweep> = OnceLock::new();
    SWEEP.get_or_init(|| {
        let task = common::load_task("place.toml");
        let opts = GraspPlaceOptions {
            trials: 2,
            weights_g: vec![500],
            strategies: vec![Strategy::Force],
            seed: 0,
            threads: 2,
            shard: None,
            ..GraspPlaceOptions::default()
        };
        let whole_dir = common::scratch("gp_whole");
        let whole = grasp_place(&task, &opts, &whole_dir).expect("whole run");
        let shard_dirs = [1, 2].map(|k| {
            let dir = common::scratch(&format!("gp_shard{k}"));
            let part = grasp_place(
                &task,
                &GraspPlaceOptions {
                    threads: 1,
                    shard: Some(Shard { k, n: 2 }),
                    ..opts.clone()
                },
                &dir,
            )
            .expect("shard run");
            assert!(!part.complete && part.shard == Some(Shard { k, n: 2 }));
            assert_eq!(part.trials.len(), 1);
            assert_eq!(part.trials[0].job, k - 1);
            dir
        });
        let merged_dir = common::scratch("gp_merged");
        let merged = merge(&shard_dirs, &merged_dir).expect("merge");
        Sweep {
            whole,
            whole_dir,
            shard_dirs,
            merged,
            merged_dir,
        }
    })
}

#[test]
fn shards_merged_equal_the_whole_run() {
    let s = sweep();
    assert!(s.whole.complete && s.merged.complete);
    assert_eq!(s.merged.rows, s.whole.rows);
    assert_eq!(s.merged.trials, s.whole.trials);
    let read = |d: &PathBuf, f: &str| std::fs::read_to_string(d.join(f)).expect(f);
    for f in ["results.json", "results.md", "results.csv"] {
        assert_eq!(read(&s.merged_dir, f), read(&s.whole_dir, f), "{f}");
    }
    assert!(s.merged_dir.join("success.png").exists());
    let json: serde_json::Value =
        serde_json::from_str(&read(&s.merged_dir, "results.json")).unwrap();
    let row = &json["rows"][0];
    for k in ["grasp_ok", "grasp_n", "place_ok", "place_n"] {
        assert!(row[k].is_u64(), "{k}: {row}");
    }
    assert_eq!(row["strategy"], "force");
    assert_eq!(row["weight_g"], 500);
}

#[test]
fn force_grasps_succeed_at_500_g() {
    let s = sweep();
    let r = &s.whole.rows[0];
    for t in &s.whole.trials {
        eprintln!(
            "trial {} at ({:.3}, {:.3}): grasp {} place {} {:?}",
            t.trial, t.start[0], t.start[1], t.grasp_ok, t.place_ok, t.reason
        );
    }
    assert_eq!((r.grasp_ok, r.grasp_n), (2, 2), "{r:?}");
    assert_eq!(r.place_n, r.grasp_ok);
}

#[test]
fn merge_refuses_mismatched_overlapping_or_incomplete_shards() {
    let s = sweep();
    let [a, b] = &s.shard_dirs;
    let err = |dirs: &[PathBuf]| -> String {
        match merge(dirs, &common::scratch("gp_bad_out")) {
            Ok(_) => panic!("merged {dirs:?}"),
            Err(e) => e.to_string(),
        }
    };
    let e = err(&[a.clone(), a.clone()]);
    assert!(e.contains("overlapping"), "{e}");
    let e = err(std::slice::from_ref(a));
    assert!(e.contains("missing jobs: 1 of 2"), "{e}");
    // Shard 2 of another seed.
    let other = common::scratch("gp_other_seed");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("results.json")).unwrap()).unwrap();
    v["config"]["seed"] = 1.into();
    std::fs::write(other.join("results.json"), v.to_string()).unwrap();
    let e = err(&[a.clone(), other.clone()]);
    assert!(
        e.contains("different configurations") && e.contains("seed 0 vs 1"),
        "{e}"
    );
    // Another experiment's result, a folder without a result, garbage.
    let circle = common::scratch("gp_circle");
    std::fs::write(circle.join("results.json"), r#"{"circle": {}}"#).unwrap();
    assert!(err(&[a.clone(), circle.clone()]).contains("not a `grasp-place` result"));
    let empty = common::scratch("gp_empty");
    assert!(err(std::slice::from_ref(&empty)).contains("results.json"));
    std::fs::write(empty.join("results.json"), "{not json").unwrap();
    assert!(err(std::slice::from_ref(&empty)).contains("not JSON"));
    // The CLI reports it as an error (exit 2), never a panic.
    let out = common::wbhold(&[
        "report",
        "merge",
        a.to_str().unwrap(),
        other.to_str().unwrap(),
        "--out",
        common::scratch("gp_cli_out").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("different configurations") && !stderr.contains("panicked"),
        "{stderr}"
    );
    let out = common::wbhold(&[
        "experiment",
        "grasp-place",
        "--shard",
        "3/2",
        "--out",
        common::scratch("gp_cli_bad").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shard must be K/N"));
}
