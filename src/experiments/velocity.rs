//! `wbhold experiment velocity`: the paper's Table II — velocity tracking of the walking policy
//! at vx = 1 m/s under loads at the pinch points.
use super::ExperimentError;
use super::report::{PlotSpec, Report, md_table};
use super::shard::parallel;
use serde::Serialize;
use std::path::Path as FsPath;
use wbhold_behavior::steps::walk::velocity_tracker;
use wbhold_control::{Variant, VelocityTracker};
use wbhold_kin::frames::quat_x_axis;
use wbhold_log::EventSink;
use wbhold_robot::Robot;
use wbhold_runtime::{Driver, Flow, RunError, Runner, StopReason};
use wbhold_sim::{Assets, Side};
use wbhold_task::TaskFile;

/// Table II settings: command, run length and the steady-state window.
pub const VELOCITY_CMD: f64 = 1.0;
pub const VELOCITY_WALK_S: f64 = 10.0;
pub const VELOCITY_WINDOW_S: f64 = 5.0;

/// The velocity experiment's settings besides the task.
#[derive(Debug, Clone)]
pub struct VelocityOptions {
    pub policy: wbhold_task::PolicyName,
    /// Upper-body controller variant while walking.
    pub upper: Variant,
    /// Total loads (kg), split equally between the two pinch points.
    pub loads: Vec<f64>,
    /// Seconds under the standing controller before the walk (0: the paper's protocol, the
    /// policy from the first tick).
    pub stand_s: f64,
    /// Also walk each load with the closed-loop velocity tracker.
    pub tracked: bool,
    /// The arms' pose while walking.
    pub arms: ArmPose,
    pub threads: usize,
}

impl Default for VelocityOptions {
    fn default() -> VelocityOptions {
        VelocityOptions {
            policy: wbhold_task::PolicyName::Homie,
            upper: Variant::Full,
            loads: vec![0.0, 0.5, 1.0, 1.5, 2.0],
            stand_s: 0.0,
            tracked: true,
            arms: ArmPose::Zero,
            threads: 1,
        }
    }
}

/// The arms' pose in the velocity experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmPose {
    /// Every arm joint at zero, the paper's protocol: upper arms down, forearms and grippers
    /// pointing forward, the pinch points about 0.4 m ahead of the pelvis.
    Zero,
    /// Elbows bent further and the hands turned down (shoulder pitch −0.3, roll 0.2 outward,
    /// elbow 1.2 rad): the pinch points hang 0.31 m ahead and below the pelvis, close over the
    /// wrists, as a carried object does.
    Carry,
}

impl ArmPose {
    pub fn parse(s: &str) -> Option<ArmPose> {
        match s {
            "zero" => Some(ArmPose::Zero),
            "carry" => Some(ArmPose::Carry),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ArmPose::Zero => "zero",
            ArmPose::Carry => "carry",
        }
    }

    /// The left arm's joints (the right arm mirrors the roll), `None` for all zero.
    fn left(self) -> Option<[f64; 7]> {
        match self {
            ArmPose::Zero => None,
            ArmPose::Carry => Some([-0.3, 0.2, 0.0, 1.2, 0.0, 0.0, 0.0]),
        }
    }
}

/// How long the arms take to reach a non-zero pose (s), from the start.
const ARM_MOVE_S: f64 = 0.8;

/// One walk's result of the velocity experiment.
#[derive(Debug, Clone, Serialize)]
pub struct VelocityRow {
    /// Total payload (kg), split equally between the two pinch points.
    pub kg: f64,
    /// Whether the closed-loop velocity tracker trimmed the command.
    pub tracked: bool,
    /// Mean |vx − vx_cmd| over the window (m/s, heading frame, sampled at 50 Hz): the gait's
    /// sway within each step is part of it.
    pub dvx: f64,
    /// Mean |vy − 0| over the window (m/s).
    pub dvy: f64,
    /// |mean vx − vx_cmd| over the window (m/s): the error of the walking speed.
    pub mean_dvx: f64,
    /// |mean vy| over the window (m/s).
    pub mean_dvy: f64,
    pub mean_vx: f64,
    /// Mean forward pitch of the pelvis over the window (rad, nose down positive).
    pub pitch: f64,
    /// Share of the window's samples in which a wrist pitch motor is at its torque limit.
    pub wrist_saturated: f64,
    /// Distance walked over the whole run (m).
    pub distance: f64,
    pub fell: bool,
}

