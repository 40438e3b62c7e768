//! The [`Policy`] trait and its manifest-driven ONNX implementation, [`OnnxPolicy`].
use crate::error::PolicyError;
use crate::manifest::{Block, CommandName, GaitSpec, Manifest, Term};
use crate::math;
use crate::net::{OnnxNet, PolicyDir, read_weights};
use std::path::Path;

/// Locomotion commands. Each policy reads the ones its manifest declares in `[commands]` and
/// ignores the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Forward velocity (m/s), heading frame.
    pub vx: f64,
    /// Lateral velocity (m/s), heading frame.
    pub vy: f64,
    /// Yaw rate (rad/s) — HOMIE.
    pub yaw_rate: f64,
    /// Absolute heading target (rad, world yaw) — AMO.
    pub heading: f64,
    /// Absolute base height (m): HOMIE's pelvis height (nominal 0.74), AMO's torso height
    /// (nominal 0.75).
    pub height: f64,
    /// Torso yaw, pitch, roll (rad) — AMO.
    pub torso_yaw: f64,
    pub torso_pitch: f64,
    pub torso_roll: f64,
}

impl Command {
    pub const ZERO: Command = Command {
        vx: 0.0,
        vy: 0.0,
        yaw_rate: 0.0,
        heading: 0.0,
        height: 0.0,
        torso_yaw: 0.0,
        torso_pitch: 0.0,
        torso_roll: 0.0,
    };

    pub fn get(&self, name: CommandName) -> f64 {
        match name {
            CommandName::Vx => self.vx,
            CommandName::Vy => self.vy,
            CommandName::YawRate => self.yaw_rate,
            CommandName::Heading => self.heading,
            CommandName::Height => self.height,
            CommandName::TorsoYaw => self.torso_yaw,
            CommandName::TorsoPitch => self.torso_pitch,
            CommandName::TorsoRoll => self.torso_roll,
        }
    }

    pub fn set(&mut self, name: CommandName, value: f64) {
        *match name {
            CommandName::Vx => &mut self.vx,
            CommandName::Vy => &mut self.vy,
            CommandName::YawRate => &mut self.yaw_rate,
            CommandName::Heading => &mut self.heading,
            CommandName::Height => &mut self.height,
            CommandName::TorsoYaw => &mut self.torso_yaw,
            CommandName::TorsoPitch => &mut self.torso_pitch,
            CommandName::TorsoRoll => &mut self.torso_roll,
        } = value;
    }

    /// Errors on the first non-finite value.
    pub fn check_finite(&self) -> Result<(), PolicyError> {
        for n in CommandName::ALL {
            let v = self.get(n);
            if !v.is_finite() {
                return Err(PolicyError::Command {
                    name: n.as_str(),
                    value: v,
                });
            }
        }
        Ok(())
    }
}

/// What a policy reads at each step: the IMU and the joints, in the policy's joint order
/// (manifest `joints`), plus the command. Independent of the simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyInput {
    /// World rotation of the IMU frame, row-major (as MuJoCo's `site_xmat`).
    pub imu_rot: [f64; 9],
    /// Angular velocity of the IMU frame, in the IMU frame (rad/s).
    pub imu_ang_vel: [f64; 3],
    /// Joint positions (rad) and velocities (rad/s), policy joint order.
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub command: Command,
}

impl PolicyInput {
    /// Upright, at rest, all joints at 0, for a policy of `n` joints.
    pub fn new(n: usize) -> PolicyInput {
        PolicyInput {
            imu_rot: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            imu_ang_vel: [0.0; 3],
            q: vec![0.0; n],
            qd: vec![0.0; n],
            command: Command::ZERO,
        }
    }
}

