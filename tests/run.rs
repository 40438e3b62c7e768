//! `wbhold run`: standing, the MCAP log, the summary, determinism, clean stops.
mod common;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wbhold_runtime::{RunOptions, run_task};

fn opts(name: &str, duration: Option<f64>) -> (RunOptions, std::path::PathBuf) {
    let dir = common::scratch(name);
    let mcap = dir.join("run.mcap");
    (
        RunOptions {
            task_path: common::task_path("stand.toml"),
            mcap: Some(mcap.clone()),
            seed: None,
            duration,
            progress: false,
            stop: Arc::new(AtomicBool::new(false)),
        },
        mcap,
    )
}

#[test]
fn robot_stands_twenty_seconds_with_little_drift() {
    let task = common::load_task("stand.toml");
    let (o, _) = opts("stand20", Some(20.0));
    let s = run_task(&task, &o).expect("run");
    assert!(s.success && !s.fell, "{}", s.render());
    assert!((s.sim_time_s - 20.0).abs() < 1e-6);
    assert!(
        s.max_pelvis_drift_m < 0.02,
        "pelvis drifted {:.4} m after the first second",
        s.max_pelvis_drift_m
    );
    assert!(
        s.pelvis_end[2] > 0.7,
        "pelvis height {:.3}",
        s.pelvis_end[2]
    );
    // The crate stays on the table.
    let crate_pose = &s.objects[0];
    assert!(
        (crate_pose.pos[2] - 0.85).abs() < 0.01,
        "crate at {:?}",
        crate_pose.pos
    );
}

#[test]
fn same_task_and_seed_give_identical_simulated_results() {
    let task = common::load_task("stand.toml");
    let (a, _) = opts("det_a", Some(2.0));
    let (b, _) = opts("det_b", Some(2.0));
    let sa = run_task(&task, &a).unwrap();
    let sb = run_task(&task, &b).unwrap();
    assert_eq!(sa.simulated(), sb.simulated());
    assert!(sa.simulated().get("wall_time_s").is_none());
}

#[test]
fn a_run_from_the_model_cache_writes_the_same_log_byte_for_byte() {
    // The first run compiles the scene and stores it in an empty cache, the second loads it from
    // there, a third runs with the cache off, a fourth compiles once with the touch zones from
    // the cache: the four logs are the same bytes.
    let dir = common::scratch("model_cache");
    let cache = dir.join("cache");
    let task = common::task_path("hold_walk.toml");
    let run = |name: &str, cache_env: &std::ffi::OsStr| {
        let mcap = dir.join(format!("{name}.mcap"));
        let summary = dir.join(format!("{name}.json"));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
            .arg("run")
            .arg(&task)
            .args(["--duration", "1.5", "--quiet", "--out"])
            .arg(&mcap)
            .arg("--summary")
            .arg(&summary)
            .env("WBHOLD_CACHE", cache_env)
            .current_dir(common::repo())
            .output()
            .expect("spawn wbhold");
        // Cut short, the walk's success criterion is not met: the run's outcome is not the
        // point, its log is.
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&summary).unwrap_or_else(|e| {
                panic!("no summary ({e}): {}", String::from_utf8_lossy(&out.stderr))
            }))
            .unwrap();
        assert_eq!(s["fell"], false);
        (std::fs::read(&mcap).unwrap(), s)
    };
    let (compiled, s1) = run("compiled", cache.as_os_str());
    let (cached, s2) = run("cached", cache.as_os_str());
    let (off, s3) = run("off", std::ffi::OsStr::new("off"));
    // The models gone, the touch zones' boxes kept: one compile, sized from the cache.
    std::fs::remove_dir_all(cache.join("models")).expect("the models folder");
    assert_eq!(
        std::fs::read_dir(cache.join("zones"))
            .map(|d| d.count())
            .unwrap_or(0),
        1,
        "one variant's touch zones kept"
    );
    let (zones, s4) = run("zones", cache.as_os_str());
    assert_eq!(s1["model"], "compiled");
    assert_eq!(s2["model"], "cache");
    assert_eq!(s3["model"], "compiled");
    assert_eq!(s4["model"], "compiled");
    assert!(compiled == cached, "the cached model's log differs");
    assert!(compiled == off, "the log with the cache off differs");
    assert!(compiled == zones, "the log with cached touch zones differs");
    let startup = |s: &serde_json::Value| s["startup_wall_s"].as_f64().expect("startup_wall_s");
    for s in [&s1, &s2, &s3, &s4] {
        assert!(startup(s) > 0.0 && startup(s) < s["wall_time_s"].as_f64().unwrap());
    }
}

