use std::path::PathBuf;

/// Everything that can go wrong in the simulation binding.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("asset {path} is missing; {hint}")]
    AssetMissing { path: PathBuf, hint: String },
    #[error(
        "asset {path} is corrupt: sha256 {actual}, expected {expected} (models/assets.sha256); {hint}"
    )]
    AssetCorrupt {
        path: PathBuf,
        expected: String,
        actual: String,
        hint: String,
    },
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "MuJoCo library version {found} is linked, wbhold needs {expected}: run `python3 scripts/setup.py`"
    )]
    MujocoVersion { found: String, expected: String },
    #[error("model editing failed while {context}: {message}")]
    Spec { context: String, message: String },
    #[error("model compilation failed: {0}")]
    Compile(String),
    #[error("the composed model has no {kind} named `{name}`")]
    MissingName { kind: &'static str, name: String },
    #[error("simulation unstable at t = {time:.4} s: {reason}")]
    Unstable { time: f64, reason: String },
    #[error("{0}")]
    Other(String),
}

impl SimError {
    pub(crate) fn spec(context: impl Into<String>, err: impl std::fmt::Debug) -> Self {
        SimError::Spec {
            context: context.into(),
            message: format!("{err:?}"),
        }
    }
}
