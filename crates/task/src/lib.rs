//! wbhold task files (format v0): a TOML description of the scene (robot,
//! objects, props) and a sequence of steps, parsed and validated with precise
//! `file:line:column: field: message; allowed: ...` errors.
//!
//! See `crates/task/README.md` for the format reference.
//!
//! ```
//! let src = r#"
//! [task]
//! name = "demo"
//!
//! [[steps]]
//! kind = "hold"
//! duration = 2.5
//! "#;
//! let task = wbhold_task::parse_task_str(src, std::path::Path::new("demo.toml")).unwrap();
//! assert_eq!(task.total_duration(), 2.5);
//! ```

mod commands;
mod error;
mod parse;
pub mod schema;
mod value;

use std::path::Path;

use serde::Serialize;

pub use wbhold_sim::{
    EndEffector, ObjectSpec, PropKind, PropSpec, RobotBody, SceneDesc, Shape, Side,
};

pub use commands::CommandLimits;
pub use error::{Diagnostic, TaskError};

/// Read and validate a task file.
///
/// I/O failures become [`TaskError::Io`] naming `path`; everything else is a
/// [`TaskError::Invalid`] diagnostic with line, column and field path.
pub fn parse_task_file(path: &Path) -> Result<TaskFile, TaskError> {
    let src = read_task_source(path)?;
    parse_task_str(&src, path)
}

/// A multi-line message (TOML's, with its source snippet) as one line: the snippet's lines
/// (`4 | seed = …`, `  |   ^^^`) left out, the rest joined.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with('|') && !l.contains(" | ") && !l.ends_with(" |")
        })
        .collect::<Vec<_>>()
        .join(": ")
}

/// The largest task file read (bytes); the shipped ones are a few kB.
pub const MAX_TASK_BYTES: u64 = 1 << 20;

/// A task file's text: only a regular file (not a directory, FIFO, device or socket, which
/// could block or never end) of at most [`MAX_TASK_BYTES`].
pub fn read_task_source(path: &Path) -> Result<String, TaskError> {
    use std::io::Read as _;
    let io = |source| TaskError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(TaskError::NotAFile {
            path: path.to_path_buf(),
            kind: file_kind(&meta),
        });
    }
    let too_large = || TaskError::TooLarge {
        path: path.to_path_buf(),
        limit: MAX_TASK_BYTES,
    };
    if meta.len() > MAX_TASK_BYTES {
        return Err(too_large());
    }
    let mut src = String::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_TASK_BYTES + 1)
        .read_to_string(&mut src)
        .map_err(io)?;
    if src.len() as u64 > MAX_TASK_BYTES {
        return Err(too_large());
    }
    Ok(src)
}

fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Validate task-file source text. `path` is only used in error messages.
pub fn parse_task_str(src: &str, path: &Path) -> Result<TaskFile, TaskError> {
    parse::parse(src, path).map_err(TaskError::Invalid)
}

/// Validates task-file source text against the JSON Schema ([`schema::json_schema`]). The
/// parser ([`parse_task_str`]) is stricter and gives line and column; run it first.
pub fn check_schema(src: &str, path: &Path) -> Result<(), TaskError> {
    static VALIDATOR: std::sync::OnceLock<Result<jsonschema::Validator, String>> =
        std::sync::OnceLock::new();
    let err = |at: &str, message: String| TaskError::Schema {
        path: path.to_path_buf(),
        at: at.to_string(),
        message,
    };
    let validator = VALIDATOR
        .get_or_init(|| {
            jsonschema::validator_for(&schema::json_schema()).map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| err("", format!("the schema does not compile: {e}")))?;
    let value: toml::Value = toml::from_str(src).map_err(|e| err("/", one_line(&e.to_string())))?;
    let json = serde_json::to_value(&value).map_err(|e| err("/", one_line(&e.to_string())))?;
    match validator.iter_errors(&json).next() {
        None => Ok(()),
        Some(e) => Err(err(&e.instance_path.to_string(), e.to_string())),
    }
}

/// A validated task file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskFile {
    pub task: TaskMeta,
    pub robot: RobotOptions,
    pub sim: SimOptions,
    pub objects: Vec<ObjectSpec>,
    pub props: Vec<PropSpec>,
    pub steps: Vec<Step>,
    /// Success criteria, evaluated when the steps end (all must hold for a successful run).
    pub success: Vec<Criterion>,
}

