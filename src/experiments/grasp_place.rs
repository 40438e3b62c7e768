//! `wbhold experiment grasp-place`: the paper's Table III — grasp and place success of a bottle
//! of several weights with the left gripper, force vs position strategy, over randomized start
//! poses. Trials run in parallel (rayon), can be split over machines with `--shard K/N`, and
//! shards are joined by `wbhold report merge`.
//!
//! A trial: a fresh [`World`] of the task's scene with the bottle's mass set to the weight and
//! its start position drawn from a box ([`POSE_X`] × [`POSE_Y`] by default); 0.5 s of standing; `gripper_grasp`;
//! then `gripper_place` to the task's fixed target (which skips its own grasp because the bottle
//! is held). Grasp success: the grasp primitive returned Done. Place success: the place
//! primitive returned Done (its last stage is [`wbhold_behavior::steps::place::place_check`]).
use super::ExperimentError;
use super::common::{
    check_weights, csv_field, parse_strategy, read_results, task_fingerprint, trial_xy,
};
use super::report::{PlotSpec, Report, md_table};
use super::shard::{Shard, join_shards, reason_suffix, run_jobs};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use wbhold_behavior::steps::grasp::{GraspParams, gripper_grasp};
use wbhold_behavior::steps::place::{PlaceParams, gripper_place};
use wbhold_behavior::{Failure, FailureKind, StageMachine, Status};
use wbhold_log::EventSink;
use wbhold_robot::Robot;
use wbhold_runtime::{Driver, Flow, RunError, Runner, StopReason};
use wbhold_sim::Assets;
use wbhold_task::{GripperPlace, Step, Strategy, TargetFrame, TaskFile};

/// The experiment's name in `results.json`.
pub const EXPERIMENT: &str = "grasp-place";
/// Version of the `results.json` layout.
pub const FORMAT: u32 = 1;
/// Standing before the grasp (s).
pub const STAND_S: f64 = 0.5;
/// Default range of the bottle's start x (world, m; robot at the origin facing +x). The grasp's IK
/// reaches x ≤ 0.43 (y ≤ 0.22) from the standing pose; nearer than x ≈ 0.36 the pre-grasp
/// approach starts to knock the bottle (see README).
pub const POSE_X: [f64; 2] = [0.36, 0.43];
/// Default range of the bottle's start y (world, m; +y is the robot's left). At y ≥ 0.24 the grasp
/// reaches only x ≤ 0.42 (those poses fall back to a pitched-down grasp).
pub const POSE_Y: [f64; 2] = [0.12, 0.26];
/// Simulated-time cap of one primitive (s); every stage has its own end, this only guards.
pub const PRIMITIVE_CAP_S: f64 = 40.0;

/// The paper's Table III: weight (g), grasp successes of 20 (both strategies), place successes of
/// 19 (force, position).
pub const PAPER: [(u32, u32, u32, u32); 4] = [
    (250, 19, 19, 15),
    (500, 19, 18, 14),
    (750, 19, 16, 13),
    (1000, 19, 15, 13),
];

/// What to run.
#[derive(Debug, Clone)]
pub struct GraspPlaceOptions {
    /// Trials per (strategy, weight).
    pub trials: usize,
    pub weights_g: Vec<u32>,
    pub strategies: Vec<Strategy>,
    /// Seed of the start-pose draw.
    pub seed: u64,
    /// The box of the bottle's start (x, y) (world, m): [min, max) each.
    pub pose_x: [f64; 2],
    pub pose_y: [f64; 2],
    /// Worker threads.
    pub threads: usize,
    /// Run only this shard's jobs.
    pub shard: Option<Shard>,
}

impl Default for GraspPlaceOptions {
    fn default() -> Self {
        GraspPlaceOptions {
            trials: 20,
            weights_g: vec![250, 500, 750, 1000],
            strategies: vec![Strategy::Force, Strategy::Position],
            seed: 0,
            pose_x: POSE_X,
            pose_y: POSE_Y,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            shard: None,
        }
    }
}

/// The scene facts a result depends on (shards must agree on them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneRecord {
    /// The task's name and a hash (FNV-1a 64 of its parsed JSON form) of the whole task.
    pub task: String,
    pub fingerprint: String,
    pub object: String,
    pub arm: String,
    pub place_target: [f64; 3],
    pub target_frame: String,
    pub tolerance_m: f64,
    /// The start-pose box: x and y uniform, z the task's (the bottle on the table).
    pub pose_x: [f64; 2],
    pub pose_y: [f64; 2],
    pub pose_z: f64,
    pub stand_s: f64,
}

