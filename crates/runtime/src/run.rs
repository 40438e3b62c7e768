//! Running a task to its summary: the run loop with the task's sequencer and its MCAP log,
//! the success criteria on the final state.
use crate::error::{RunError, StopReason};
use crate::runner::Runner;
use crate::summary::{ObjectPose, Summary};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use wbhold_log::{Event, Level};
use wbhold_sim::ModelOrigin;
use wbhold_task::TaskFile;

/// Options of one run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub task_path: PathBuf,
    /// MCAP output; `None` picks `runs/<task>-<time>.mcap`.
    pub mcap: Option<PathBuf>,
    /// Seed override (the task's `[sim] seed` otherwise).
    pub seed: Option<u64>,
    /// Run length override (s). Steps that do not fit are cut; if the steps end earlier the
    /// robot keeps standing until then.
    pub duration: Option<f64>,
    /// Show a progress bar (only on a terminal).
    pub progress: bool,
    /// Set asynchronously (Ctrl-C, SIGTERM) to stop the run cleanly.
    pub stop: Arc<AtomicBool>,
}

/// The default MCAP path: `runs/<task>-<UTC time>.mcap`.
pub fn default_mcap_path(task: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    PathBuf::from("runs").join(format!("{task}-{}.mcap", utc_stamp(secs)))
}

/// `YYYYMMDDTHHMMSSZ` for Unix seconds (proleptic Gregorian calendar).
pub fn utc_stamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// Runs a parsed task. The MCAP log is finalised on every path out of the loop.
pub fn run_task(task: &TaskFile, opts: &RunOptions) -> Result<Summary, RunError> {
    let wall = Instant::now();
    let seed = opts.seed.unwrap_or(task.sim.seed);
    let mcap_path = opts
        .mcap
        .clone()
        .unwrap_or_else(|| default_mcap_path(&task.task.name));
    let mut runner = Runner::for_task(task, seed, Some((&mcap_path, None)))?;
    let startup_wall_s = wall.elapsed().as_secs_f64();
    let model = match runner.robot().sim().model().origin() {
        ModelOrigin::Cached => "cache".to_string(),
        ModelOrigin::Compiled | ModelOrigin::CompiledAndCached => "compiled".to_string(),
        ModelOrigin::CompiledNotCached(why) => format!("compiled, not cached: {why}"),
    };

    let dt = runner.robot().sim().timestep();
    let expected = opts.duration.unwrap_or_else(|| task.expected_duration());
    let cap_ticks = opts.duration.map(|d| (d / dt).round() as u64);
    let progress = make_progress(opts.progress, expected);
    let mut reason = StopReason::Completed;

    let loop_result: Result<(), RunError> = (|| {
        loop {
            if cap_ticks.is_some_and(|c| runner.ticks() >= c) {
                runner.cut()?;
                break;
            }
            // With --duration longer than the steps, keep standing until it is reached.
            if let Some(r) = runner.step(cap_ticks.is_some(), opts.stop.load(Ordering::Relaxed))? {
                reason = r;
                break;
            }
            if let Some(pb) = &progress
                && runner.ticks().is_multiple_of(100)
            {
                // Simulated milliseconds; the expected duration is an estimate (walks by
                // distance), so the bar grows when the run outlasts it.
                let ms = (runner.robot().time() * 1000.0).round() as u64;
                if ms > pb.length().unwrap_or(0) {
                    pb.set_length(ms);
                }
                pb.set_position(ms);
            }
        }
        Ok(())
    })();

    // The success criteria on the final state, logged before the log closes.
    let mut criteria = Vec::new();
    if loop_result.is_ok() {
        criteria =
            wbhold_behavior::criteria::evaluate(runner.robot(), task, runner.driver().holds());
        let time = runner.robot().time();
        for c in &criteria {
            runner.event(Event {
                time,
                level: if c.ok { Level::Info } else { Level::Error },
                name: "criterion".into(),
                message: format!(
                    "success criterion {} `{}` {}: {}",
                    c.kind,
                    c.object,
                    if c.ok { "met" } else { "NOT met" },
                    c.detail
                ),
            })?;
        }
    }
    let criteria_ok = criteria.iter().all(|c| c.ok);
    let held = runner.driver().holds().list().to_vec();
    let end = runner.finish(&reason, loop_result)?;
    if let Some(pb) = progress {
        // The run is over: the bar ends full at the simulated time reached, wherever the
        // estimate put its end.
        let ms = (end.robot.sim().time() * 1000.0).round() as u64;
        pb.set_length(ms.max(1));
        pb.set_position(ms.max(1));
        pb.finish();
    }
    let robot = &end.robot;
    let sim = robot.sim();
    let time = sim.time();
    let ok = reason == StopReason::Completed;
    let objects = robot
        .objects()
        .iter()
        .map(|o| ObjectPose {
            name: o.name.clone(),
            pos: sim.xpos(o.body),
            quat: sim.xquat(o.body),
        })
        .collect();
    // The run was logged from its start, so its log's statistics are there.
    let (mcap, mcap_messages) = end.stats.map_or_else(
        || (mcap_path.display().to_string(), 0),
        |s| (s.path.display().to_string(), s.messages),
    );
    let wall_s = wall.elapsed().as_secs_f64();
    Ok(Summary {
        task: task.task.name.clone(),
        task_file: opts.task_path.display().to_string(),
        seed,
        sim_time_s: time,
        wall_time_s: wall_s,
        real_time_factor: if wall_s > 0.0 { time / wall_s } else { 0.0 },
        physics_wall_s: sim.physics_time().as_secs_f64(),
        startup_wall_s,
        model,
        fell: end.fell,
        success: ok && !end.fell && criteria_ok,
        stop_reason: reason.label(),
        steps: end.driver.into_results(),
        criteria,
        held,
        objects,
        pelvis_start: end.drift.pelvis0,
        pelvis_end: sim.xpos(robot.pelvis()),
        max_pelvis_drift_m: end.drift.max_drift,
        mcap,
        mcap_messages,
        log_error: match &reason {
            StopReason::LogFailed(why) => Some(why.clone()),
            _ => None,
        },
    })
}

fn make_progress(enabled: bool, total_s: f64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = indicatif::ProgressBar::new((total_s * 1000.0).round() as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} sim {pos:>6}/{len} ms [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    Some(pb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamp_known_dates() {
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(1_735_689_600), "20250101T000000Z");
        assert_eq!(utc_stamp(1_781_340_245), "20260613T084405Z");
    }
}