/// A success criterion of a task (`[[success]]`), checked on the final state.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Criterion {
    /// The robot still holds the object (a grasp or body hold that never broke or was released).
    Held { object: String },
    /// The object rests on the prop's top (table, block) within its footprint.
    On { object: String, prop: String },
    /// The object is inside the container prop: within its inner walls, below its rim.
    Inside { object: String, prop: String },
    /// The object's vertical axis is within `max_tilt_deg` of upright.
    Upright { object: String, max_tilt_deg: f64 },
    /// The object's centre is within `tolerance` (m) of `pos` (world).
    Near {
        object: String,
        pos: [f64; 3],
        tolerance: f64,
    },
}

impl Criterion {
    pub const DEFAULT_MAX_TILT_DEG: f64 = 10.0;

    pub fn object(&self) -> &str {
        match self {
            Criterion::Held { object }
            | Criterion::On { object, .. }
            | Criterion::Inside { object, .. }
            | Criterion::Upright { object, .. }
            | Criterion::Near { object, .. } => object,
        }
    }

    pub fn kind_name(&self) -> &'static str {
        match self {
            Criterion::Held { .. } => "held",
            Criterion::On { .. } => "on",
            Criterion::Inside { .. } => "inside",
            Criterion::Upright { .. } => "upright",
            Criterion::Near { .. } => "near",
        }
    }
}

/// Robustness randomization of [`TaskFile::randomized`]: each object's start x and y move by up
/// to ± this (m)…
pub const RANDOM_POS: f64 = 0.02;
/// …its yaw by up to ± this (degrees)…
pub const RANDOM_YAW_DEG: f64 = 10.0;
/// …and its mass and sliding friction are scaled by a factor in 1 ± this.
pub const RANDOM_SCALE: f64 = 0.10;

/// Draw `k` of the splitmix64 stream of `seed`, uniform in [0, 1).
fn unit(seed: u64, k: u64) -> f64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(k.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl TaskFile {
    /// The task with every object's start pose, mass and friction perturbed for robustness
    /// runs (`wbhold run --seeds`): uniform draws, x and y ±[`RANDOM_POS`], yaw
    /// ±[`RANDOM_YAW_DEG`], mass and sliding friction ×(1 ± [`RANDOM_SCALE`]), five draws per
    /// object in order from the splitmix64 stream of `seed`; the `[sim] seed` becomes `seed`.
    /// A `handover` step's pose is perturbed the same way (three draws per handover step, after
    /// the objects' draws): x and y ±[`RANDOM_POS`] and the yaw ±[`RANDOM_YAW_DEG`] where it is
    /// held beside the robot; into a gripper, where the jaws leave no room across, the offset
    /// along the jaws' height (pinch z) ±[`RANDOM_POS`] and the yaw about it.
    /// Deterministic: the same seed gives the same task.
    pub fn randomized(&self, seed: u64) -> TaskFile {
        let mut t = self.clone();
        t.sim.seed = seed;
        for (i, o) in t.objects.iter_mut().enumerate() {
            let k = 5 * i as u64;
            let sym = |j: u64| 2.0 * unit(seed, k + j) - 1.0;
            o.pos[0] += RANDOM_POS * sym(0);
            o.pos[1] += RANDOM_POS * sym(1);
            o.yaw_deg += RANDOM_YAW_DEG * sym(2);
            o.mass *= 1.0 + RANDOM_SCALE * sym(3);
            o.friction[0] *= 1.0 + RANDOM_SCALE * sym(4);
        }
        let base = 5 * t.objects.len() as u64;
        let handovers = t.steps.iter_mut().filter_map(|s| match s {
            Step::Handover {
                arm, pos, yaw_deg, ..
            } => Some((arm.is_some(), pos, yaw_deg)),
            _ => None,
        });
        for (i, (gripper, at, yaw_deg)) in handovers.enumerate() {
            let k = base + 3 * i as u64;
            let sym = |j: u64| 2.0 * unit(seed, k + j) - 1.0;
            if gripper {
                at[2] += RANDOM_POS * sym(0);
            } else {
                at[0] += RANDOM_POS * sym(0);
                at[1] += RANDOM_POS * sym(1);
            }
            *yaw_deg += RANDOM_YAW_DEG * sym(2);
        }
        t
    }

    /// What the simulation builds for this task: its robot variant, objects, props and
    /// timestep.
    pub fn scene(&self) -> SceneDesc {
        SceneDesc {
            timestep: self.sim.timestep,
            body: self.robot.body,
            end_effectors: self.robot.end_effectors,
            objects: self.objects.clone(),
            props: self.props.clone(),
        }
    }

    /// Sum of the durations of all steps that have one, in seconds.
    pub fn total_duration(&self) -> f64 {
        self.steps.iter().filter_map(Step::duration).sum()
    }

    /// Expected run time: fixed durations plus, for walks by distance, distance / speed.
    pub fn expected_duration(&self) -> f64 {
        self.steps.iter().map(Step::expected_duration).sum()
    }

    /// The locomotion policies the steps use, in the order of first use, each once: the
    /// policy of every walk and turn, and for a `hold` with a base height the one walking
    /// then (HOMIE when none walks yet). A run loads them before its first tick, so that
    /// missing weights stop it before anything is simulated or logged.
    pub fn policies(&self) -> Vec<PolicyName> {
        let mut used: Vec<PolicyName> = Vec::new();
        let mut walking: Option<PolicyName> = None;
        for step in &self.steps {
            let name = match step {
                Step::Walk(w) => Some(w.policy),
                Step::Turn { policy, .. } => Some(*policy),
                Step::Hold {
                    height: Some(_), ..
                } => Some(walking.unwrap_or(PolicyName::Homie)),
                Step::Stand { .. } => {
                    walking = None;
                    None
                }
                _ => None,
            };
            if let Some(n) = name {
                walking = Some(n);
                if !used.contains(&n) {
                    used.push(n);
                }
            }
        }
        used
    }
}

/// `[task]`
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskMeta {
    pub name: String,
    pub description: Option<String>,
}

/// `[robot]`
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotOptions {
    pub body: RobotBody,
    /// The end-effector on each arm (left, right): `end_effector` sets both,
    /// `left_end_effector` / `right_end_effector` override one.
    pub end_effectors: [EndEffector; 2],
    /// World position of the pelvis (free joint) at start, metres.
    pub base_pos: [f64; 3],
    /// Heading about +z at start, degrees (0 = facing +x).
    pub base_yaw_deg: f64,
    /// The upper-body controller variant (the paper's comparison).
    pub upper_controller: UpperController,
}

/// `[robot] upper_controller`: the paper's upper-body controller and its baselines (Table I).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum UpperController {
    /// Cascaded position → velocity PID plus dynamic feedforward.
    #[default]
    Full,
    /// Position PID plus dynamic feedforward.
    NoVelPid,
    /// PD without feedforward.
    Pd,
}