/// The configuration of a result; shards merge only when theirs are equal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConfigRecord {
    pub trials: usize,
    pub weights_g: Vec<u32>,
    pub strategies: Vec<String>,
    pub seed: u64,
    pub scene: SceneRecord,
}

/// One trial's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Global job index (strategy-major, then weight, then trial).
    pub job: usize,
    pub strategy: String,
    pub weight_g: u32,
    pub trial: usize,
    /// The bottle's start position (world, m).
    pub start: [f64; 3],
    pub grasp_ok: bool,
    pub place_ok: bool,
    /// `stand`, `grasp` or `place`; null on success.
    pub failed_in: Option<String>,
    /// Index of the failing stage within its primitive.
    pub failed_stage: Option<usize>,
    /// A short class of the reason (see [`reason_class`]).
    pub reason_class: Option<String>,
    pub reason: Option<String>,
    /// The bottle's position at the end (world, m).
    pub end: [f64; 3],
    pub sim_time_s: f64,
}

/// Per (strategy, weight): grasps of all trials, places of the grasped ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub strategy: String,
    pub weight_g: u32,
    pub grasp_ok: usize,
    pub grasp_n: usize,
    pub place_ok: usize,
    pub place_n: usize,
    /// Horizontal distance of the placed bottles from the target (mm, 0.01 mm steps): mean and
    /// max over the placed trials; null if none was placed.
    pub place_err_mm_mean: Option<f64>,
    pub place_err_mm_max: Option<f64>,
}

/// `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspPlaceResults {
    pub experiment: String,
    pub format: u32,
    pub config: ConfigRecord,
    /// The shard run; null for a whole run or a merge.
    pub shard: Option<Shard>,
    pub jobs_total: usize,
    /// Every job of the configuration is in `trials`.
    pub complete: bool,
    pub rows: Vec<Row>,
    pub trials: Vec<TrialRecord>,
}

/// One job of the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Job {
    pub index: usize,
    pub strategy: Strategy,
    pub weight_g: u32,
    pub trial: usize,
}

/// All jobs of a configuration in global order: strategy-major, then weight, then trial.
pub fn jobs(trials: usize, weights_g: &[u32], strategies: &[Strategy]) -> Vec<Job> {
    let mut out = Vec::new();
    for &strategy in strategies {
        for &weight_g in weights_g {
            for trial in 0..trials {
                out.push(Job {
                    index: out.len(),
                    strategy,
                    weight_g,
                    trial,
                });
            }
        }
    }
    out
}

/// What the experiment takes from the task: its first `gripper_place` step and its object.
struct Setup {
    object_index: usize,
    place: GripperPlace,
    scene: SceneRecord,
}

fn setup(task: &TaskFile, pose_x: [f64; 2], pose_y: [f64; 2]) -> Result<Setup, ExperimentError> {
    let place = task
        .steps
        .iter()
        .find_map(|s| match s {
            Step::GripperPlace(p) => Some(p.clone()),
            _ => None,
        })
        .ok_or_else(|| {
            ExperimentError::Task(format!(
                "task `{}` has no gripper_place step: the experiment takes its object, arm, \
                 target and tolerance from it (see tasks/place.toml)",
                task.task.name
            ))
        })?;
    let object_index = task
        .objects
        .iter()
        .position(|o| o.name == place.grasp.object)
        .ok_or_else(|| {
            ExperimentError::Task(format!(
                "task `{}`: the gripper_place object `{}` is not among its objects",
                task.task.name, place.grasp.object
            ))
        })?;
    let scene = SceneRecord {
        task: task.task.name.clone(),
        fingerprint: task_fingerprint(task)?,
        object: place.grasp.object.clone(),
        arm: place.grasp.arm.as_str().to_string(),
        place_target: place.target,
        target_frame: match place.frame {
            TargetFrame::World => "world",
            TargetFrame::Pelvis => "pelvis",
            TargetFrame::Heading => "heading",
        }
        .into(),
        tolerance_m: place.tolerance,
        pose_x,
        pose_y,
        pose_z: task.objects[object_index].pos[2],
        stand_s: STAND_S,
    };
    Ok(Setup {
        object_index,
        place,
        scene,
    })
}

