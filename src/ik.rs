//! `wbhold ik TASK.toml --targets FILE.json --out RESULT.json`: a reachability tool for task
//! authors. Solves a list of pinch-site targets with the differential IK (`wbhold-kin`), each
//! from the task's initial pose (the robot placed standing, as `wbhold run` starts), and writes
//! per target whether it converged, the remaining errors, the joint solution by name and the
//! mean time per IK iteration.
//!
//! Targets file: a JSON list of
//! `{"site": "left_pinch", "frame": "world" | "pelvis" | "torso_link", "pos": [x, y, z],
//! "quat": [w, x, y, z]}`; `frame` defaults to `"world"`, `quat` is optional (position only).
//! A `pelvis`/`torso_link` target is expressed in that body's frame (the local mode).
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use wbhold_kin::{
    Configuration, ConfigurationLimit, ConvergeOptions, Frame, FrameTask, IkError, IkStack, Pose,
    RelativeFrameTask, Task, VelocityLimit,
};
use wbhold_robot::{Robot, RobotError};
use wbhold_sim::{Assets, SimError};
use wbhold_task::TaskFile;

/// Frames a target may be expressed in.
pub const TARGET_FRAMES: [&str; 3] = ["world", "pelvis", "torso_link"];

/// Errors of `wbhold ik`; each names the file and, for a bad target, its index (0-based).
#[derive(Debug, thiserror::Error)]
pub enum IkCmdError {
    // The causes are part of the messages (not `source()`), so `{:#}` chains print once.
    #[error("cannot read the targets file {path}: {cause}")]
    Read {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("the targets file {path} is not valid JSON: {cause}")]
    Json {
        path: PathBuf,
        cause: serde_json::Error,
    },
    #[error(
        "the targets file {path} must hold a JSON list of targets like \
         [{{\"site\": \"left_pinch\", \"frame\": \"world\", \"pos\": [0.4, 0.2, 0.9], \
         \"quat\": [1, 0, 0, 0]}}], found {found}"
    )]
    NotAList { path: PathBuf, found: &'static str },
    #[error("the targets file {path} holds no targets")]
    Empty { path: PathBuf },
    #[error("{path}: target {index}: {message}")]
    Entry {
        path: PathBuf,
        index: usize,
        message: String,
    },
    #[error("{path}: target {index}: unknown site `{site}`; the model's sites are: {known}")]
    UnknownSite {
        path: PathBuf,
        index: usize,
        site: String,
        known: String,
    },
    #[error(
        "{path}: target {index}: frame `{frame}` is not one of {}",
        TARGET_FRAMES.map(|f| format!("\"{f}\"")).join(", ")
    )]
    BadFrame {
        path: PathBuf,
        index: usize,
        frame: String,
    },
    #[error(
        "{path}: target {index}: quat {quat:?} cannot be normalised (it must be a non-zero, \
         finite [w, x, y, z])"
    )]
    BadQuat {
        path: PathBuf,
        index: usize,
        quat: [f64; 4],
    },
    #[error("{path}: target {index}: pos {pos:?} must be finite (m)")]
    BadPos {
        path: PathBuf,
        index: usize,
        pos: [f64; 3],
    },
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error("IK set-up: {0}")]
    Setup(Box<IkError>),
    #[error("target {index} ({site}): {cause}")]
    Solve {
        index: usize,
        site: String,
        cause: Box<IkError>,
    },
    #[error("cannot write {path}: {cause}")]
    Write {
        path: PathBuf,
        cause: std::io::Error,
    },
}

/// One entry of the targets file.
#[derive(Debug, Clone)]
struct TargetSpec {
    site: String,
    frame: String,
    pos: [f64; 3],
    quat: Option<[f64; 4]>,
}

const TARGET_KEYS: [&str; 4] = ["site", "frame", "pos", "quat"];

