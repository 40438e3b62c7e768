//! `wbhold experiment velocity`: the paper's Table II — velocity tracking of the walking policy
//! at vx = 1 m/s under loads at the pinch points.
use super::ExperimentError;
use super::report::{PlotSpec, Report, md_table};
use super::shard::parallel;
use serde::Serialize;
use std::path::Path as FsPath;
use wbhold_control::Variant;
use wbhold_kin::frames::{unrotate_yaw, yaw_of_quat};
use wbhold_log::EventSink;
use wbhold_robot::Robot;
use wbhold_runtime::{Driver, Flow, RunError, Runner, StopReason};
use wbhold_sim::Assets;
use wbhold_task::TaskFile;

/// Table II settings: command, run length and the steady-state window.
pub const VELOCITY_CMD: f64 = 1.0;
pub const VELOCITY_WALK_S: f64 = 10.0;
pub const VELOCITY_WINDOW_S: f64 = 5.0;

/// One load's result of the velocity experiment.
#[derive(Debug, Clone, Serialize)]
pub struct VelocityRow {
    /// Total payload (kg), split equally between the two pinch points.
    pub kg: f64,
    /// Mean |vx − vx_cmd| over the window (m/s, heading frame, sampled at 50 Hz).
    pub dvx: f64,
    /// Mean |vy − 0| over the window (m/s).
    pub dvy: f64,
    pub mean_vx: f64,
    pub fell: bool,
}

/// The pelvis's horizontal velocity in its heading frame.
fn heading_velocity(robot: &Robot) -> [f64; 2] {
    let v = robot.sim().qvel();
    let yaw = yaw_of_quat(robot.sim().xquat(robot.pelvis()));
    let [vx, vy, _] = unrotate_yaw(yaw, [v[0], v[1], 0.0]);
    [vx, vy]
}

/// One load's walk as a driver of the run loop: the policy walks from the first tick; every
/// 20th tick the velocity is sampled, over the window into the errors.
struct VelocityTrial {
    kg: f64,
    steps: usize,
    window_start: usize,
    /// Ticks done.
    k: usize,
    dvx: f64,
    dvy: f64,
    vxs: f64,
    n: usize,
    trace: Vec<Vec<String>>,
    fell: bool,
}

impl Driver for VelocityTrial {
    fn update(&mut self, _: &mut Robot, _: &mut dyn EventSink) -> Result<Flow, RunError> {
        Ok(if self.k >= self.steps {
            Flow::Finished
        } else {
            Flow::Running
        })
    }

    fn observe(&mut self, robot: &Robot, _: u64) -> Result<(), RunError> {
        let k = self.k;
        self.k += 1;
        // A fallen robot's last state is not sampled (the run stops on it).
        if robot.fallen() || !k.is_multiple_of(20) {
            return Ok(());
        }
        let v = heading_velocity(robot);
        self.trace.push(vec![
            format!("{}", self.kg),
            format!("{:.3}", k as f64 * 1e-3),
            format!("{:.4}", v[0]),
            format!("{:.4}", v[1]),
        ]);
        if k >= self.window_start {
            self.dvx += (v[0] - VELOCITY_CMD).abs();
            self.dvy += v[1].abs();
            self.vxs += v[0];
            self.n += 1;
        }
        Ok(())
    }

    fn abort(
        &mut self,
        _: &mut Robot,
        _: &mut dyn EventSink,
        why: &StopReason,
    ) -> Result<(), RunError> {
        self.fell = *why == StopReason::Fell;
        Ok(())
    }
}