/// Where a trial is.
enum Phase {
    /// Standing before the grasp: ticks so far.
    Stand(usize),
    /// A primitive runs, until its simulated-time cap.
    Grasp {
        machine: StageMachine,
        cap: f64,
    },
    Place {
        machine: StageMachine,
        cap: f64,
    },
}

impl Phase {
    fn name(&self) -> &'static str {
        match self {
            Phase::Stand(_) => "stand",
            Phase::Grasp { .. } => "grasp",
            Phase::Place { .. } => "place",
        }
    }

    /// The index of the running stage (0 while standing).
    fn stage_index(&self) -> usize {
        match self {
            Phase::Stand(_) => 0,
            Phase::Grasp { machine, .. } | Phase::Place { machine, .. } => machine.stage_index(),
        }
    }
}

/// A trial as a driver of the run loop: [`STAND_S`] of standing, `gripper_grasp`, then
/// `gripper_place` to the task's target (which skips its own grasp because the bottle is held).
struct Trial<'a> {
    setup: &'a Setup,
    strategy: Strategy,
    stand_ticks: usize,
    phase: Phase,
    grasp: Option<GraspParams>,
    grasp_ok: bool,
    place_ok: bool,
    /// The phase it failed in, and why.
    failure: Option<(&'static str, Failure)>,
}

impl Trial<'_> {
    fn fail(&mut self, failure: Failure) -> Flow {
        let stage = failure.stage_index.unwrap_or(self.phase.stage_index());
        self.failure = Some((self.phase.name(), failure.at_stage_index(stage)));
        Flow::Failed
    }

    fn grasp_params(&self) -> GraspParams {
        let g = &self.setup.place.grasp;
        let mut grasp = GraspParams::new(&g.object, g.arm, self.strategy);
        grasp.grip_force = g.grip_force;
        grasp.pre_pre_grasp = g.pre_pre_grasp;
        grasp
    }
}

/// The failure of a primitive that ran over [`PRIMITIVE_CAP_S`].
fn over_cap(name: &str) -> Failure {
    Failure::new(
        FailureKind::Timeout,
        format!("{name} ran over {PRIMITIVE_CAP_S} s simulated"),
    )
}

impl Driver for Trial<'_> {
    fn update(&mut self, robot: &mut Robot, _: &mut dyn EventSink) -> Result<Flow, RunError> {
        loop {
            match &mut self.phase {
                Phase::Stand(ticks) if *ticks < self.stand_ticks => {
                    *ticks += 1;
                    return Ok(Flow::Running);
                }
                Phase::Stand(_) => {
                    let grasp = self.grasp_params();
                    match gripper_grasp(robot, &grasp) {
                        Ok(stages) => {
                            self.phase = Phase::Grasp {
                                machine: StageMachine::new(stages),
                                cap: robot.time() + PRIMITIVE_CAP_S,
                            };
                            self.grasp = Some(grasp);
                        }
                        Err(f) => {
                            self.phase = Phase::Grasp {
                                machine: StageMachine::new(Vec::new()),
                                cap: 0.0,
                            };
                            return Ok(self.fail(f));
                        }
                    }
                }
                Phase::Grasp { machine, cap } => match machine.update(robot) {
                    Status::Running if robot.time() > *cap => {
                        return Ok(self.fail(over_cap("gripper_grasp")));
                    }
                    Status::Running => return Ok(Flow::Running),
                    Status::Failed(f) => return Ok(self.fail(f)),
                    Status::Done => {
                        self.grasp_ok = true;
                        let place = &self.setup.place;
                        let params = PlaceParams {
                            grasp: self.grasp.clone().unwrap_or_else(|| self.grasp_params()),
                            ..PlaceParams::of_step(
                                place,
                                robot.target_in_world(place.frame, place.target),
                            )
                        };
                        match gripper_place(robot, &params) {
                            Ok(stages) => {
                                self.phase = Phase::Place {
                                    machine: StageMachine::new(stages),
                                    cap: robot.time() + PRIMITIVE_CAP_S,
                                };
                            }
                            Err(f) => {
                                self.phase = Phase::Place {
                                    machine: StageMachine::new(Vec::new()),
                                    cap: 0.0,
                                };
                                return Ok(self.fail(f.at_stage_index(0)));
                            }
                        }
                    }
                },
                Phase::Place { machine, cap } => match machine.update(robot) {
                    Status::Running if robot.time() > *cap => {
                        return Ok(self.fail(over_cap("gripper_place")));
                    }
                    Status::Running => return Ok(Flow::Running),
                    Status::Failed(f) => return Ok(self.fail(f)),
                    Status::Done => {
                        self.place_ok = true;
                        return Ok(Flow::Finished);
                    }
                },
            }
        }
    }

    fn abort(
        &mut self,
        _: &mut Robot,
        _: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError> {
        let f = match why {
            StopReason::Fell => Failure::new(FailureKind::Fell, "the robot fell"),
            StopReason::Unstable(r) => Failure::new(FailureKind::Unstable, r.clone()),
            other => Failure::aborted(other.label()),
        };
        self.fail(f);
        Ok(())
    }
}