/// Reads one entry, with a message naming the offending field.
fn parse_entry(v: &serde_json::Value) -> Result<TargetSpec, String> {
    let obj = v
        .as_object()
        .ok_or_else(|| format!("must be an object with keys {TARGET_KEYS:?}, found {v}"))?;
    if let Some(k) = obj.keys().find(|k| !TARGET_KEYS.contains(&k.as_str())) {
        return Err(format!("unknown field `{k}` (allowed: {TARGET_KEYS:?})"));
    }
    let site = match obj.get("site") {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(other) => return Err(format!("`site` must be a string, found {other}")),
        None => return Err("missing field `site`".into()),
    };
    let frame = match obj.get("frame") {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(other) => return Err(format!("`frame` must be a string, found {other}")),
        None => "world".into(),
    };
    fn numbers<const N: usize>(key: &str, v: &serde_json::Value) -> Result<[f64; N], String> {
        let bad = || format!("`{key}` must be a list of {N} numbers, found {v}");
        let list = v.as_array().ok_or_else(bad)?;
        if list.len() != N {
            return Err(bad());
        }
        let mut out = [0.0; N];
        for (o, x) in out.iter_mut().zip(list) {
            *o = x.as_f64().ok_or_else(bad)?;
        }
        Ok(out)
    }
    let pos = match obj.get("pos") {
        Some(v) => numbers::<3>("pos", v)?,
        None => return Err("missing field `pos` ([x, y, z] in m)".into()),
    };
    let quat = match obj.get("quat") {
        None | Some(serde_json::Value::Null) => None,
        Some(v) => Some(numbers::<4>("quat", v)?),
    };
    Ok(TargetSpec {
        site,
        frame,
        pos,
        quat,
    })
}

/// The result for one target.
#[derive(Debug, Clone, Serialize)]
pub struct IkTargetResult {
    pub index: usize,
    pub site: String,
    pub frame: String,
    pub converged: bool,
    /// `converged`, `stalled`, or `max_iterations`.
    pub status: String,
    pub iterations: usize,
    pub restarts: usize,
    pub pos_err_mm: f64,
    /// `null` for a position-only target.
    pub rot_err_deg: Option<f64>,
    /// The IK joints' solution (rad), by name.
    pub joints: BTreeMap<String, f64>,
    pub mean_us_per_iter: f64,
}

/// What `wbhold ik` writes.
#[derive(Debug, Clone, Serialize)]
pub struct IkReport {
    pub task: String,
    pub targets_file: PathBuf,
    pub converged: usize,
    pub total: usize,
    /// Tolerances of "converged": position (mm) and orientation (°).
    pub tolerance_mm: f64,
    pub tolerance_deg: f64,
    pub max_iterations: usize,
    pub results: Vec<IkTargetResult>,
}

impl IkReport {
    /// A short human-readable table.
    pub fn render(&self) -> String {
        let mut s = format!(
            "IK reachability for task `{}` ({}): {}/{} converged (tolerance {:.3} mm, {:.3}°)\n",
            self.task,
            self.targets_file.display(),
            self.converged,
            self.total,
            self.tolerance_mm,
            self.tolerance_deg
        );
        for r in &self.results {
            let rot = r
                .rot_err_deg
                .map(|d| format!("{d:.3}°"))
                .unwrap_or_else(|| "-".into());
            s += &format!(
                "  #{:<3} {:<12} {:<10} {:<15} {:>4} it  {:>9.3} mm  {:>8}  {:.1} µs/it\n",
                r.index,
                r.site,
                r.frame,
                r.status,
                r.iterations,
                r.pos_err_mm,
                rot,
                r.mean_us_per_iter
            );
        }
        s
    }
}

/// Solver settings of the tool (the values the crate's reachability test uses, with restarts
/// and a larger iteration budget: this answers "can the robot get there?").
fn options() -> ConvergeOptions {
    ConvergeOptions {
        dt: 0.01,
        max_iterations: 300,
        restarts: 30,
        ..ConvergeOptions::default()
    }
}

fn setup_err(e: IkError) -> IkCmdError {
    IkCmdError::Setup(Box::new(e))
}

