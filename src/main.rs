//! `wbhold`: run G1 loco-manipulation tasks in MuJoCo and log them for Foxglove.
use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wbhold_runtime::{RunOptions, run_task};

#[derive(Parser, Debug)]
#[command(
    name = "wbhold",
    version,
    about = "Whole-body holding for the Unitree G1 in MuJoCo"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a task file: simulate, log to MCAP, print a summary. Exit code 0 only on success.
    Run {
        /// Task file (TOML), e.g. tasks/four.toml; its format: crates/task/README.md.
        task: PathBuf,
        /// MCAP log path (default: runs/<task>-<UTC time>.mcap); with --seeds, the folder of
        /// the logs (default runs/<task>-seeds-<UTC time>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Robustness sweep: A..B or a list; one randomized run per seed (object poses ±2 cm,
        /// yaw ±10°, mass and friction ±10 %), in parallel; reports the success rate.
        #[arg(long)]
        seeds: Option<String>,
        /// Worker threads of a --seeds sweep (default: all cores).
        #[arg(long, value_parser = threads_parser())]
        threads: Option<usize>,
        /// Write the run summary as JSON here.
        #[arg(long)]
        summary: Option<PathBuf>,
        /// Seed (overrides the task's [sim] seed).
        #[arg(long)]
        seed: Option<u64>,
        /// Simulated seconds to run (overrides the sum of the step durations).
        #[arg(long)]
        duration: Option<f64>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Run a task live: paced to real time, streamed to Foxglove over WebSocket, recorded to
    /// MCAP, steered from Foxglove (Teleop panel on /cmd_vel, services). Stops on Ctrl-C/SIGTERM.
    Serve {
        /// Task file (default: the robot standing on an open floor).
        task: Option<PathBuf>,
        /// WebSocket port (0 picks a free one).
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// Address to bind.
        #[arg(long, default_value = "127.0.0.1")]
        host: String,
        /// Simulated seconds per wall-clock second.
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// MCAP log path (default: runs/<task>-<UTC time>.mcap).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the session summary as JSON here when it ends.
        #[arg(long)]
        summary: Option<PathBuf>,
    },
    /// Validate a task file (the parser, the JSON Schema, and composing its scene) without
    /// running it.
    Check {
        /// Task file (TOML) to check.
        task: PathBuf,
    },
    /// Print the task file's JSON Schema (or write it to --out).
    Schema {
        /// Write the schema to this file instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Solve IK targets from a task's initial pose (reachability). Exit 0 only if all converged.
    Ik {
        /// Task file whose initial pose the targets are solved from.
        task: PathBuf,
        /// JSON list of targets: [{"site", "frame": "world"|"pelvis"|"torso_link", "pos", "quat"?}].
        #[arg(long)]
        targets: PathBuf,
        /// Where to write the per-target results (JSON).
        #[arg(long)]
        out: PathBuf,
    },
    /// Run an experiment and write results.json, results.md, results.csv and PNG plots.
    Experiment {
        #[command(subcommand)]
        which: Experiment,
    },
    /// Work on experiment reports.
    Report {
        #[command(subcommand)]
        which: ReportCmd,
    },
    /// Work on MCAP logs.
    Log {
        #[command(subcommand)]
        which: LogCmd,
    },
    /// Write the composed scene of a task as MJCF, loadable by MuJoCo's viewer and bindings.
    Scene {
        /// Task file whose scene is composed.
        task: PathBuf,
        /// MJCF file to write (its meshes are referenced from the assets folder).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum Experiment {
    /// Table I: the left pinch point reaches 10 static targets, per controller variant.
    Reach(ArmArgs),
    /// Fig. 6: the left pinch point follows a 0.1 m circle in the world y-z plane.
    Circle(ArmArgs),
    /// Table III: grasp and place a bottle of several weights, force vs position strategy.
    GraspPlace(GraspPlaceArgs),
    /// Table IV and Fig. 7: hold an object with a body hold and walk until it drops or a cap.
    HoldWalk(HoldWalkArgs),
    /// Table II: velocity tracking at vx = 1 m/s under loads at the pinch points.
    Velocity {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Locomotion policy: homie or amo.
        #[arg(long, default_value = "homie")]
        policy: String,
        /// Upper-body controller variant while walking: full, no_vel_pid, pd.
        #[arg(long, default_value = "full")]
        upper: String,
        /// Total loads (kg), split equally between the hands.
        #[arg(long, value_delimiter = ',', default_value = "0,0.5,1.0,1.5,2.0")]
        loads: Vec<f64>,
        /// Task file giving the robot and simulation settings (its props and objects are left
        /// out: the walks are on a bare floor).
        #[arg(long, default_value = "tasks/walk.toml")]
        task: PathBuf,
        /// Seconds under the standing controller before the walk starts (0: the paper's
        /// protocol, the policy from the first tick).
        #[arg(long, default_value_t = 0.0)]
        stand: f64,
        /// The arms' pose: zero (the paper's protocol) or carry (hands turned down).
        #[arg(long, default_value = "zero")]
        arms: String,
        /// Walk open loop only (no closed-loop velocity tracker column).
        #[arg(long)]
        open_loop: bool,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = threads_parser())]
        threads: Option<usize>,
    },
}