/// Runs one trial.
fn run_trial(
    assets: &Assets,
    base: &TaskFile,
    setup: &Setup,
    seed: u64,
    job: &Job,
) -> Result<TrialRecord, RunError> {
    let mut task = base.clone();
    let xy = trial_xy(seed, job.trial, setup.scene.pose_x, setup.scene.pose_y);
    let start = [xy[0], xy[1], setup.scene.pose_z];
    {
        let o = &mut task.objects[setup.object_index];
        o.mass = f64::from(job.weight_g) / 1000.0;
        o.pos = start;
    }
    let robot = Robot::new(assets, &task)?;
    let body = robot.objects()[setup.object_index].body;
    let stand_ticks = (STAND_S / robot.sim().timestep()).round() as usize;
    let trial = Trial {
        setup,
        strategy: job.strategy,
        stand_ticks,
        phase: Phase::Stand(0),
        grasp: None,
        grasp_ok: false,
        place_ok: false,
        failure: None,
    };
    let mut runner = Runner::new(robot, trial);
    runner.run(&|| false)?;
    let end = runner.finish(&StopReason::Completed, Ok(()))?;
    let t = end.driver;
    let (failed_in, failed_stage, reason_class, reason) = match t.failure {
        Some((phase, f)) => (
            Some(phase.to_string()),
            f.stage_index,
            Some(f.kind.class().to_string()),
            Some(f.to_string()),
        ),
        None => (None, None, None, None),
    };
    Ok(TrialRecord {
        job: job.index,
        strategy: job.strategy.as_str().into(),
        weight_g: job.weight_g,
        trial: job.trial,
        start,
        grasp_ok: t.grasp_ok,
        place_ok: t.place_ok,
        failed_in,
        failed_stage,
        reason_class,
        reason,
        end: end.robot.sim().xpos(body),
        sim_time_s: end.robot.time(),
    })
}

/// The per-(strategy, weight) rows of a configuration from the trials present.
fn rows(config: &ConfigRecord, trials: &[TrialRecord]) -> Vec<Row> {
    let mut out = Vec::new();
    for s in &config.strategies {
        for &w in &config.weights_g {
            let mine: Vec<&TrialRecord> = trials
                .iter()
                .filter(|t| &t.strategy == s && t.weight_g == w)
                .collect();
            let grasped: Vec<&&TrialRecord> = mine.iter().filter(|t| t.grasp_ok).collect();
            let t = config.scene.place_target;
            let errs: Vec<f64> = grasped
                .iter()
                .filter(|r| r.place_ok)
                .map(|r| (r.end[0] - t[0]).hypot(r.end[1] - t[1]) * 1e3)
                .collect();
            let round = |x: f64| (x * 100.0).round() / 100.0;
            out.push(Row {
                place_err_mm_mean: (!errs.is_empty())
                    .then(|| round(errs.iter().sum::<f64>() / errs.len() as f64)),
                place_err_mm_max: errs.iter().copied().reduce(f64::max).map(round),
                strategy: s.clone(),
                weight_g: w,
                grasp_ok: grasped.len(),
                grasp_n: mine.len(),
                place_ok: grasped.iter().filter(|t| t.place_ok).count(),
                place_n: grasped.len(),
            });
        }
    }
    out
}

fn validate(opts: &GraspPlaceOptions) -> Result<(), ExperimentError> {
    let bad = |m: String| Err(ExperimentError::Options(m));
    if opts.trials == 0 {
        return bad("--trials must be at least 1".into());
    }
    check_weights(&opts.weights_g)?;
    if opts.strategies.is_empty() {
        return bad("--strategy must name force, position or both".into());
    }
    for (name, r) in [("--pose-x", opts.pose_x), ("--pose-y", opts.pose_y)] {
        if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
            return bad(format!(
                "{name} must be MIN,MAX (m) with MIN <= MAX, got {},{}",
                r[0], r[1]
            ));
        }
    }
    let dup = opts
        .strategies
        .iter()
        .enumerate()
        .any(|(i, s)| opts.strategies[..i].contains(s));
    if dup {
        return bad("--strategy lists a strategy twice".into());
    }
    Ok(())
}

