//! `wbhold experiment reach|circle`: the paper's upper-body controller experiments (Table I,
//! Fig. 6), per controller variant, with the robot standing.
use super::ExperimentError;
use super::report::{PlotSpec, Report, md_table, mean_std};
use super::shard::parallel;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path as FsPath;
use wbhold_control::Variant;
use wbhold_kin::frames::{distance, rotate_yaw, yaw_of_quat};
use wbhold_log::EventSink;
use wbhold_robot::{ArmFrame, ArmReference, Circle, Line, Path, Robot};
use wbhold_runtime::{Driver, Flow, RunError, Runner, StopReason};
use wbhold_sim::Assets;
use wbhold_sim::Side;
use wbhold_task::TaskFile;

/// Steps per trial (the paper's 7000 timesteps at 1 ms).
pub const TRIAL_STEPS: usize = 7000;
/// The reach threshold for T_min (m).
pub const REACH_THRESHOLD: f64 = 0.01;
/// Minimum-jerk duration of the straight-line reach reference (s).
pub const REACH_MOVE_TIME: f64 = 0.7;
/// Circle radius (m).
pub const CIRCLE_RADIUS: f64 = 0.1;

/// The 10 static reach targets: offsets (m) of the left pinch point from where it starts, in
/// the robot's heading frame (x forward, y left, z up). All inside the left arm's workspace and
/// clear of the torso: the IK knows no collisions, and inward targets (y < −0.05 with the hand
/// raised) make the upper arm hit the torso.
pub const REACH_OFFSETS: [[f64; 3]; 10] = [
    [0.10, 0.00, 0.10],
    [0.05, 0.10, 0.00],
    [0.05, 0.15, 0.10],
    [0.10, -0.05, -0.05],
    [-0.05, 0.05, 0.20],
    [0.12, 0.00, 0.00],
    [0.00, 0.12, 0.05],
    [0.10, 0.10, -0.08],
    [-0.08, 0.00, 0.10],
    [0.08, 0.05, 0.22],
];

/// Options shared by both experiments.
#[derive(Debug, Clone)]
pub struct ArmExperiment {
    pub variants: Vec<Variant>,
    /// IK rate of the reference generation (Hz).
    pub ik_rate: f64,
    /// Worker threads for the independent trials.
    pub threads: usize,
}

impl Default for ArmExperiment {
    fn default() -> Self {
        ArmExperiment {
            variants: Variant::ALL.to_vec(),
            ik_rate: 100.0,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
        }
    }
}

/// One trial's trace: per step, the target and the actual pinch point.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    pub target: Vec<[f64; 3]>,
    pub actual: Vec<[f64; 3]>,
    pub fell: bool,
}

/// Ticks the stance settles for before a trial (not counted).
const SETTLE_TICKS: u64 = 500;

type MakePath<'a> = &'a (dyn Fn(&Robot) -> Box<dyn Path> + Sync);

/// A trial as a driver of the run loop: the stance settles, then the left pinch point
/// follows `make_path(start)` for [`TRIAL_STEPS`] ticks, traced after every tick.
struct ArmTrial<'a> {
    variant: Variant,
    ik_rate: f64,
    make_path: MakePath<'a>,
    reference: Option<ArmReference>,
    /// Ticks of settling done so far.
    settled: u64,
    /// Ticks of the trial done so far.
    k: usize,
    site: usize,
    trace: Trace,
}

impl Driver for ArmTrial<'_> {
    fn update(&mut self, robot: &mut Robot, _: &mut dyn EventSink) -> Result<Flow, RunError> {
        if self.reference.is_none() {
            if self.settled < SETTLE_TICKS {
                self.settled += 1;
                return Ok(Flow::Running);
            }
            let upper = robot.upper_mut();
            upper.variant = self.variant;
            upper.reset();
            let path = (self.make_path)(robot);
            self.reference = Some(ArmReference::plan(robot, "left_pinch", path, self.ik_rate)?);
            self.site = robot.sim().site_id("left_pinch")?;
        }
        if self.k >= TRIAL_STEPS {
            return Ok(Flow::Finished);
        }
        let t = self.k as f64 * robot.sim().timestep();
        if let Some(r) = &mut self.reference {
            r.apply(robot, t)?;
        }
        Ok(Flow::Running)
    }

    fn observe(&mut self, robot: &Robot, _: u64) -> Result<(), RunError> {
        let Some(r) = &self.reference else {
            return Ok(());
        };
        let dt = robot.sim().timestep();
        self.trace.target.push(r.target(self.k as f64 * dt + dt));
        self.trace.actual.push(robot.sim().site_xpos(self.site));
        self.k += 1;
        Ok(())
    }

    fn abort(
        &mut self,
        _: &mut Robot,
        _: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError> {
        self.trace.fell = *why == StopReason::Fell;
        Ok(())
    }
}

