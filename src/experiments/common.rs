//! What the grasp-place and hold-walk experiments share: the seeded trial poses, the task
//! fingerprint that keeps shards of different scenes apart, strategy names, CSV fields, and
//! reading a shard's results back.
use super::ExperimentError;
use serde::de::DeserializeOwned;
use std::path::Path;
use wbhold_task::{Strategy, TaskFile};

/// `force` or `position`.
pub fn parse_strategy(s: &str) -> Option<Strategy> {
    match s {
        "force" => Some(Strategy::Force),
        "position" => Some(Strategy::Position),
        _ => None,
    }
}

/// Draw `k` of the splitmix64 stream started at `seed`, as a uniform number in [0, 1).
fn splitmix_unit(seed: u64, k: u64) -> f64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(k.wrapping_add(1)));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The object's start (x, y) of trial `trial`: draws 2·trial and 2·trial + 1 of the splitmix64
/// stream of `seed`, mapped to the box `x` × `y`. Depends only on (seed, trial), so every
/// strategy and weight sees the same poses.
pub fn trial_xy(seed: u64, trial: usize, x: [f64; 2], y: [f64; 2]) -> [f64; 2] {
    let k = 2 * trial as u64;
    let u = splitmix_unit(seed, k);
    let v = splitmix_unit(seed, k + 1);
    [x[0] + u * (x[1] - x[0]), y[0] + v * (y[1] - y[0])]
}

/// A hash of a parsed task's content (experiments record it so shards of different scenes
/// do not merge).
pub fn task_fingerprint(task: &TaskFile) -> Result<String, ExperimentError> {
    let json = serde_json::to_string(task).map_err(|source| ExperimentError::Json {
        what: "task".into(),
        source,
    })?;
    Ok(format!("{:016x}", fnv1a(json.as_bytes())))
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A CSV field, quoted when it holds a comma, a quote or a newline.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Reads the `results.json` in `dir` of the sharded experiment `name` whose layout is version
/// `format`: refuses other experiments' results and other formats, naming what it found.
pub fn read_results<R: DeserializeOwned>(
    dir: &Path,
    name: &str,
    format: u32,
) -> Result<R, ExperimentError> {
    let path = dir.join("results.json");
    let text = std::fs::read_to_string(&path).map_err(ExperimentError::io(&path))?;
    let bad = |m: String| ExperimentError::Merge(format!("{}: {m}", path.display()));
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    match v.get("experiment").and_then(|e| e.as_str()) {
        Some(e) if e == name => {}
        Some(other) => {
            return Err(bad(format!(
                "a result of experiment `{other}`, not `{name}`"
            )));
        }
        None => {
            return Err(bad(format!(
                "not a `{name}` result (no \"experiment\" key; the reach, circle and velocity \
                 experiments are not sharded)"
            )));
        }
    }
    if v.get("format").and_then(|f| f.as_u64()) != Some(u64::from(format)) {
        return Err(bad(format!(
            "results format {} (this wbhold reads format {format})",
            v.get("format").unwrap_or(&serde_json::Value::Null)
        )));
    }
    serde_json::from_value(v).map_err(|e| bad(format!("malformed result: {e}")))
}

/// Checks a `--weights` list: one or more weights > 0 g, none twice.
pub fn check_weights(weights_g: &[u32]) -> Result<(), ExperimentError> {
    if weights_g.is_empty() || weights_g.contains(&0) {
        return Err(ExperimentError::Options(
            "--weights must be one or more weights > 0 g".into(),
        ));
    }
    let mut w = weights_g.to_vec();
    w.sort_unstable();
    w.dedup();
    if w.len() != weights_g.len() {
        return Err(ExperimentError::Options(
            "--weights lists a weight twice".into(),
        ));
    }
    Ok(())
}