/// Runs the experiment (or one shard of it) and writes its report to `out`.
pub fn grasp_place(
    task: &TaskFile,
    opts: &GraspPlaceOptions,
    out: &Path,
) -> Result<GraspPlaceResults, ExperimentError> {
    validate(opts)?;
    let setup = setup(task, opts.pose_x, opts.pose_y)?;
    let config = ConfigRecord {
        trials: opts.trials,
        weights_g: opts.weights_g.clone(),
        strategies: opts
            .strategies
            .iter()
            .map(|s| s.as_str().to_string())
            .collect(),
        seed: opts.seed,
        scene: setup.scene.clone(),
    };
    let all = jobs(opts.trials, &opts.weights_g, &opts.strategies);
    let mine: Vec<Job> = all
        .iter()
        .filter(|j| opts.shard.is_none_or(|s| s.has(j.index)))
        .copied()
        .collect();
    let report = Report::create(out)?;
    let assets = Assets::locate().map_err(RunError::from)?;
    let trials = run_jobs(
        &mine,
        opts.threads,
        |job| run_trial(&assets, task, &setup, opts.seed, job),
        |t: &TrialRecord| {
            format!(
                "{} {} g trial {}: grasp {}, place {}{}",
                t.strategy,
                t.weight_g,
                t.trial,
                ok_word(t.grasp_ok),
                ok_word(t.place_ok),
                reason_suffix(&t.reason)
            )
        },
        |job| {
            format!(
                "grasp-place job {} ({} {} g trial {})",
                job.index,
                job.strategy.as_str(),
                job.weight_g,
                job.trial
            )
        },
    )?;
    let complete = trials.len() == all.len();
    let res = GraspPlaceResults {
        experiment: EXPERIMENT.into(),
        format: FORMAT,
        rows: rows(&config, &trials),
        config,
        shard: if complete { None } else { opts.shard },
        jobs_total: all.len(),
        complete,
        trials,
    };
    write_report(&report, &res)?;
    Ok(res)
}

fn ok_word(ok: bool) -> &'static str {
    if ok { "ok" } else { "failed" }
}

/// The first configuration key where two differ, for the error message.
fn config_difference(a: &ConfigRecord, b: &ConfigRecord) -> String {
    let (va, vb) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    let mut diffs = Vec::new();
    if let (Some(ma), Some(mb)) = (va.as_object(), vb.as_object()) {
        for (k, x) in ma {
            let y = mb.get(k).unwrap_or(&serde_json::Value::Null);
            if k == "scene"
                && let (Some(sa), Some(sb)) = (x.as_object(), y.as_object())
            {
                for (k2, x2) in sa {
                    let y2 = sb.get(k2).unwrap_or(&serde_json::Value::Null);
                    if x2 != y2 {
                        diffs.push(format!("scene.{k2} {x2} vs {y2}"));
                    }
                }
            } else if x != y {
                diffs.push(format!("{k} {x} vs {y}"));
            }
        }
    }
    diffs.join(", ")
}