/// Reads an MCAP file with the Rust reader: per topic, the message log times.
fn read_mcap(path: &std::path::Path) -> BTreeMap<String, Vec<u64>> {
    let bytes = std::fs::read(path).expect("read mcap");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("summary present");
    assert!(summary.stats.is_some(), "statistics present");
    assert!(!summary.chunk_indexes.is_empty(), "chunk indexes present");
    let mut topics: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).expect("stream") {
        let msg = msg.expect("message decodes (CRC checked)");
        topics
            .entry(msg.channel.topic.clone())
            .or_default()
            .push(msg.log_time);
    }
    topics
}

/// The raw payloads of `/events` (foxglove.Log protobuf; its strings are plain UTF-8 inside).
fn event_texts(path: &std::path::Path) -> Vec<String> {
    let bytes = std::fs::read(path).expect("read mcap");
    mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message decodes"))
        .filter(|m| m.channel.topic == "/events")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect()
}

#[test]
fn run_log_has_every_topic_with_monotonic_timestamps() {
    let task = common::load_task("stand.toml");
    let (o, mcap) = opts("mcap_topics", Some(1.0));
    let s = run_task(&task, &o).unwrap();
    assert!(s.success);
    let topics = read_mcap(&mcap);
    for t in [
        "/tf",
        "/scene",
        "/joint_states",
        "/touch",
        "/events",
        "/contacts",
        "/ik_targets",
        "/base_velocity",
        "/tracking_error",
        "/wrist_force",
        "/objects",
    ] {
        let times = topics.get(t).unwrap_or_else(|| panic!("topic {t} missing"));
        assert!(!times.is_empty());
        assert!(
            times.iter().all(|&t| t > wbhold_log::DEFAULT_EPOCH_NS - 1),
            "{t}: timestamp before the epoch"
        );
        assert!(
            times.windows(2).all(|w| w[0] <= w[1]),
            "{t}: timestamps not monotonic"
        );
    }
    // 100 Hz logging over 1 s.
    assert_eq!(topics["/tf"].len(), 100);
    assert_eq!(topics["/events"].len(), 2, "step start and end");
    // The independent Python reader agrees.
    let report = common::validate_mcap_py(&mcap);
    assert_eq!(report["ok"], true);
    assert_eq!(report["topics"]["/tf"], 100);
}