impl UpperController {
    pub fn as_str(self) -> &'static str {
        match self {
            UpperController::Full => "full",
            UpperController::NoVelPid => "no_vel_pid",
            UpperController::Pd => "pd",
        }
    }
}

impl RobotOptions {
    pub const DEFAULT_BASE_POS: [f64; 3] = [0.0, 0.0, 0.793];

    /// Why this robot cannot run `step`, if it cannot: a declared limit of the body or of the
    /// step's arm's end-effector ([`body_limits`], [`effector_limits`]), or a joint
    /// the body lacks. The parser reports it at the step, so a task asks only for what its
    /// variant can do.
    pub fn cannot_run(&self, step: &Step) -> Option<String> {
        let kind = step.kind_name();
        let arm = match step {
            Step::GripperGrasp(g) => Some(g.arm),
            Step::GripperPlace(p) => Some(p.grasp.arm),
            Step::WristTorsoHold(h) => Some(h.arm),
            // The other arm's gripper inserts (and takes back) the object.
            Step::UnderArmHold(h) => Some(h.arm.other()),
            Step::UnderArmRetrieve { arm, .. } => Some(*arm),
            Step::Arm { arm, .. } => Some(*arm),
            _ => None,
        };
        if let Some(l) = body_limits(self.body).iter().find(|l| l.kind == kind) {
            return Some(format!("{} cannot: {}", self.body.as_str(), l.why));
        }
        if let Some(arm) = arm {
            let side = arm.as_str();
            let e = self.end_effectors[arm.index()];
            if let Some(l) = effector_limits(e).iter().find(|l| l.kind == kind) {
                return Some(format!(
                    "the {side} arm's end-effector (robot.{side}_end_effector = \"{}\") cannot: {}",
                    e.as_str(),
                    l.why
                ));
            }
        }
        let missing = missing_joints(self.body);
        match step {
            Step::Torso { roll, pitch, .. } => {
                let asks = [("waist_roll", *roll), ("waist_pitch", *pitch)];
                asks.iter()
                    .find(|(j, q)| *q != 0.0 && missing.contains(j))
                    .map(|(j, _)| format!("{} has no {j} joint", self.body.as_str()))
            }
            Step::Arm { joints, .. } => ARM_JOINT_KEYS
                .iter()
                .zip(joints)
                .find(|(k, q)| q.is_some() && missing.contains(k))
                .map(|(k, _)| format!("{} has no {k} joint", self.body.as_str())),
            _ => None,
        }
    }
}

