//! `wbhold experiment hold-walk`: the paper's Table IV and Fig. 7 — hold an object with a body
//! hold, then walk forward with HOMIE until it drops or a distance cap (50 m), per hold, weight
//! and strategy. Trials run in parallel (rayon), split over machines with `--shard K/N`, joined
//! by `wbhold report merge`.
//!
//! A trial runs its hold's task file's steps (by default `tasks/hold_walk.toml` for the
//! wrist–torso hold, `tasks/under_arm_walk.toml` for the under-arm hold) with the sequencer and its
//! hold monitor, on a fresh [`Robot`]: the object's mass set to the weight, its start position
//! jittered by up to [`JITTER`] in x and y (seeded, paired across conditions), the hold step's
//! strategy (and, if given, force) set, and the task's last `walk` step turned into a walk of the
//! cap distance (later steps dropped). The distance is the pelvis's horizontal path length during
//! that walk until the hold monitor reports the object dropped (a hold that never forms, or
//! breaks before the walk, scores 0 m). Capped: the walk reached the cap with the object held.
use super::ExperimentError;
use super::common::{
    check_weights, csv_field, parse_strategy, read_results, task_fingerprint, trial_xy,
};
use super::report::{PlotSpec, Report, md_table};
use super::shard::{Shard, join_shards, reason_suffix, run_jobs};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use wbhold_behavior::{HoldKind, Sequencer};
use wbhold_log::EventSink;
use wbhold_robot::{PRESS_FILTER_S, Robot};
use wbhold_runtime::{Driver, Flow, RunError, Runner, StopReason};
use wbhold_sim::{Assets, Side};
use wbhold_task::{Step, Strategy, TaskFile, WalkUntil};

pub const EXPERIMENT: &str = "hold-walk";
pub const FORMAT: u32 = 2;
/// Largest offset (m) of the object's start position in x and y.
pub const JITTER: f64 = 0.004;
/// Force-series sampling period (s) kept per trial (Fig. 7).
pub const SERIES_PERIOD_S: f64 = 0.05;

/// The paper's Table IV (m; `None`: 50+): hold, weight (g), force, position.
pub const PAPER: [(&str, u32, Option<f64>, Option<f64>); 8] = [
    ("under_arm", 250, None, Some(19.79)),
    ("under_arm", 500, None, Some(18.14)),
    ("under_arm", 750, Some(30.67), Some(8.71)),
    ("under_arm", 1000, Some(17.50), Some(0.0)),
    ("wrist_torso", 250, None, Some(0.0)),
    ("wrist_torso", 500, None, Some(0.0)),
    ("wrist_torso", 750, None, Some(0.0)),
    ("wrist_torso", 1000, None, Some(0.0)),
];

/// What to run.
#[derive(Debug, Clone)]
pub struct HoldWalkOptions {
    pub holds: Vec<HoldKind>,
    pub weights_g: Vec<u32>,
    pub strategies: Vec<Strategy>,
    pub trials: usize,
    /// Walking distance cap (m).
    pub distance_m: f64,
    /// Press force (N) of the force strategy; `None`: the task's.
    pub force: Option<f64>,
    pub seed: u64,
    pub threads: usize,
    pub shard: Option<Shard>,
    /// The weight whose first trial Fig. 7 shows.
    pub fig7_weight_g: Option<u32>,
}

impl Default for HoldWalkOptions {
    fn default() -> Self {
        HoldWalkOptions {
            holds: vec![HoldKind::WristTorso],
            weights_g: vec![250, 500, 750, 1000],
            strategies: vec![Strategy::Force, Strategy::Position],
            trials: 1,
            distance_m: 50.0,
            force: None,
            seed: 0,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            shard: None,
            fig7_weight_g: None,
        }
    }
}

/// The task file a hold is measured with unless `--task` names one.
pub fn default_task(h: HoldKind) -> &'static str {
    match h {
        HoldKind::UnderArm => "tasks/under_arm_walk.toml",
        _ => "tasks/hold_walk.toml",
    }
}