#[test]
fn cli_run_exits_zero_and_writes_summary_json() {
    let dir = common::scratch("cli_run");
    let (mcap, summary) = (dir.join("a.mcap"), dir.join("s.json"));
    let out = common::wbhold(&[
        "run",
        "tasks/stand.toml",
        "--duration",
        "1",
        "--quiet",
        "--out",
        mcap.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("SUCCESS"));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    for key in [
        "task",
        "seed",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "fell",
        "success",
        "steps",
        "objects",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(s["fell"], false);
    assert_eq!(s["steps"][0]["kind"], "hold");
    assert_eq!(s["objects"][0]["name"], "crate");
    assert!(s["sim_time_s"].as_f64().unwrap() > 0.999);
    // The physics' share of the wall clock: some of it, never more than all of it.
    let (physics, wall) = (
        s["physics_wall_s"].as_f64().expect("physics_wall_s"),
        s["wall_time_s"].as_f64().unwrap(),
    );
    assert!(
        physics > 0.0 && physics < wall,
        "physics {physics} s of {wall} s"
    );
}

#[test]
fn sigterm_stops_the_run_with_a_valid_log() {
    let dir = common::scratch("sigterm");
    let mcap = dir.join("t.mcap");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args([
            "run",
            "tasks/stand.toml",
            "--duration",
            "600",
            "--quiet",
            "--out",
        ])
        .arg(&mcap)
        .current_dir(common::repo())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the log exists and has grown (the run is under way).
    let t0 = std::time::Instant::now();
    while std::fs::metadata(&mcap).map(|m| m.len()).unwrap_or(0) < 2_000_000 {
        assert!(t0.elapsed().as_secs() < 120, "run never started logging");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "interrupted run is not a success"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("interrupted"));
    let report = common::validate_mcap_py(&mcap);
    assert_eq!(report["ok"], true);
}

#[test]
fn unstable_simulation_stops_cleanly_with_the_log_finalised() {
    // The crate with a sliding friction of 1e200 dropped 5 cm onto the table: on impact the
    // contact solver's numbers overflow and MuJoCo reports a non-finite acceleration. The
    // parser refuses such a friction (at most 10), so the task is changed after parsing, as a
    // program using the library may (a 10 ms timestep makes the robot fall at 0.35 s instead).
    let src = std::fs::read_to_string(common::task_path("stand.toml"))
        .unwrap()
        .replace("pos = [0.7, 0.0, 0.85]", "pos = [0.7, 0.0, 0.90]");
    assert!(src.contains("0.90]"), "{src}");
    let dir = common::scratch("unstable");
    let path = dir.join("unstable.toml");
    std::fs::write(&path, src.replace("[1.0, 0.005", "[1e200, 0.005")).unwrap();
    let refused = wbhold_task::parse_task_file(&path).expect_err("friction 1e200 is refused");
    assert!(refused.to_string().contains("[0, 10]"), "{refused}");
    std::fs::write(&path, &src).unwrap();
    let mut task = wbhold_task::parse_task_file(&path).unwrap();
    task.objects[0].friction[0] = 1e200;
    let (mut o, mcap) = opts("unstable_run", Some(10.0));
    o.task_path = path;
    let stray = common::repo().join("MUJOCO_LOG.TXT");
    let _ = std::fs::remove_file(&stray);
    let s = run_task(&task, &o).expect("an unstable run still returns a summary");
    assert!(!s.success && !s.fell, "{}", s.render());
    assert_eq!(
        s.stop_reason,
        "unstable: MuJoCo warning: bad qacc (unstable)",
        "{}",
        s.render()
    );
    // The summary is of the state it failed in (MuJoCo's automatic reset is off): at the
    // impact, 0.10 s in, not the initial state.
    assert!(
        (0.05..0.15).contains(&s.sim_time_s),
        "stopped at {} s",
        s.sim_time_s
    );
    let report = common::validate_mcap_py(&mcap);
    assert_eq!(report["ok"], true);
    // The run was logged up to the impact (the crate falls 5 cm in 0.10 s) and stopped there.
    let topics = read_mcap(&mcap);
    let tf = &topics["/tf"];
    let last_s = (tf[tf.len() - 1] - wbhold_log::DEFAULT_EPOCH_NS) as f64 * 1e-9;
    assert!(
        tf.len() >= 5 && (0.05..0.15).contains(&last_s),
        "{} /tf messages, the last at {last_s} s",
        tf.len()
    );
    // MuJoCo's own warning is in the log, and not in a file in the working directory.
    let texts = event_texts(&mcap);
    assert!(
        texts
            .iter()
            .any(|t| t.contains("mujoco") && t.contains("QACC") && t.contains("unstable")),
        "MuJoCo's message on /events: {texts:?}"
    );
    assert!(
        texts.iter().any(|t| t.contains("run stopped: unstable")),
        "{texts:?}"
    );
    assert!(!stray.exists(), "MuJoCo wrote {}", stray.display());
}

#[test]
fn a_walking_task_without_its_weights_is_refused_by_check_and_leaves_no_log() {
    let empty = common::scratch("no_weights");
    let cli = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
            .args(args)
            .env("WBHOLD_POLICIES", &empty)
            .current_dir(common::repo())
            .output()
            .expect("spawn wbhold")
    };
    let one_error_line = |out: &std::process::Output| {
        assert_eq!(out.status.code(), Some(2), "bad input: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.starts_with("error: "), "{err}");
        let want = empty.join("homie/deploy.onnx");
        assert!(err.contains(&want.display().to_string()), "the file: {err}");
        assert!(err.contains("scripts/setup.py"), "the fix: {err}");
        assert!(!err.contains("../shared"), "{err}");
        err
    };
    let err = one_error_line(&cli(&["check", "tasks/walk.toml"]));
    assert!(err.contains("cannot run"), "{err}");

    let mcap = empty.join("walk.mcap");
    let summary = empty.join("walk.json");
    let out = cli(&[
        "run",
        "tasks/walk.toml",
        "--quiet",
        "--out",
        mcap.to_str().expect("utf-8"),
        "--summary",
        summary.to_str().expect("utf-8"),
    ]);
    one_error_line(&out);
    assert!(!mcap.exists(), "no log of a run that never ticked");
    assert!(!summary.exists(), "no summary of it either");

    // A task that does not walk needs no weights.
    let out = cli(&["check", "tasks/stand.toml"]);
    assert!(out.status.success(), "{out:?}");
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("walking policies: none"),
        "{out:?}"
    );
    let out = cli(&["check", "tasks/four.toml"]);
    assert_eq!(out.status.code(), Some(2), "four.toml walks with HOMIE");
}

#[test]
fn success_criteria_are_evaluated_on_the_final_state_and_decide_success() {
    let src = std::fs::read_to_string(common::task_path("stand.toml")).unwrap()
        + r#"
[[success]]
kind = "on"
object = "crate"
prop = "table"

[[success]]
kind = "upright"
object = "crate"

[[success]]
kind = "near"
object = "crate"
pos = [0.2, 0.0, 0.85]
tolerance = 0.05
"#;
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("crit.toml")).unwrap();
    let (o, mcap) = opts("criteria", Some(1.0));
    let s = run_task(&task, &o).expect("run");
    let ok: Vec<bool> = s.criteria.iter().map(|c| c.ok).collect();
    // On the table and upright, but 0.5 m from the `near` target: the run fails on it.
    assert_eq!(ok, [true, true, false], "{}", s.render());
    assert!(
        s.criteria[2].detail.contains("500 mm"),
        "{}",
        s.criteria[2].detail
    );
    assert!(!s.success && s.stop_reason == "completed", "{}", s.render());
    // Each criterion is an /events entry.
    let events = event_texts(&mcap);
    assert_eq!(
        events
            .iter()
            .filter(|e| e.contains("success criterion"))
            .count(),
        3,
        "{events:?}"
    );
}