/// A step kind a robot variant cannot run, and why (as measured on that variant).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// The step's `kind`.
    pub kind: &'static str,
    pub why: &'static str,
}

impl Default for RobotOptions {
    fn default() -> Self {
        RobotOptions {
            body: RobotBody::default(),
            end_effectors: [EndEffector::default(); 2],
            base_pos: Self::DEFAULT_BASE_POS,
            base_yaw_deg: 0.0,
            upper_controller: UpperController::default(),
        }
    }
}

/// Step kinds a body cannot run ([`RobotOptions::cannot_run`]).
pub fn body_limits(body: RobotBody) -> &'static [Limit] {
    match body {
        RobotBody::G1_29dof => &[],
        RobotBody::G1_23dof => &[
            Limit {
                kind: "wrist_torso_hold",
                why: "without wrist pitch and yaw its arm cannot lay the wrist over the object \
                      (the IK ends 52° from the hold's keypoint)",
            },
            Limit {
                kind: "under_arm_hold",
                why: UNDER_ARM_23DOF,
            },
            Limit {
                kind: "under_arm_retrieve",
                why: UNDER_ARM_23DOF,
            },
        ],
    }
}

/// The 29-DoF G1's joints a body lacks, by key (`waist_roll`; arm joints as in
/// [`ARM_JOINT_KEYS`], for both arms).
pub fn missing_joints(body: RobotBody) -> &'static [&'static str] {
    match body {
        RobotBody::G1_29dof => &[],
        RobotBody::G1_23dof => &["waist_roll", "waist_pitch", "wrist_pitch", "wrist_yaw"],
    }
}

/// Step kinds an arm with this end-effector cannot run.
pub fn effector_limits(e: EndEffector) -> &'static [Limit] {
    const NO_HAND: &str = "there is no hand to grasp with (use \"robotiq_2f85\" or \"allegro\")";
    const HOLD: &str = "the wrist–torso hold is tuned with the 2F-85 on the wrist: with this \
                        end-effector the box slips out as the robot stands up";
    const UNDER_ARM: &str = "the under-arm hold's insertion and retrieval grasp a long box's \
                             end with the 2F-85's jaws closing vertically; no other grasp of it \
                             is built";
    match e {
        EndEffector::Robotiq2f85 => &[],
        EndEffector::Allegro => &[
            Limit {
                kind: "wrist_torso_hold",
                why: HOLD,
            },
            Limit {
                kind: "under_arm_hold",
                why: UNDER_ARM,
            },
            Limit {
                kind: "under_arm_retrieve",
                why: UNDER_ARM,
            },
        ],
        EndEffector::None => &[
            Limit {
                kind: "gripper_grasp",
                why: NO_HAND,
            },
            Limit {
                kind: "gripper_place",
                why: NO_HAND,
            },
            Limit {
                kind: "wrist_torso_hold",
                why: HOLD,
            },
            Limit {
                kind: "under_arm_hold",
                why: NO_HAND,
            },
            Limit {
                kind: "under_arm_retrieve",
                why: NO_HAND,
            },
        ],
    }
}

/// Why the 23-DoF G1 runs no under-arm hold (see [`body_limits`]).
const UNDER_ARM_23DOF: &str = "the under-arm hold is built and tested for the 29-DoF G1 only (its \
                               insertion poses are planned for an arm with wrist pitch and yaw)";

/// `[sim]`
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimOptions {
    /// Physics timestep, seconds, in (0, 0.01].
    pub timestep: f64,
    pub seed: u64,
    /// Logging rate, Hz, in (0, 1000].
    pub log_rate_hz: f64,
}

impl SimOptions {
    pub const DEFAULT_TIMESTEP: f64 = 0.001;
    /// 10 kHz: a finer step makes a run of seconds take hours.
    pub const MIN_TIMESTEP: f64 = 0.0001;
    pub const MAX_TIMESTEP: f64 = 0.01;
    pub const DEFAULT_LOG_RATE_HZ: f64 = 100.0;
    pub const MAX_LOG_RATE_HZ: f64 = 1000.0;
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            timestep: Self::DEFAULT_TIMESTEP,
            seed: 0,
            log_rate_hz: Self::DEFAULT_LOG_RATE_HZ,
        }
    }
}