/// Runs one trial: a fresh standing robot, the left pinch point following `make_path(start)`.
fn trial(
    assets: &Assets,
    task: &TaskFile,
    variant: Variant,
    ik_rate: f64,
    make_path: MakePath<'_>,
) -> Result<Trace, RunError> {
    let robot = Robot::new(assets, task)?;
    let driver = ArmTrial {
        variant,
        ik_rate,
        make_path,
        reference: None,
        settled: 0,
        k: 0,
        site: 0,
        trace: Trace::default(),
    };
    let mut runner = Runner::new(robot, driver);
    match runner.run(&|| false)? {
        StopReason::Unstable(why) => Err(RunError::Sim(wbhold_sim::SimError::Unstable {
            time: runner.robot().time(),
            reason: why,
        })),
        _ => Ok(runner.finish(&StopReason::Completed, Ok(()))?.driver.trace),
    }
}

fn heading_offset(robot: &Robot, off: [f64; 3]) -> [f64; 3] {
    rotate_yaw(yaw_of_quat(robot.sim().xquat(robot.pelvis())), off)
}

/// Per-variant results of the reach experiment (Table I).
#[derive(Debug, Clone, Serialize)]
pub struct ReachRow {
    #[serde(rename = "E_x_mm")]
    pub e_x_mm: f64,
    pub sigma_x_mm: f64,
    /// Mean first step with error < 10 mm over the trials that got there; null if none did.
    #[serde(rename = "T_min_steps")]
    pub t_min_steps: Option<f64>,
    #[serde(rename = "sigma_T_steps")]
    pub sigma_t_steps: Option<f64>,
    /// Trials that reached 10 mm.
    pub reached: usize,
    pub trials: usize,
    pub fell: usize,
}

