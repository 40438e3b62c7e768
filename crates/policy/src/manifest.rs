//! Policy manifests (`policies/<name>.toml`): weights, the policy's joints by name, the
//! observation as an ordered list of terms, the history, the action → joint target mapping, PD
//! gains, torque limits, rate and commands. See `crates/policy/README.md` for the format.
//!
//! Parsing rejects unknown keys and wrong types (with line and column); [`Manifest::validate`]
//! then checks every cross-reference (joint names, groups, commands, terms that need a
//! `[gait]` or `[adapter]` section) and reports the file and the field.
use crate::error::ManifestError;
use serde::Deserialize;
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// The manifest format version this crate reads.
pub const FORMAT: u32 = 1;

/// HOMIE's manifest, as shipped in `policies/homie.toml`.
pub const HOMIE_TOML: &str = include_str!("../../../policies/homie.toml");
/// AMO's manifest, as shipped in `policies/amo.toml`.
pub const AMO_TOML: &str = include_str!("../../../policies/amo.toml");

/// A parsed policy manifest. Fields are public so that experiments can override them (e.g. an
/// explicit weights path); [`Manifest::validate`] checks them again.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Must be [`FORMAT`].
    pub format: u32,
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub license: String,
    pub timing: Timing,
    pub base: Base,
    /// The policy's joints, in its own order (the order of its observation vectors).
    pub joints: Vec<JointSpec>,
    /// Named joint lists, usable wherever a term takes `joints`.
    #[serde(default)]
    pub joint_groups: BTreeMap<String, Vec<String>>,
    pub action: ActionSpec,
    /// The commands the policy takes, with defaults and trained ranges.
    pub commands: BTreeMap<CommandName, CommandSpec>,
    pub observation: ObservationSpec,
    pub network: NetworkSpec,
    #[serde(default)]
    pub adapter: Option<AdapterSpec>,
    #[serde(default)]
    pub gait: Option<GaitSpec>,
    /// The file this manifest was read from (for error messages); not part of the TOML.
    #[serde(skip)]
    pub source: PathBuf,
}

/// `[timing]`
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Policy rate (Hz). The PD loop runs at the simulation rate; the policy every
    /// `1 / (policy_hz · timestep)` ticks, which must be an integer.
    pub policy_hz: f64,
}

/// `[base]`: where the policy's IMU readings come from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Base {
    /// The free joint of the floating base.
    pub free_joint: String,
    /// The body that free joint moves (its angular velocity is expressed in this body's frame).
    pub body: String,
    /// The IMU site, rigidly attached to `body`: orientation and angular velocity are given in
    /// its frame.
    pub imu_site: String,
}

/// One entry of `joints`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Joint name in the simulated model.
    pub name: String,
    /// Default position (rad): observation offset and action origin.
    pub default: f64,
    /// PD gains and torque limit; required for the action joints.
    #[serde(default)]
    pub kp: Option<f64>,
    #[serde(default)]
    pub kd: Option<f64>,
    /// N·m; the torque is clipped to min(this, the model's actuator limit).
    #[serde(default)]
    pub torque_limit: Option<f64>,
}

/// `[action]`: `q_target = default + scale · clamp(raw, −clip, clip)` for each action joint.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionSpec {
    /// Action joints, in the order of the network output.
    pub joints: Vec<String>,
    pub scale: f64,
    pub clip: f64,
}

/// Command names the observation terms can refer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandName {
    /// Forward velocity (m/s), heading frame.
    Vx,
    /// Lateral velocity (m/s), heading frame.
    Vy,
    /// Yaw rate (rad/s).
    YawRate,
    /// Absolute heading target (rad, world yaw).
    Heading,
    /// Absolute base (torso) height (m).
    Height,
    /// Torso orientation commands (rad).
    TorsoYaw,
    TorsoPitch,
    TorsoRoll,
}

impl CommandName {
    pub const ALL: [CommandName; 8] = [
        CommandName::Vx,
        CommandName::Vy,
        CommandName::YawRate,
        CommandName::Heading,
        CommandName::Height,
        CommandName::TorsoYaw,
        CommandName::TorsoPitch,
        CommandName::TorsoRoll,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            CommandName::Vx => "vx",
            CommandName::Vy => "vy",
            CommandName::YawRate => "yaw_rate",
            CommandName::Heading => "heading",
            CommandName::Height => "height",
            CommandName::TorsoYaw => "torso_yaw",
            CommandName::TorsoPitch => "torso_pitch",
            CommandName::TorsoRoll => "torso_roll",
        }
    }
}

