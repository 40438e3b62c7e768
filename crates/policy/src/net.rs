//! Finding, checking and running the ONNX networks (tract-onnx).
use crate::error::{PolicyError, WeightsFile};
use crate::manifest::{AlternativeFile, Manifest};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;

/// The folder the manifests' weights paths are relative to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyDir {
    root: PathBuf,
}

impl PolicyDir {
    /// `WBHOLD_POLICIES` if set; else `.deps/policies` in the current folder or in the checkout
    /// this crate was built from, the first that exists. When none exists the checkout's folder
    /// is returned, so that loading names the exact missing file.
    pub fn locate() -> PolicyDir {
        if let Some(dir) = std::env::var_os("WBHOLD_POLICIES") {
            return PolicyDir::at(dir);
        }
        let mut candidates = vec![PathBuf::from(".deps/policies")];
        if let Some(repo) = option_env!("WBHOLD_REPO_DIR") {
            candidates.push(Path::new(repo).join(".deps/policies"));
        }
        let found = candidates.iter().find(|c| c.is_dir()).cloned();
        PolicyDir {
            root: found.unwrap_or_else(|| candidates.pop().unwrap_or_default()),
        }
    }

    pub fn at(root: impl Into<PathBuf>) -> PolicyDir {
        PolicyDir { root: root.into() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// A manifest path: relative ones are taken from this folder, absolute ones as they are.
    pub fn resolve(&self, file: &Path) -> PathBuf {
        self.root.join(file)
    }
}

/// Lowercase hex sha256.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Reads a weights file and checks its sha256 (when the manifest gives one). When the file is
/// absent, the `alternatives` (file, sha256) are tried in order; if none is there either, the
/// error names the first.
pub(crate) fn read_weights(
    manifest: &Manifest,
    section: &str,
    dir: &PolicyDir,
    file: &Path,
    sha256: Option<&str>,
    upstream: &str,
    alternatives: &[AlternativeFile],
) -> Result<(PathBuf, Vec<u8>), PolicyError> {
    let primary = dir.resolve(file);
    let (path, sha256, field) = if primary.is_file() {
        (primary, sha256, section.to_string())
    } else if let Some((i, alt)) = alternatives
        .iter()
        .enumerate()
        .find(|(_, alt)| dir.resolve(&alt.file).is_file())
    {
        (
            dir.resolve(&alt.file),
            Some(alt.sha256.as_str()),
            format!("{section}.alternatives[{i}]"),
        )
    } else {
        (primary, sha256, section.to_string())
    };
    let upstream = if upstream.is_empty() {
        "see the manifest".to_string()
    } else {
        upstream.to_string()
    };
    let info = |f: &str| {
        Box::new(WeightsFile {
            path: path.clone(),
            manifest: manifest.source.clone(),
            field: format!("{field}.{f}"),
            upstream: upstream.clone(),
        })
    };
    if !path.is_file() {
        return Err(PolicyError::WeightsMissing(info("file")));
    }
    let bytes = std::fs::read(&path).map_err(|source| PolicyError::Io {
        path: path.clone(),
        source,
    })?;
    if let Some(expected) = sha256 {
        let actual = sha256_hex(&bytes);
        if actual != expected {
            return Err(PolicyError::WeightsCorrupt {
                file: info("sha256"),
                expected: expected.to_string(),
                actual,
            });
        }
    }
    Ok((path, bytes))
}

/// One loaded network: f32 inputs `[1, n]` by name, one f32 output `[1, m]`.
pub struct OnnxNet {
    path: PathBuf,
    state: TypedSimpleState,
    /// For each model input (in the file's order), the index of the caller's input.
    order: Vec<usize>,
    /// Caller's input lengths.
    lens: Vec<usize>,
    output_len: usize,
}

impl std::fmt::Debug for OnnxNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxNet")
            .field("path", &self.path)
            .field("inputs", &self.lens)
            .field("output", &self.output_len)
            .finish()
    }
}