fn parse_targets(path: &Path) -> Result<Vec<TargetSpec>, IkCmdError> {
    let text = std::fs::read_to_string(path).map_err(|cause| IkCmdError::Read {
        path: path.to_path_buf(),
        cause,
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|cause| IkCmdError::Json {
            path: path.to_path_buf(),
            cause,
        })?;
    let list = match value {
        serde_json::Value::Array(list) => list,
        other => {
            return Err(IkCmdError::NotAList {
                path: path.to_path_buf(),
                found: match other {
                    serde_json::Value::Object(_) => "an object",
                    serde_json::Value::Null => "null",
                    serde_json::Value::Bool(_) => "a boolean",
                    serde_json::Value::Number(_) => "a number",
                    serde_json::Value::String(_) => "a string",
                    serde_json::Value::Array(_) => "a list",
                },
            });
        }
    };
    if list.is_empty() {
        return Err(IkCmdError::Empty {
            path: path.to_path_buf(),
        });
    }
    list.into_iter()
        .enumerate()
        .map(|(index, v)| {
            let spec = parse_entry(&v).map_err(|message| IkCmdError::Entry {
                path: path.to_path_buf(),
                index,
                message,
            })?;
            if !TARGET_FRAMES.contains(&spec.frame.as_str()) {
                return Err(IkCmdError::BadFrame {
                    path: path.to_path_buf(),
                    index,
                    frame: spec.frame,
                });
            }
            if spec.pos.iter().any(|v| !v.is_finite()) {
                return Err(IkCmdError::BadPos {
                    path: path.to_path_buf(),
                    index,
                    pos: spec.pos,
                });
            }
            if let Some(q) = spec.quat
                && wbhold_kin::normalize_quat(q).is_err()
            {
                return Err(IkCmdError::BadQuat {
                    path: path.to_path_buf(),
                    index,
                    quat: q,
                });
            }
            Ok(spec)
        })
        .collect()
}

/// Solves every target of `targets_json` from the task's initial pose and writes the report
/// to `out_json` (pretty JSON). Input errors are found before anything is solved.
pub fn run_ik(
    task: &TaskFile,
    targets_json: &Path,
    out_json: &Path,
) -> Result<IkReport, IkCmdError> {
    let specs = parse_targets(targets_json)?;
    let assets = Assets::locate()?;
    let robot = Robot::new(&assets, task)?;
    let q0 = robot.sim().qpos().to_vec();
    let model = robot.sim().model().clone();
    let mut cfg = Configuration::new(&model, &q0).map_err(setup_err)?;
    // Sites by name, checked before solving anything.
    let site_names = model.site_names();
    let mut frames: Vec<Frame> = Vec::with_capacity(specs.len());
    for (index, spec) in specs.iter().enumerate() {
        if !site_names.contains(&spec.site) {
            return Err(IkCmdError::UnknownSite {
                path: targets_json.to_path_buf(),
                index,
                site: spec.site.clone(),
                known: site_names
                    .iter()
                    .filter(|s| !s.is_empty())
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        frames.push(cfg.site(&spec.site).map_err(setup_err)?);
    }
    let roots = [
        None,
        Some(cfg.body("pelvis").map_err(setup_err)?),
        Some(cfg.body("torso_link").map_err(setup_err)?),
    ];
    let position = ConfigurationLimit::new(&cfg);
    let velocity = VelocityLimit::g1(&cfg);
    let mut stack = IkStack::new(&cfg, 1e-4, 1e-2).map_err(setup_err)?;
    let opts = options();
    let mut results = Vec::with_capacity(specs.len());
    for (index, (spec, &frame)) in specs.iter().zip(&frames).enumerate() {
        let solve_err = |e| IkCmdError::Solve {
            index,
            site: spec.site.clone(),
            cause: Box::new(e),
        };
        cfg.set_qpos(&q0).map_err(solve_err)?;
        let target = match spec.quat {
            Some(q) => Pose::from_pos_quat(spec.pos, q).map_err(solve_err)?,
            None => Pose::from_pos(spec.pos),
        };
        let orientation_cost = if spec.quat.is_some() { 1.0 } else { 0.0 };
        let root = TARGET_FRAMES
            .iter()
            .position(|f| *f == spec.frame)
            .and_then(|i| roots[i]);
        let mut task: Box<dyn Task> = match root {
            None => {
                let mut t = FrameTask::new(&cfg, frame)
                    .and_then(|t| t.with_costs(1.0, orientation_cost))
                    .and_then(|t| t.with_lm_damping(0.1))
                    .map_err(solve_err)?;
                t.set_target(target).map_err(solve_err)?;
                Box::new(t)
            }
            Some(root) => {
                let mut t = RelativeFrameTask::new(&cfg, frame, root)
                    .and_then(|t| t.with_costs(1.0, orientation_cost))
                    .and_then(|t| t.with_lm_damping(0.1))
                    .map_err(solve_err)?;
                t.set_target(target).map_err(solve_err)?;
                Box::new(t)
            }
        };
        let started = Instant::now();
        let report = stack
            .converge(&mut cfg, task.as_mut(), &[&position, &velocity], &opts)
            .map_err(solve_err)?;
        let elapsed = started.elapsed().as_secs_f64();
        // Errors measured from the final poses (in the target's frame).
        let reached = match root {
            None => cfg.pose(frame),
            Some(r) => cfg.pose(frame).relative_to(&cfg.pose(r)),
        };
        let (pos_err, rot_err) = reached.distance(&target);
        let q = cfg.joint_positions_vec();
        results.push(IkTargetResult {
            index,
            site: spec.site.clone(),
            frame: spec.frame.clone(),
            converged: report.converged(),
            status: match report.status {
                wbhold_kin::IkStatus::Converged => "converged",
                wbhold_kin::IkStatus::Stalled => "stalled",
                wbhold_kin::IkStatus::MaxIterations => "max_iterations",
            }
            .into(),
            iterations: report.iterations,
            restarts: report.restarts,
            pos_err_mm: pos_err * 1e3,
            rot_err_deg: spec.quat.map(|_| rot_err.to_degrees()),
            joints: cfg
                .joints()
                .iter()
                .zip(&q)
                .map(|(j, v)| (j.name.clone(), *v))
                .collect(),
            mean_us_per_iter: elapsed * 1e6 / report.iterations.max(1) as f64,
        });
    }
    let report = IkReport {
        task: task.task.name.clone(),
        targets_file: targets_json.to_path_buf(),
        converged: results.iter().filter(|r| r.converged).count(),
        total: results.len(),
        tolerance_mm: opts.position_tolerance * 1e3,
        tolerance_deg: opts.orientation_tolerance.to_degrees(),
        max_iterations: opts.max_iterations,
        results,
    };
    let json = serde_json::to_string_pretty(&report).map_err(|cause| IkCmdError::Json {
        path: out_json.to_path_buf(),
        cause,
    })?;
    std::fs::write(out_json, json + "\n").map_err(|cause| IkCmdError::Write {
        path: out_json.to_path_buf(),
        cause,
    })?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stand_task() -> TaskFile {
        wbhold_task::parse_task_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/stand.toml"),
        )
        .unwrap_or_else(|e| panic!("{e}"))
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("wbhold-ik-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        dir
    }

    #[test]
    fn solves_world_and_pelvis_targets_and_reports_unreachable_ones() {
        let task = stand_task();
        let dir = scratch("ok");
        // Targets near where the pinch sites start (the standing pose), from the same world.
        let assets = Assets::locate().unwrap_or_else(|e| panic!("{e}"));
        let robot = Robot::new(&assets, &task).unwrap_or_else(|e| panic!("{e}"));
        let l = robot.sim().site_id("left_pinch").unwrap();
        let r = robot.sim().site_id("right_pinch").unwrap();
        let (pl, pr) = (robot.sim().site_xpos(l), robot.sim().site_xpos(r));
        let pelvis = robot.sim().xpos(robot.pelvis());
        let targets = serde_json::json!([
            {"site": "left_pinch", "frame": "world",
             "pos": [pl[0] + 0.05, pl[1] + 0.05, pl[2] + 0.1], "quat": [1, 0, 0, 0]},
            {"site": "right_pinch", "frame": "pelvis",
             "pos": [pr[0] - pelvis[0] + 0.05, pr[1] - pelvis[1], pr[2] - pelvis[2] + 0.05]},
            {"site": "left_pinch", "pos": [pl[0] + 3.0, pl[1], pl[2]]}
        ]);
        let input = dir.join("targets.json");
        let out = dir.join("result.json");
        std::fs::write(&input, targets.to_string()).unwrap();
        let report = run_ik(&task, &input, &out).unwrap_or_else(|e| panic!("{e}"));
        println!("{}", report.render());
        assert_eq!(report.total, 3);
        assert_eq!(report.converged, 2);
        let [a, b, c] = &report.results[..] else {
            panic!("3 results")
        };
        assert!(a.converged && a.pos_err_mm < 0.5 && a.rot_err_deg.is_some_and(|d| d < 0.5));
        assert!(b.converged && b.pos_err_mm < 0.5 && b.rot_err_deg.is_none());
        assert_eq!(c.frame, "world");
        assert!(!c.converged && c.status != "converged" && c.pos_err_mm > 2000.0);
        for r in &report.results {
            assert_eq!(r.joints.len(), 17);
            assert!(r.joints.values().all(|v| v.is_finite()));
            assert!(r.mean_us_per_iter > 0.0 && r.mean_us_per_iter.is_finite());
        }
        assert!(a.iterations > 0 && a.iterations <= 300);
        // The file holds the same, with the fields task authors read.
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(written["converged"], 2);
        let first = &written["results"][0];
        for key in [
            "converged",
            "iterations",
            "pos_err_mm",
            "rot_err_deg",
            "joints",
            "mean_us_per_iter",
        ] {
            assert!(!first[key].is_null(), "{key}");
        }
        assert!(first["joints"]["left_elbow_joint"].is_number());
        assert!(written["results"][1]["rot_err_deg"].is_null());
    }

    #[test]
    fn bad_target_files_name_the_file_and_the_entry() {
        let task = stand_task();
        let dir = scratch("bad");
        let out = dir.join("out.json");
        let check = |name: &str, text: &str, expect: &[&str]| {
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap();
            let err = run_ik(&task, &path, &out).expect_err(name);
            let msg = err.to_string();
            assert!(msg.contains(&path.display().to_string()), "{msg}");
            for e in expect {
                assert!(msg.contains(e), "{name}: `{e}` not in: {msg}");
            }
            assert!(!out.exists(), "{name}: no report on error");
        };
        check(
            "syntax.json",
            "[{\"site\": \"left_pinch\",]",
            &["not valid JSON", "line 1"],
        );
        check(
            "object.json",
            "{\"site\": \"left_pinch\"}",
            &["JSON list", "an object"],
        );
        check("empty.json", "[]", &["no targets"]);
        check(
            "missing.json",
            r#"[{"site": "left_pinch", "pos": [0, 0, 1]}, {"site": "left_pinch"}]"#,
            &["target 1", "missing field `pos`"],
        );
        check(
            "typo.json",
            r#"[{"site": "left_pinch", "pos": [0, 0, 1], "orientation": [1, 0, 0, 0]}]"#,
            &["target 0", "unknown field `orientation`"],
        );
        check(
            "site.json",
            r#"[{"site": "left_pinch", "pos": [0, 0, 1]}, {"site": "left_hand", "pos": [0, 0, 1]}]"#,
            &[
                "target 1",
                "unknown site `left_hand`",
                "left_pinch",
                "right_pinch",
            ],
        );
        check(
            "frame.json",
            r#"[{"site": "left_pinch", "frame": "torso", "pos": [0, 0, 1]}]"#,
            &[
                "target 0",
                "frame `torso`",
                "\"world\", \"pelvis\", \"torso_link\"",
            ],
        );
        check(
            "quat.json",
            r#"[{"site": "left_pinch", "pos": [0, 0, 1], "quat": [0, 0, 0, 0]}]"#,
            &["target 0", "cannot be normalised"],
        );
        check(
            "pos.json",
            r#"[{"site": "left_pinch", "pos": [0, 1]}]"#,
            &["target 0", "`pos` must be a list of 3 numbers"],
        );
        let missing = dir.join("nope.json");
        let err = run_ik(&task, &missing, &out).unwrap_err();
        assert!(matches!(err, IkCmdError::Read { .. }), "{err}");
        assert!(err.to_string().contains("nope.json"));
    }
}