/// One entry of `[commands]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandSpec {
    pub default: f64,
    /// The range the policy was trained on (informational: values outside are passed through,
    /// see [`Manifest::out_of_range`]).
    pub range: [f64; 2],
    #[serde(default)]
    pub unit: String,
    #[serde(default)]
    pub note: String,
}

/// `[observation]`
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationSpec {
    /// One frame: the terms in order. Frames go into the history.
    pub frame: Vec<Term>,
}

/// A joint selection: `"all"` (the policy's joints), `"action"` (the action joints), a
/// `joint_groups` name, or an explicit list of names (each one of the policy's joints).
#[derive(Debug, Clone, PartialEq)]
pub enum JointSel {
    Named(String),
    List(Vec<String>),
}

impl<'de> Deserialize<'de> for JointSel {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<JointSel, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = JointSel;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a joint selection: \"all\", \"action\", a [joint_groups] name, or a list of \
                     joint names",
                )
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<JointSel, E> {
                Ok(JointSel::Named(v.to_string()))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<JointSel, A::Error> {
                let mut names = Vec::new();
                while let Some(n) = a.next_element::<String>()? {
                    names.push(n);
                }
                Ok(JointSel::List(names))
            }
        }
        d.deserialize_any(V)
    }
}

fn one() -> f64 {
    1.0
}
fn one_usize() -> usize {
    1
}
fn yes() -> bool {
    true
}

/// One observation term; `scale` multiplies every value it writes.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "term", rename_all = "snake_case", deny_unknown_fields)]
pub enum Term {
    /// One command value.
    Command {
        command: CommandName,
        #[serde(default = "one")]
        scale: f64,
    },
    /// `count` copies of `value`.
    Constant {
        #[serde(default)]
        value: f64,
        #[serde(default = "one_usize")]
        count: usize,
    },
    /// Angular velocity of the IMU frame, in the IMU frame (3).
    BaseAngVel {
        #[serde(default = "one")]
        scale: f64,
    },
    /// `R_world←imu^T · (0, 0, −1)` (3).
    ProjectedGravity {
        #[serde(default = "one")]
        scale: f64,
    },
    /// Roll and pitch of the IMU frame, ZYX Euler angles (2).
    BaseRollPitch {
        #[serde(default = "one")]
        scale: f64,
    },
    /// `sin(Δ), cos(Δ)` with `Δ = wrap(yaw − heading)`, Δ = 0 while the gait's standing flag
    /// (of the previous step) is set (2). Needs `[gait]` and the `heading` command.
    HeadingError,
    /// Joint positions, minus the defaults if `relative` (default true).
    JointPos {
        joints: JointSel,
        #[serde(default = "yes")]
        relative: bool,
        #[serde(default = "one")]
        scale: f64,
    },
    /// Joint velocities.
    JointVel {
        joints: JointSel,
        #[serde(default = "one")]
        scale: f64,
    },
    /// The previous step's action: for an action joint the clipped raw output, for any other
    /// joint `(q − default) / action.scale` measured at the previous step. Zeros at start.
    PrevAction {
        joints: JointSel,
        #[serde(default = "one")]
        scale: f64,
    },
    /// `sin(2π·φ_left), sin(2π·φ_right)` of the gait clock (2). Needs `[gait]`.
    GaitClock,
    /// The adapter network's output at this step (`adapter.size`). Needs `[adapter]`.
    Adapter,
}

/// `[network]`: the main policy network.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// ONNX file, relative to the policy folder (or absolute).
    pub file: PathBuf,
    /// Lowercase hex sha256 of the file. May be left out only for a file each user converts
    /// (its bytes depend on the exporter version); it is then not checked.
    #[serde(default)]
    pub sha256: Option<String>,
    /// Where the file comes from upstream (printed when it is missing or wrong).
    #[serde(default)]
    pub upstream: String,
    /// Other copies of the same network that are accepted, in order, when `file` is absent
    /// (e.g. an earlier converted copy with renamed inputs). Each is checked against its own
    /// sha256.
    #[serde(default)]
    pub alternatives: Vec<AlternativeFile>,
    /// The network inputs, each a concatenation of blocks. When the file and the manifest both
    /// have a single input, the names need not agree (the file's is read at load time).
    pub inputs: Vec<InputSpec>,
    /// Name of the output (`[1, action.joints.len()]`); like a single input, a single output is
    /// taken whatever the file calls it.
    pub output: String,
}

