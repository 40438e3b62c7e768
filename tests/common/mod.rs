//! Shared helpers of the integration tests.
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn task_path(name: &str) -> PathBuf {
    repo().join("tasks").join(name)
}

pub fn load_task(name: &str) -> wbhold_task::TaskFile {
    wbhold_task::parse_task_file(&task_path(name)).expect("shipped task parses")
}

pub fn assets() -> wbhold_sim::Assets {
    wbhold_sim::Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}

/// A fresh scratch folder under the cargo target tmpdir.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// Runs the built `wbhold` binary.
pub fn wbhold(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("spawn wbhold")
}

/// The project's Python (made by scripts/setup.py), with the MCAP reader and MuJoCo bindings.
pub fn venv_python() -> PathBuf {
    let py = repo().join(".deps/venv/bin/python");
    assert!(
        py.exists(),
        "{} is missing: run `python3 scripts/setup.py` first",
        py.display()
    );
    py
}

/// Validates an MCAP file with the independent Python reader (CRCs, summary, every message
/// decoded); returns its JSON report.
pub fn validate_mcap_py(path: &Path) -> serde_json::Value {
    let out = Command::new(venv_python())
        .arg(repo().join("tests/validate_mcap.py"))
        .arg(path)
        .output()
        .expect("run validate_mcap.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "validate_mcap.py rejected {}:\n{stdout}\n{}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let last = stdout.lines().last().unwrap_or("");
    serde_json::from_str(last).expect("validator prints JSON")
}

/// Drives a stage machine tick by tick until it ends (or `max_s` simulated seconds pass).
pub fn drive(
    robot: &mut wbhold_robot::Robot,
    machine: &mut wbhold_behavior::StageMachine,
    max_s: f64,
) -> wbhold_behavior::Status {
    use wbhold_behavior::{Failure, FailureKind, Status};
    let end = robot.time() + max_s;
    loop {
        let p = machine.update(robot);
        if p != Status::Running {
            return p;
        }
        if robot.time() > end {
            return Status::Failed(Failure::new(FailureKind::Timeout, "test timeout"));
        }
        robot.tick().expect("tick");
    }
}

/// Runs a shipped task with the `wbhold` CLI (quiet, MCAP and summary in a scratch folder),
/// asserts it succeeded, and returns its summary.
pub fn run_task_cli(task: &str, scratch_name: &str) -> serde_json::Value {
    let dir = scratch(scratch_name);
    let summary = dir.join("summary.json");
    let out = wbhold(&[
        "run",
        &format!("tasks/{task}"),
        "--quiet",
        "--out",
        dir.join("run.mcap").to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    serde_json::from_str(&std::fs::read_to_string(summary).expect("summary written"))
        .expect("summary is JSON")
}

/// Runs a carrying task (`tasks/<task>`) from the CLI and checks the outcome every one shares:
/// it succeeded, all `criteria` criteria held, and the pelvis went more than `walked` m
/// forward. Returns the summary.
pub fn run_carry_task(
    task: &str,
    scratch_name: &str,
    criteria: usize,
    walked: f64,
) -> serde_json::Value {
    let s = run_task_cli(task, scratch_name);
    assert_eq!(s["success"], serde_json::Value::Bool(true), "{s}");
    let pelvis = numbers(&s["pelvis_end"]);
    let start = numbers(&s["pelvis_start"]);
    assert!(
        pelvis[0] - start[0] > walked,
        "walked {pelvis:?} from {start:?}"
    );
    let c = s["criteria"].as_array().expect("criteria");
    assert_eq!(c.len(), criteria);
    assert!(c.iter().all(|c| c["ok"] == true), "{c:?}");
    s
}

/// Asserts that each named object is held, in the named kind of hold, and carried: within
/// 0.4 m of the pelvis (horizontally) and above 0.8 m.
pub fn assert_carried(
    seq: &wbhold_behavior::Sequencer,
    robot: &wbhold_robot::Robot,
    held: &[(&str, wbhold_behavior::HoldKind)],
) {
    let p = robot.sim().xpos(robot.pelvis());
    for (name, kind) in held {
        let h = seq
            .holds()
            .get(name)
            .unwrap_or_else(|| panic!("`{name}` held"));
        assert_eq!(h.kind, *kind, "{name}");
        let o = robot.sim().xpos(h.body);
        assert!(
            (o[0] - p[0]).hypot(o[1] - p[1]) < 0.4 && o[2] > 0.8,
            "{name} at {o:?}, pelvis {p:?}"
        );
    }
}

/// A JSON array of numbers.
pub fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// What a test run of a task's steps ends with: the sequencer's last state, the sequencer, the
/// robot and every event.
pub type StepsRun = (
    wbhold_behavior::SeqState,
    wbhold_behavior::Sequencer,
    wbhold_robot::Robot,
    Vec<wbhold_log::Event>,
);

/// Runs a task's steps with the sequencer on the run loop (no log) until they end or `cap_s`
/// simulated seconds pass.
pub fn run_steps(task: &wbhold_task::TaskFile, cap_s: f64) -> StepsRun {
    use wbhold_behavior::{SeqState, Sequencer};
    use wbhold_runtime::{Runner, StopReason};
    let robot = wbhold_robot::Robot::new(&assets(), task).unwrap();
    let mut runner = Runner::new(robot, Sequencer::new(&task.steps)).recording_events();
    let state = loop {
        if runner.robot().time() > cap_s {
            break SeqState::Running;
        }
        match runner.step(false, false).unwrap() {
            None => {}
            Some(StopReason::Completed) => break SeqState::Finished,
            Some(_) => break SeqState::Failed,
        }
    };
    let end = runner.finish(&StopReason::Completed, Ok(())).unwrap();
    (state, end.driver, end.robot, end.events)
}

/// Parses a task from TOML text and runs its steps as [`run_steps`] does.
pub fn run_src(src: &str, cap_s: f64) -> StepsRun {
    let task = wbhold_task::parse_task_str(src, Path::new("test.toml")).expect("the task parses");
    run_steps(&task, cap_s)
}

/// A 0.5 kg box on a small stand just in front of the torso's left half (as in
/// tasks/wrist_hold.toml), without steps: tests append theirs.
pub const WRIST_BOX_SCENE: &str = r#"
[task]
name = "wrist_box"
[[props]]
name = "stand"
kind = "block"
size = [0.03, 0.04, 0.01]
pos = [0.125, 0.05, 0.85]
[[objects]]
name = "box"
shape = "box"
size = [0.03, 0.04, 0.06]
mass = 0.5
pos = [0.125, 0.05, 0.92]
"#;

/// The index of the first step of `kind` on `object`.
pub fn step_on(task: &wbhold_task::TaskFile, kind: &str, object: &str) -> usize {
    task.steps
        .iter()
        .position(|s| s.kind_name() == kind && s.object() == Some(object))
        .unwrap_or_else(|| panic!("a `{kind}` step on `{object}`"))
}

/// A frame's pose in the first (or the last) `/tf` message of an MCAP log: translation and
/// rotation, [x, y, z, qx, qy, qz, qw].
pub fn tf_pose(path: &Path, frame: &str, last: bool) -> [f64; 7] {
    use foxglove::Decode;
    let bytes = std::fs::read(path).expect("read mcap");
    let mut tf = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message decodes"))
        .filter(|m| m.channel.topic == "/tf");
    let msg = if last { tf.last() } else { tf.next() }
        .unwrap_or_else(|| panic!("{}: no /tf", path.display()));
    let frames = foxglove::messages::FrameTransforms::decode(&msg.data[..]).expect("/tf decodes");
    let t = frames
        .transforms
        .iter()
        .find(|t| t.child_frame_id == frame)
        .unwrap_or_else(|| panic!("{}: no frame `{frame}` in /tf", path.display()));
    let (p, q) = (
        t.translation.expect("translation"),
        t.rotation.expect("rotation"),
    );
    [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
}

/// The yaw (degrees, about world z) of a [`tf_pose`]'s rotation.
pub fn yaw_deg(pose: &[f64; 7]) -> f64 {
    let [_, _, _, x, y, z, w] = *pose;
    (2.0 * (w * z + x * y))
        .atan2(1.0 - 2.0 * (y * y + z * z))
        .to_degrees()
}