/// `velocity`: walk at vx = 1 m/s for 10 s per load from the default pose; velocity errors over
/// the last 5 s.
pub fn velocity(
    task: &TaskFile,
    policy: wbhold_task::PolicyName,
    upper: Variant,
    loads: &[f64],
    threads: usize,
    out: &FsPath,
) -> Result<Vec<VelocityRow>, ExperimentError> {
    let assets = Assets::locate().map_err(RunError::from)?;
    let report = Report::create(out)?;
    let results = parallel(
        loads,
        threads,
        |&kg| -> Result<(VelocityRow, Vec<Vec<String>>), RunError> {
            let opts = wbhold_sim::scene::SceneOptions {
                pinch_load_kg: Some(kg / 2.0),
                ..Default::default()
            };
            let mut robot = Robot::with_options(&assets, task, opts)?;
            robot.upper_mut().variant = upper;
            // The policy starts at once from the placed default pose, as in the paper (and
            // HOMIE's reference check on this model, docs/models.md): no standing phase first.
            robot.set_walk_command(policy, VELOCITY_CMD, 0.0, 0.0)?;
            let dt = robot.sim().timestep();
            let steps = (VELOCITY_WALK_S / dt).round() as usize;
            let trial = VelocityTrial {
                kg,
                steps,
                window_start: steps - (VELOCITY_WINDOW_S / dt).round() as usize,
                k: 0,
                dvx: 0.0,
                dvy: 0.0,
                vxs: 0.0,
                n: 0,
                trace: Vec::new(),
                fell: false,
            };
            let mut runner = Runner::new(robot, trial);
            if let StopReason::Unstable(reason) = runner.run(&|| false)? {
                return Err(RunError::Sim(wbhold_sim::SimError::Unstable {
                    time: runner.robot().time(),
                    reason,
                }));
            }
            let t = runner.finish(&StopReason::Completed, Ok(()))?.driver;
            // A robot that fell before the window has no steady state: NaN (null in JSON).
            let n = if t.n == 0 { f64::NAN } else { t.n as f64 };
            Ok((
                VelocityRow {
                    kg,
                    dvx: t.dvx / n,
                    dvy: t.dvy / n,
                    mean_vx: t.vxs / n,
                    fell: t.fell,
                },
                t.trace,
            ))
        },
    )?;
    let mut rows = Vec::new();
    let mut csv = Vec::new();
    for (kg, r) in loads.iter().zip(results) {
        let (row, trace) =
            r.map_err(|e| ExperimentError::Job(format!("velocity, load {kg} kg: {e}")))?;
        rows.push(row);
        csv.extend(trace);
    }
    report.write_csv("results.csv", &["load_kg", "time_s", "vx", "vy"], &csv)?;
    report.write_json(
        "results.json",
        &serde_json::json!({
            "policy": policy.as_str(),
            "upper_body": upper.name(),
            "vx_cmd": VELOCITY_CMD,
            "loads": rows.iter().map(|r| serde_json::json!({"kg": r.kg, "dvx": r.dvx, "dvy": r.dvy, "fell": r.fell, "mean_vx": r.mean_vx})).collect::<Vec<_>>(),
        }),
    )?;
    let paper_homie: [(f64, &str, &str); 5] = [
        (0.0, "0.0243", "0.0131"),
        (0.5, "0.0108", "0.0100"),
        (1.0, "0.0112", "0.0093"),
        (1.5, "0.0497", "0.0151"),
        (2.0, "0.1131", "0.0254"),
    ];
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let p = paper_homie
                .iter()
                .find(|p| (p.0 - r.kg).abs() < 1e-9 && policy == wbhold_task::PolicyName::Homie)
                .map(|p| format!("{} / {}", p.1, p.2))
                .unwrap_or_else(|| "—".into());
            let num = |x: f64, d: usize| {
                if x.is_finite() {
                    format!("{x:.d$}")
                } else {
                    "—".into()
                }
            };
            vec![
                format!("{}", r.kg),
                num(r.dvx, 4),
                num(r.dvy, 4),
                num(r.mean_vx, 3),
                r.fell.to_string(),
                p,
            ]
        })
        .collect();
    report.write(
        "results.md",
        &format!(
            "# Velocity tracking under load ({}, upper body `{}`, Table II)\n\n{}\n\
             vx command {VELOCITY_CMD} m/s, vy 0, for {VELOCITY_WALK_S} s from the default standing pose; Δv = mean \
             absolute error of the pelvis velocity in its heading frame, sampled at 50 Hz over the last \
             {VELOCITY_WINDOW_S} s. The load is the total, split equally between the two pinch points \
             (a rigid non-colliding mass on each wrist).\n",
            policy.as_str(),
            upper.name(),
            md_table(&["load (kg)", "Δv_x (m/s)", "Δv_y (m/s)", "mean v_x", "fell", "paper Δv_x / Δv_y"], &table)
        ),
    )?;
    report.plot(&PlotSpec {
        csv: "results.csv",
        png: "velocity.png",
        x: "time_s",
        y: &["vx"],
        group: Some("load_kg"),
        title: "Forward velocity under load (command 1 m/s)",
        xlabel: "time since walk start (s)",
        ylabel: "v_x (m/s)",
        equal: false,
    })?;
    Ok(rows)
}