/// A hold and the task it is measured with.
#[derive(Debug, Clone)]
pub struct HoldTask {
    pub hold: HoldKind,
    pub task: TaskFile,
    /// The task file's path, for the report.
    pub name: String,
}

/// The command-line name of a hold.
pub fn hold_name(h: HoldKind) -> &'static str {
    h.name()
}

pub fn parse_hold(s: &str) -> Option<HoldKind> {
    match s {
        "wrist_torso" => Some(HoldKind::WristTorso),
        "under_arm" => Some(HoldKind::UnderArm),
        _ => None,
    }
}

/// The configuration a result was made with (shards must agree on it to merge).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConfigRecord {
    pub holds: Vec<String>,
    pub weights_g: Vec<u32>,
    pub strategies: Vec<String>,
    pub trials: usize,
    pub distance_m: f64,
    pub force_n: Option<f64>,
    pub seed: u64,
    /// The task of each hold, in `holds` order.
    pub tasks: Vec<TaskRecord>,
    pub jitter_m: f64,
    pub fig7_weight_g: Option<u32>,
}

/// The task file a hold was measured with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskRecord {
    pub hold: String,
    pub task: String,
    /// Hash of the task file's parsed content.
    pub fingerprint: String,
}

/// One trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    pub job: usize,
    pub hold: String,
    pub strategy: String,
    pub weight_g: u32,
    pub trial: usize,
    pub start: [f64; 3],
    /// The hold formed (its step succeeded).
    pub held: bool,
    pub distance_m: f64,
    pub capped: bool,
    /// Why the trial ended short of the cap.
    pub reason: Option<String>,
    /// Mean wrist/forearm contact force while walking (N).
    pub walk_force_mean_n: Option<f64>,
    pub sim_time_s: f64,
    /// Contact force of the holding zone, low-passed (time constant
    /// [`PRESS_FILTER_S`]: contacts chatter tick to tick), every
    /// [`SERIES_PERIOD_S`] from the hold step's start: (time since the hold step began (s), N).
    pub series: Vec<[f64; 2]>,
    /// Time (since the hold step began) the walk started (s).
    pub walk_start_s: Option<f64>,
}

/// A table cell: one hold, strategy and weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub hold: String,
    pub strategy: String,
    pub weight_g: u32,
    /// Mean over the trials (m).
    pub distance_m: f64,
    /// Every trial reached the cap.
    pub capped: bool,
    pub trials: usize,
    pub capped_n: usize,
    pub distance_min_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoldWalkResults {
    pub experiment: String,
    pub format: u32,
    pub rows: Vec<Row>,
    pub config: ConfigRecord,
    pub shard: Option<Shard>,
    pub jobs_total: usize,
    pub complete: bool,
    pub trials: Vec<TrialRecord>,
}

#[derive(Debug, Clone, Copy)]
struct Job {
    index: usize,
    hold: HoldKind,
    strategy: Strategy,
    weight_g: u32,
    trial: usize,
}

