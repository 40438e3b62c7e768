//! Stand-in networks written from Rust: an ONNX MLP with random weights and any input/output
//! signature, encoded with tract-onnx's own protobuf types (`tract_onnx::pb`) and `prost`.
//!
//! AMO's main network (`amo_jit.pt`) is not available here, so its whole pipeline is tested
//! against [`write_mlp`] with AMO's signature (`obs` [1,1043], `extra_hist` [1,2325] →
//! `action` [1,15]). No Python and no network weights are needed.
use prost::Message;
use std::path::Path;
use tract_onnx::pb;

/// Shape of a stand-in MLP: the inputs are concatenated, then `hidden` ELU layers, then a
/// linear output layer.
#[derive(Debug, Clone, PartialEq)]
pub struct MlpSpec {
    pub inputs: Vec<(String, usize)>,
    pub output: (String, usize),
    pub hidden: Vec<usize>,
    pub seed: u64,
}

impl MlpSpec {
    /// AMO's signature with a network about the size of the real one (~17.8 MB of TorchScript:
    /// 3368 → 1024 → 1024 → 512 → 15, 5.0 M parameters, 20 MB of f32).
    pub fn amo(seed: u64) -> MlpSpec {
        MlpSpec {
            inputs: vec![("obs".into(), 1043), ("extra_hist".into(), 2325)],
            output: ("action".into(), 15),
            hidden: vec![1024, 1024, 512],
            seed,
        }
    }

    /// Number of weights and biases.
    pub fn parameters(&self) -> usize {
        let mut width: usize = self.inputs.iter().map(|i| i.1).sum();
        let mut n = 0;
        for &h in self.hidden.iter().chain([&self.output.1]) {
            n += width * h + h;
            width = h;
        }
        n
    }
}

/// splitmix64, for reproducible weights without a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [−1, 1).
    fn uniform(&mut self) -> f32 {
        ((self.next() >> 40) as f32 / (1u64 << 23) as f32) - 1.0
    }
}

fn value_info(name: &str, width: usize) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            denotation: String::new(),
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: [1, width as i64]
                        .into_iter()
                        .map(|d| Dimension {
                            denotation: String::new(),
                            value: Some(Value::DimValue(d)),
                        })
                        .collect(),
                }),
            })),
        }),
        doc_string: String::new(),
    }
}

fn tensor(name: &str, dims: &[usize], data: Vec<f32>) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: pb::tensor_proto::DataType::Float as i32,
        raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn node(op: &str, inputs: &[&str], output: &str, attrs: Vec<pb::AttributeProto>) -> pb::NodeProto {
    pb::NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        name: format!("{op}_{output}"),
        op_type: op.into(),
        attribute: attrs,
        ..Default::default()
    }
}

fn int_attr(name: &str, i: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i,
        ..Default::default()
    }
}

/// The ONNX bytes of a stand-in MLP (opset 17, IR 8). Weights are uniform in ±1/√fan_in
/// (PyTorch's Linear default), so activations stay O(1).
pub fn mlp_bytes(spec: &MlpSpec) -> Vec<u8> {
    let mut rng = Rng(spec.seed);
    let mut nodes = Vec::new();
    let mut init = Vec::new();
    let names: Vec<&str> = spec.inputs.iter().map(|i| i.0.as_str()).collect();
    let mut width: usize = spec.inputs.iter().map(|i| i.1).sum();
    let mut x = if names.len() == 1 {
        names[0].to_string()
    } else {
        nodes.push(node("Concat", &names, "x0", vec![int_attr("axis", 1)]));
        "x0".to_string()
    };
    let layers: Vec<usize> = spec.hidden.iter().copied().chain([spec.output.1]).collect();
    for (l, &h) in layers.iter().enumerate() {
        let bound = 1.0 / (width as f32).sqrt();
        let w: Vec<f32> = (0..h * width).map(|_| rng.uniform() * bound).collect();
        let b: Vec<f32> = (0..h).map(|_| rng.uniform() * bound).collect();
        let (wn, bn) = (format!("w{l}"), format!("b{l}"));
        init.push(tensor(&wn, &[h, width], w));
        init.push(tensor(&bn, &[h], b));
        let last = l + 1 == layers.len();
        let y = if last {
            spec.output.0.clone()
        } else {
            format!("h{l}")
        };
        nodes.push(node(
            "Gemm",
            &[&x, &wn, &bn],
            &y,
            vec![int_attr("transB", 1)],
        ));
        if last {
            break;
        }
        let a = format!("a{l}");
        nodes.push(node("Elu", &[&y], &a, vec![]));
        x = a;
        width = h;
    }
    let model = pb::ModelProto {
        ir_version: 8,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: 17,
        }],
        producer_name: "wbhold-policy stand-in".into(),
        doc_string: "random-weight stand-in with a policy's I/O signature; not a policy".into(),
        graph: Some(pb::GraphProto {
            node: nodes,
            name: "standin".into(),
            initializer: init,
            input: spec.inputs.iter().map(|(n, w)| value_info(n, *w)).collect(),
            output: vec![value_info(&spec.output.0, spec.output.1)],
            ..Default::default()
        }),
        ..Default::default()
    };
    model.encode_to_vec()
}

/// Writes [`mlp_bytes`] to `path` (creating its folder); returns the file's sha256.
pub fn write_mlp(spec: &MlpSpec, path: &Path) -> std::io::Result<String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let bytes = mlp_bytes(spec);
    std::fs::write(path, &bytes)?;
    Ok(crate::net::sha256_hex(&bytes))
}