#[test]
fn a_seed_sweep_randomizes_the_scene_and_reports_the_success_rate() {
    // stand.toml held for 1 s instead of 20.
    let dir = common::scratch("seeds");
    let task = dir.join("stand_1s.toml");
    let src = std::fs::read_to_string(common::task_path("stand.toml")).unwrap();
    assert!(src.contains("duration = 20.0"));
    std::fs::write(&task, src.replace("duration = 20.0", "duration = 1.0")).unwrap();
    let sweep = |seeds: &str, out: &str| {
        let (out, summary) = (dir.join(out), dir.join(format!("{out}.json")));
        let run = common::wbhold(&[
            "run",
            task.to_str().unwrap(),
            "--seeds",
            seeds,
            "--threads",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        (out, v)
    };
    let (out, v) = sweep("1..2", "sweep");
    assert_eq!(v["successes"], 2);
    assert_eq!(v["success_rate"], 1.0);
    assert_eq!(v["runs"].as_array().map(Vec::len), Some(2));
    for (run, seed) in v["runs"].as_array().unwrap().iter().zip([1, 2]) {
        assert_eq!(run["seed"], seed);
        assert_eq!(run["success"], true, "{run}");
        assert_eq!(run["stop_reason"], "completed", "{run}");
    }
    // The logs show it: each seed started the crate somewhere else, within the randomization
    // (±2 cm, yaw ±10°) of the file's pose, resting on the table.
    let poses =
        [1, 2].map(|n| common::tf_pose(&out.join(format!("seed-{n}.mcap")), "crate", false));
    eprintln!(
        "first crate poses: seed 1 {:?}, seed 2 {:?}",
        poses[0], poses[1]
    );
    let dist = |a: &[f64; 7], b: &[f64]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let (apart, turned) = (
        dist(&poses[0], &poses[1][..2]),
        (common::yaw_deg(&poses[0]) - common::yaw_deg(&poses[1])).abs(),
    );
    assert!(
        apart > 5e-4 || turned > 1.0,
        "seeds 1 and 2 start the crate {apart:.4} m and {turned:.2}° apart"
    );
    for p in &poses {
        let (moved, yaw) = (dist(p, &[0.7, 0.0]), common::yaw_deg(p));
        assert!(moved > 5e-4 || yaw.abs() > 1.0, "not randomized: {p:?}");
        assert!(
            moved < 0.0285 && yaw.abs() < 10.01,
            "{moved} m, {yaw}°: {p:?}"
        );
        assert!((p[2] - 0.85).abs() < 0.005, "on the table: {p:?}");
    }
    // The same seed, run again, starts the same.
    let (again, _) = sweep("1", "again");
    assert_eq!(
        common::tf_pose(&again.join("seed-1.mcap"), "crate", false),
        poses[0]
    );
    let bad = common::wbhold(&["run", "tasks/stand.toml", "--seeds", "3..1"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--seeds"));
}

#[test]
fn a_task_with_an_unreachable_keypoint_fails_naming_the_step_and_the_reason() {
    // tasks/place.toml with its bottle moved out of the left arm's reach (x 0.8 m).
    let src = std::fs::read_to_string(common::task_path("place.toml"))
        .unwrap()
        .replace("pos = [0.42, 0.2, 0.74]", "pos = [0.8, 0.2, 0.74]");
    assert!(src.contains("[0.8, 0.2, 0.74]"));
    let task = wbhold_task::parse_task_str(&src, std::path::Path::new("far.toml")).unwrap();
    let (mut o, mcap) = opts("unreachable", None);
    o.task_path = "far.toml".into();
    let s = run_task(&task, &o).expect("run");
    assert!(
        !s.success && s.stop_reason == "step failed",
        "{}",
        s.render()
    );
    // The grasp (step 1) failed with the reason, and nothing after it ran.
    let failed: Vec<_> = s.steps.iter().filter(|r| !r.ok).collect();
    assert_eq!(failed.len(), 1, "{}", s.render());
    assert_eq!(
        (failed[0].index, failed[0].kind.as_str()),
        (1, "gripper_grasp")
    );
    assert!(
        failed[0].message.contains("unreachable"),
        "{}",
        failed[0].message
    );
    assert_eq!(s.steps.len(), 2, "{}", s.render());
    // The summary's text and the log's /events say which step and why.
    let text = s.render();
    assert!(
        text.contains("step 1 gripper_grasp") && text.contains("unreachable"),
        "{text}"
    );
    let events = event_texts(&mcap);
    assert!(
        events
            .iter()
            .any(|e| e.contains("step 1 (gripper_grasp) failed:") && e.contains("unreachable")),
        "{events:?}"
    );
}

/// `/objects` and `/wrist_force` of a wrist–torso hold: the box is pressed between the torso and
/// the left arm (both touch it with real force, inside the friction cone), its logged slip
/// velocity integrates to its logged motion against the torso (a 5 N press lets it slide a
/// little), and the press's admittance offset is logged.
#[test]
fn a_held_objects_contacts_slip_and_the_press_state_are_logged() {
    use mcap::MessageStream;
    let task = common::load_task("wrist_hold.toml");
    let dir = common::scratch("objects_topic");
    let mcap = dir.join("run.mcap");
    let o = RunOptions {
        task_path: common::task_path("wrist_hold.toml"),
        mcap: Some(mcap.clone()),
        seed: None,
        duration: None,
        progress: false,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let s = run_task(&task, &o).unwrap();
    assert!(s.success, "{}", s.render());
    let hold_end = s.steps.last().unwrap().start_s;
    let bytes = std::fs::read(&mcap).unwrap();
    let (mut torso, mut arm, mut samples, mut slip_sum, mut offset) = (0.0, 0.0, 0, 0.0, None);
    // The logged slip velocity integrated over the samples (10 ms apart), from the second on.
    let mut integrated = [0.0f64; 3];
    let (mut first, mut last): (Option<[f64; 3]>, [f64; 3]) = (None, [0.0; 3]);
    for m in MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v: serde_json::Value = match &*m.channel.topic {
            "/objects" | "/wrist_force" => serde_json::from_slice(&m.data).unwrap(),
            _ => continue,
        };
        // The last step keeps holding: its second half is the steady hold.
        if v["time"].as_f64().unwrap() < hold_end + 1.5 {
            continue;
        }
        if m.channel.topic == "/wrist_force" {
            offset = v["left"]["offset"].as_f64();
            continue;
        }
        let b = &v["objects"][0];
        assert_eq!(b["name"], "box");
        samples += 1;
        slip_sum += b["slip_speed"].as_f64().unwrap();
        let p: Vec<f64> = b["in_torso"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        last = [p[0], p[1], p[2]];
        if first.is_some() {
            for (k, v) in b["slip"].as_array().unwrap().iter().enumerate() {
                integrated[k] += v.as_f64().unwrap() * 0.01;
            }
        }
        first.get_or_insert(last);
        for c in b["contacts"].as_array().unwrap() {
            let body = c["body"].as_str().unwrap();
            let n = c["normal"].as_f64().unwrap();
            assert!(c["cone"].as_f64().unwrap() <= 1.0 + 1e-6, "{c}");
            if body == "torso_link" {
                torso += n;
            } else if body.starts_with("left_") {
                arm += n;
            }
        }
    }
    assert!(samples >= 100, "{samples} samples of the steady hold");
    let (torso, arm) = (torso / samples as f64, arm / samples as f64);
    let first = first.expect("samples");
    let moved = (0..3)
        .map(|k| (last[k] - first[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    let slip_mean = slip_sum / samples as f64;
    eprintln!(
        "mean normal force: torso {torso:.1} N, left arm {arm:.1} N; the box moved {:.1} mm \
         against the torso, mean slip speed {slip_mean:.4} m/s",
        moved * 1e3
    );
    assert!(
        torso > 3.0 && arm > 3.0,
        "torso {torso:.1} N, arm {arm:.1} N"
    );
    // The slip velocity is the box's motion against the torso: integrated, it gives the move.
    for k in 0..3 {
        let d = last[k] - first[k];
        assert!(
            (integrated[k] - d).abs() < 1e-3,
            "axis {k}: slip integrates to {:.2} mm, the box moved {:.2} mm",
            integrated[k] * 1e3,
            d * 1e3
        );
    }
    // A 5 N press holds the box, slowly sliding: it stays within 3 cm over the 1.5 s.
    assert!(
        moved < 0.03,
        "the box moved {:.1} mm against the torso",
        moved * 1e3
    );
    assert!(slip_mean < 0.05, "mean slip speed {slip_mean:.4} m/s");
    let offset = offset.expect("the press's offset is logged");
    assert!(offset < 0.0, "the arm presses in: offset {offset}");
}
