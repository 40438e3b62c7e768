//! HOMIE's weights as upstream publishes them (`deploy.onnx`: a symbolic batch, I/O named
//! `input` / `output`) load with the shipped manifest and act exactly like a copy converted by
//! hand (batch fixed to 1, I/O renamed), which the manifest still accepts as an alternative.
mod common;
use prost::Message;
use std::path::{Path, PathBuf};
use tract_onnx::pb;
use wbhold_policy::manifest::Manifest;
use wbhold_policy::{OnnxNet, OnnxPolicy, PolicyDir, PolicyError, sha256_hex};

fn upstream() -> (PathBuf, Vec<u8>) {
    let m = Manifest::homie().expect("homie.toml");
    let path = common::policies().resolve(&m.network.file);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run scripts/setup.py, which fetches it)",
            path.display()
        )
    });
    assert_eq!(
        Some(sha256_hex(&bytes)),
        m.network.sha256,
        "{} is not the pinned upstream file",
        path.display()
    );
    (path, bytes)
}

/// The hand conversion: the same graph and weights, the batch fixed to 1, the I/O renamed.
fn convert(bytes: &[u8], input: &str, output: &str) -> Vec<u8> {
    use pb::tensor_shape_proto::dimension::Value;
    let mut model = pb::ModelProto::decode(bytes).expect("an ONNX protobuf");
    let g = model.graph.as_mut().expect("a graph");
    assert_eq!(
        (g.input.len(), g.output.len()),
        (1, 1),
        "one input, one output"
    );
    let (old_in, old_out) = (g.input[0].name.clone(), g.output[0].name.clone());
    for node in &mut g.node {
        for i in node.input.iter_mut().filter(|i| **i == old_in) {
            *i = input.to_string();
        }
        for o in node.output.iter_mut().filter(|o| **o == old_out) {
            *o = output.to_string();
        }
    }
    g.input[0].name = input.to_string();
    g.output[0].name = output.to_string();
    let mut symbolic = 0;
    for vi in [&mut g.input[0], &mut g.output[0]] {
        if let Some(pb::type_proto::Value::TensorType(t)) =
            vi.r#type.as_mut().and_then(|t| t.value.as_mut())
            && let Some(batch) = t.shape.as_mut().and_then(|s| s.dim.first_mut())
        {
            if matches!(batch.value, Some(Value::DimParam(_))) {
                symbolic += 1;
            }
            batch.value = Some(Value::DimValue(1));
        }
    }
    assert_eq!(
        symbolic, 2,
        "upstream leaves the batch of its input and output symbolic"
    );
    model.encode_to_vec()
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("homie")).expect("scratch dir");
    dir
}

/// Deterministic observations in [-3, 3).
fn observations(n: usize, len: usize) -> Vec<Vec<f32>> {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    (0..n)
        .map(|_| {
            (0..len)
                .map(|_| {
                    state = state
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1_442_695_040_888_963_407);
                    ((state >> 40) as f32 / (1u64 << 24) as f32) * 6.0 - 3.0
                })
                .collect()
        })
        .collect()
}

#[test]
fn the_shipped_manifest_loads_the_upstream_file_as_published() {
    let (path, _) = upstream();
    let policy = OnnxPolicy::load(&Manifest::homie().expect("homie"), &common::policies())
        .expect("deploy.onnx loads as published");
    assert_eq!(policy.weights_path(), path);
    assert!(path.ends_with("homie/deploy.onnx"), "{}", path.display());
}

#[test]
fn the_upstream_file_and_a_converted_copy_act_the_same_to_the_bit() {
    let (path, bytes) = upstream();
    let converted = convert(&bytes, "obs_history", "action");
    assert_ne!(bytes, converted);
    // Names need not match for a single input and output: each loads with any.
    let mut up = OnnxNet::load(&bytes, &path, &[("obs", 456)], ("act", 12)).expect("upstream");
    let mut conv = OnnxNet::load(
        &converted,
        Path::new("converted.onnx"),
        &[("x", 456)],
        ("y", 12),
    )
    .expect("converted");
    let (mut a, mut b) = ([0f32; 12], [0f32; 12]);
    let mut moved = 0;
    for obs in observations(200, 456) {
        up.run(&[&obs], &mut a).expect("upstream runs");
        conv.run(&[&obs], &mut b).expect("converted runs");
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "{a:?} vs {b:?}");
        assert!(a.iter().all(|v| v.is_finite()));
        moved += a.iter().filter(|v| v.abs() > 1e-3).count();
    }
    assert!(moved > 1000, "the network answers, not zeros: {moved}");
    // The width is still checked against the manifest's layout.
    let err = OnnxNet::load(&bytes, &path, &[("obs", 455)], ("act", 12))
        .expect_err("455 is not the file's width");
    assert!(err.to_string().contains("456"), "{err}");
}

#[test]
fn a_converted_copy_is_taken_when_the_upstream_file_is_absent() {
    let (_, bytes) = upstream();
    let converted = convert(&bytes, "obs_history", "action");
    let dir = scratch("policy-alternative");
    std::fs::write(dir.join("homie/homie_policy.onnx"), &converted).expect("write");
    let mut m = Manifest::homie().expect("homie");
    assert_eq!(m.network.alternatives.len(), 1);
    assert!(
        m.network.alternatives[0]
            .file
            .ends_with("homie/homie_policy.onnx")
    );
    m.network.alternatives[0].sha256 = sha256_hex(&converted);
    let policy = OnnxPolicy::load(&m, &PolicyDir::at(&dir)).expect("the alternative loads");
    assert_eq!(policy.weights_path(), dir.join("homie/homie_policy.onnx"));

    // The alternative is checked against its own digest.
    m.network.alternatives[0].sha256 = "0".repeat(64);
    let err = OnnxPolicy::load(&m, &PolicyDir::at(&dir)).expect_err("wrong digest");
    assert!(matches!(err, PolicyError::WeightsCorrupt { .. }), "{err}");
    assert!(
        err.to_string().contains("network.alternatives[0].sha256"),
        "{err}"
    );

    // Neither there: the error names the upstream file and how to get it.
    let empty = scratch("policy-neither");
    let msg = OnnxPolicy::load(&m, &PolicyDir::at(&empty))
        .expect_err("nothing there")
        .to_string();
    assert!(
        msg.contains(&empty.join("homie/deploy.onnx").display().to_string()),
        "{msg}"
    );
    assert!(msg.contains("scripts/setup.py"), "{msg}");
    assert!(
        !msg.contains("../"),
        "no path outside the repository: {msg}"
    );
}
