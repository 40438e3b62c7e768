//! `wbhold run TASK --seeds A..B`: the task under randomized object poses, masses and friction
//! ([`wbhold_task::TaskFile::randomized`]), one run per seed in parallel, and the success rate.
use crate::experiments::ExperimentError;
use crate::experiments::shard::run_jobs;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wbhold_runtime::{RunError, RunOptions, run_task};
use wbhold_task::TaskFile;

/// Parses `A..B` (inclusive) or a comma-separated list of seeds.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let bad =
        || format!("--seeds takes A..B (inclusive, A <= B) or a comma-separated list, got `{s}`");
    let seeds: Vec<u64> = if let Some((a, b)) = s.split_once("..") {
        let a: u64 = a.trim().parse().map_err(|_| bad())?;
        let b: u64 = b.trim().parse().map_err(|_| bad())?;
        if a > b || b - a >= 10_000 {
            return Err(bad());
        }
        (a..=b).collect()
    } else {
        s.split(',')
            .map(|x| x.trim().parse().map_err(|_| bad()))
            .collect::<Result<_, _>>()?
    };
    if seeds.is_empty() {
        return Err(bad());
    }
    Ok(seeds)
}

/// One seed's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct SeedRun {
    pub seed: u64,
    pub success: bool,
    pub stop_reason: String,
    /// The first failed step or unmet criterion.
    pub failure: Option<String>,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub mcap: String,
}

/// All seeds.
#[derive(Debug, Clone, Serialize)]
pub struct SeedReport {
    pub task: String,
    pub task_file: String,
    pub seeds: Vec<u64>,
    pub successes: usize,
    pub success_rate: f64,
    /// What was randomized, and how much.
    pub randomization: String,
    pub runs: Vec<SeedRun>,
}

impl SeedReport {
    pub fn render(&self) -> String {
        let mut s = format!(
            "task `{}`: {}/{} seeds succeeded ({:.0} %) — {}\n",
            self.task,
            self.successes,
            self.runs.len(),
            100.0 * self.success_rate,
            self.randomization
        );
        for r in &self.runs {
            s += &format!(
                "  seed {:>4}: {} ({:.1} s sim){}\n",
                r.seed,
                if r.success { "ok    " } else { "FAILED" },
                r.sim_time_s,
                r.failure
                    .as_ref()
                    .map(|f| format!(" — {f}"))
                    .unwrap_or_default()
            );
        }
        s
    }
}

/// Runs the task once per seed (randomized), `threads` at a time, logging each run to
/// `dir/seed-<N>.mcap`.
pub fn run_seeds(
    task: &TaskFile,
    task_path: &Path,
    seeds: &[u64],
    threads: usize,
    dir: &Path,
    stop: Arc<AtomicBool>,
) -> Result<SeedReport, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(ExperimentError::io(dir))?;
    let runs = run_jobs(
        seeds,
        threads,
        |&seed| {
            let t = task.randomized(seed);
            let opts = RunOptions {
                task_path: task_path.to_path_buf(),
                mcap: Some(dir.join(format!("seed-{seed}.mcap"))),
                seed: Some(seed),
                duration: None,
                progress: false,
                stop: stop.clone(),
            };
            let s = run_task(&t, &opts)?;
            let failure = s
                .steps
                .iter()
                .find(|r| !r.ok)
                .map(|r| format!("step {} ({}): {}", r.index, r.kind, r.message))
                .or_else(|| {
                    s.criteria.iter().find(|c| !c.ok).map(|c| {
                        format!("success criterion {} `{}`: {}", c.kind, c.object, c.detail)
                    })
                })
                .or_else(|| (!s.success).then(|| s.stop_reason.clone()));
            Ok::<SeedRun, RunError>(SeedRun {
                seed,
                success: s.success,
                stop_reason: s.stop_reason,
                failure,
                sim_time_s: s.sim_time_s,
                wall_time_s: s.wall_time_s,
                mcap: s.mcap,
            })
        },
        |r: &SeedRun| {
            format!(
                "seed {}: {}{}",
                r.seed,
                if r.success { "ok" } else { "FAILED" },
                r.failure
                    .as_ref()
                    .map(|f| format!(" — {f}"))
                    .unwrap_or_default()
            )
        },
        |seed| format!("seed {seed}"),
    )?;
    let successes = runs.iter().filter(|r| r.success).count();
    Ok(SeedReport {
        task: task.task.name.clone(),
        task_file: task_path.display().to_string(),
        seeds: seeds.to_vec(),
        successes,
        success_rate: successes as f64 / runs.len().max(1) as f64,
        randomization: format!(
            "objects' x, y ±{:.0} mm, yaw ±{:.0}°, mass and friction ×(1 ± {:.0} %)",
            wbhold_task::RANDOM_POS * 1e3,
            wbhold_task::RANDOM_YAW_DEG,
            wbhold_task::RANDOM_SCALE * 100.0
        ),
        runs,
    })
}

/// Default folder of a seed sweep's logs.
pub fn default_dir(task: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from("runs").join(format!("{task}-seeds-{}", wbhold_runtime::utc_stamp(secs)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_lists_and_ranges() {
        assert_eq!(parse_seeds("1..3"), Ok(vec![1, 2, 3]));
        assert_eq!(parse_seeds("5"), Ok(vec![5]));
        assert_eq!(parse_seeds("4, 9"), Ok(vec![4, 9]));
        for bad in ["", "3..1", "a..2", "1,,2", "1..x", "0..20000"] {
            let e = parse_seeds(bad).expect_err(bad);
            assert!(e.contains("--seeds"), "{e}");
        }
    }
}