/// `[[steps]]`: what the controller does, in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Step {
    /// Stand and hold the current grasp for `duration` seconds.
    Hold {
        duration: f64,
        /// Base-height command of the walking policy while holding still (m; squat below 0.74
        /// for HOMIE). Given, the walking policy (HOMIE unless one walks already) takes the legs.
        height: Option<f64>,
    },
    /// Stand still under the standing controller (no policy) for `duration` seconds.
    Stand { duration: f64 },
    /// Walk with a velocity command (heading frame) for a time or a distance.
    Walk(Walk),
    /// Grasp an object with a gripper (pre-grasp, grasp pose, close, lift).
    GripperGrasp(GripperGrasp),
    /// Grasp (unless already held), move to a placement, release, retract.
    GripperPlace(GripperPlace),
    /// Press an object against the torso with the wrist (admittance or position control).
    WristTorsoHold(BodyHold),
    /// Hold a long object under an arm: the other arm's gripper puts it between the upper arm
    /// and the torso's side, the arm presses it there (admittance or position control).
    UnderArmHold(UnderArmHold),
    /// Take an object out of an under-arm hold with the other arm's gripper (it ends in that
    /// gripper).
    UnderArmRetrieve {
        object: String,
        /// The gripper that takes it (the holding arm is the other one).
        arm: Side,
        /// Grip force per pad (N); default [`UnderArmHold::DEFAULT_GRIP_FORCE`].
        grip_force: Option<f64>,
    },
    /// Move the waist to (yaw, roll, pitch) rad over `duration` s (minimum jerk), then hold it.
    Torso {
        yaw: f64,
        roll: f64,
        pitch: f64,
        duration: f64,
    },
    /// Move one arm's joints (the model's angles, rad; `None` keeps the joint where it is)
    /// over `duration` s (minimum jerk), then hold them: poses an arm in free space, e.g. out of
    /// the way before a body hold.
    Arm {
        arm: Side,
        /// Shoulder pitch, roll, yaw, elbow, wrist roll, pitch, yaw (`ARM_JOINT_KEYS`).
        joints: [Option<f64>; 7],
        duration: f64,
    },
    /// Turn in place by `angle_deg` (counter-clockwise positive) at `yaw_rate`.
    Turn {
        angle_deg: f64,
        yaw_rate: f64,
        policy: PolicyName,
        /// Give up after this many seconds; default: twice the expected time + 5 s.
        timeout: Option<f64>,
    },
    /// Let go of a held object: open the gripper, or end the body hold's press (the arm goes
    /// home); the object is no longer watched.
    Release { object: String },
    /// A helper hands an object over (the paper's tasks start with the objects held): the
    /// object is held still where it is put, as a person would hold it, until the robot holds
    /// it. With `arm`, it goes into that arm's open gripper — its centre at the pinch point
    /// plus `pos` (pinch frame: x along the jaws' approach, z across the jaws' closing
    /// direction), its z axis along the pinch frame's z, turned `yaw_deg` about it — and the
    /// gripper closes on it (the step ends with a gripper hold). Without `arm`, it is held at
    /// `pos` in the pelvis's heading frame (x, y; z the world height), turned `yaw_deg` from
    /// the heading, until a later body hold (`wrist_torso_hold`) on it succeeds.
    Handover {
        object: String,
        arm: Option<Side>,
        pos: [f64; 3],
        yaw_deg: f64,
    },
    /// Keep everything as it is for `duration` s, or until a condition (then `duration` is the
    /// timeout and not meeting it fails the step).
    Wait {
        duration: f64,
        until: Option<WaitUntil>,
    },
}

/// What a `wait` step waits for.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "until", rename_all = "snake_case")]
pub enum WaitUntil {
    /// The object moves slower than 2 cm/s for 0.3 s.
    Settled { object: String },
    /// The object touches `with` (a prop or another object; `None`: anything but itself).
    Contact {
        object: String,
        with: Option<String>,
    },
}

/// The keys of an `arm` step's joints, in the arm chain's order (joint `left_<key>_joint` or
/// `right_<key>_joint` of the model).
pub const ARM_JOINT_KEYS: [&str; 7] = [
    "shoulder_pitch",
    "shoulder_roll",
    "shoulder_yaw",
    "elbow",
    "wrist_roll",
    "wrist_pitch",
    "wrist_yaw",
];

