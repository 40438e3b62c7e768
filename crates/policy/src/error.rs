use std::path::PathBuf;

/// Hint printed with every missing or wrong weights file: what a user can do about it.
pub const WEIGHTS_HINT: &str = "run `python3 scripts/setup.py` to fetch HOMIE's weights into \
.deps/policies, or set WBHOLD_POLICIES to a folder holding homie/deploy.onnx (and, for AMO, \
amo/adapter.onnx and amo/amo_policy.onnx); policies/README.md says where each file comes from";

/// A manifest that cannot be read, parsed or validated. Every variant names the file; semantic
/// errors also name the field (`joints[3].kp`, `observation.frame[6].joints`, ...).
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("cannot read policy manifest {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key, a missing key or a wrong type (the message carries the line
    /// and column).
    #[error("policy manifest {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("policy manifest {path}: {field}: {message}")]
    Invalid {
        path: PathBuf,
        field: String,
        message: String,
    },
}

/// A weights file as the manifest names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WeightsFile {
    /// Where it was looked for.
    pub path: PathBuf,
    pub manifest: PathBuf,
    /// The manifest field naming it (`network.file`, `adapter.sha256`, ...).
    pub field: String,
    /// Where it comes from upstream.
    pub upstream: String,
}

/// Everything that can go wrong loading or running a policy.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    /// A weights file is not where the manifest says.
    #[error(
        "policy weights {} are missing (manifest {}, field {}); {WEIGHTS_HINT}. Upstream: {}",
        .0.path.display(), .0.manifest.display(), .0.field, .0.upstream
    )]
    WeightsMissing(Box<WeightsFile>),
    /// A weights file whose sha256 differs from the manifest's.
    #[error(
        "policy weights {} do not match the manifest {} ({}): sha256 {actual}, expected \
         {expected}; {WEIGHTS_HINT}. Upstream: {}",
        .file.path.display(), .file.manifest.display(), .file.field, .file.upstream
    )]
    WeightsCorrupt {
        file: Box<WeightsFile>,
        expected: String,
        actual: String,
    },
    #[error("cannot read policy weights {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The ONNX file does not load, or its inputs/outputs differ from the manifest's layout.
    #[error("network {path}: {message}")]
    Network { path: PathBuf, message: String },
    /// A joint, body or site of the manifest is not in the simulated model.
    #[error("policy manifest {manifest}: {field}: the model has no {kind} named `{name}`{extra}")]
    UnknownName {
        manifest: PathBuf,
        field: String,
        kind: &'static str,
        name: String,
        extra: String,
    },
    /// The policy rate does not divide the simulation rate.
    #[error(
        "policy manifest {manifest}: timing.policy_hz = {policy_hz} does not divide the simulation \
         rate 1/{timestep} s: the policy must run every integer number of ticks"
    )]
    Timing {
        manifest: PathBuf,
        policy_hz: f64,
        timestep: f64,
    },
    #[error("command {name} = {value} is not a finite number")]
    Command { name: &'static str, value: f64 },
    /// Wrong buffer sizes handed to [`crate::Policy::step`] (a caller bug).
    #[error("policy input: {0}")]
    Input(String),
    /// The network produced NaN or infinity.
    #[error("network {path} produced a non-finite output at policy step {step}")]
    NonFinite { path: PathBuf, step: u64 },
    #[error("inference with {path} failed: {message}")]
    Inference { path: PathBuf, message: String },
}