/// `[[network.alternatives]]`: another accepted copy of the network.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlternativeFile {
    pub file: PathBuf,
    pub sha256: String,
}

/// One network input (shape `[1, n]`, f32).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    pub name: String,
    pub blocks: Vec<Block>,
}

/// A piece of a network input.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "block", rename_all = "snake_case", deny_unknown_fields)]
pub enum Block {
    /// The current frame.
    Frame,
    /// Extra terms, evaluated at this step, not stored in the history.
    Terms { terms: Vec<Term> },
    /// `frames` frames, oldest first: up to and including the current one if `current`, else
    /// the `frames` before it. Zeros before the first step.
    History { frames: usize, current: bool },
}

/// `[adapter]`: a second network whose output is the `adapter` term.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdapterSpec {
    pub file: PathBuf,
    #[serde(default)]
    pub sha256: Option<String>,
    #[serde(default)]
    pub upstream: String,
    pub input: String,
    pub output: String,
    /// Output size.
    pub size: usize,
    /// The adapter's input, in order.
    pub terms: Vec<Term>,
}

/// `[gait]`: a two-leg phase clock with a standing flag (AMO).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitSpec {
    /// Phase advance per second: φ ← (φ + frequency_hz / policy_hz) mod 1 after each step.
    pub frequency_hz: f64,
    /// Phase at start, and where a standing robot's clock is snapped to.
    pub initial_phase: [f64; 2],
    /// Phase a walking robot's clock is snapped to when both legs are near `initial_phase[0]`.
    pub walking_phase: [f64; 2],
    /// The standing flag is `|vx| < standing_below_vx`.
    pub standing_below_vx: f64,
    /// Snap window around `initial_phase[0]`.
    pub snap_window: f64,
}

/// What a joint selection resolves to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Selector<'a> {
    All,
    Action,
    List(&'a [String]),
}