#[derive(Subcommand, Debug)]
enum ReportCmd {
    /// Join the shards of a sharded experiment (`--shard K/N`) into the full results.
    Merge {
        /// Shard result folders (each with a results.json).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder of the merged results.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum LogCmd {
    /// Rewrite a log cut short (SIGKILL, power loss, a full disk) as a complete MCAP file,
    /// keeping every record up to the last complete chunk (at most 1 MiB of messages is lost).
    Recover {
        /// The damaged log.
        input: PathBuf,
        /// The file to write (replaced if it exists; not the input).
        output: PathBuf,
    },
}

#[derive(clap::Args, Debug)]
struct GraspPlaceArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Trials per strategy and weight.
    #[arg(long, default_value_t = 20)]
    trials: usize,
    /// Bottle weights (g), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "250,500,750,1000")]
    weights: Vec<u32>,
    /// Strategies, comma-separated: force, position.
    #[arg(long, value_delimiter = ',', default_value = "force,position")]
    strategy: Vec<String>,
    /// Seed of the bottle's start-pose draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Range MIN,MAX of the bottle's start x (world, m).
    #[arg(long, value_delimiter = ',', value_name = "MIN,MAX", default_values_t = wbhold::experiments::grasp_place::POSE_X)]
    pose_x: Vec<f64>,
    /// Range MIN,MAX of the bottle's start y (world, m).
    #[arg(long, value_delimiter = ',', value_name = "MIN,MAX", default_values_t = wbhold::experiments::grasp_place::POSE_Y)]
    pose_y: Vec<f64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = threads_parser())]
    threads: Option<usize>,
    /// Run only shard K of N (1-based): the jobs with index i % N == K-1.
    #[arg(long)]
    shard: Option<String>,
    /// Task file giving the scene, object, arm and place target.
    #[arg(long, default_value = "tasks/place.toml")]
    task: PathBuf,
}

