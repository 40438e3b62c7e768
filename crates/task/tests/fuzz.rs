//! Deterministic mutation fuzzing: the parser must never panic and every
//! error must carry a position, a field path and a message.

use std::collections::BTreeSet;
use std::path::Path;

use wbhold_task::{TaskError, parse_task_str};

const RICH: &str = r#"
[task]
name = "rich"
description = "every section"

[robot]
body = "g1_29dof"
end_effector = "robotiq_2f85"
base_pos = [0.0, 0.0, 0.793]
base_yaw_deg = 10

[sim]
timestep = 0.002
seed = 42
log_rate_hz = 50

[[props]]
name = "table"
kind = "table"
size = [0.3, 0.5, 0.02]
pos = [0.6, 0.0, 0.75]

[[props]]
name = "bin"
kind = "container"
size = [0.2, 0.15, 0.1]
wall = 0.02
pos = [0.6, 0.3, 0.75]

[[objects]]
name = "crate"
shape = "box"
size = [0.1, 0.1, 0.1]
mass = 0.5
friction = 0.9
pos = [0.5, 0.0, 0.85]
rgba = [0.8, 0.3, 0.2, 1]

[[objects]]
name = "bottle"
shape = "bottle"
size = [0.03, 0.1]
mass = 0.3
pos = [0.6, -0.2, 0.85]
yaw_deg = 30

[[steps]]
kind = "hold"
duration = 2.0

[[steps]]
kind = "hold"
duration = 1

[[steps]]
kind = "wait"
duration = 0.5

[[steps]]
kind = "wait"
until = "settled"
object = "crate"
duration = 3

[[steps]]
kind = "wait"
until = "contact"
object = "bottle"
with = "table"
duration = 2
"#;

struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

const BYTES: &[u8] = b"[]{}=\",.'#\n -+_0123456789abcdefxyzeinf\t\\";
const VALUES: &[&str] = &[
    "\"cube\"",
    "\"\"",
    "\"crate\"",
    "-1",
    "0",
    "nan",
    "-inf",
    "1e400",
    "99999999999999999999",
    "0x7f",
    "true",
    "[1, 2]",
    "[]",
    "[[1]]",
    "{ a = 1 }",
    "1979-05-27T07:32:00Z",
    "\"é\u{1F600}\"",
    "[0.1, \"x\", 0.1]",
    "0.011",
];