/// Sums over the steady-state window.
#[derive(Debug, Default)]
struct Window {
    n: usize,
    abs_x: f64,
    abs_y: f64,
    vx: f64,
    vy: f64,
    pitch: f64,
    wrist_saturated: usize,
}

/// One load's walk as a driver of the run loop: the standing controller for `stand_ticks`,
/// then the policy; every 20th tick (the policy's 50 Hz) the velocity is sampled, over the
/// window into the errors, and the tracker (if any) trims the command.
struct VelocityTrial {
    kg: f64,
    policy: wbhold_task::PolicyName,
    stand_ticks: usize,
    steps: usize,
    window_start: usize,
    tracker: Option<VelocityTracker>,
    /// The wrist pitch actuators and their torque limits.
    wrists: [(usize, f64); 2],
    /// Ticks done.
    k: usize,
    w: Window,
    start_xy: [f64; 2],
    distance: f64,
    trace: Vec<Vec<String>>,
    fell: bool,
}

/// The pelvis's forward pitch (rad, nose down positive).
fn pelvis_pitch(robot: &Robot) -> f64 {
    -quat_x_axis(robot.sim().xquat(robot.pelvis()))[2].asin()
}

impl Driver for VelocityTrial {
    fn update(&mut self, robot: &mut Robot, _: &mut dyn EventSink) -> Result<Flow, RunError> {
        let k = self.k;
        if k >= self.steps {
            return Ok(Flow::Finished);
        }
        if k == self.stand_ticks {
            if let Some(t) = &mut self.tracker {
                t.start(robot.planar_velocity());
            }
            robot.set_walk_command(self.policy, VELOCITY_CMD, 0.0, 0.0)?;
        } else if k > self.stand_ticks
            && (k - self.stand_ticks).is_multiple_of(20)
            && let Some(t) = &mut self.tracker
        {
            let dt = 20.0 * robot.sim().timestep();
            let [vx, vy] = t.command([VELOCITY_CMD, 0.0], robot.planar_velocity(), dt);
            robot.set_walk_command(self.policy, vx, vy, 0.0)?;
        }
        Ok(Flow::Running)
    }

