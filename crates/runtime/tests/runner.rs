//! The run loop (physics; run in release): drivers, observers, the MCAP log, and the ways a
//! run ends — done, failed, fallen, unstable, interrupted.
use std::path::{Path, PathBuf};
use wbhold_log::{EventSink, Level};
use wbhold_robot::Robot;
use wbhold_runtime::{Driver, Flow, McapLog, RunError, Runner, StopReason};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn stand_task() -> wbhold_task::TaskFile {
    wbhold_task::parse_task_file(&repo().join("tasks/stand.toml")).expect("tasks/stand.toml")
}

fn robot() -> Robot {
    let assets = wbhold_sim::Assets::locate().expect("assets (WBHOLD_ASSETS)");
    Robot::new(&assets, &stand_task()).expect("the robot builds")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Stands for `ticks` ticks, reporting an event at the first update; records what it saw.
#[derive(Default)]
struct Counter {
    ticks: u64,
    updates: u64,
    observed: Vec<u64>,
    aborted: Option<StopReason>,
    /// At update number `push`, kick the pelvis sideways (to make it fall).
    push: Option<u64>,
    /// At update number `explode`, make the state non-finite.
    explode: Option<u64>,
}

impl Driver for Counter {
    fn update(&mut self, robot: &mut Robot, events: &mut dyn EventSink) -> Result<Flow, RunError> {
        self.updates += 1;
        if self.updates == 1 {
            events.event(wbhold_log::Event {
                time: robot.time(),
                level: Level::Info,
                name: "counter".into(),
                message: "started".into(),
            })?;
        }
        let base = robot.sim().joint("floating_base_joint")?.dof;
        if self.push == Some(self.updates) {
            robot.sim_mut().qvel_mut()[base + 1] = 4.0;
        }
        if self.explode == Some(self.updates) {
            robot.sim_mut().qvel_mut()[base] = f64::NAN;
        }
        Ok(if self.updates > self.ticks {
            Flow::Finished
        } else {
            Flow::Running
        })
    }

    fn observe(&mut self, _: &Robot, tick: u64) -> Result<(), RunError> {
        self.observed.push(tick);
        Ok(())
    }

    fn abort(
        &mut self,
        _: &mut Robot,
        _: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError> {
        self.aborted = Some(why.clone());
        Ok(())
    }
}

#[test]
fn a_driver_runs_until_it_is_done_and_sees_every_tick() {
    let driver = Counter {
        ticks: 300,
        ..Counter::default()
    };
    let mut runner = Runner::new(robot(), driver);
    assert_eq!(runner.run(&|| false).unwrap(), StopReason::Completed);
    assert_eq!(runner.ticks(), 300);
    let end = runner.finish(&StopReason::Completed, Ok(())).unwrap();
    assert!(end.stats.is_none(), "no log was asked for");
    assert_eq!(end.driver.observed, (1..=300).collect::<Vec<_>>());
    assert_eq!(end.driver.updates, 301, "one update more, which finished");
    assert!(end.driver.aborted.is_none());
    assert!((end.robot.time() - 0.3).abs() < 1e-9);
}

#[test]
fn a_fall_aborts_the_driver_and_ends_the_run() {
    let driver = Counter {
        ticks: 5000,
        push: Some(10),
        ..Counter::default()
    };
    let mut runner = Runner::new(robot(), driver);
    assert_eq!(runner.run(&|| false).unwrap(), StopReason::Fell);
    assert!(runner.fell());
    assert!(
        runner.ticks() < 5000,
        "stopped when it fell, at tick {}",
        runner.ticks()
    );
    let end = runner.finish(&StopReason::Fell, Ok(())).unwrap();
    assert_eq!(end.driver.aborted, Some(StopReason::Fell));
    assert!(end.robot.fallen());
}

#[test]
fn an_unstable_simulation_ends_the_run_cleanly_with_a_valid_log() {
    let dir = scratch("runner_unstable");
    let path = dir.join("unstable.mcap");
    let robot = robot();
    let log = McapLog::create(&path, &robot, "stand", 0, 100.0, None).unwrap();
    let driver = Counter {
        ticks: 5000,
        explode: Some(50),
        ..Counter::default()
    };
    let mut runner = Runner::new(robot, driver).with_log(log);
    let reason = runner.run(&|| false).unwrap();
    // MuJoCo's own check catches the NaN velocity first ("bad qvel"), ours otherwise.
    assert!(
        matches!(&reason, StopReason::Unstable(why) if why.contains("qvel") || why.contains("non-finite")),
        "{reason:?}"
    );
    assert_eq!(runner.ticks(), 49, "the 50th tick went unstable");
    let end = runner.finish(&reason, Ok(())).unwrap();
    assert!(matches!(end.driver.aborted, Some(StopReason::Unstable(_))));
    let stats = end.stats.expect("the log's statistics");
    let bytes = std::fs::read(&stats.path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a finished MCAP");
    assert!(summary.stats.is_some());
    // The driver's event and the failure note are in `/events`.
    let events: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == "/events")
        .map(|m| String::from_utf8_lossy(&m.data).into_owned())
        .collect();
    assert!(events.iter().any(|e| e.contains("started")), "{events:?}");
    assert!(
        events.iter().any(|e| e.contains("run stopped: unstable")),
        "{events:?}"
    );
    // MuJoCo's own message, through wbhold's handler, is there too.
    assert!(
        events
            .iter()
            .any(|e| e.contains("mujoco") && e.contains("Nan, Inf or huge value in QVEL")),
        "{events:?}"
    );
}

#[test]
fn a_stop_request_interrupts_the_run_and_the_log_snapshots_follow_its_rate() {
    let dir = scratch("runner_stop");
    let path = dir.join("stop.mcap");
    let robot = robot();
    let log = McapLog::create(&path, &robot, "stand", 0, 50.0, None).unwrap();
    let driver = Counter {
        ticks: 10_000,
        ..Counter::default()
    };
    let mut runner = Runner::new(robot, driver).with_log(log);
    let reason = loop {
        let stop = runner.ticks() >= 1000;
        if let Some(r) = runner.step(false, stop).unwrap() {
            break r;
        }
    };
    assert_eq!(reason, StopReason::Interrupted);
    assert_eq!(runner.ticks(), 1000);
    let end = runner.finish(&reason, Ok(())).unwrap();
    assert_eq!(end.driver.aborted, Some(StopReason::Interrupted));
    let stats = end.stats.unwrap();
    // 1 s at 50 Hz: 50 snapshots.
    assert_eq!(stats.snapshots, 50, "{stats:?}");
}