impl Manifest {
    /// Parses and validates manifest text; `path` is used in error messages.
    pub fn parse(src: &str, path: &Path) -> Result<Manifest, ManifestError> {
        let mut m: Manifest = toml::from_str(src).map_err(|e| ManifestError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().replace('\n', "\n  "),
        })?;
        m.source = path.to_path_buf();
        m.validate()?;
        Ok(m)
    }

    /// Reads, parses and validates a manifest file.
    pub fn load(path: &Path) -> Result<Manifest, ManifestError> {
        let src = std::fs::read_to_string(path).map_err(|source| ManifestError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Manifest::parse(&src, path)
    }

    /// The shipped `policies/homie.toml`.
    pub fn homie() -> Result<Manifest, ManifestError> {
        Manifest::parse(HOMIE_TOML, Path::new("policies/homie.toml"))
    }

    /// The shipped `policies/amo.toml`.
    pub fn amo() -> Result<Manifest, ManifestError> {
        Manifest::parse(AMO_TOML, Path::new("policies/amo.toml"))
    }

    fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> ManifestError {
        ManifestError::Invalid {
            path: self.source.clone(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// Index of a joint in `joints`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Indices (into `joints`) of the action joints, in action order.
    pub fn action_indices(&self) -> Vec<usize> {
        self.action
            .joints
            .iter()
            .filter_map(|n| self.joint_index(n))
            .collect()
    }

    /// Default value of every command (0 for those the policy does not take).
    pub fn default_command(&self) -> crate::Command {
        let mut c = crate::Command::ZERO;
        for (name, spec) in &self.commands {
            c.set(*name, spec.default);
        }
        c
    }

    /// The commands outside their trained range: `(name, value, range)`.
    pub fn out_of_range(&self, cmd: &crate::Command) -> Vec<(CommandName, f64, [f64; 2])> {
        self.commands
            .iter()
            .filter(|(n, s)| {
                let v = cmd.get(**n);
                v < s.range[0] || v > s.range[1]
            })
            .map(|(n, s)| (*n, cmd.get(*n), s.range))
            .collect()
    }

    pub(crate) fn selector<'a>(&'a self, sel: &'a JointSel) -> Option<Selector<'a>> {
        match sel {
            JointSel::Named(n) if n == "all" => Some(Selector::All),
            JointSel::Named(n) if n == "action" => Some(Selector::Action),
            JointSel::Named(n) => self.joint_groups.get(n).map(|g| Selector::List(g)),
            JointSel::List(l) => Some(Selector::List(l)),
        }
    }

    /// Indices into `joints` of a selection (after validation every name resolves).
    pub(crate) fn select(&self, sel: &JointSel) -> Vec<usize> {
        match self.selector(sel) {
            Some(Selector::All) => (0..self.joints.len()).collect(),
            Some(Selector::Action) => self.action_indices(),
            Some(Selector::List(l)) => l.iter().filter_map(|n| self.joint_index(n)).collect(),
            None => Vec::new(),
        }
    }

    /// Number of values a term writes.
    pub fn term_len(&self, term: &Term) -> usize {
        match term {
            Term::Command { .. } => 1,
            Term::Constant { count, .. } => *count,
            Term::BaseAngVel { .. } | Term::ProjectedGravity { .. } => 3,
            Term::BaseRollPitch { .. } | Term::HeadingError | Term::GaitClock => 2,
            Term::JointPos { joints, .. }
            | Term::JointVel { joints, .. }
            | Term::PrevAction { joints, .. } => self.select(joints).len(),
            Term::Adapter => self.adapter.as_ref().map_or(0, |a| a.size),
        }
    }

    /// Length of one observation frame.
    pub fn frame_len(&self) -> usize {
        self.observation
            .frame
            .iter()
            .map(|t| self.term_len(t))
            .sum()
    }

    /// Length of a network input.
    pub fn input_len(&self, input: &InputSpec) -> usize {
        input
            .blocks
            .iter()
            .map(|b| match b {
                Block::Frame => self.frame_len(),
                Block::Terms { terms } => terms.iter().map(|t| self.term_len(t)).sum(),
                Block::History { frames, .. } => frames * self.frame_len(),
            })
            .sum()
    }

    /// Number of frames the history must keep.
    pub fn history_capacity(&self) -> usize {
        self.network
            .inputs
            .iter()
            .flat_map(|i| &i.blocks)
            .map(|b| match b {
                Block::History { frames, current } => frames + usize::from(!current),
                _ => 0,
            })
            .max()
            .unwrap_or(0)
    }

    /// Checks every field and cross-reference.
    pub fn validate(&self) -> Result<(), ManifestError> {
        if self.format != FORMAT {
            return Err(self.invalid(
                "format",
                format!(
                    "unsupported format {}; this build reads {FORMAT}",
                    self.format
                ),
            ));
        }
        if self.name.trim().is_empty() {
            return Err(self.invalid("name", "must not be empty"));
        }
        let hz = self.timing.policy_hz;
        if !(hz.is_finite() && hz > 0.0) {
            return Err(self.invalid("timing.policy_hz", format!("{hz} is not a rate > 0 Hz")));
        }
        for (field, v) in [
            ("base.free_joint", &self.base.free_joint),
            ("base.body", &self.base.body),
            ("base.imu_site", &self.base.imu_site),
        ] {
            if v.trim().is_empty() {
                return Err(self.invalid(field, "must not be empty"));
            }
        }
        self.validate_joints()?;
        self.validate_action()?;
        for (name, c) in &self.commands {
            let f = format!("commands.{}", name.as_str());
            if ![c.default, c.range[0], c.range[1]]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(self.invalid(f, "default and range must be finite"));
            }
            if c.range[0] > c.range[1] {
                return Err(self.invalid(f + ".range", "range must be [min, max] with min ≤ max"));
            }
            if c.default < c.range[0] || c.default > c.range[1] {
                return Err(self.invalid(f + ".default", "the default lies outside the range"));
            }
        }
        if self.observation.frame.is_empty() {
            return Err(self.invalid("observation.frame", "must list at least one term"));
        }
        for (i, t) in self.observation.frame.iter().enumerate() {
            self.validate_term(&format!("observation.frame[{i}]"), t, false)?;
        }
        self.validate_network()?;
        if let Some(a) = &self.adapter {
            validate_file(self, "adapter", &a.file, a.sha256.as_deref())?;
            if a.size == 0 {
                return Err(self.invalid("adapter.size", "must be > 0"));
            }
            if a.terms.is_empty() {
                return Err(self.invalid("adapter.terms", "must list at least one term"));
            }
            for (i, t) in a.terms.iter().enumerate() {
                self.validate_term(&format!("adapter.terms[{i}]"), t, true)?;
            }
        }
        if let Some(g) = &self.gait {
            let ok = [g.frequency_hz, g.standing_below_vx, g.snap_window]
                .iter()
                .chain(&g.initial_phase)
                .chain(&g.walking_phase)
                .all(|v| v.is_finite());
            if !ok || g.frequency_hz < 0.0 || g.snap_window < 0.0 {
                return Err(self.invalid(
                    "gait",
                    "all values must be finite; frequency_hz and snap_window ≥ 0",
                ));
            }
        }
        Ok(())
    }

    fn validate_joints(&self) -> Result<(), ManifestError> {
        if self.joints.is_empty() {
            return Err(self.invalid("joints", "must list at least one joint"));
        }
        let mut seen = HashSet::new();
        for (i, j) in self.joints.iter().enumerate() {
            if j.name.trim().is_empty() {
                return Err(self.invalid(format!("joints[{i}].name"), "must not be empty"));
            }
            if !seen.insert(j.name.as_str()) {
                return Err(self.invalid(
                    format!("joints[{i}].name"),
                    format!("joint `{}` is listed twice", j.name),
                ));
            }
            if !j.default.is_finite() {
                return Err(self.invalid(format!("joints[{i}].default"), "must be finite"));
            }
            for (k, v) in [("kp", j.kp), ("kd", j.kd)] {
                if let Some(v) = v
                    && !(v.is_finite() && v >= 0.0)
                {
                    return Err(self.invalid(format!("joints[{i}].{k}"), "must be finite and ≥ 0"));
                }
            }
            if let Some(t) = j.torque_limit
                && !(t.is_finite() && t > 0.0)
            {
                return Err(self.invalid(
                    format!("joints[{i}].torque_limit"),
                    "must be finite and > 0 (N·m)",
                ));
            }
        }
        for (g, names) in &self.joint_groups {
            if g == "all" || g == "action" {
                return Err(self.invalid(
                    format!("joint_groups.{g}"),
                    "`all` and `action` are reserved selections",
                ));
            }
            for (k, n) in names.iter().enumerate() {
                if self.joint_index(n).is_none() {
                    return Err(self.invalid(
                        format!("joint_groups.{g}[{k}]"),
                        format!("`{n}` is not one of the policy's joints (`joints`)"),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_action(&self) -> Result<(), ManifestError> {
        let a = &self.action;
        if a.joints.is_empty() {
            return Err(self.invalid("action.joints", "must list at least one joint"));
        }
        if !(a.scale.is_finite() && a.scale > 0.0) {
            return Err(self.invalid("action.scale", "must be finite and > 0"));
        }
        if !(a.clip.is_finite() && a.clip > 0.0) {
            return Err(self.invalid("action.clip", "must be finite and > 0"));
        }
        let mut seen = HashSet::new();
        for (k, n) in a.joints.iter().enumerate() {
            let f = format!("action.joints[{k}]");
            let Some(i) = self.joint_index(n) else {
                return Err(self.invalid(
                    f,
                    format!("`{n}` is not one of the policy's joints (`joints`)"),
                ));
            };
            if !seen.insert(n.as_str()) {
                return Err(self.invalid(f, format!("`{n}` is listed twice")));
            }
            let j = &self.joints[i];
            if j.kp.is_none() || j.kd.is_none() || j.torque_limit.is_none() {
                return Err(self.invalid(
                    format!("joints[{i}]"),
                    format!("action joint `{n}` needs kp, kd and torque_limit"),
                ));
            }
        }
        Ok(())
    }

    fn validate_term(&self, field: &str, t: &Term, in_adapter: bool) -> Result<(), ManifestError> {
        let scale_ok = |s: f64| s.is_finite();
        match t {
            Term::Command { command, scale } => {
                if !self.commands.contains_key(command) {
                    return Err(self.invalid(
                        format!("{field}.command"),
                        format!(
                            "command `{}` is not declared in [commands]",
                            command.as_str()
                        ),
                    ));
                }
                if !scale_ok(*scale) {
                    return Err(self.invalid(format!("{field}.scale"), "must be finite"));
                }
            }
            Term::Constant { value, count } => {
                if !value.is_finite() || *count == 0 {
                    return Err(self.invalid(field, "value must be finite and count ≥ 1"));
                }
            }
            Term::BaseAngVel { scale }
            | Term::ProjectedGravity { scale }
            | Term::BaseRollPitch { scale } => {
                if !scale_ok(*scale) {
                    return Err(self.invalid(format!("{field}.scale"), "must be finite"));
                }
            }
            Term::HeadingError => {
                if self.gait.is_none() {
                    return Err(self.invalid(
                        field,
                        "heading_error needs a [gait] section (its standing flag)",
                    ));
                }
                if !self.commands.contains_key(&CommandName::Heading) {
                    return Err(self.invalid(
                        field,
                        "heading_error needs the `heading` command in [commands]",
                    ));
                }
            }
            Term::GaitClock => {
                if self.gait.is_none() {
                    return Err(self.invalid(field, "gait_clock needs a [gait] section"));
                }
            }
            Term::Adapter => {
                if in_adapter {
                    return Err(self.invalid(field, "the adapter cannot read its own output"));
                }
                if self.adapter.is_none() {
                    return Err(self.invalid(field, "the adapter term needs an [adapter] section"));
                }
            }
            Term::JointPos { joints, scale, .. }
            | Term::JointVel { joints, scale }
            | Term::PrevAction { joints, scale } => {
                if !scale_ok(*scale) {
                    return Err(self.invalid(format!("{field}.scale"), "must be finite"));
                }
                if in_adapter && matches!(t, Term::PrevAction { .. }) {
                    return Err(self.invalid(field, "prev_action is not available to the adapter"));
                }
                match self.selector(joints) {
                    None => {
                        let n = match joints {
                            JointSel::Named(n) => n.as_str(),
                            JointSel::List(_) => "",
                        };
                        return Err(self.invalid(
                            format!("{field}.joints"),
                            format!(
                                "`{n}` is neither `all`, `action` nor a group in [joint_groups]"
                            ),
                        ));
                    }
                    Some(Selector::List(l)) => {
                        if l.is_empty() {
                            return Err(self.invalid(format!("{field}.joints"), "empty list"));
                        }
                        for (k, n) in l.iter().enumerate() {
                            if self.joint_index(n).is_none() {
                                return Err(self.invalid(
                                    format!("{field}.joints[{k}]"),
                                    format!("`{n}` is not one of the policy's joints (`joints`)"),
                                ));
                            }
                        }
                    }
                    Some(_) => {}
                }
            }
        }
        Ok(())
    }

    fn validate_network(&self) -> Result<(), ManifestError> {
        let n = &self.network;
        validate_file(self, "network", &n.file, n.sha256.as_deref())?;
        for (i, alt) in n.alternatives.iter().enumerate() {
            validate_file(
                self,
                &format!("network.alternatives[{i}]"),
                &alt.file,
                Some(&alt.sha256),
            )?;
        }
        if n.output.trim().is_empty() {
            return Err(self.invalid("network.output", "must not be empty"));
        }
        if n.inputs.is_empty() {
            return Err(self.invalid("network.inputs", "must list at least one input"));
        }
        let mut seen = HashSet::new();
        for (i, input) in n.inputs.iter().enumerate() {
            let f = format!("network.inputs[{i}]");
            if input.name.trim().is_empty() || !seen.insert(input.name.as_str()) {
                return Err(self.invalid(f + ".name", "must be non-empty and unique"));
            }
            if input.blocks.is_empty() {
                return Err(self.invalid(f + ".blocks", "must list at least one block"));
            }
            for (k, b) in input.blocks.iter().enumerate() {
                let bf = format!("{f}.blocks[{k}]");
                match b {
                    Block::Frame => {}
                    Block::History { frames, .. } => {
                        if *frames == 0 {
                            return Err(self.invalid(bf + ".frames", "must be ≥ 1"));
                        }
                    }
                    Block::Terms { terms } => {
                        if terms.is_empty() {
                            return Err(self.invalid(bf + ".terms", "must list at least one term"));
                        }
                        for (t_i, t) in terms.iter().enumerate() {
                            self.validate_term(&format!("{bf}.terms[{t_i}]"), t, false)?;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

fn validate_file(
    m: &Manifest,
    section: &str,
    file: &Path,
    sha: Option<&str>,
) -> Result<(), ManifestError> {
    if file.as_os_str().is_empty() {
        return Err(m.invalid(format!("{section}.file"), "must not be empty"));
    }
    if let Some(s) = sha
        && !(s.len() == 64
            && s.bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)))
    {
        return Err(m.invalid(
            format!("{section}.sha256"),
            format!("`{s}` is not 64 lowercase hex digits"),
        ));
    }
    Ok(())
}