/// A locomotion policy: observation → action at the policy rate. The policy keeps its own
/// state (history, previous action, gait clock); the caller runs it every `1/policy_hz` s and
/// turns the action into joint targets (`default + action.scale · action`, see
/// [`crate::PolicyLegs`]).
pub trait Policy: Send {
    fn manifest(&self) -> &Manifest;
    /// Back to the start state (empty history, zero previous action, initial gait phase).
    fn reset(&mut self);
    /// One policy step: builds this step's observation from `input`, runs the network(s) and
    /// returns the action (the raw output clipped to ±`action.clip`, action-joint order).
    fn step(&mut self, input: &PolicyInput) -> Result<&[f32], PolicyError>;
    /// The action of the last step (zeros before the first).
    fn action(&self) -> &[f32];
    /// A network input of the last step, by its manifest name.
    fn network_input(&self, name: &str) -> Option<&[f32]>;
}

/// A term with its joint indices resolved.
#[derive(Debug, Clone)]
enum Eval {
    Command(CommandName, f64),
    Constant(f64, usize),
    AngVel(f64),
    Gravity(f64),
    RollPitch(f64),
    Heading,
    JointPos {
        joints: Vec<usize>,
        relative: bool,
        scale: f64,
    },
    JointVel(Vec<usize>, f64),
    PrevAction(Vec<usize>, f64),
    Gait,
    Adapter,
}

fn resolve(m: &Manifest, terms: &[Term]) -> Vec<Eval> {
    terms
        .iter()
        .map(|t| match t {
            Term::Command { command, scale } => Eval::Command(*command, *scale),
            Term::Constant { value, count } => Eval::Constant(*value, *count),
            Term::BaseAngVel { scale } => Eval::AngVel(*scale),
            Term::ProjectedGravity { scale } => Eval::Gravity(*scale),
            Term::BaseRollPitch { scale } => Eval::RollPitch(*scale),
            Term::HeadingError => Eval::Heading,
            Term::JointPos {
                joints,
                relative,
                scale,
            } => Eval::JointPos {
                joints: m.select(joints),
                relative: *relative,
                scale: *scale,
            },
            Term::JointVel { joints, scale } => Eval::JointVel(m.select(joints), *scale),
            Term::PrevAction { joints, scale } => Eval::PrevAction(m.select(joints), *scale),
            Term::GaitClock => Eval::Gait,
            Term::Adapter => Eval::Adapter,
        })
        .collect()
}

/// A block of a network input, resolved.
#[derive(Debug, Clone)]
enum BlockPlan {
    Frame,
    Terms(Vec<Eval>),
    /// Range of frames in the history buffer (frame units).
    History(usize, usize),
}

/// The state terms read besides the input.
struct Ctx<'a> {
    input: &'a PolicyInput,
    defaults: &'a [f64],
    prev: &'a [f32],
    phase: [f64; 2],
    standing: bool,
    adapter: &'a [f32],
}

/// Writes the terms into `out` (exactly filled, sizes checked at load).
fn eval_terms(terms: &[Eval], cx: &Ctx, out: &mut [f32]) {
    let mut k = 0;
    let mut put = |v: f64| {
        if let Some(o) = out.get_mut(k) {
            *o = v as f32;
        }
        k += 1;
    };
    let r = &cx.input.imu_rot;
    for t in terms {
        match t {
            Eval::Command(c, s) => put(cx.input.command.get(*c) * s),
            Eval::Constant(v, n) => (0..*n).for_each(|_| put(*v)),
            Eval::AngVel(s) => cx.input.imu_ang_vel.iter().for_each(|w| put(w * s)),
            // R^T·(0, 0, −1) is minus the third row of R.
            Eval::Gravity(s) => [-r[6], -r[7], -r[8]].iter().for_each(|g| put(g * s)),
            Eval::RollPitch(s) => {
                let (roll, pitch, _) = math::rpy_of_mat(r);
                put(roll * s);
                put(pitch * s);
            }
            Eval::Heading => {
                let d = if cx.standing {
                    0.0
                } else {
                    let (_, _, yaw) = math::rpy_of_mat(r);
                    math::wrap_pi(yaw - cx.input.command.heading)
                };
                put(d.sin());
                put(d.cos());
            }
            Eval::JointPos {
                joints,
                relative,
                scale,
            } => {
                for &j in joints {
                    let off = if *relative { cx.defaults[j] } else { 0.0 };
                    put((cx.input.q[j] - off) * scale);
                }
            }
            Eval::JointVel(joints, s) => joints.iter().for_each(|&j| put(cx.input.qd[j] * s)),
            Eval::PrevAction(joints, s) => {
                joints.iter().for_each(|&j| put(f64::from(cx.prev[j]) * s))
            }
            Eval::Gait => {
                for p in cx.phase {
                    put((std::f64::consts::TAU * p).sin());
                }
            }
            Eval::Adapter => cx.adapter.iter().for_each(|&v| put(f64::from(v))),
        }
    }
}