#[derive(clap::Args, Debug)]
struct HoldWalkArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Holds, comma-separated: wrist_torso, under_arm.
    #[arg(long, value_delimiter = ',', default_value = "wrist_torso")]
    hold: Vec<String>,
    /// Object weights (g), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "250,500,750,1000")]
    weights: Vec<u32>,
    /// Strategies, comma-separated: force, position.
    #[arg(long, value_delimiter = ',', default_value = "force,position")]
    strategy: Vec<String>,
    /// Trials per cell (the object's start is jittered per trial).
    #[arg(long, default_value_t = 1)]
    trials: usize,
    /// Walking distance cap (m).
    #[arg(long, default_value_t = 50.0)]
    distance: f64,
    /// Press force of the force strategy (N; default: the task's).
    #[arg(long)]
    force: Option<f64>,
    /// Seed of the start-pose jitter.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Weight (g) whose first trial Fig. 7 shows (default 500 if measured).
    #[arg(long)]
    fig7_weight: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = threads_parser())]
    threads: Option<usize>,
    /// Run only shard K of N (1-based): the jobs with index i % N == K-1.
    #[arg(long)]
    shard: Option<String>,
    /// Task file with the scene, the hold step and a walk after it, for every hold (default:
    /// tasks/hold_walk.toml for wrist_torso, tasks/under_arm_walk.toml for under_arm).
    #[arg(long)]
    task: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct ArmArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Task file giving the scene.
    #[arg(long, default_value = "tasks/stand.toml")]
    task: PathBuf,
    /// Controller variants, comma-separated: full, no_vel_pid, pd.
    #[arg(long, value_delimiter = ',', default_value = "full,no_vel_pid,pd")]
    variants: Vec<String>,
    /// IK rate of the reference generation (Hz).
    #[arg(long, default_value_t = 100.0)]
    ik_rate: f64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = threads_parser())]
    threads: Option<usize>,
}

fn arm_options(a: &ArmArgs) -> Result<wbhold::experiments::arm::ArmExperiment> {
    let variants = a
        .variants
        .iter()
        .map(|v| {
            wbhold_control::Variant::parse(v)
                .with_context(|| format!("unknown variant `{v}`; allowed: full, no_vel_pid, pd"))
        })
        .collect::<Result<_>>()?;
    let mut o = wbhold::experiments::arm::ArmExperiment {
        variants,
        ..Default::default()
    };
    if !(a.ik_rate.is_finite() && a.ik_rate > 0.0 && a.ik_rate <= 1000.0) {
        bail!("--ik-rate must be in (0, 1000] Hz, got {}", a.ik_rate);
    }
    o.ik_rate = a.ik_rate;
    if let Some(t) = a.threads {
        o.threads = t.max(1);
    }
    Ok(o)
}

fn parse_strategies(names: &[String]) -> Result<Vec<wbhold_task::Strategy>> {
    names
        .iter()
        .map(|s| {
            wbhold::experiments::common::parse_strategy(s)
                .with_context(|| format!("unknown strategy `{s}`; allowed: force, position"))
        })
        .collect()
}

fn parse_shard(s: Option<&str>) -> Result<Option<wbhold::experiments::shard::Shard>> {
    Ok(s.map(wbhold::experiments::shard::Shard::parse)
        .transpose()?)
}

/// `--threads`: at least one.
fn threads_parser() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(1..)
}

/// `--threads`, or every core.
fn threads_or_all(t: Option<usize>) -> usize {
    t.map(|t| t.max(1)).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}

/// A MIN,MAX pair.
fn range2(name: &str, v: &[f64]) -> Result<[f64; 2]> {
    match v {
        [a, b] => Ok([*a, *b]),
        _ => bail!("{name} takes two numbers MIN,MAX, got {} values", v.len()),
    }
}

fn print_report(name: &str, out: &std::path::Path) {
    println!(
        "{}",
        std::fs::read_to_string(out.join("results.md")).unwrap_or_default()
    );
    println!("{name}: results in {}", out.display());
}

fn main() -> std::process::ExitCode {
    match real_main() {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            std::process::ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, `a: b: c`, leaving out a cause whose text the line
/// already holds (library errors often print their source themselves).
fn one_line(e: &anyhow::Error) -> String {
    wbhold_runtime::with_causes(e.as_ref())
}

/// Writes `value` as pretty JSON (and a newline) to `path` through a temporary file beside it,
/// so that a failed write (a full disk) leaves no partial file: the old one, if any, stays.
fn write_json_replacing(path: &std::path::Path, value: &impl serde::Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value)? + "\n";
    if path.metadata().is_ok_and(|m| !m.is_file()) {
        // A device or pipe (`--summary /dev/stdout`): written in place.
        return std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()));
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        use std::io::Write as _;
        f.write_all(text.as_bytes())?;
        f.sync_all()
    });
    let result = written.and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("writing {}", path.display()))
}

