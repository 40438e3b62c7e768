//! Shared helpers of the behaviour tests: the robot of a small scene, run by the sequencer or a
//! stage machine tick by tick, without a log.
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use wbhold_behavior::{Failure, FailureKind, SeqState, Sequencer, StageMachine, Status};
use wbhold_log::Event;
use wbhold_robot::Robot;

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn task_path(name: &str) -> PathBuf {
    repo().join("tasks").join(name)
}

pub fn load_task(name: &str) -> wbhold_task::TaskFile {
    wbhold_task::parse_task_file(&task_path(name)).expect("shipped task parses")
}

pub fn parse(src: &str) -> wbhold_task::TaskFile {
    wbhold_task::parse_task_str(src, Path::new("test.toml")).expect("the task parses")
}

pub fn assets() -> wbhold_sim::Assets {
    wbhold_sim::Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}

/// The robot of a task, after `ticks` ticks of standing.
pub fn settled(task: &wbhold_task::TaskFile, ticks: usize) -> Robot {
    let mut robot = Robot::new(&assets(), task).expect("the robot builds");
    for _ in 0..ticks {
        robot.tick().expect("tick");
    }
    robot
}

/// Drives a stage machine tick by tick until it ends (or `max_s` simulated seconds pass).
pub fn drive(robot: &mut Robot, machine: &mut StageMachine, max_s: f64) -> Status {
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

/// What a test run of a task's steps ends with: the sequencer's last state, the sequencer, the
/// robot and every event.
pub type StepsRun = (SeqState, Sequencer, Robot, Vec<Event>);

/// Runs a task's steps with the sequencer (no log) until they end or `cap_s` simulated seconds.
pub fn run_steps(task: &wbhold_task::TaskFile, cap_s: f64) -> StepsRun {
    let mut robot = Robot::new(&assets(), task).expect("the robot builds");
    let mut seq = Sequencer::new(&task.steps);
    let mut events = Vec::new();
    let state = loop {
        let state = seq.update(&mut robot, &mut events).expect("update");
        if state != SeqState::Running || robot.time() > cap_s {
            break state;
        }
        robot.tick().expect("tick");
    };
    (state, seq, robot, events)
}

/// Parses a task from TOML text and runs its steps as [`run_steps`] does.
pub fn run_src(src: &str, cap_s: f64) -> StepsRun {
    run_steps(&parse(src), cap_s)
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

/// A bottle on a table within the left arm's reach.
pub const BOTTLE_SCENE: &str = r#"
[task]
name = "grasp"
[[props]]
name = "table"
kind = "table"
size = [0.3, 0.5, 0.02]
pos = [0.55, 0.0, 0.66]
[[objects]]
name = "bottle"
shape = "bottle"
size = [0.03, 0.08]
mass = 0.5
pos = [0.42, 0.2, 0.74]
[[steps]]
kind = "hold"
duration = 1.0
"#;