    fn observe(&mut self, robot: &Robot, _: u64) -> Result<(), RunError> {
        let k = self.k;
        self.k += 1;
        let p = robot.sim().xpos(robot.pelvis());
        if k == self.stand_ticks {
            self.start_xy = [p[0], p[1]];
        }
        // A fallen robot's last state is not sampled (the run stops on it).
        if robot.fallen() || k < self.stand_ticks || !(k - self.stand_ticks).is_multiple_of(20) {
            return Ok(());
        }
        self.distance = (p[0] - self.start_xy[0]).hypot(p[1] - self.start_xy[1]);
        let v = robot.planar_velocity();
        let t = (k - self.stand_ticks) as f64 * robot.sim().timestep();
        self.trace.push(vec![
            format!("{}", self.kg),
            format!(
                "{} kg{}",
                self.kg,
                if self.tracker.is_some() {
                    " tracked"
                } else {
                    ""
                }
            ),
            format!("{:.3}", t),
            format!("{:.4}", v[0]),
            format!("{:.4}", v[1]),
        ]);
        if k >= self.window_start {
            let w = &mut self.w;
            w.abs_x += (v[0] - VELOCITY_CMD).abs();
            w.abs_y += v[1].abs();
            w.vx += v[0];
            w.vy += v[1];
            w.pitch += pelvis_pitch(robot);
            let ctrl = robot.sim().ctrl();
            if self
                .wrists
                .iter()
                .any(|&(a, lim)| ctrl[a].abs() >= 0.99 * lim)
            {
                w.wrist_saturated += 1;
            }
            w.n += 1;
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

/// One walk: `kg` at the pinch points, with or without the tracker.
fn walk_once(
    assets: &Assets,
    task: &TaskFile,
    o: &VelocityOptions,
    kg: f64,
    tracked: bool,
) -> Result<(VelocityRow, Vec<Vec<String>>), RunError> {
    let opts = wbhold_sim::scene::SceneOptions {
        pinch_load_kg: Some(kg / 2.0),
        ..Default::default()
    };
    let mut robot = Robot::with_options(assets, task, opts)?;
    robot.upper_mut().variant = o.upper;
    robot.load_policies(&[o.policy])?;
    if let Some(q) = o.arms.left() {
        let mut right = q;
        right[1] = -q[1];
        robot.move_arm_joints(Side::Left, &q, ARM_MOVE_S);
        robot.move_arm_joints(Side::Right, &right, ARM_MOVE_S);
    }
    let wrist = |side: Side| -> Result<(usize, f64), RunError> {
        let sim = robot.sim();
        let a = sim
            .actuator_for_joint(&format!("{side}_wrist_pitch_joint"))
            .map_err(wbhold_robot::RobotError::from)?;
        let lim = sim
            .ctrl_range(a)
            .map_or(f64::INFINITY, |[lo, hi]| lo.abs().min(hi.abs()));
        Ok((a, lim))
    };
    let wrists = [wrist(Side::Left)?, wrist(Side::Right)?];
    let dt = robot.sim().timestep();
    let stand_ticks = (o.stand_s / dt).round() as usize;
    let walk_ticks = (VELOCITY_WALK_S / dt).round() as usize;
    let trial = VelocityTrial {
        kg,
        policy: o.policy,
        stand_ticks,
        steps: stand_ticks + walk_ticks,
        window_start: stand_ticks + walk_ticks - (VELOCITY_WINDOW_S / dt).round() as usize,
        tracker: tracked.then(|| velocity_tracker(o.policy)),
        wrists,
        k: 0,
        w: Window::default(),
        start_xy: [0.0; 2],
        distance: 0.0,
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
    let n = if t.w.n == 0 { f64::NAN } else { t.w.n as f64 };
    let w = &t.w;
    Ok((
        VelocityRow {
            kg,
            tracked,
            dvx: w.abs_x / n,
            dvy: w.abs_y / n,
            mean_dvx: (w.vx / n - VELOCITY_CMD).abs(),
            mean_dvy: (w.vy / n).abs(),
            mean_vx: w.vx / n,
            pitch: w.pitch / n,
            wrist_saturated: w.wrist_saturated as f64 / n,
            distance: t.distance,
            fell: t.fell,
        },
        t.trace,
    ))
}

/// The paper's HOMIE row of Table II for a load, if it has one: (Δv_x, Δv_y).
pub fn paper_homie(kg: f64) -> Option<(f64, f64)> {
    [
        (0.0, 0.0243, 0.0131),
        (0.5, 0.0108, 0.0100),
        (1.0, 0.0112, 0.0093),
        (1.5, 0.0497, 0.0151),
        (2.0, 0.1131, 0.0254),
    ]
    .iter()
    .find(|p| (p.0 - kg).abs() < 1e-9)
    .map(|p| (p.1, p.2))
}

/// `velocity`: walk at vx = 1 m/s for 10 s per load on a bare floor (the task's robot and
/// simulation settings; its props and objects are left out, so nothing stands in the way);
/// velocity errors over the last 5 s, open loop and (with `tracked`) with the tracker.
pub fn velocity(
    task: &TaskFile,
    o: &VelocityOptions,
    out: &FsPath,
) -> Result<Vec<VelocityRow>, ExperimentError> {
    let assets = Assets::locate().map_err(RunError::from)?;
    let report = Report::create(out)?;
    let mut floor = task.clone();
    floor.props.clear();
    floor.objects.clear();
    floor.steps.clear();
    floor.success.clear();
    let modes: &[bool] = if o.tracked { &[false, true] } else { &[false] };
    let jobs: Vec<(f64, bool)> = o
        .loads
        .iter()
        .flat_map(|&kg| modes.iter().map(move |&m| (kg, m)))
        .collect();
    let results = parallel(&jobs, o.threads, |&(kg, tracked)| {
        walk_once(&assets, &floor, o, kg, tracked)
    })?;
    let mut rows = Vec::new();
    let mut csv = Vec::new();
    for ((kg, tracked), r) in jobs.iter().zip(results) {
        let (row, trace) = r.map_err(|e| {
            let mode = if *tracked { ", tracked" } else { "" };
            ExperimentError::Job(format!("velocity, load {kg} kg{mode}: {e}"))
        })?;
        rows.push(row);
        csv.extend(trace);
    }
    report.write_csv(
        "results.csv",
        &["load_kg", "run", "time_s", "vx", "vy"],
        &csv,
    )?;
    report.write_json(
        "results.json",
        &serde_json::json!({
            "policy": o.policy.as_str(),
            "upper_body": o.upper.name(),
            "vx_cmd": VELOCITY_CMD,
            "stand_s": o.stand_s,
            "arms": o.arms,
            "walks": rows,
        }),
    )?;
    let homie = o.policy == wbhold_task::PolicyName::Homie;
    let num = |x: f64, d: usize| {
        if x.is_finite() {
            format!("{x:.d$}")
        } else {
            "—".into()
        }
    };
    let table: Vec<Vec<String>> = o
        .loads
        .iter()
        .map(|&kg| {
            let open = rows.iter().find(|r| r.kg == kg && !r.tracked);
            let closed = rows.iter().find(|r| r.kg == kg && r.tracked);
            let p = paper_homie(kg)
                .filter(|_| homie)
                .map(|(x, y)| format!("{x:.4} / {y:.4}"))
                .unwrap_or_else(|| "—".into());
            let cells = |r: Option<&VelocityRow>, full: bool| -> Vec<String> {
                let Some(r) = r else {
                    return vec!["—".into(); if full { 7 } else { 3 }];
                };
                let fell = if r.fell {
                    format!("fell ({:.1} m)", r.distance)
                } else {
                    format!("{:.1} m", r.distance)
                };
                if full {
                    vec![
                        num(r.mean_dvx, 4),
                        num(r.mean_dvy, 4),
                        format!("{} / {}", num(r.dvx, 3), num(r.dvy, 3)),
                        num(r.mean_vx, 3),
                        num(r.pitch, 3),
                        format!("{}%", num(100.0 * r.wrist_saturated, 0)),
                        fell,
                    ]
                } else {
                    vec![num(r.mean_dvx, 4), num(r.mean_dvy, 4), fell]
                }
            };
            let mut row = vec![format!("{kg}")];
            row.extend(cells(open, true));
            if o.tracked {
                row.extend(cells(closed, false));
            }
            row.push(p);
            row
        })
        .collect();
    let mut header = vec![
        "load (kg)",
        "Δv_x",
        "Δv_y",
        "per-sample Δv_x / Δv_y",
        "mean v_x",
        "pelvis pitch (rad)",
        "wrist at limit",
        "walked",
    ];
    if o.tracked {
        header.extend(["tracked Δv_x", "tracked Δv_y", "tracked walked"]);
    }
    header.push("paper Δv_x / Δv_y");
    let start = if o.stand_s > 0.0 {
        format!("after {} s under the standing controller", o.stand_s)
    } else {
        "from the first tick, from the default standing pose".to_owned()
    };
    report.write(
        "results.md",
        &format!(
            "# Velocity tracking under load ({}, upper body `{}`, arms `{}`, Table II)\n\n{}\n\
             vx command {VELOCITY_CMD} m/s, vy 0, for {VELOCITY_WALK_S} s on a bare floor, the policy \
             walking {start}. Δv = |mean velocity − command| over the last {VELOCITY_WINDOW_S} s \
             (pelvis velocity in its heading frame, sampled at 50 Hz, m/s); per-sample = the mean \
             of |velocity − command| over the same samples, which includes the gait's sway within \
             each step. Pelvis pitch: its mean over the window, nose down positive; wrist at limit: the share \
             of those samples in which a wrist pitch motor gives its full torque. Tracked: the \
             same walk with the closed-loop velocity tracker (an outer loop on the measured \
             velocity that trims the command). The load is the total, split equally between the \
             two pinch points (a rigid non-colliding mass on each wrist).\n",
            o.policy.as_str(),
            o.upper.name(),
            o.arms.name(),
            md_table(&header, &table)
        ),
    )?;
    report.plot(&PlotSpec {
        csv: "results.csv",
        png: "velocity.png",
        x: "time_s",
        y: &["vx"],
        group: Some("run"),
        title: "Forward velocity under load (command 1 m/s)",
        xlabel: "time since walk start (s)",
        ylabel: "v_x (m/s)",
        equal: false,
    })?;
    Ok(rows)
}