struct Adapter {
    net: OnnxNet,
    terms: Vec<Eval>,
    input: Vec<f32>,
    output: Vec<f32>,
}

/// A policy described by a [`Manifest`], run with tract-onnx: HOMIE, AMO, or any policy whose
/// observation the manifest's term vocabulary describes.
pub struct OnnxPolicy {
    manifest: Manifest,
    net: OnnxNet,
    adapter: Option<Adapter>,
    gait: Option<GaitSpec>,
    /// Joint defaults, policy joint order.
    defaults: Vec<f64>,
    /// Per policy joint: its index in the action, if it is an action joint.
    action_of: Vec<Option<usize>>,
    frame_terms: Vec<Eval>,
    frame: Vec<f32>,
    /// `capacity` frames, oldest first; the newest frame is the last.
    history: Vec<f32>,
    input_names: Vec<String>,
    input_plans: Vec<Vec<BlockPlan>>,
    input_bufs: Vec<Vec<f32>>,
    action: Vec<f32>,
    /// Previous action per policy joint (see [`Term::PrevAction`]).
    prev: Vec<f32>,
    phase: [f64; 2],
    standing: bool,
    steps: u64,
}

impl std::fmt::Debug for OnnxPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxPolicy")
            .field("name", &self.manifest.name)
            .field("net", &self.net)
            .field("steps", &self.steps)
            .finish()
    }
}

impl OnnxPolicy {
    /// Validates the manifest, finds its weights in `dir`, checks their sha256, and loads the
    /// networks with the input shapes the manifest's layout gives.
    pub fn load(manifest: &Manifest, dir: &PolicyDir) -> Result<OnnxPolicy, PolicyError> {
        manifest.validate()?;
        let m = manifest;
        let n = m.joints.len();
        let frame_len = m.frame_len();
        let cap = m.history_capacity();

        let (mut input_names, mut input_plans, mut input_bufs) =
            (Vec::new(), Vec::new(), Vec::new());
        for input in &m.network.inputs {
            let mut plan = Vec::new();
            for b in &input.blocks {
                plan.push(match b {
                    Block::Frame => BlockPlan::Frame,
                    Block::Terms { terms } => BlockPlan::Terms(resolve(m, terms)),
                    Block::History { frames, current } => {
                        let end = if *current { cap } else { cap - 1 };
                        BlockPlan::History(end - frames, end)
                    }
                });
            }
            input_names.push(input.name.clone());
            input_plans.push(plan);
            input_bufs.push(vec![0.0; m.input_len(input)]);
        }
        let (path, bytes) = read_weights(
            m,
            "network",
            dir,
            &m.network.file,
            m.network.sha256.as_deref(),
            &m.network.upstream,
            &m.network.alternatives,
        )?;
        let shapes: Vec<(&str, usize)> = input_names
            .iter()
            .zip(&input_bufs)
            .map(|(name, buf)| (name.as_str(), buf.len()))
            .collect();
        let net = OnnxNet::load(
            &bytes,
            &path,
            &shapes,
            (&m.network.output, m.action.joints.len()),
        )?;
        let adapter = match &m.adapter {
            None => None,
            Some(a) => {
                let (path, bytes) = read_weights(
                    m,
                    "adapter",
                    dir,
                    &a.file,
                    a.sha256.as_deref(),
                    &a.upstream,
                    &[],
                )?;
                let terms = resolve(m, &a.terms);
                let in_len: usize = a.terms.iter().map(|t| m.term_len(t)).sum();
                let net = OnnxNet::load(&bytes, &path, &[(&a.input, in_len)], (&a.output, a.size))?;
                Some(Adapter {
                    net,
                    terms,
                    input: vec![0.0; in_len],
                    output: vec![0.0; a.size],
                })
            }
        };
        let mut action_of = vec![None; n];
        for (k, i) in m.action_indices().into_iter().enumerate() {
            action_of[i] = Some(k);
        }
        let mut p = OnnxPolicy {
            manifest: m.clone(),
            net,
            adapter,
            gait: m.gait.clone(),
            defaults: m.joints.iter().map(|j| j.default).collect(),
            action_of,
            frame_terms: resolve(m, &m.observation.frame),
            frame: vec![0.0; frame_len],
            history: vec![0.0; cap * frame_len],
            input_names,
            input_plans,
            input_bufs,
            action: vec![0.0; m.action.joints.len()],
            prev: vec![0.0; n],
            phase: [0.0; 2],
            standing: true,
            steps: 0,
        };
        p.reset();
        Ok(p)
    }