fn mutate(rng: &mut XorShift, src: &str) -> String {
    let mut bytes = src.as_bytes().to_vec();
    let rounds = 1 + rng.below(3);
    for _ in 0..rounds {
        let len = bytes.len();
        match rng.below(8) {
            0 if len > 0 => {
                let at = rng.below(len);
                let n = 1 + rng.below(8.min(len - at));
                bytes.drain(at..at + n);
            }
            1 => {
                let at = rng.below(len + 1);
                bytes.insert(at, *rng.pick(BYTES));
            }
            2 if len > 0 => {
                let at = rng.below(len);
                bytes[at] = *rng.pick(BYTES);
            }
            3..=5 => {
                // Line-level: duplicate, swap, or replace a value.
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
                if lines.is_empty() {
                    continue;
                }
                let i = rng.below(lines.len());
                let j = rng.below(lines.len());
                match rng.below(3) {
                    0 => {
                        let l = lines[i].clone();
                        lines.insert(j, l);
                    }
                    1 => lines.swap(i, j),
                    _ => {
                        if let Some((k, _)) = lines[i].split_once('=') {
                            lines[i] = format!("{k}= {}", rng.pick(VALUES));
                        }
                    }
                }
                bytes = lines.join("\n").into_bytes();
            }
            6 if len > 0 => bytes.truncate(rng.below(len)),
            _ => {
                // Insert a random (possibly invalid UTF-8) byte.
                let at = rng.below(len + 1);
                bytes.insert(at, (rng.next() & 0xff) as u8);
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn mutated_task_files_never_panic() {
    let shipped = |name: &str| {
        std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../tasks")
                .join(name),
        )
        .unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    // The bases together cover every step kind and every success criterion (checked below):
    // RICH has the props, objects and `wait` in both forms, three.toml the turn, grasps and
    // under-arm steps, four.toml the torso, arm, release and handover steps and `inside`.
    let (stand, place, hold_walk, three, four) = (
        shipped("stand.toml"),
        shipped("place.toml"),
        shipped("hold_walk.toml"),
        shipped("three.toml"),
        shipped("four.toml"),
    );
    let bases = [
        stand.as_str(),
        RICH,
        place.as_str(),
        hold_walk.as_str(),
        three.as_str(),
        four.as_str(),
    ];
    let (mut steps_seen, mut criteria_seen) = (BTreeSet::new(), BTreeSet::new());
    for base in bases {
        let task = parse_task_str(base, Path::new("base.toml")).unwrap_or_else(|e| panic!("{e}"));
        let json = serde_json::to_value(&task).expect("a task serialises");
        for (section, seen) in [("steps", &mut steps_seen), ("success", &mut criteria_seen)] {
            for entry in json[section].as_array().expect(section) {
                seen.insert(entry["kind"].as_str().expect("kind").to_owned());
            }
        }
    }
    // The parser's tables of step kinds and criteria, as the generated schema lists them.
    let schema = wbhold_task::schema::json_schema();
    let table = |section: &str| -> BTreeSet<String> {
        schema["properties"][section]["items"]["oneOf"]
            .as_array()
            .unwrap_or_else(|| panic!("schema: no {section} kinds"))
            .iter()
            .map(|v| {
                v["properties"]["kind"]["const"]
                    .as_str()
                    .expect("kind const")
                    .to_owned()
            })
            .collect()
    };
    let (step_kinds, criteria) = (table("steps"), table("success"));
    assert!(step_kinds.len() >= 14, "step table: {step_kinds:?}");
    assert!(criteria.len() >= 5, "criteria: {criteria:?}");
    let missing: Vec<_> = step_kinds.difference(&steps_seen).collect();
    assert!(missing.is_empty(), "no base has the step kinds {missing:?}");
    let missing: Vec<_> = criteria.difference(&criteria_seen).collect();
    assert!(missing.is_empty(), "no base has the criteria {missing:?}");

    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let (mut n_ok, mut n_err) = (0usize, 0usize);
    let mut fields = BTreeSet::new();
    // WBHOLD_FUZZ_ITERS=200000 for a longer run.
    let n: usize = std::env::var("WBHOLD_FUZZ_ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12_000);
    let mut samples = Vec::new();
    for iter in 0..n {
        let base = bases[iter % bases.len()];
        let src = mutate(&mut rng, base);
        let result = std::panic::catch_unwind(|| parse_task_str(&src, Path::new("fuzz.toml")));
        let Ok(result) = result else {
            panic!("parser panicked on iteration {iter}; input:\n{src}");
        };
        match result {
            Ok(_) => {
                n_ok += 1;
                // The JSON Schema accepts everything the parser accepts.
                if let Err(e) = wbhold_task::check_schema(&src, Path::new("fuzz.toml")) {
                    panic!("the parser accepts but the schema rejects ({e}):\n{src}");
                }
            }
            Err(TaskError::Invalid(d)) => {
                n_err += 1;
                let lines = src.split('\n').count();
                assert!(!d.field.is_empty(), "empty field: {d}\n{src}");
                assert!(!d.message.is_empty(), "empty message: {d}\n{src}");
                assert!(d.line >= 1 && d.line <= lines, "bad line: {d}\n{src}");
                assert!(d.column >= 1, "bad column: {d}\n{src}");
                assert!(!d.to_string().contains('\n'), "multi-line: {d:?}");
                if fields.insert(d.field.clone()) && samples.len() < 40 {
                    samples.push(d.to_string());
                }
            }
            Err(e) => panic!("unexpected {e}"),
        }
    }
    eprintln!(
        "{n_ok} ok, {n_err} errors, {} distinct fields",
        fields.len()
    );
    for s in &samples {
        eprintln!("  {s}");
    }
    // The mutations must exercise both outcomes and many fields.
    assert!(n_ok > n / 80, "only {n_ok} ok of {n}");
    assert!(n_err > n / 2, "only {n_err} errors of {n}");
    assert!(
        fields.len() > 30,
        "only {} distinct fields: {fields:?}",
        fields.len()
    );
}