/// A body-hold step (`wrist_torso_hold`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyHold {
    pub object: String,
    pub arm: Side,
    pub strategy: Strategy,
    /// Commanded contact force (N).
    pub force: f64,
    /// Admittance virtual mass (kg), damping (N·s/m), stiffness (N/m): paper Eq. 2.
    pub admittance: [f64; 3],
    /// Forward incline of the upper body before pressing (rad).
    pub incline: f64,
    /// Press this fraction of the object's half height above its centre.
    pub press_above: f64,
    /// Which face of the torso the object is held against.
    pub at: HoldAt,
    /// Least outward shoulder roll (rad) while the arm approaches the object; `None`: the
    /// default of `at` (0 in front, 0.5 at the side).
    pub elbow_out: Option<f64>,
    /// How the wrist comes to the object.
    pub approach: Approach,
}

/// How a wrist–torso hold's wrist comes to its object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Approach {
    /// Over the object and down beside it (the arm may start anywhere, e.g. hanging between
    /// the object and the torso).
    #[default]
    Over,
    /// Straight to the pre-hold pose beside the object: the arm is already posed outside it
    /// (an `arm` step), e.g. before a `handover` puts the object against the torso.
    Direct,
}

/// Where a wrist–torso hold holds its object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldAt {
    /// Against the front of the torso's half on the holding side, the forearm across the body
    /// (the gripper points inward).
    #[default]
    Front,
    /// Against the torso's side, the forearm along it (the gripper points forward and stays
    /// free for a grasp).
    Side,
}

impl HoldAt {
    pub fn as_str(self) -> &'static str {
        match self {
            HoldAt::Front => "front",
            HoldAt::Side => "side",
        }
    }
}

/// An `under_arm_hold` step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnderArmHold {
    pub object: String,
    /// The holding arm (the other arm's gripper inserts the object).
    pub arm: Side,
    pub strategy: Strategy,
    /// Commanded contact force of the upper arm (N).
    pub force: f64,
    /// Admittance virtual mass (kg), damping (N·s/m), stiffness (N/m).
    pub admittance: [f64; 3],
    /// Position strategy: how far past first contact the upper arm is driven (m).
    pub squeeze: f64,
    /// How far the object travels back under the arm from the pre-insert pose (m).
    pub insert: f64,
    /// Grip force per pad of the inserting gripper (N).
    pub grip_force: f64,
}

impl UnderArmHold {
    pub const DEFAULT_FORCE: f64 = 40.0;
    pub const DEFAULT_ADMITTANCE: [f64; 3] = [2.0, 250.0, 20.0];
    pub const DEFAULT_SQUEEZE: f64 = 0.03;
    pub const DEFAULT_INSERT: f64 = 0.15;
    pub const DEFAULT_GRIP_FORCE: f64 = 40.0;
    /// The least half length (x) of an under-arm object (m): from under the arm it must reach
    /// ahead of the chest, where the other gripper holds it.
    pub const MIN_HALF_LENGTH: f64 = 0.12;
    /// The largest half length (m): longer, the gripper cannot carry it by one end.
    pub const MAX_HALF_LENGTH: f64 = 0.25;
    /// The largest half width (y, m): between the torso's side and the upper arm.
    pub const MAX_HALF_WIDTH: f64 = 0.025;
    /// The largest half height (z, m): between the forearm and the shoulder, and inside the
    /// 2F-85's 85 mm opening.
    pub const MAX_HALF_HEIGHT: f64 = 0.035;

    /// Why `object` cannot be held under the arm, if it cannot: it must be a box longest
    /// along its x axis, thin enough to fit between the torso and the upper arm.
    pub fn object_fits(object: &ObjectSpec) -> Result<(), String> {
        let Shape::Box { half_size: h } = object.shape else {
            return Err(format!(
                "the under-arm hold holds a long box, and `{}` is not a box",
                object.name
            ));
        };
        let fits = (Self::MIN_HALF_LENGTH..=Self::MAX_HALF_LENGTH).contains(&h[0])
            && h[1] <= Self::MAX_HALF_WIDTH
            && h[2] <= Self::MAX_HALF_HEIGHT;
        if fits {
            Ok(())
        } else {
            Err(format!(
                "`{}` (half size {:?}) does not fit under the arm: its half size must be \
                 x in [{}, {}], y ≤ {}, z ≤ {} m (long along x)",
                object.name,
                h,
                Self::MIN_HALF_LENGTH,
                Self::MAX_HALF_LENGTH,
                Self::MAX_HALF_WIDTH,
                Self::MAX_HALF_HEIGHT
            ))
        }
    }
}

impl BodyHold {
    pub const DEFAULT_FORCE: f64 = 5.0;
    pub const DEFAULT_ADMITTANCE: [f64; 3] = [1.0, 120.0, 20.0];
    pub const DEFAULT_INCLINE: f64 = 0.12;
}