    /// The main network's weights file, as found (the manifest's `file` or an alternative).
    pub fn weights_path(&self) -> &std::path::Path {
        self.net.path()
    }

    /// The current frame (the last one built).
    pub fn frame(&self) -> &[f32] {
        &self.frame
    }

    /// The history buffer: `history_capacity` frames, oldest first, newest last.
    pub fn history(&self) -> &[f32] {
        &self.history
    }

    /// The adapter's output of the last step.
    pub fn adapter_output(&self) -> Option<&[f32]> {
        self.adapter.as_ref().map(|a| a.output.as_slice())
    }

    /// The gait phase (φ_left, φ_right) the next step will observe, and the standing flag.
    pub fn gait_state(&self) -> ([f64; 2], bool) {
        (self.phase, self.standing)
    }

    /// Number of steps since the start or the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Runs the adapter alone on a given input (for tests and diagnostics).
    pub fn run_adapter(&mut self, input: &[f32], out: &mut [f32]) -> Result<(), PolicyError> {
        match &mut self.adapter {
            Some(a) => a.net.run(&[input], out),
            None => Err(PolicyError::Input(format!(
                "policy {} has no adapter",
                self.manifest.name
            ))),
        }
    }
}

impl Policy for OnnxPolicy {
    fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    fn reset(&mut self) {
        self.frame.iter_mut().for_each(|v| *v = 0.0);
        self.history.iter_mut().for_each(|v| *v = 0.0);
        self.action.iter_mut().for_each(|v| *v = 0.0);
        self.prev.iter_mut().for_each(|v| *v = 0.0);
        for buf in &mut self.input_bufs {
            buf.iter_mut().for_each(|v| *v = 0.0);
        }
        if let Some(a) = &mut self.adapter {
            a.output.iter_mut().for_each(|v| *v = 0.0);
        }
        self.phase = self.gait.as_ref().map_or([0.0; 2], |g| g.initial_phase);
        self.standing = true;
        self.steps = 0;
    }

