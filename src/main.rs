//! `wbhold`: run G1 loco-manipulation tasks in MuJoCo and log them for Foxglove.
use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wbhold::{RunOptions, run_task};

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
        task: PathBuf,
        /// MCAP log path (default: runs/<task>-<UTC time>.mcap).
        #[arg(long)]
        out: Option<PathBuf>,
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
    /// Validate a task file (and compose its scene) without running it.
    Check { task: PathBuf },
    /// Write the composed scene of a task as MJCF, loadable by MuJoCo's viewer and bindings.
    Scene {
        task: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> std::process::ExitCode {
    match real_main() {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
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
            if let Some(path) = summary {
                let json = serde_json::to_string_pretty(&result)?;
                std::fs::write(&path, json + "\n")
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(result.success)
        }
        Command::Check { task } => {
            let parsed = wbhold_task::parse_task_file(&task)?;
            let assets = wbhold_sim::Assets::locate()?;
            wbhold_sim::build(&assets, &parsed)
                .with_context(|| format!("composing the scene of {}", task.display()))?;
            println!(
                "{}: ok — task `{}`, {} objects, {} props, {} steps, {:.1} s",
                task.display(),
                parsed.task.name,
                parsed.objects.len(),
                parsed.props.len(),
                parsed.steps.len(),
                parsed.total_duration()
            );
            Ok(true)
        }
        Command::Scene { task, out } => {
            let parsed = wbhold_task::parse_task_file(&task)?;
            wbhold::run::export_scene(&parsed, &out)
                .with_context(|| format!("exporting the scene of {}", task.display()))?;
            println!("wrote {}", out.display());
            Ok(true)
        }
    }
}