fn real_main() -> Result<bool> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            task,
            out,
            summary,
            seed,
            duration,
            quiet,
            seeds,
            threads,
        } => {
            if let Some(d) = duration
                && !(d.is_finite() && d > 0.0)
            {
                bail!("--duration must be a positive number of seconds, got {d}");
            }
            let parsed = wbhold_task::parse_task_file(&task)?;
            let stop = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                signal_hook::flag::register(sig, stop.clone())
                    .context("installing the signal handler")?;
            }
            if let Some(spec) = seeds {
                if seed.is_some() || duration.is_some() {
                    bail!("--seeds cannot be combined with --seed or --duration");
                }
                let list = wbhold::seeds::parse_seeds(&spec).map_err(anyhow::Error::msg)?;
                let dir = out.unwrap_or_else(|| wbhold::seeds::default_dir(&parsed.task.name));
                let report = wbhold::seeds::run_seeds(
                    &parsed,
                    &task,
                    &list,
                    threads_or_all(threads),
                    &dir,
                    stop,
                )
                .with_context(|| format!("running {} over seeds {spec}", task.display()))?;
                print!("{}", report.render());
                println!("logs in {}", dir.display());
                if let Some(path) = summary {
                    write_json_replacing(&path, &report)?;
                }
                return Ok(report.successes == report.runs.len());
            }
            let opts = RunOptions {
                task_path: task.clone(),
                mcap: out,
                seed,
                duration,
                progress: !quiet,
                stop,
            };
            let result =
                run_task(&parsed, &opts).with_context(|| format!("running {}", task.display()))?;
            print!("{}", result.render());
            let written = match &summary {
                Some(path) => write_json_replacing(path, &result),
                None => Ok(()),
            };
            if let Some(why) = &result.log_error {
                let also = match &written {
                    Ok(()) => String::new(),
                    Err(e) => format!("; {}", one_line(e)),
                };
                bail!(
                    "the run stopped at {:.2} s because its log could not be written: {why} \
                     (`wbhold log recover {} OUT.mcap` keeps what was written){also}",
                    result.sim_time_s,
                    result.mcap
                );
            }
            written?;
            Ok(result.success)
        }
        Command::Log {
            which: LogCmd::Recover { input, output },
        } => {
            let r = wbhold_log::recover(&input, &output)?;
            let how = match (&r.stopped, r.complete) {
                (_, true) => "the log was complete".to_string(),
                (Some(why), false) => format!("reading stopped at: {why}"),
                (None, false) => "the log ends without its data-end record".to_string(),
            };
            println!(
                "recovered {} messages on {} channels spanning {:.2} s ({how}); wrote {}",
                r.messages,
                r.channels,
                r.span_s(),
                r.path.display()
            );
            Ok(true)
        }
        Command::Schema { out } => {
            let text = wbhold_task::schema::json_schema_text();
            match out {
                Some(path) => {
                    std::fs::write(&path, text)
                        .with_context(|| format!("writing {}", path.display()))?;
                    println!("wrote {}", path.display());
                }
                None => print!("{text}"),
            }
            Ok(true)
        }
        Command::Serve {
            task,
            port,
            host,
            rate,
            out,
            summary: summary_path,
        } => {
            let stop = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                signal_hook::flag::register(sig, stop.clone())
                    .context("installing the signal handler")?;
            }
            let opts = wbhold::serve::ServeOptions {
                task_path: task,
                host,
                port,
                rate,
                mcap: out,
                stop,
            };
            let serve =
                wbhold::serve::Serve::start(opts.clone()).context("starting `wbhold serve`")?;
            println!(
                "wbhold serve: listening on ws://{}:{} (open it in Foxglove; Ctrl-C stops)",
                opts.host,
                serve.port()
            );
            use std::io::Write as _;
            std::io::stdout().flush().ok();
            let summary = serve.run().context("serving")?;
            print!("{}", summary.render());
            if let Some(path) = summary_path {
                write_json_replacing(&path, &summary)?;
            }
            Ok(true)
        }
        Command::Check { task } => {
            let parsed = wbhold_task::parse_task_file(&task)?;
            let src = wbhold_task::read_task_source(&task)?;
            wbhold_task::check_schema(&src, &task)?;
            let assets = wbhold_sim::Assets::locate()?;
            wbhold_sim::build(&assets, &parsed.scene())
                .with_context(|| format!("composing the scene of {}", task.display()))?;
            // Runnable only with the policies' weights: load each as a run would.
            let policies = parsed.policies();
            for &name in &policies {
                let manifest = wbhold_robot::shipped_manifest(name)?;
                wbhold_policy::OnnxPolicy::load(&manifest, &wbhold_policy::PolicyDir::locate())
                    .with_context(|| {
                        format!(
                            "{} cannot run: it walks with {}",
                            task.display(),
                            name.as_str()
                        )
                    })?;
            }
            let walkers = if policies.is_empty() {
                "none".to_string()
            } else {
                policies
                    .iter()
                    .map(|p| p.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
                    + " (weights verified)"
            };
            println!(
                "{}: ok — task `{}`, {} objects, {} props, {} steps; fixed-duration steps {:.1} s, \
                 expected run ≈ {:.1} s; walking policies: {walkers}",
                task.display(),
                parsed.task.name,
                parsed.objects.len(),
                parsed.props.len(),
                parsed.steps.len(),
                parsed.total_duration(),
                parsed.expected_duration()
            );
            Ok(true)
        }
        Command::Ik { task, targets, out } => {
            let parsed = wbhold_task::parse_task_file(&task)?;
            let report = wbhold::ik::run_ik(&parsed, &targets, &out)
                .with_context(|| format!("solving the IK targets of {}", task.display()))?;
            print!("{}", report.render());
            println!("wrote {}", out.display());
            Ok(report.converged == report.total)
        }
        Command::Experiment {
            which:
                Experiment::Velocity {
                    out,
                    policy,
                    upper,
                    loads,
                    task,
                    stand,
                    arms,
                    open_loop,
                    threads,
                },
        } => {
            let upper = wbhold_control::Variant::parse(&upper).with_context(|| {
                format!("unknown --upper `{upper}`; allowed: full, no_vel_pid, pd")
            })?;
            let policy = match policy.as_str() {
                "homie" => wbhold_task::PolicyName::Homie,
                "amo" => wbhold_task::PolicyName::Amo,
                other => bail!("unknown policy `{other}`; allowed: homie, amo"),
            };
            if let Some(bad) = loads.iter().find(|l| !(l.is_finite() && **l >= 0.0)) {
                bail!("--loads must be numbers >= 0 kg, got {bad}");
            }
            if !(stand.is_finite() && (0.0..=60.0).contains(&stand)) {
                bail!("--stand must be a number of seconds in [0, 60], got {stand}");
            }
            let arms = wbhold::experiments::velocity::ArmPose::parse(&arms)
                .with_context(|| format!("unknown --arms `{arms}`; allowed: zero, carry"))?;
            let parsed = wbhold_task::parse_task_file(&task)?;
            let opts = wbhold::experiments::velocity::VelocityOptions {
                arms,
                policy,
                upper,
                loads,
                stand_s: stand,
                tracked: !open_loop,
                threads: threads_or_all(threads),
            };
            wbhold::experiments::velocity::velocity(&parsed, &opts, &out)?;
            print_report("velocity", &out);
            Ok(true)
        }
        Command::Experiment {
            which: Experiment::Reach(args),
        } => {
            let task = wbhold_task::parse_task_file(&args.task)?;
            wbhold::experiments::arm::reach(&task, &arm_options(&args)?, &args.out)?;
            print_report("reach", &args.out);
            Ok(true)
        }
        Command::Experiment {
            which: Experiment::Circle(args),
        } => {
            let task = wbhold_task::parse_task_file(&args.task)?;
            wbhold::experiments::arm::circle(&task, &arm_options(&args)?, &args.out)?;
            print_report("circle", &args.out);
            Ok(true)
        }
        Command::Experiment {
            which: Experiment::GraspPlace(a),
        } => {
            let strategies = parse_strategies(&a.strategy)?;
            let shard = parse_shard(a.shard.as_deref())?;
            let task = wbhold_task::parse_task_file(&a.task)?;
            let opts = wbhold::experiments::grasp_place::GraspPlaceOptions {
                trials: a.trials,
                weights_g: a.weights,
                strategies,
                seed: a.seed,
                pose_x: range2("--pose-x", &a.pose_x)?,
                pose_y: range2("--pose-y", &a.pose_y)?,
                threads: threads_or_all(a.threads),
                shard,
            };
            let wall = std::time::Instant::now();
            let res = wbhold::experiments::grasp_place::grasp_place(&task, &opts, &a.out)?;
            print_report("grasp-place", &a.out);
            println!(
                "grasp-place: {} trials in {:.0} s wall",
                res.trials.len(),
                wall.elapsed().as_secs_f64()
            );
            Ok(true)
        }
        Command::Experiment {
            which: Experiment::HoldWalk(a),
        } => {
            let strategies = parse_strategies(&a.strategy)?;
            let holds: Vec<wbhold_behavior::HoldKind> = a
                .hold
                .iter()
                .map(|h| {
                    wbhold::experiments::hold_walk::parse_hold(h).with_context(|| {
                        format!("unknown hold `{h}`; allowed: wrist_torso, under_arm")
                    })
                })
                .collect::<Result<_>>()?;
            let shard = parse_shard(a.shard.as_deref())?;
            let tasks = holds
                .iter()
                .map(|&hold| {
                    let path = a.task.clone().unwrap_or_else(|| {
                        PathBuf::from(wbhold::experiments::hold_walk::default_task(hold))
                    });
                    Ok(wbhold::experiments::hold_walk::HoldTask {
                        hold,
                        task: wbhold_task::parse_task_file(&path)?,
                        name: path.display().to_string(),
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let opts = wbhold::experiments::hold_walk::HoldWalkOptions {
                holds,
                weights_g: a.weights,
                strategies,
                trials: a.trials,
                distance_m: a.distance,
                force: a.force,
                seed: a.seed,
                threads: threads_or_all(a.threads),
                shard,
                fig7_weight_g: a.fig7_weight,
            };
            let wall = std::time::Instant::now();
            let res = wbhold::experiments::hold_walk::hold_walk(&tasks, &opts, &a.out)?;
            print_report("hold-walk", &a.out);
            println!(
                "hold-walk: {} trials in {:.0} s wall",
                res.trials.len(),
                wall.elapsed().as_secs_f64()
            );
            Ok(true)
        }
        Command::Report {
            which: ReportCmd::Merge { dirs, out },
        } => {
            // Each shard names its experiment.
            let first = dirs.first().map(|d| d.join("results.json"));
            let kind = first
                .as_ref()
                .and_then(|p| std::fs::read_to_string(p).ok())
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .and_then(|v| {
                    v.get("experiment")
                        .and_then(|e| e.as_str())
                        .map(String::from)
                });
            if kind.as_deref() == Some(wbhold::experiments::hold_walk::EXPERIMENT) {
                wbhold::experiments::hold_walk::merge(&dirs, &out)?;
            } else {
                wbhold::experiments::grasp_place::merge(&dirs, &out)?;
            }
            print_report("merge", &out);
            Ok(true)
        }
        Command::Scene { task, out } => {
            let parsed = wbhold_task::parse_task_file(&task)?;
            export_scene(&parsed, &out)
                .with_context(|| format!("exporting the scene of {}", task.display()))?;
            println!("wrote {}", out.display());
            Ok(true)
        }
    }
}

/// Writes a task's composed scene as MJCF.
fn export_scene(task: &wbhold_task::TaskFile, out: &std::path::Path) -> Result<()> {
    let assets = wbhold_sim::Assets::locate()?;
    let mut spec = wbhold_sim::scene::compose(&assets, &task.scene())?;
    wbhold_sim::scene::save_xml(&mut spec, out)?;
    Ok(())
}
