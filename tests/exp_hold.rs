//! `experiment hold-walk` (Table IV, Fig. 7) on a short sweep: the physical outcome of both
//! strategies, Fig. 7's data, sharding + merging (physics; run in release).
mod common;
use std::sync::OnceLock;
use wbhold::experiments::hold_walk::{
    HoldTask, HoldWalkOptions, HoldWalkResults, hold_walk, merge,
};
use wbhold::experiments::shard::Shard;
use wbhold_behavior::HoldKind;
use wbhold_task::Strategy;

/// The distance cap of the short sweep (m).
const CAP: f64 = 3.0;

/// 500 g, force and position, walking at most 3 m: whole (2 threads) and as 2 shards, merged.
struct Sweep {
    whole: HoldWalkResults,
    whole_dir: std::path::PathBuf,
    merged: HoldWalkResults,
}

fn sweep() -> &'static Sweep {
    static SWEEP: OnceLock<Sweep> = OnceLock::new();
    SWEEP.get_or_init(|| {
        let tasks = [HoldTask {
            hold: HoldKind::WristTorso,
            task: common::load_task("hold_walk.toml"),
            name: "hold_walk.toml".into(),
        }];
        let opts = HoldWalkOptions {
            weights_g: vec![500],
            strategies: vec![Strategy::Force, Strategy::Position],
            distance_m: CAP,
            threads: 2,
            ..HoldWalkOptions::default()
        };
        let whole_dir = common::scratch("hw_whole");
        let whole = hold_walk(&tasks, &opts, &whole_dir).expect("whole run");
        let shard_dirs = [1, 2].map(|k| {
            let dir = common::scratch(&format!("hw_shard{k}"));
            let part = hold_walk(
                &tasks,
                &HoldWalkOptions {
                    threads: 1,
                    shard: Some(Shard { k, n: 2 }),
                    ..opts.clone()
                },
                &dir,
            )
            .expect("shard run");
            assert!(!part.complete);
            assert_eq!(part.trials.len(), 1);
            dir
        });
        let merged = merge(&shard_dirs, &common::scratch("hw_merged")).expect("merge");
        Sweep {
            whole,
            whole_dir,
            merged,
        }
    })
}

fn row<'a>(res: &'a HoldWalkResults, strategy: &str) -> &'a wbhold::experiments::hold_walk::Row {
    res.rows
        .iter()
        .find(|r| r.strategy == strategy)
        .expect("row of the strategy")
}

#[test]
fn force_control_carries_the_box_to_the_cap_and_position_control_loses_it() {
    let s = sweep();
    let force = row(&s.whole, "force");
    assert!(force.capped, "{force:?}");
    assert!(force.distance_m >= CAP, "{force:?}");
    let position = row(&s.whole, "position");
    assert!(!position.capped, "{position:?}");
    assert!(position.distance_m < 0.5, "{position:?}");
    let t = s
        .whole
        .trials
        .iter()
        .find(|t| t.strategy == "position")
        .expect("position trial");
    let reason = t.reason.as_deref().unwrap_or("");
    assert!(
        reason.contains("dropped") && reason.contains("`box`"),
        "{reason}"
    );
}

#[test]
fn the_force_strategy_regulates_the_wrist_force_near_its_command_while_walking() {
    let s = sweep();
    let t = s
        .whole
        .trials
        .iter()
        .find(|t| t.strategy == "force")
        .expect("force trial");
    // tasks/hold_walk.toml's command with K = 200 N/m: the press settles at the admittance's
    // equilibrium F + K·x below it (35 N commanded: ≈ 26 N); it must stay pressing while walking.
    let commanded = common::load_task("hold_walk.toml")
        .steps
        .iter()
        .find_map(|s| match s {
            wbhold_task::Step::WristTorsoHold(h) => Some(h.force),
            _ => None,
        })
        .expect("a wrist_torso_hold step");
    let mean = t.walk_force_mean_n.expect("walked");
    assert!(
        (0.4 * commanded..=1.1 * commanded).contains(&mean),
        "mean wrist force while walking {mean:.2} N for {commanded} N"
    );
    let walk_t = t.walk_start_s.expect("walked");
    let weakest = t
        .series
        .iter()
        .filter(|p| p[0] > walk_t)
        .map(|p| p[1])
        .fold(f64::INFINITY, f64::min);
    assert!(
        weakest > 0.25 * commanded,
        "the low-passed wrist force fell to {weakest:.2} N while walking"
    );
    // Fig. 7's data and plot.
    let csv = std::fs::read_to_string(s.whole_dir.join("fig7.csv")).expect("fig7.csv");
    assert!(csv.lines().count() > 100);
    assert!(csv.contains(",wrist_torso force") && csv.contains(",wrist_torso position"));
    let png = std::fs::metadata(s.whole_dir.join("fig7.png")).expect("fig7.png");
    assert!(png.len() > 1000);
}

#[test]
fn shards_merge_to_the_whole_result() {
    let s = sweep();
    assert!(s.merged.complete);
    assert_eq!(s.merged.rows, s.whole.rows);
    assert_eq!(s.merged.trials, s.whole.trials);
}

#[test]
fn both_holds_run_in_one_sweep_each_on_its_own_task() {
    let tasks = [
        HoldTask {
            hold: HoldKind::UnderArm,
            task: common::load_task("under_arm_walk.toml"),
            name: "under_arm_walk.toml".into(),
        },
        HoldTask {
            hold: HoldKind::WristTorso,
            task: common::load_task("hold_walk.toml"),
            name: "hold_walk.toml".into(),
        },
    ];
    let opts = HoldWalkOptions {
        holds: vec![HoldKind::UnderArm, HoldKind::WristTorso],
        weights_g: vec![250],
        strategies: vec![Strategy::Force],
        distance_m: 0.5,
        threads: 2,
        ..HoldWalkOptions::default()
    };
    let dir = common::scratch("hw_both");
    let res = hold_walk(&tasks, &opts, &dir).expect("the sweep runs");
    assert!(res.complete);
    // One trial per hold; each formed its hold and carried the box to the (short) cap.
    for hold in ["under_arm", "wrist_torso"] {
        let t = res
            .trials
            .iter()
            .find(|t| t.hold == hold)
            .unwrap_or_else(|| panic!("a {hold} trial: {:?}", res.trials));
        assert!(t.held && t.capped, "{t:?}");
        let f = t.walk_force_mean_n.expect("walked");
        assert!(
            f > 5.0,
            "{hold}: the holding zone pressed {f:.1} N while walking"
        );
    }
    // The report names both tasks and the cap as given.
    let md = std::fs::read_to_string(dir.join("results.md")).expect("results.md");
    assert!(md.contains("under_arm `under_arm_walk.toml`"), "{md}");
    assert!(md.contains("| under_arm | 250 | 0.5+ |"), "{md}");
}