    fn step(&mut self, input: &PolicyInput) -> Result<&[f32], PolicyError> {
        let n = self.defaults.len();
        if input.q.len() != n || input.qd.len() != n {
            return Err(PolicyError::Input(format!(
                "{} joint positions and {} velocities given, policy {} has {n} joints",
                input.q.len(),
                input.qd.len(),
                self.manifest.name
            )));
        }
        // 1. The adapter, from this step's command and joints.
        if let Some(a) = &mut self.adapter {
            let cx = Ctx {
                input,
                defaults: &self.defaults,
                prev: &self.prev,
                phase: self.phase,
                standing: self.standing,
                adapter: &[],
            };
            eval_terms(&a.terms, &cx, &mut a.input);
            a.net.run(&[a.input.as_slice()], &mut a.output)?;
        }
        let adapter_out: &[f32] = self.adapter.as_ref().map_or(&[], |a| &a.output);
        let cx = Ctx {
            input,
            defaults: &self.defaults,
            prev: &self.prev,
            phase: self.phase,
            // The heading term reads the previous step's flag.
            standing: self.standing,
            adapter: adapter_out,
        };
        // 2. The frame, pushed into the history (oldest first).
        eval_terms(&self.frame_terms, &cx, &mut self.frame);
        let fl = self.frame.len();
        if !self.history.is_empty() {
            self.history.copy_within(fl.., 0);
            let len = self.history.len();
            self.history[len - fl..].copy_from_slice(&self.frame);
        }
        // 3. The network inputs.
        for (blocks, buf) in self.input_plans.iter().zip(&mut self.input_bufs) {
            let mut at = 0;
            for b in blocks.iter() {
                match b {
                    BlockPlan::Frame => {
                        buf[at..at + fl].copy_from_slice(&self.frame);
                        at += fl;
                    }
                    BlockPlan::Terms(terms) => {
                        let len: usize = terms.iter().map(|t| eval_len(t, adapter_out)).sum();
                        eval_terms(terms, &cx, &mut buf[at..at + len]);
                        at += len;
                    }
                    BlockPlan::History(a, b) => {
                        let src = &self.history[a * fl..b * fl];
                        buf[at..at + src.len()].copy_from_slice(src);
                        at += src.len();
                    }
                }
            }
        }
        // 4. The network.
        self.net.run(&self.input_bufs, &mut self.action)?;
        let clip = self.manifest.action.clip as f32;
        for a in &mut self.action {
            if !a.is_finite() {
                return Err(PolicyError::NonFinite {
                    path: self.net.path().to_path_buf(),
                    step: self.steps,
                });
            }
            *a = a.clamp(-clip, clip);
        }
        // 5. The previous-action slots for the next step.
        let scale = self.manifest.action.scale;
        for (j, p) in self.prev.iter_mut().enumerate() {
            *p = match self.action_of[j] {
                Some(k) => self.action[k],
                None => ((input.q[j] - self.defaults[j]) / scale) as f32,
            };
        }
        // 6. The gait clock: advance, then snap (standing flag of this step).
        if let Some(g) = &self.gait {
            self.standing = input.command.vx.abs() < g.standing_below_vx;
            let dphi = g.frequency_hz / self.manifest.timing.policy_hz;
            for p in &mut self.phase {
                *p = (*p + dphi).rem_euclid(1.0);
            }
            let near = |p: f64| (p - g.initial_phase[0]).abs() < g.snap_window;
            let (l, r) = (near(self.phase[0]), near(self.phase[1]));
            if self.standing && (l || r) {
                self.phase = g.initial_phase;
            } else if !self.standing && l && r {
                self.phase = g.walking_phase;
            }
        }
        self.steps += 1;
        Ok(&self.action)
    }

    fn action(&self) -> &[f32] {
        &self.action
    }

    fn network_input(&self, name: &str) -> Option<&[f32]> {
        self.input_names
            .iter()
            .position(|n| n == name)
            .map(|i| self.input_bufs[i].as_slice())
    }
}

/// Values a resolved term writes.
fn eval_len(t: &Eval, adapter: &[f32]) -> usize {
    match t {
        Eval::Command(..) => 1,
        Eval::Constant(_, n) => *n,
        Eval::AngVel(_) | Eval::Gravity(_) => 3,
        Eval::RollPitch(_) | Eval::Heading | Eval::Gait => 2,
        Eval::JointPos { joints, .. } => joints.len(),
        Eval::JointVel(j, _) | Eval::PrevAction(j, _) => j.len(),
        Eval::Adapter => adapter.len(),
    }
}

/// Loads a policy from a manifest file, with weights from `dir` (or [`PolicyDir::locate`]).
pub fn load_policy(manifest: &Path, dir: Option<&PolicyDir>) -> Result<OnnxPolicy, PolicyError> {
    let m = Manifest::load(manifest)?;
    match dir {
        Some(d) => OnnxPolicy::load(&m, d),
        None => OnnxPolicy::load(&m, &PolicyDir::locate()),
    }
}