fn jobs(c: &ConfigRecord) -> Result<Vec<Job>, ExperimentError> {
    let mut out = Vec::new();
    for h in &c.holds {
        let hold =
            parse_hold(h).ok_or_else(|| ExperimentError::Options(format!("unknown hold `{h}`")))?;
        for s in &c.strategies {
            let strategy = parse_strategy(s)
                .ok_or_else(|| ExperimentError::Options(format!("unknown strategy `{s}`")))?;
            for &weight_g in &c.weights_g {
                for trial in 0..c.trials {
                    out.push(Job {
                        index: out.len(),
                        hold,
                        strategy,
                        weight_g,
                        trial,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// Where in the task the experiment works: the hold step, its object and the final walk.
struct Setup {
    hold_step: usize,
    walk_step: usize,
    object_index: usize,
    side: Side,
}

fn setup(task: &TaskFile, hold: HoldKind) -> Result<Setup, ExperimentError> {
    let unsupported = |m: String| ExperimentError::Task(format!("task `{}`: {m}", task.task.name));
    let found = task
        .steps
        .iter()
        .enumerate()
        .find_map(|(i, s)| match (hold, s) {
            (HoldKind::WristTorso, Step::WristTorsoHold(h)) => Some((i, h.object.clone(), h.arm)),
            (HoldKind::UnderArm, Step::UnderArmHold(h)) => Some((i, h.object.clone(), h.arm)),
            _ => None,
        });
    let (hold_step, object, side) = found.ok_or_else(|| {
        unsupported(format!(
            "no {} step: the experiment holds with it (see {})",
            match hold {
                HoldKind::UnderArm => "under_arm_hold",
                _ => "wrist_torso_hold",
            },
            default_task(hold)
        ))
    })?;
    if hold == HoldKind::Gripper {
        return Err(ExperimentError::Options(
            "hold-walk measures body holds: wrist_torso, under_arm".into(),
        ));
    }
    let walk_step = task
        .steps
        .iter()
        .rposition(|s| matches!(s, Step::Walk(_)))
        .filter(|&w| w > hold_step)
        .ok_or_else(|| unsupported("no walk step after the hold step".into()))?;
    let object_index = task
        .objects
        .iter()
        .position(|o| o.name == object)
        .ok_or_else(|| unsupported(format!("the hold's object `{object}` is not an object")))?;
    Ok(Setup {
        hold_step,
        walk_step,
        object_index,
        side,
    })
}

/// The trial's task: weight, jittered start, strategy, force, the capped walk.
fn trial_task(base: &TaskFile, s: &Setup, c: &ConfigRecord, job: &Job) -> TaskFile {
    let mut task = base.clone();
    let o = &mut task.objects[s.object_index];
    o.mass = f64::from(job.weight_g) / 1000.0;
    let p = o.pos;
    let xy = trial_xy(
        c.seed,
        job.trial,
        [p[0] - JITTER, p[0] + JITTER],
        [p[1] - JITTER, p[1] + JITTER],
    );
    o.pos = [xy[0], xy[1], p[2]];
    match &mut task.steps[s.hold_step] {
        Step::WristTorsoHold(h) => {
            h.strategy = job.strategy;
            if let Some(f) = c.force_n {
                h.force = f;
            }
        }
        Step::UnderArmHold(h) => {
            h.strategy = job.strategy;
            if let Some(f) = c.force_n {
                h.force = f;
            }
        }
        _ => {}
    }
    if let Step::Walk(w) = &mut task.steps[s.walk_step] {
        w.until = WalkUntil::Distance(c.distance_m);
        w.timeout = Some(2.0 * c.distance_m / w.vx.hypot(w.vy).max(0.05) + 20.0);
    }
    task.steps.truncate(s.walk_step + 1);
    task
}

/// A trial as a driver of the run loop: the task's steps under the sequencer; between update
/// and tick the walked distance and the holding zone's force, after every tick the low-passed
/// force series.
struct Trial<'a> {
    seq: Sequencer,
    setup: &'a Setup,
    frame: wbhold_robot::ArmFrame,
    every: u64,
    lowpass: f64,
    rec: TrialRecord,
    hold_t0: Option<f64>,
    last_xy: Option<[f64; 2]>,
    f_sum: f64,
    f_n: u64,
    filtered: f64,
}

impl Driver for Trial<'_> {
    fn update(&mut self, robot: &mut Robot, events: &mut dyn EventSink) -> Result<Flow, RunError> {
        let flow = Driver::update(&mut self.seq, robot, events)?;
        if flow != Flow::Running {
            return Ok(flow);
        }
        let s = self.setup;
        let cur = self.seq.current();
        if self.hold_t0.is_none() && cur == Some(s.hold_step) {
            self.hold_t0 = Some(robot.time());
        }
        if cur == Some(s.walk_step) {
            let p = robot.sim().xpos(robot.pelvis());
            if let Some(q) = self.last_xy {
                self.rec.distance_m += (p[0] - q[0]).hypot(p[1] - q[1]);
            } else if let Some(t0) = self.hold_t0 {
                self.rec.walk_start_s = Some(robot.time() - t0);
            }
            self.last_xy = Some([p[0], p[1]]);
            self.f_sum += robot.zone_force(s.side, self.frame);
            self.f_n += 1;
        }
        Ok(Flow::Running)
    }

    fn observe(&mut self, robot: &Robot, tick: u64) -> Result<(), RunError> {
        if let Some(t0) = self.hold_t0 {
            self.filtered +=
                self.lowpass * (robot.zone_force(self.setup.side, self.frame) - self.filtered);
            if tick.is_multiple_of(self.every) {
                self.rec.series.push([
                    ((robot.time() - t0) * 1e3).round() / 1e3,
                    (self.filtered * 1e3).round() / 1e3,
                ]);
            }
        }
        Ok(())
    }

    fn abort(
        &mut self,
        robot: &mut Robot,
        events: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError> {
        let during = self
            .seq
            .current()
            .map(|i| format!(" in step {i}"))
            .unwrap_or_default();
        self.rec.reason = Some(match why {
            StopReason::Fell => format!("the robot fell{during}"),
            other => format!("{}{during}", other.label()),
        });
        Driver::abort(&mut self.seq, robot, events, why)
    }
}

fn run_trial(
    assets: &Assets,
    base: &TaskFile,
    s: &Setup,
    c: &ConfigRecord,
    job: &Job,
) -> Result<TrialRecord, RunError> {
    let task = trial_task(base, s, c, job);
    let robot = Robot::new(assets, &task)?;
    let dt = robot.sim().timestep();
    let rec = TrialRecord {
        job: job.index,
        hold: hold_name(job.hold).into(),
        strategy: job.strategy.as_str().into(),
        weight_g: job.weight_g,
        trial: job.trial,
        start: task.objects[s.object_index].pos,
        held: false,
        distance_m: 0.0,
        capped: false,
        reason: None,
        walk_force_mean_n: None,
        sim_time_s: 0.0,
        series: Vec::new(),
        walk_start_s: None,
    };
    let trial = Trial {
        seq: Sequencer::new(&task.steps),
        setup: s,
        frame: job.hold.frame(),
        every: (SERIES_PERIOD_S / dt).round().max(1.0) as u64,
        lowpass: (dt / PRESS_FILTER_S).min(1.0),
        rec,
        hold_t0: None,
        last_xy: None,
        f_sum: 0.0,
        f_n: 0,
        filtered: 0.0,
    };
    let mut runner = Runner::new(robot, trial);
    let reason = runner.run(&|| false)?;
    let end = runner.finish(&StopReason::Completed, Ok(()))?;
    let Trial {
        seq,
        mut rec,
        f_sum,
        f_n,
        ..
    } = end.driver;
    rec.held = seq.results().iter().any(|r| r.index == s.hold_step && r.ok);
    rec.capped = reason == StopReason::Completed;
    if rec.reason.is_none()
        && let Some(r) = seq.results().iter().find(|r| !r.ok)
    {
        rec.reason = Some(format!("step {} ({}): {}", r.index, r.kind, r.message));
    }
    rec.distance_m = (rec.distance_m * 1e3).round() / 1e3;
    rec.walk_force_mean_n = (f_n > 0).then(|| ((f_sum / f_n as f64) * 1e3).round() / 1e3);
    rec.sim_time_s = end.robot.time();
    Ok(rec)
}

fn rows(c: &ConfigRecord, trials: &[TrialRecord]) -> Vec<Row> {
    let mut out = Vec::new();
    for h in &c.holds {
        for s in &c.strategies {
            for &w in &c.weights_g {
                let mine: Vec<&TrialRecord> = trials
                    .iter()
                    .filter(|t| &t.hold == h && &t.strategy == s && t.weight_g == w)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let d: Vec<f64> = mine.iter().map(|t| t.distance_m).collect();
                let capped_n = mine.iter().filter(|t| t.capped).count();
                out.push(Row {
                    hold: h.clone(),
                    strategy: s.clone(),
                    weight_g: w,
                    distance_m: (d.iter().sum::<f64>() / d.len() as f64 * 100.0).round() / 100.0,
                    capped: capped_n == mine.len(),
                    trials: mine.len(),
                    capped_n,
                    distance_min_m: d.iter().copied().fold(f64::INFINITY, f64::min),
                });
            }
        }
    }
    out
}

fn validate(o: &HoldWalkOptions) -> Result<(), ExperimentError> {
    let bad = |m: &str| Err(ExperimentError::Options(m.into()));
    if o.trials == 0 {
        return bad("--trials must be at least 1");
    }
    check_weights(&o.weights_g)?;
    if o.holds.is_empty() || o.strategies.is_empty() {
        return bad("--hold and --strategy need at least one value each");
    }
    if !(o.distance_m.is_finite() && o.distance_m > 0.0 && o.distance_m <= 1000.0) {
        return bad("--distance must be in (0, 1000] m");
    }
    if o.force
        .is_some_and(|f| !(f.is_finite() && f > 0.0 && f <= 100.0))
    {
        return bad("--force must be in (0, 100] N");
    }
    Ok(())
}

/// Runs the experiment (or one shard of it) and writes its report to `out`.
pub fn hold_walk(
    tasks: &[HoldTask],
    o: &HoldWalkOptions,
    out: &Path,
) -> Result<HoldWalkResults, ExperimentError> {
    validate(o)?;
    let setups: Vec<(HoldKind, &TaskFile, Setup)> = o
        .holds
        .iter()
        .map(|&h| {
            let t = tasks.iter().find(|t| t.hold == h).ok_or_else(|| {
                ExperimentError::Options(format!("no task for the {} hold", h.label()))
            })?;
            Ok((h, &t.task, setup(&t.task, h)?))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let task_records = o
        .holds
        .iter()
        .filter_map(|&h| tasks.iter().find(|t| t.hold == h))
        .map(|t| {
            Ok(TaskRecord {
                hold: hold_name(t.hold).into(),
                task: t.name.clone(),
                fingerprint: task_fingerprint(&t.task)?,
            })
        })
        .collect::<Result<Vec<_>, ExperimentError>>()?;
    let config = ConfigRecord {
        holds: o.holds.iter().map(|&h| hold_name(h).into()).collect(),
        weights_g: o.weights_g.clone(),
        strategies: o.strategies.iter().map(|s| s.as_str().into()).collect(),
        trials: o.trials,
        distance_m: o.distance_m,
        force_n: o.force,
        seed: o.seed,
        tasks: task_records,
        jitter_m: JITTER,
        fig7_weight_g: o.fig7_weight_g,
    };
    let all = jobs(&config)?;
    let mine: Vec<Job> = all
        .iter()
        .filter(|j| o.shard.is_none_or(|s| s.has(j.index)))
        .copied()
        .collect();
    let report = Report::create(out)?;
    let assets = Assets::locate().map_err(RunError::from)?;
    let trials = run_jobs(
        &mine,
        o.threads,
        |job| -> Result<TrialRecord, ExperimentError> {
            let (task, s) = setups
                .iter()
                .find(|(h, _, _)| *h == job.hold)
                .map(|(_, t, s)| (*t, s))
                .ok_or_else(|| ExperimentError::Options("hold without a setup".into()))?;
            Ok(run_trial(&assets, task, s, &config, job)?)
        },
        |t: &TrialRecord| {
            format!(
                "{} {} {} g trial {}: {:.2} m{}{}",
                t.hold,
                t.strategy,
                t.weight_g,
                t.trial,
                t.distance_m,
                if t.capped { " (cap)" } else { "" },
                reason_suffix(&t.reason)
            )
        },
        |job| format!("hold-walk job {}", job.index),
    )?;
    let complete = trials.len() == all.len();
    let res = HoldWalkResults {
        experiment: EXPERIMENT.into(),
        format: FORMAT,
        rows: rows(&config, &trials),
        shard: if complete { None } else { o.shard },
        jobs_total: all.len(),
        complete,
        config,
        trials,
    };
    write_report(&report, &res)?;
    Ok(res)
}

/// Joins `hold-walk` shard results into the full result, written to `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<HoldWalkResults, ExperimentError> {
    let parts: Vec<(String, HoldWalkResults)> = dirs
        .iter()
        .map(|d| {
            Ok((
                d.display().to_string(),
                read_results(d, EXPERIMENT, FORMAT)?,
            ))
        })
        .collect::<Result<_, ExperimentError>>()?;
    let Some((first, first_res)) = parts.first() else {
        return Err(ExperimentError::Merge(
            "report merge needs at least one result folder".into(),
        ));
    };
    let config = first_res.config.clone();
    let all = jobs(&config)?;
    for (name, p) in &parts {
        if p.config != config {
            return Err(ExperimentError::Merge(format!(
                "{name} and {first} are results of different configurations: they cannot be \
                 merged"
            )));
        }
        for t in &p.trials {
            let ok = all.get(t.job).is_some_and(|j| {
                hold_name(j.hold) == t.hold
                    && j.strategy.as_str() == t.strategy
                    && j.weight_g == t.weight_g
                    && j.trial == t.trial
            });
            if !ok {
                return Err(ExperimentError::Merge(format!(
                    "{name}: trial record of job {} does not match its configuration's job list",
                    t.job
                )));
            }
        }
    }
    let describe = |i: usize| {
        all.get(i)
            .map(|j| {
                format!(
                    "{} {} {} g trial {}",
                    hold_name(j.hold),
                    j.strategy.as_str(),
                    j.weight_g,
                    j.trial
                )
            })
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
    let res = HoldWalkResults {
        experiment: EXPERIMENT.into(),
        format: FORMAT,
        rows: rows(&config, &trials),
        shard: None,
        jobs_total: all.len(),
        complete: true,
        config,
        trials,
    };
    write_report(&Report::create(out)?, &res)?;
    Ok(res)
}

fn paper_cell(hold: &str, strategy: &str, weight_g: u32) -> String {
    let Some(p) = PAPER.iter().find(|p| p.0 == hold && p.1 == weight_g) else {
        return "—".into();
    };
    let v = if strategy == "force" { p.2 } else { p.3 };
    v.map_or("50+".into(), |d| format!("{d:.2}"))
}

fn cell(r: &Row, cap: f64) -> String {
    if r.capped {
        format!("{cap}+")
    } else if r.trials > 1 {
        format!("{:.2} ({}/{} capped)", r.distance_m, r.capped_n, r.trials)
    } else {
        format!("{:.2}", r.distance_m)
    }
}

fn write_report(report: &Report, res: &HoldWalkResults) -> Result<(), ExperimentError> {
    report.write_json("results.json", res)?;
    let c = &res.config;
    let header = [
        "job",
        "hold",
        "strategy",
        "weight_g",
        "trial",
        "held",
        "distance_m",
        "capped",
        "walk_force_mean_n",
        "reason",
    ];
    let lines: Vec<Vec<String>> = res
        .trials
        .iter()
        .map(|t| {
            vec![
                t.job.to_string(),
                t.hold.clone(),
                t.strategy.clone(),
                t.weight_g.to_string(),
                t.trial.to_string(),
                t.held.to_string(),
                format!("{:.3}", t.distance_m),
                t.capped.to_string(),
                t.walk_force_mean_n
                    .map(|f| format!("{f:.3}"))
                    .unwrap_or_default(),
                csv_field(t.reason.as_deref().unwrap_or("")),
            ]
        })
        .collect();
    report.write_csv("results.csv", &header, &lines)?;
    let mut md = String::from("# Hold an object and walk until it drops (Table IV, Fig. 7)\n\n");
    if !res.complete {
        md.push_str(&format!(
            "**Partial result**: {} of {} jobs. Join the shards with `wbhold report merge`.\n\n",
            res.trials.len(),
            res.jobs_total
        ));
    }
    let mut head = vec!["hold".to_string(), "weight (g)".to_string()];
    for s in &c.strategies {
        head.push(format!("{s} (m)"));
        head.push(format!("paper {s}"));
    }
    let mut table = Vec::new();
    for h in &c.holds {
        for &w in &c.weights_g {
            let mut line = vec![h.clone(), w.to_string()];
            for s in &c.strategies {
                line.push(
                    res.rows
                        .iter()
                        .find(|r| &r.hold == h && &r.strategy == s && r.weight_g == w)
                        .map_or("—".into(), |r| cell(r, c.distance_m)),
                );
                line.push(paper_cell(h, s, w));
            }
            table.push(line);
        }
    }
    let head_ref: Vec<&str> = head.iter().map(String::as_str).collect();
    md.push_str(&md_table(&head_ref, &table));
    md.push_str(&format!(
        "\nDistance walked (HOMIE, forward) with the object held, until it dropped or {} m \
         (\"{}+\"); mean of {} trial(s) per cell, the object's start jittered ±{:.0} mm \
         (seed {}). Tasks: {}; press force {}.\n",
        c.distance_m,
        c.distance_m,
        c.trials,
        c.jitter_m * 1e3,
        c.seed,
        c.tasks
            .iter()
            .map(|t| format!("{} `{}`", t.hold, t.task))
            .collect::<Vec<_>>()
            .join(", "),
        c.force_n
            .map_or("as in the task".into(), |f| format!("{f} N"))
    ));
    md.push_str("\n## Trials\n\n");
    let trial_rows: Vec<Vec<String>> = res
        .trials
        .iter()
        .map(|t| {
            vec![
                t.hold.clone(),
                t.strategy.clone(),
                t.weight_g.to_string(),
                t.trial.to_string(),
                format!("{:.2}", t.distance_m),
                t.walk_force_mean_n
                    .map(|f| format!("{f:.2}"))
                    .unwrap_or_default(),
                t.reason.clone().unwrap_or_else(|| "reached the cap".into()),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "hold",
            "strategy",
            "weight (g)",
            "trial",
            "distance (m)",
            "walk force (N)",
            "outcome",
        ],
        &trial_rows,
    ));
    report.write("results.md", &md)?;
    if res.complete {
        write_fig7(report, res)?;
    }
    Ok(())
}

/// Fig. 7: the holding zone's contact force over time, one line per strategy, for the first
/// trial at the chosen weight (default: 500 g if measured, else the first weight).
fn write_fig7(report: &Report, res: &HoldWalkResults) -> Result<(), ExperimentError> {
    let c = &res.config;
    let weight = c
        .fig7_weight_g
        .or_else(|| c.weights_g.contains(&500).then_some(500))
        .or_else(|| c.weights_g.first().copied());
    let Some(weight) = weight else {
        return Ok(());
    };
    let mut lines = Vec::new();
    for hold in &c.holds {
        for s in &c.strategies {
            if let Some(t) = res.trials.iter().find(|t| {
                &t.hold == hold && &t.strategy == s && t.weight_g == weight && t.trial == 0
            }) {
                for p in &t.series {
                    lines.push(vec![
                        format!("{:.3}", p[0]),
                        format!("{:.3}", p[1]),
                        format!("{hold} {s}"),
                    ]);
                }
            }
        }
    }
    if lines.is_empty() {
        return Ok(());
    }
    report.write_csv("fig7.csv", &["time_s", "force_n", "hold_strategy"], &lines)?;
    let title = format!("{weight} g: contact force of the holding zone from the hold's start");
    report.plot(&PlotSpec {
        csv: "fig7.csv",
        png: "fig7.png",
        x: "time_s",
        y: &["force_n"],
        group: Some("hold_strategy"),
        title: &title,
        xlabel: "time since the hold step began (s)",
        ylabel: "wrist / upper-arm contact force, 0.2 s low-pass (N)",
        equal: false,
    })?;
    Ok(())
}