/// Joins shard results (each a folder with a `results.json` of `grasp-place`) into the full
/// result, written to `out`. Refuses results of other experiments or configurations, and shards
/// that overlap or leave jobs out.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<GraspPlaceResults, ExperimentError> {
    let Some(first_dir) = dirs.first() else {
        return Err(ExperimentError::Merge(
            "report merge needs at least one result folder".into(),
        ));
    };
    let parts: Vec<(String, GraspPlaceResults)> = dirs
        .iter()
        .map(|d| {
            Ok((
                d.display().to_string(),
                read_results(d, EXPERIMENT, FORMAT)?,
            ))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let config = parts[0].1.config.clone();
    let strategies = config
        .strategies
        .iter()
        .map(|s| {
            parse_strategy(s).ok_or_else(|| {
                ExperimentError::Merge(format!(
                    "{}: unknown strategy `{s}` in the configuration",
                    first_dir.display()
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let all = jobs(config.trials, &config.weights_g, &strategies);
    for (name, p) in &parts {
        if p.config != config {
            return Err(ExperimentError::Merge(format!(
                "{name} and {} are results of different configurations ({}): they cannot be merged",
                parts[0].0,
                config_difference(&config, &p.config)
            )));
        }
        if p.jobs_total != all.len() {
            return Err(ExperimentError::Merge(format!(
                "{name}: jobs_total {} does not match its configuration's {} jobs",
                p.jobs_total,
                all.len()
            )));
        }
        for t in &p.trials {
            let ok = all.get(t.job).is_some_and(|j| {
                j.strategy.as_str() == t.strategy && j.weight_g == t.weight_g && j.trial == t.trial
            });
            if !ok {
                return Err(ExperimentError::Merge(format!(
                    "{name}: trial record of job {} ({} {} g trial {}) does not match its \
                     configuration's job list",
                    t.job, t.strategy, t.weight_g, t.trial
                )));
            }
        }
    }
    let describe = |i: usize| {
        all.get(i)
            .map(|j| format!("{} {} g trial {}", j.strategy.as_str(), j.weight_g, j.trial))
            .unwrap_or_default()
    };
    let trials = join_shards(
        all.len(),
        parts
            .into_iter()
            .map(|(name, p)| (name, p.trials))
            .collect(),
        |t: &TrialRecord| t.job,
        describe,
    )?;
    let res = GraspPlaceResults {
        experiment: EXPERIMENT.into(),
        format: FORMAT,
        rows: rows(&config, &trials),
        config,
        shard: None,
        jobs_total: all.len(),
        complete: true,
        trials,
    };
    write_report(&Report::create(out)?, &res)?;
    Ok(res)
}

fn paper_cell(strategy: &str, weight_g: u32, place: bool) -> Option<String> {
    let p = PAPER.iter().find(|p| p.0 == weight_g)?;
    match (strategy, place) {
        ("force" | "position", false) => Some(format!("{}/20", p.1)),
        ("force", true) => Some(format!("{}/19", p.2)),
        ("position", true) => Some(format!("{}/19", p.3)),
        _ => None,
    }
}

fn rate(ok: usize, n: usize) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        ok as f64 / n as f64
    }
}

/// Writes results.json, results.csv (one line per trial), results.md and, for a complete
/// result, rates.csv and success.png.
fn write_report(report: &Report, res: &GraspPlaceResults) -> Result<(), ExperimentError> {
    report.write_json("results.json", res)?;
    let header = [
        "job",
        "strategy",
        "weight_g",
        "trial",
        "start_x",
        "start_y",
        "grasp_ok",
        "place_ok",
        "failed_in",
        "failed_stage",
        "reason_class",
        "reason",
        "end_x",
        "end_y",
        "end_z",
    ];
    let csv: Vec<Vec<String>> = res
        .trials
        .iter()
        .map(|t| {
            vec![
                t.job.to_string(),
                t.strategy.clone(),
                t.weight_g.to_string(),
                t.trial.to_string(),
                format!("{:.4}", t.start[0]),
                format!("{:.4}", t.start[1]),
                t.grasp_ok.to_string(),
                t.place_ok.to_string(),
                t.failed_in.clone().unwrap_or_default(),
                t.failed_stage.map(|s| s.to_string()).unwrap_or_default(),
                t.reason_class.clone().unwrap_or_default(),
                csv_field(t.reason.as_deref().unwrap_or("")),
                format!("{:.4}", t.end[0]),
                format!("{:.4}", t.end[1]),
                format!("{:.4}", t.end[2]),
            ]
        })
        .collect();
    report.write_csv("results.csv", &header, &csv)?;
    report.write("results.md", &markdown(res))?;
    if res.complete {
        let mut rates = Vec::new();
        for r in &res.rows {
            rates.push(vec![
                r.strategy.clone(),
                r.weight_g.to_string(),
                format!("{:.4}", rate(r.grasp_ok, r.grasp_n)),
                format!("{:.4}", rate(r.place_ok, r.place_n)),
            ]);
        }
        for s in &res.config.strategies {
            for p in PAPER {
                if !res.config.weights_g.contains(&p.0) {
                    continue;
                }
                let place = if s == "force" { p.2 } else { p.3 };
                rates.push(vec![
                    format!("{s} (paper)"),
                    p.0.to_string(),
                    format!("{:.4}", f64::from(p.1) / 20.0),
                    format!("{:.4}", f64::from(place) / 19.0),
                ]);
            }
        }
        report.write_csv(
            "rates.csv",
            &["series", "weight_g", "grasp_rate", "place_rate"],
            &rates,
        )?;
        report.plot(&PlotSpec {
            csv: "rates.csv",
            png: "success.png",
            x: "weight_g",
            y: &["grasp_rate", "place_rate"],
            group: Some("series"),
            title: "Grasp (solid) and place (dashed) success vs weight (Table III)",
            xlabel: "bottle weight (g)",
            ylabel: "success rate (place: of the grasped trials)",
            equal: false,
        })?;
    }
    Ok(())
}

fn markdown(res: &GraspPlaceResults) -> String {
    let c = &res.config;
    let sc = &c.scene;
    let mut md = String::new();
    md.push_str("# Grasp and place a bottle under weight, force vs position (Table III)\n\n");
    if !res.complete {
        md.push_str(&format!(
            "**Partial result**: shard {} — {} of {} jobs. Join the shards with \
             `wbhold report merge DIR... --out DIR`.\n\n",
            res.shard
                .map(|s| s.to_string())
                .unwrap_or_else(|| "?".into()),
            res.trials.len(),
            res.jobs_total
        ));
    }
    // Table III layout: weight rows; grasp and place per strategy; ours (paper).
    let mut header = vec!["weight (g)".to_string()];
    for what in ["grasp", "place"] {
        for s in &c.strategies {
            header.push(format!("{what}, {s}"));
        }
    }
    let table: Vec<Vec<String>> = c
        .weights_g
        .iter()
        .map(|&w| {
            let mut line = vec![w.to_string()];
            for place in [false, true] {
                for s in &c.strategies {
                    let cell = res
                        .rows
                        .iter()
                        .find(|r| &r.strategy == s && r.weight_g == w)
                        .map(|r| {
                            if place {
                                format!("{}/{}", r.place_ok, r.place_n)
                            } else {
                                format!("{}/{}", r.grasp_ok, r.grasp_n)
                            }
                        })
                        .unwrap_or_else(|| "—".into());
                    let paper = paper_cell(s, w, place).unwrap_or_else(|| "—".into());
                    line.push(format!("**{cell}** ({paper})"));
                }
            }
            line
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    md.push_str(&md_table(&h, &table));
    md.push_str(&format!(
        "\nOurs in bold, the paper's in brackets. **grasp**: trials whose `gripper_grasp` \
         succeeded (approach, close, lift {lift:.0} cm, the bottle still between the pads) of all \
         {n} trials; **place**: trials whose `gripper_place` succeeded (released, upright within \
         10°, within {tol:.0} mm of the target horizontally and 20 mm vertically) of the trials \
         whose grasp succeeded — the paper's counting (place 19/19 after 19/20 grasps).\n\n",
        lift = GraspParams::new("", wbhold_sim::Side::Left, Strategy::Force).lift * 100.0,
        n = c.trials,
        tol = sc.tolerance_m * 1e3,
    ));
    let err_table: Vec<Vec<String>> = c
        .weights_g
        .iter()
        .map(|&w| {
            let mut line = vec![w.to_string()];
            for s in &c.strategies {
                let r = res
                    .rows
                    .iter()
                    .find(|r| &r.strategy == s && r.weight_g == w);
                line.push(
                    match r.and_then(|r| r.place_err_mm_mean.zip(r.place_err_mm_max)) {
                        Some((m, x)) => format!("{m:.1} / {x:.1}"),
                        None => "—".into(),
                    },
                );
            }
            line
        })
        .collect();
    let mut h = vec!["weight (g)".to_string()];
    h.extend(c.strategies.iter().map(|s| format!("{s}: mean / max (mm)")));
    let h: Vec<&str> = h.iter().map(String::as_str).collect();
    md.push_str(
        "Placement accuracy of the placed bottles: horizontal distance of the bottle's centre \
         from the target at the end of the trial.\n\n",
    );
    md.push_str(&md_table(&h, &err_table));
    md.push_str("\n## Setup\n\n");
    md.push_str(&format!(
        "- Scene: task `{}` (fingerprint `{}`): the G1 standing at the origin facing +x before a \
         table, the `{}` arm, place target ({:.3}, {:.3}, {:.3}) m ({} frame), tolerance {:.0} mm.\n",
        sc.task,
        sc.fingerprint,
        sc.arm,
        sc.place_target[0],
        sc.place_target[1],
        sc.place_target[2],
        sc.target_frame,
        sc.tolerance_m * 1e3
    ));
    md.push_str(&format!(
        "- Per trial: a fresh simulation, {:.1} s standing, `gripper_grasp`, then `gripper_place` \
         (which skips its own grasp: the bottle is held). Object `{}` with its mass set to the \
         weight.\n",
        sc.stand_s, sc.object
    ));
    md.push_str(&format!(
        "- Start pose: x uniform in [{:.2}, {:.2}] m, y uniform in [{:.2}, {:.2}] m (world), \
         z = {:.3} m (standing upright on the table), drawn from the splitmix64 stream of seed \
         {} (draws 2i, 2i+1 for trial i): the same {} poses for every strategy and weight \
         (a paired comparison).\n",
        sc.pose_x[0], sc.pose_x[1], sc.pose_y[0], sc.pose_y[1], sc.pose_z, c.seed, c.trials
    ));
    md.push_str(
        "- Force strategy: grip-force regulation at 3× what friction needs for the weight \
         (6–25 N per pad), lowering until the wrist feels the table, slow release. Position \
         strategy: the gripper closes fully, lowers to the planned height, opens.\n\n",
    );
    // Failure counts by phase and class, per strategy.
    let mut counts: BTreeMap<(String, String), BTreeMap<String, usize>> = BTreeMap::new();
    for t in &res.trials {
        if let (Some(p), Some(cl)) = (&t.failed_in, &t.reason_class) {
            *counts
                .entry((p.clone(), cl.clone()))
                .or_default()
                .entry(t.strategy.clone())
                .or_default() += 1;
        }
    }
    md.push_str("## Failures\n\n");
    if counts.is_empty() {
        md.push_str("None.\n");
    } else {
        let mut header = vec!["failed in", "reason"];
        header.extend(c.strategies.iter().map(String::as_str));
        let table: Vec<Vec<String>> = counts
            .iter()
            .map(|((p, cl), by)| {
                let mut line = vec![p.clone(), cl.clone()];
                line.extend(
                    c.strategies
                        .iter()
                        .map(|s| by.get(s).copied().unwrap_or(0).to_string()),
                );
                line
            })
            .collect();
        md.push_str(&md_table(&header, &table));
        md.push_str("\n### Failed trials\n\n");
        let table: Vec<Vec<String>> = res
            .trials
            .iter()
            .filter(|t| t.failed_in.is_some())
            .map(|t| {
                vec![
                    t.strategy.clone(),
                    t.weight_g.to_string(),
                    t.trial.to_string(),
                    format!("({:.3}, {:.3})", t.start[0], t.start[1]),
                    t.failed_in.clone().unwrap_or_default(),
                    t.failed_stage.map(|s| s.to_string()).unwrap_or_default(),
                    t.reason.clone().unwrap_or_default().replace('|', "/"),
                ]
            })
            .collect();
        md.push_str(&md_table(
            &[
                "strategy",
                "weight (g)",
                "trial",
                "start (x, y)",
                "failed in",
                "stage",
                "reason",
            ],
            &table,
        ));
    }
    md.push_str("\nPer-trial outcomes: `results.csv` and the `trials` list of `results.json`.\n");
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_are_deterministic_in_the_box_and_differ_between_trials() {
        let a: Vec<[f64; 2]> = (0..50).map(|i| trial_xy(7, i, POSE_X, POSE_Y)).collect();
        let b: Vec<[f64; 2]> = (0..50).map(|i| trial_xy(7, i, POSE_X, POSE_Y)).collect();
        assert_eq!(a, b);
        for p in &a {
            assert!(p[0] >= POSE_X[0] && p[0] < POSE_X[1], "{p:?}");
            assert!(p[1] >= POSE_Y[0] && p[1] < POSE_Y[1], "{p:?}");
        }
        assert_ne!(a[0], a[1]);
        assert_ne!(
            trial_xy(7, 0, POSE_X, POSE_Y),
            trial_xy(8, 0, POSE_X, POSE_Y)
        );
    }

    #[test]
    fn job_order() {
        let j = jobs(2, &[250, 500], &[Strategy::Force, Strategy::Position]);
        assert_eq!(j.len(), 8);
        assert_eq!((j[3].weight_g, j[3].trial), (500, 1));
        assert_eq!(j[4].strategy, Strategy::Position);
        assert!(j.iter().enumerate().all(|(i, x)| x.index == i));
    }
}