/// The frame a step's target is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TargetFrame {
    /// World coordinates (global keypoints).
    #[default]
    World,
    /// The pelvis frame when the step starts (local keypoints: x forward, y left, z up).
    Pelvis,
    /// x forward and y left of the pelvis in its heading frame when the step starts, z the world
    /// height: a place on a table of known height wherever the robot stopped.
    Heading,
}

/// A `gripper_grasp` step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GripperGrasp {
    pub object: String,
    pub arm: Side,
    pub strategy: Strategy,
    /// Grip force per pad in force mode (N); default: 3× what friction needs for the mass.
    pub grip_force: Option<f64>,
    /// Insert a waypoint further back and higher before the pre-grasp.
    pub pre_pre_grasp: bool,
}

/// A `gripper_place` step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GripperPlace {
    pub grasp: GripperGrasp,
    /// Where the object's centre goes (metres, in `frame`).
    pub target: [f64; 3],
    pub frame: TargetFrame,
    /// Horizontal tolerance of the placement (m).
    pub tolerance: f64,
    /// Turn the gripper first so that the object's z axis stands vertical (an object that
    /// tilted in the jaws is set down upright).
    pub level: bool,
    /// Send the arm home after the retract (default); `false` leaves it where it retracted to.
    pub home: bool,
    /// How far the pinch point backs off along the gripper's heading and rises after the
    /// release, `[back, up]` (m); `None`: the end effector's own (e.g. 4 cm back, 6 cm up for
    /// the 2F-85).
    pub retract: Option<[f64; 2]>,
}

impl GripperPlace {
    pub const DEFAULT_TOLERANCE: f64 = 0.03;
    /// Most a place may retract by, each way (m): within the arm's reach from any placement.
    pub const MAX_RETRACT: f64 = 0.2;
}

/// Control strategy of a grasp, place or hold (the paper's comparison, Tables III–IV).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Grip-force regulation, contact-aware placing, admittance-controlled holds.
    #[default]
    Force,
    /// Fixed closures and poses.
    Position,
}

impl Strategy {
    pub fn as_str(self) -> &'static str {
        match self {
            Strategy::Force => "force",
            Strategy::Position => "position",
        }
    }
}

/// Which locomotion policy walks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PolicyName {
    #[default]
    Homie,
    Amo,
}

impl PolicyName {
    pub fn as_str(self) -> &'static str {
        match self {
            PolicyName::Homie => "homie",
            PolicyName::Amo => "amo",
        }
    }
}

/// How long a `release` step takes (s): open (or lift off) and move the arm home.
pub const RELEASE_S: f64 = 2.0;
/// Typical time of a `handover` into a gripper (the gripper closes and settles), s.
pub const HANDOVER_GRIP_S: f64 = 2.0;
/// Time a `handover` beside the robot takes: the object is put there and let settle, s.
pub const HANDOVER_S: f64 = 0.3;

/// How long a walk lasts.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WalkUntil {
    /// Seconds.
    Duration(f64),
    /// Metres travelled by the pelvis in the horizontal plane.
    Distance(f64),
    /// Until an object is at a place relative to the robot.
    Reach(WalkTarget),
}

/// Where a walk brings the robot: until the goal is at `at` in the pelvis's heading frame
/// (x forward, y left; m): its mean error over [`REACH_SETTLE_S`], standing, within `tolerance` (m).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WalkTarget {
    pub goal: ReachGoal,
    pub at: [f64; 2],
    pub tolerance: f64,
}

/// What a walk to a place steers on.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReachGoal {
    /// A task object (where it is now, every tick).
    Object(String),
    /// A fixed world point (x, y; m): with `at` = [0, 0] the pelvis walks onto it.
    Point([f64; 2]),
}

impl WalkTarget {
    /// The object steered on, if the goal is one.
    pub fn object(&self) -> Option<&str> {
        match &self.goal {
            ReachGoal::Object(o) => Some(o),
            ReachGoal::Point(_) => None,
        }
    }
}

/// A walk to an object ends once the robot has stood this long (s) with the goal within
/// tolerance on average: the pelvis sways within every step and at a stand.
pub const REACH_SETTLE_S: f64 = 0.6;
/// Top speed of a walk to an object when the step gives no `vx` (m/s).
pub const REACH_SPEED: f64 = 0.3;
/// Default tolerance of a walk to an object (m).
pub const REACH_TOLERANCE: f64 = 0.02;

