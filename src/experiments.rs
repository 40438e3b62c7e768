//! `wbhold experiment reach|circle`: the paper's upper-body controller experiments (Table I,
//! Fig. 6), per controller variant, with the robot standing.
use crate::arm::{ArmReference, Circle, Line, Path};
use crate::report::{PlotSpec, Report, md_table, mean_std};
use crate::run::{RunError, World};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path as FsPath;
use wbhold_control::Variant;
use wbhold_sim::Assets;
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

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Runs one trial: a fresh standing robot, the left pinch point following `make_path(start)`.
fn trial(
    assets: &Assets,
    task: &TaskFile,
    variant: Variant,
    ik_rate: f64,
    make_path: &(dyn Fn(&World) -> Box<dyn Path> + Sync),
) -> Result<Trace, RunError> {
    let mut world = World::new(assets, task)?;
    let mut cmd = vec![0.0; world.sim.nu()];
    // Settle the stance first (not counted).
    for _ in 0..500 {
        world.tick(&mut cmd)?;
    }
    world.control.upper.variant = variant;
    world.control.upper.reset();
    let path = make_path(&world);
    let mut reference = ArmReference::plan(&world, "left_pinch", path, ik_rate)?;
    let site = world.sim.site_id("left_pinch")?;
    let dt = world.sim.timestep();
    let mut trace = Trace::default();
    for k in 0..TRIAL_STEPS {
        let t = k as f64 * dt;
        reference.apply(&mut world, t)?;
        world.tick(&mut cmd)?;
        trace.target.push(reference.target(t + dt));
        trace.actual.push(world.sim.site_xpos(site));
        if world.fallen() {
            trace.fell = true;
            break;
        }
    }
    Ok(trace)
}

/// Runs jobs on `threads` workers; results come back in job order.
fn parallel<J: Sync, R: Send>(jobs: &[J], threads: usize, f: impl Fn(&J) -> R + Sync) -> Vec<R> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let out: Vec<std::sync::Mutex<Option<R>>> =
        jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..threads.max(1).min(jobs.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let r = f(job);
                    if let Ok(mut slot) = out[i].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    out.into_iter()
        .filter_map(|m| m.into_inner().ok().flatten())
        .collect()
}

fn heading_offset(world: &World, off: [f64; 3]) -> [f64; 3] {
    let q = world.sim.xquat(world.pelvis);
    let yaw = (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
    let (s, c) = yaw.sin_cos();
    [c * off[0] - s * off[1], s * off[0] + c * off[1], off[2]]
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
) -> Result<BTreeMap<String, ReachRow>, RunError> {
    let assets = Assets::locate()?;
    let report = Report::create(out)?;
    let jobs: Vec<(Variant, usize)> = opts
        .variants
        .iter()
        .flat_map(|&v| (0..REACH_OFFSETS.len()).map(move |i| (v, i)))
        .collect();
    let results = parallel(&jobs, opts.threads, |&(v, i)| {
        let make = move |w: &World| -> Box<dyn Path> {
            let site = w.sim.site_id("left_pinch").unwrap_or(0);
            let p0 = w.sim.site_xpos(site);
            let d = heading_offset(w, REACH_OFFSETS[i]);
            Box::new(Line {
                from: p0,
                to: [p0[0] + d[0], p0[1] + d[1], p0[2] + d[2]],
                move_time: REACH_MOVE_TIME,
                total: TRIAL_STEPS as f64 * 0.001,
            })
        };
        trial(&assets, task, v, opts.ik_rate, &make)
    });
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
                .map_err(|e| RunError::Io(format!("reach {} target {i}: {e}", v.name())))?;
            // The static target is where the line ends.
            let goal = *tr.target.last().unwrap_or(&[0.0; 3]);
            let errs: Vec<f64> = tr.actual.iter().map(|a| dist(*a, goal)).collect();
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
) -> Result<BTreeMap<String, CircleRow>, RunError> {
    let assets = Assets::locate()?;
    let report = Report::create(out)?;
    let results = parallel(&opts.variants, opts.threads, |&v| {
        let make = |w: &World| -> Box<dyn Path> {
            let site = w.sim.site_id("left_pinch").unwrap_or(0);
            Box::new(Circle {
                start: w.sim.site_xpos(site),
                radius: CIRCLE_RADIUS,
                total: TRIAL_STEPS as f64 * 0.001,
            })
        };
        trial(&assets, task, v, opts.ik_rate, &make)
    });
    let mut rows = BTreeMap::new();
    let mut csv = Vec::new();
    for (v, r) in opts.variants.iter().zip(&results) {
        let tr = r
            .as_ref()
            .map_err(|e| RunError::Io(format!("circle {}: {e}", v.name())))?;
        let errs: Vec<f64> = tr
            .actual
            .iter()
            .zip(&tr.target)
            .map(|(a, t)| dist(*a, *t))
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
fn heading_velocity(world: &World) -> [f64; 2] {
    let v = world.sim.qvel();
    let q = world.sim.xquat(world.pelvis);
    let yaw = (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
    let (s, c) = yaw.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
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
) -> Result<Vec<VelocityRow>, RunError> {
    let assets = Assets::locate()?;
    let report = Report::create(out)?;
    let results = parallel(
        loads,
        threads,
        |&kg| -> Result<(VelocityRow, Vec<Vec<String>>), RunError> {
            let opts = wbhold_sim::scene::SceneOptions {
                pinch_load_kg: Some(kg / 2.0),
                ..Default::default()
            };
            let mut world = World::with_options(&assets, task, opts)?;
            world.control.upper.variant = upper;
            let mut cmd = vec![0.0; world.sim.nu()];
            // The policy starts at once from the placed default pose, as in the paper (and the
            // reference check in ../shared/notes): no standing phase first.
            world.set_walk_command(policy, VELOCITY_CMD, 0.0, 0.0)?;
            let steps = (VELOCITY_WALK_S / world.sim.timestep()).round() as usize;
            let window_start = steps - (VELOCITY_WINDOW_S / world.sim.timestep()).round() as usize;
            let (mut dvx, mut dvy, mut vxs, mut n) = (0.0, 0.0, 0.0, 0usize);
            let mut trace = Vec::new();
            let mut fell = false;
            for k in 0..steps {
                world.tick(&mut cmd)?;
                if world.fallen() {
                    fell = true;
                    break;
                }
                if k % 20 == 0 {
                    let v = heading_velocity(&world);
                    trace.push(vec![
                        format!("{kg}"),
                        format!("{:.3}", k as f64 * 1e-3),
                        format!("{:.4}", v[0]),
                        format!("{:.4}", v[1]),
                    ]);
                    if k >= window_start {
                        dvx += (v[0] - VELOCITY_CMD).abs();
                        dvy += v[1].abs();
                        vxs += v[0];
                        n += 1;
                    }
                }
            }
            // A robot that fell before the window has no steady state: NaN (null in JSON).
            let n = if n == 0 { f64::NAN } else { n as f64 };
            Ok((
                VelocityRow {
                    kg,
                    dvx: dvx / n,
                    dvy: dvy / n,
                    mean_vx: vxs / n,
                    fell,
                },
                trace,
            ))
        },
    );
    let mut rows = Vec::new();
    let mut csv = Vec::new();
    for (kg, r) in loads.iter().zip(results) {
        let (row, trace) = r.map_err(|e| RunError::Io(format!("velocity, load {kg} kg: {e}")))?;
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