/// `reach`: 10 static targets per variant.
pub fn reach(
    task: &TaskFile,
    opts: &ArmExperiment,
    out: &FsPath,
) -> Result<BTreeMap<String, ReachRow>, ExperimentError> {
    let assets = Assets::locate().map_err(RunError::from)?;
    let report = Report::create(out)?;
    let jobs: Vec<(Variant, usize)> = opts
        .variants
        .iter()
        .flat_map(|&v| (0..REACH_OFFSETS.len()).map(move |i| (v, i)))
        .collect();
    let results = parallel(&jobs, opts.threads, |&(v, i)| {
        let make = move |r: &Robot| -> Box<dyn Path> {
            let p0 = r.sim().site_xpos(r.zone_site(Side::Left, ArmFrame::Pinch));
            let d = heading_offset(r, REACH_OFFSETS[i]);
            Box::new(Line {
                from: p0,
                to: [p0[0] + d[0], p0[1] + d[1], p0[2] + d[2]],
                move_time: REACH_MOVE_TIME,
                total: TRIAL_STEPS as f64 * 0.001,
            })
        };
        trial(&assets, task, v, opts.ik_rate, &make)
    })?;
    let mut rows = BTreeMap::new();
    let mut csv = Vec::new();
    let mut detail = Vec::new();
    for &v in &opts.variants {
        let (mut finals, mut tmins, mut fell) = (Vec::new(), Vec::new(), 0);
        for ((jv, i), r) in jobs.iter().zip(&results) {
            if *jv != v {
                continue;
            }
            let tr = r
                .as_ref()
                .map_err(|e| ExperimentError::Job(format!("reach {} target {i}: {e}", v.name())))?;
            // The static target is where the line ends.
            let goal = *tr.target.last().unwrap_or(&[0.0; 3]);
            let errs: Vec<f64> = tr.actual.iter().map(|a| distance(*a, goal)).collect();
            let final_err = *errs.last().unwrap_or(&f64::NAN);
            let tmin = errs.iter().position(|&e| e < REACH_THRESHOLD);
            fell += usize::from(tr.fell);
            finals.push(final_err * 1e3);
            if let Some(t) = tmin {
                tmins.push(t as f64);
            }
            for (k, e) in errs.iter().enumerate().step_by(10) {
                csv.push(vec![
                    v.name().to_string(),
                    i.to_string(),
                    k.to_string(),
                    format!("{:.3}", e * 1e3),
                ]);
            }
            detail.push(vec![
                v.name().to_string(),
                i.to_string(),
                format!("{:.2}", final_err * 1e3),
                tmin.map(|t| t.to_string()).unwrap_or_else(|| "—".into()),
            ]);
        }
        let (e, se) = mean_std(&finals);
        let (t, st) = mean_std(&tmins);
        rows.insert(
            v.name().to_string(),
            ReachRow {
                e_x_mm: e,
                sigma_x_mm: se,
                t_min_steps: (!tmins.is_empty()).then_some(t),
                sigma_t_steps: (!tmins.is_empty()).then_some(st),
                reached: tmins.len(),
                trials: finals.len(),
                fell,
            },
        );
    }
    report.write_csv(
        "results.csv",
        &["variant", "target", "step", "error_mm"],
        &csv,
    )?;
    report.write_json(
        "results.json",
        &serde_json::json!({ "reach": { "variants": &rows } }),
    )?;
    let paper: BTreeMap<&str, (&str, &str, &str, &str)> = [
        ("full", ("1.9", "0.8", "1864", "828.3")),
        ("no_vel_pid", ("1.9", "0.8", "1968", "864.2")),
        ("pd", ("41.8", "12.5", "—", "—")),
    ]
    .into_iter()
    .collect();
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|(name, r)| {
            let p = paper
                .get(name.as_str())
                .copied()
                .unwrap_or(("", "", "", ""));
            vec![
                name.clone(),
                format!("{:.2}", r.e_x_mm),
                format!("{:.2}", r.sigma_x_mm),
                r.t_min_steps
                    .map(|t| format!("{t:.0}"))
                    .unwrap_or_else(|| "never".into()),
                r.sigma_t_steps
                    .map(|t| format!("{t:.0}"))
                    .unwrap_or_else(|| "—".into()),
                format!("{}/{}", r.reached, r.trials),
                format!("{} / {} / {} / {}", p.0, p.1, p.2, p.3),
            ]
        })
        .collect();
    let md = format!(
        "# Reach: left pinch point to 10 static targets, standing (Table I)\n\n{}\n\
         E_x: mean final Euclidean error after {TRIAL_STEPS} steps; σ_x its standard deviation; \
         T_min: first step with error < 10 mm (mean over trials that reached it); σ_T its standard \
         deviation. Reference: straight line with {REACH_MOVE_TIME} s minimum-jerk timing, IK at {} Hz.\n\n\
         ## Per target\n\n{}",
        md_table(
            &[
                "variant",
                "E_x (mm)",
                "σ_x (mm)",
                "T_min (steps)",
                "σ_T (steps)",
                "reached 10 mm",
                "paper E_x / σ_x / T_min / σ_T"
            ],
            &table
        ),
        opts.ik_rate,
        md_table(
            &["variant", "target", "final error (mm)", "T_min (steps)"],
            &detail
        ),
    );
    report.write("results.md", &md)?;
    // Mean error over the targets vs time, per variant.
    let mut mean_rows = Vec::new();
    for &v in &opts.variants {
        let mut sums: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
        for r in csv.iter().filter(|r| r[0] == v.name()) {
            let k: usize = r[2].parse().unwrap_or(0);
            let e: f64 = r[3].parse().unwrap_or(f64::NAN);
            let s = sums.entry(k).or_insert((0.0, 0));
            s.0 += e;
            s.1 += 1;
        }
        for (k, (s, n)) in sums {
            mean_rows.push(vec![
                v.name().to_string(),
                k.to_string(),
                format!("{:.3}", s / n as f64),
            ]);
        }
    }
    report.write_csv(
        "reach_mean_error.csv",
        &["variant", "step", "mean_error_mm"],
        &mean_rows,
    )?;
    report.plot(&PlotSpec {
        csv: "reach_mean_error.csv",
        png: "reach_error.png",
        x: "step",
        y: &["mean_error_mm"],
        group: Some("variant"),
        title: "Reach: mean pinch error over 10 targets",
        xlabel: "step (1 ms)",
        ylabel: "error (mm)",
        equal: false,
    })?;
    Ok(rows)
}