impl OnnxNet {
    /// Loads an ONNX model from its bytes, pins the inputs (`name`, length) to f32 `[1, len]`,
    /// checks the output's name and length, and optimises it. `path` is for messages.
    pub fn load(
        bytes: &[u8],
        path: &Path,
        inputs: &[(&str, usize)],
        output: (&str, usize),
    ) -> Result<OnnxNet, PolicyError> {
        let err = |message: String| PolicyError::Network {
            path: path.to_path_buf(),
            message,
        };
        let mut model = tract_onnx::onnx()
            .model_for_read(&mut std::io::Cursor::new(bytes))
            .map_err(|e| err(format!("not a loadable ONNX model: {e:#}")))?;
        let outlets = model
            .input_outlets()
            .map_err(|e| err(format!("{e:#}")))?
            .to_vec();
        let names: Vec<String> = outlets
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        if names.len() != inputs.len() {
            return Err(err(format!(
                "the file has inputs {names:?}, the manifest expects {:?}",
                inputs.iter().map(|i| i.0).collect::<Vec<_>>()
            )));
        }
        // One input on each side: the file's name is whatever its exporter chose (upstream
        // HOMIE calls it `input`), so it is taken as the manifest's.
        let single = names.len() == 1;
        let mut order = Vec::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            let found = if single {
                Some(0)
            } else {
                inputs.iter().position(|(n, _)| n == name)
            };
            let Some(k) = found else {
                return Err(err(format!(
                    "input `{name}` of the file is not in the manifest (expected {:?})",
                    inputs.iter().map(|i| i.0).collect::<Vec<_>>()
                )));
            };
            let len = inputs[k].1;
            // The declared width, when the file gives one, must match the manifest's layout.
            let fact = model.input_fact(i).map_err(|e| err(format!("{e:#}")))?;
            // (upstream files leave the batch symbolic: only the last dimension is compared)
            if let Some(last) = fact
                .shape
                .dims()
                .last()
                .and_then(|d| d.concretize())
                .and_then(|d| d.to_i64().ok())
                && last != len as i64
            {
                return Err(err(format!(
                    "input `{name}` is {last} wide in the file, the manifest's layout gives {len}"
                )));
            }
            model
                .set_input_fact(i, f32::fact([1, len]).into())
                .map_err(|e| err(format!("{e:#}")))?;
            order.push(k);
        }
        let out_outlets = model
            .output_outlets()
            .map_err(|e| err(format!("{e:#}")))?
            .to_vec();
        let out_names: Vec<String> = out_outlets
            .iter()
            .map(|o| {
                model
                    .outlet_label(*o)
                    .map(str::to_string)
                    .unwrap_or_else(|| model.node(o.node).name.clone())
            })
            .collect();
        if out_names.len() != 1 {
            return Err(err(format!(
                "the file has outputs {out_names:?}, the manifest expects [\"{}\"]",
                output.0
            )));
        }
        let typed = model.into_optimized().map_err(|e| {
            err(format!(
                "cannot be optimised with the manifest's shapes: {e:#}"
            ))
        })?;
        let out_fact = typed.output_fact(0).map_err(|e| err(format!("{e:#}")))?;
        let out_len: Option<usize> = out_fact.shape.as_concrete().map(|d| d.iter().product());
        if out_len != Some(output.1) || out_fact.datum_type != f32::datum_type() {
            return Err(err(format!(
                "output `{}` is {:?}, the manifest expects f32 [1, {}]",
                output.0, out_fact, output.1
            )));
        }
        let plan = typed.into_runnable().map_err(|e| err(format!("{e:#}")))?;
        let state = plan.spawn().map_err(|e| err(format!("{e:#}")))?;
        Ok(OnnxNet {
            path: path.to_path_buf(),
            state,
            order,
            lens: inputs.iter().map(|i| i.1).collect(),
            output_len: output.1,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn output_len(&self) -> usize {
        self.output_len
    }

    /// Runs the network on `inputs` (in the order given to [`OnnxNet::load`]) into `out`.
    /// tract allocates its input tensors and intermediate values per call.
    pub fn run<S: AsRef<[f32]>>(
        &mut self,
        inputs: &[S],
        out: &mut [f32],
    ) -> Result<(), PolicyError> {
        let err = |message: String| PolicyError::Inference {
            path: self.path.clone(),
            message,
        };
        if inputs.len() != self.lens.len()
            || inputs
                .iter()
                .zip(&self.lens)
                .any(|(i, n)| i.as_ref().len() != *n)
            || out.len() != self.output_len
        {
            return Err(err(format!(
                "buffers of lengths {:?} → {} given, the network takes {:?} → {}",
                inputs.iter().map(|i| i.as_ref().len()).collect::<Vec<_>>(),
                out.len(),
                self.lens,
                self.output_len
            )));
        }
        let mut values: TVec<TValue> = TVec::new();
        for &k in &self.order {
            let t = Tensor::from_shape(&[1, self.lens[k]], inputs[k].as_ref())
                .map_err(|e| err(format!("{e:#}")))?;
            values.push(t.into_tvalue());
        }
        let result = self.state.run(values).map_err(|e| err(format!("{e:#}")))?;
        let first = result
            .first()
            .ok_or_else(|| err("the network returned no output".into()))?;
        let view = first
            .to_plain_array_view::<f32>()
            .map_err(|e| err(format!("{e:#}")))?;
        if view.len() != out.len() {
            return Err(err(format!(
                "the output has {} values, expected {}",
                view.len(),
                out.len()
            )));
        }
        for (o, v) in out.iter_mut().zip(view.iter()) {
            *o = *v;
        }
        Ok(())
    }
}