/// A `walk` step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Walk {
    /// Forward velocity command (m/s).
    pub vx: f64,
    /// Lateral velocity command (m/s, left positive).
    pub vy: f64,
    /// Yaw-rate command (rad/s, counter-clockwise positive).
    pub yaw_rate: f64,
    pub until: WalkUntil,
    pub policy: PolicyName,
    /// Give up (step fails) after this many seconds; default: twice the expected time + 5 s.
    pub timeout: Option<f64>,
    /// Closed-loop velocity tracking: an outer loop on the measured base velocity trims the
    /// policy's command so the mean velocity is `vx`, `vy` (straight walks; default off).
    pub track_velocity: bool,
}

impl Step {
    /// The TOML `kind` string.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Step::Hold { .. } => "hold",
            Step::Stand { .. } => "stand",
            Step::Walk(_) => "walk",
            Step::GripperGrasp(_) => "gripper_grasp",
            Step::GripperPlace(_) => "gripper_place",
            Step::WristTorsoHold(_) => "wrist_torso_hold",
            Step::UnderArmHold(_) => "under_arm_hold",
            Step::UnderArmRetrieve { .. } => "under_arm_retrieve",
            Step::Torso { .. } => "torso",
            Step::Arm { .. } => "arm",
            Step::Turn { .. } => "turn",
            Step::Release { .. } => "release",
            Step::Handover { .. } => "handover",
            Step::Wait { .. } => "wait",
        }
    }

    /// The object the step works on, if any.
    pub fn object(&self) -> Option<&str> {
        match self {
            Step::GripperGrasp(g) => Some(&g.object),
            Step::GripperPlace(p) => Some(&p.grasp.object),
            Step::WristTorsoHold(h) => Some(&h.object),
            Step::UnderArmHold(h) => Some(&h.object),
            Step::UnderArmRetrieve { object, .. } => Some(object),
            Step::Release { object } | Step::Handover { object, .. } => Some(object),
            Step::Wait {
                until: Some(WaitUntil::Settled { object } | WaitUntil::Contact { object, .. }),
                ..
            } => Some(object),
            Step::Walk(Walk {
                until: WalkUntil::Reach(r),
                ..
            }) => r.object(),
            Step::Hold { .. }
            | Step::Stand { .. }
            | Step::Walk(_)
            | Step::Torso { .. }
            | Step::Arm { .. }
            | Step::Turn { .. }
            | Step::Wait { .. } => None,
        }
    }

    /// Expected duration (s): the fixed duration, or distance over commanded speed.
    pub fn expected_duration(&self) -> f64 {
        match self {
            Step::Walk(w) => match w.until {
                WalkUntil::Duration(d) => d,
                WalkUntil::Distance(d) => d / w.vx.hypot(w.vy).max(1e-6),
                // A short approach, typically.
                WalkUntil::Reach(_) => 8.0,
            },
            // Typical times of the keypoint sequences (the run decides).
            Step::GripperGrasp(_) => 6.0,
            Step::GripperPlace(_) => 14.0,
            Step::WristTorsoHold(_) => 7.0,
            Step::UnderArmHold(_) => 16.0,
            Step::UnderArmRetrieve { .. } => 9.0,
            Step::Turn {
                angle_deg,
                yaw_rate,
                ..
            } => angle_deg.to_radians().abs() / yaw_rate.abs().max(1e-6),
            Step::Release { .. } => RELEASE_S,
            Step::Handover { arm: Some(_), .. } => HANDOVER_GRIP_S,
            Step::Handover { arm: None, .. } => HANDOVER_S,
            // At most the timeout.
            Step::Wait { duration, .. } => *duration,
            other => other.duration().unwrap_or(0.0),
        }
    }

    /// Fixed duration in seconds, if the step has one.
    pub fn duration(&self) -> Option<f64> {
        match self {
            Step::Hold { duration, .. }
            | Step::Stand { duration }
            | Step::Torso { duration, .. }
            | Step::Arm { duration, .. }
            | Step::Wait {
                duration,
                until: None,
            } => Some(*duration),
            Step::Walk(w) => match w.until {
                WalkUntil::Duration(d) => Some(d),
                WalkUntil::Distance(_) | WalkUntil::Reach(_) => None,
            },
            Step::GripperGrasp(_)
            | Step::GripperPlace(_)
            | Step::WristTorsoHold(_)
            | Step::UnderArmHold(_)
            | Step::UnderArmRetrieve { .. }
            | Step::Turn { .. }
            | Step::Release { .. }
            | Step::Handover { .. }
            | Step::Wait { until: Some(_), .. } => None,
        }
    }
}