/// Per-variant result of the circle experiment (Fig. 6).
#[derive(Debug, Clone, Serialize)]
pub struct CircleRow {
    pub mean_error_pct: f64,
    pub max_error_mm: f64,
    pub fell: bool,
}

/// `circle`: the left pinch point follows a 0.1 m circle in the world y–z plane.
pub fn circle(
    task: &TaskFile,
    opts: &ArmExperiment,
    out: &FsPath,
) -> Result<BTreeMap<String, CircleRow>, ExperimentError> {
    let assets = Assets::locate().map_err(RunError::from)?;
    let report = Report::create(out)?;
    let results = parallel(&opts.variants, opts.threads, |&v| {
        let make = |r: &Robot| -> Box<dyn Path> {
            Box::new(Circle {
                start: r.sim().site_xpos(r.zone_site(Side::Left, ArmFrame::Pinch)),
                radius: CIRCLE_RADIUS,
                total: TRIAL_STEPS as f64 * 0.001,
            })
        };
        trial(&assets, task, v, opts.ik_rate, &make)
    })?;
    let mut rows = BTreeMap::new();
    let mut csv = Vec::new();
    for (v, r) in opts.variants.iter().zip(&results) {
        let tr = r
            .as_ref()
            .map_err(|e| ExperimentError::Job(format!("circle {}: {e}", v.name())))?;
        let errs: Vec<f64> = tr
            .actual
            .iter()
            .zip(&tr.target)
            .map(|(a, t)| distance(*a, *t))
            .collect();
        let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
        rows.insert(
            v.name().to_string(),
            CircleRow {
                mean_error_pct: mean / CIRCLE_RADIUS * 100.0,
                max_error_mm: errs.iter().cloned().fold(0.0, f64::max) * 1e3,
                fell: tr.fell,
            },
        );
        for (k, (a, t)) in tr.actual.iter().zip(&tr.target).enumerate().step_by(10) {
            csv.push(vec![
                v.name().to_string(),
                k.to_string(),
                format!("{:.5}", t[1]),
                format!("{:.5}", t[2]),
                format!("{:.5}", a[1]),
                format!("{:.5}", a[2]),
                format!("{:.3}", errs[k] * 1e3),
            ]);
        }
    }
    let header = [
        "variant", "step", "target_y", "target_z", "actual_y", "actual_z", "error_mm",
    ];
    report.write_csv("results.csv", &header, &csv)?;
    report.write_json(
        "results.json",
        &serde_json::json!({ "circle": { "variants": &rows } }),
    )?;
    let paper: BTreeMap<&str, &str> = [("full", "3.18"), ("no_vel_pid", "3.20"), ("pd", "8.29")]
        .into_iter()
        .collect();
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|(n, r)| {
            vec![
                n.clone(),
                format!("{:.2}", r.mean_error_pct),
                format!("{:.2}", r.max_error_mm),
                paper.get(n.as_str()).unwrap_or(&"").to_string(),
            ]
        })
        .collect();
    report.write(
        "results.md",
        &format!(
            "# Circle: left pinch point on a {CIRCLE_RADIUS} m circle in the world y–z plane, {TRIAL_STEPS} steps, standing (Fig. 6)\n\n{}\n\
             Mean tracking error as % of the radius. The angle follows minimum-jerk timing, once around; IK at {} Hz.\n",
            md_table(&["variant", "mean error (% of r)", "max error (mm)", "paper (%)"], &table),
            opts.ik_rate
        ),
    )?;
    // Paths: target once, then each variant's actual path.
    let mut paths = Vec::new();
    if let Some(first) = opts.variants.first() {
        for r in csv.iter().filter(|r| r[0] == first.name()) {
            paths.push(vec!["target".to_string(), r[2].clone(), r[3].clone()]);
        }
    }
    for r in &csv {
        paths.push(vec![r[0].clone(), r[4].clone(), r[5].clone()]);
    }
    report.write_csv("circle_paths.csv", &["series", "y", "z"], &paths)?;
    report.plot(&PlotSpec {
        csv: "circle_paths.csv",
        png: "circle.png",
        x: "y",
        y: &["z"],
        group: Some("series"),
        title: "Circle tracking (Fig. 6): target vs actual",
        xlabel: "world y (m)",
        ylabel: "world z (m)",
        equal: true,
    })?;
    Ok(rows)
}
