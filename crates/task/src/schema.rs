//! The task file's JSON Schema (draft 2020-12), generated from the parser's own tables of
//! sections, kinds and keys (so it cannot drift from what the parser accepts: a test checks
//! that every file the parser accepts validates). It is looser than the parser where JSON
//! Schema cannot say a rule (cross-field rules, object names, ranges that depend on other
//! keys); the parser's errors stay the precise ones. Editors (e.g. taplo / Even Better TOML)
//! use it for completion and validation; `wbhold check` validates against it too.
use crate::parse::{
    CRITERIA, END_EFFECTORS, OBJECT_KEYS, PROP_KINDS, ROBOT_BODIES, ROBOT_KEYS, ROOT_KEYS, SHAPES,
    SIM_KEYS, STEP_KINDS, TASK_KEYS,
};
use serde_json::{Map, Value, json};

/// The schema's `$id`-less title and version.
pub const SCHEMA_TITLE: &str = "wbhold task file v1";

fn num() -> Value {
    json!({"type": "number"})
}

fn positive() -> Value {
    json!({"type": "number", "exclusiveMinimum": 0})
}

fn nums(n: usize) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n})
}

fn one_of_strings(names: &[&str]) -> Value {
    json!({"type": "string", "enum": names})
}

fn names<T>(xs: &[(&str, T)]) -> Vec<String> {
    xs.iter().map(|(n, _)| n.to_string()).collect()
}

/// The type of a key in a section (`"steps"`, `"objects"`, …).
fn key_type(section: &str, key: &str) -> Option<Value> {
    Some(match (section, key) {
        (_, "name" | "object" | "prop" | "with") => json!({"type": "string", "minLength": 1}),
        (_, "description") => json!({"type": "string"}),
        ("robot", "body") => json!({"type": "string", "enum": names(ROBOT_BODIES)}),
        ("robot", "end_effector" | "left_end_effector" | "right_end_effector") => {
            json!({"type": "string", "enum": names(END_EFFECTORS)})
        }
        ("robot", "upper_controller") => one_of_strings(&["full", "no_vel_pid", "pd"]),
        (_, "base_pos" | "pos" | "target" | "admittance") => nums(3),
        ("sim", "seed") => json!({"type": "integer", "minimum": 0}),
        ("objects", "shape") => json!({"type": "string", "enum": names(SHAPES)}),
        ("objects", "size") => json!({
            "type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": 3
        }),
        ("objects", "friction") => json!({
            "oneOf": [
                {"type": "number", "minimum": 0},
                {"type": "array", "items": {"type": "number", "minimum": 0},
                 "minItems": 3, "maxItems": 3}
            ]
        }),
        ("props", "size") => nums(3),
        ("steps", "object_at" | "to") => nums(2),
        ("steps", "retract") => json!({
            "type": "array", "minItems": 2, "maxItems": 2,
            "items": {"type": "number", "minimum": 0, "maximum": crate::GripperPlace::MAX_RETRACT}
        }),
        (_, "rgba") => json!({
            "type": "array", "items": {"type": "number", "minimum": 0, "maximum": 1},
            "minItems": 4, "maxItems": 4
        }),
        (
            _,
            "timestep" | "log_rate_hz" | "mass" | "wall" | "duration" | "distance" | "timeout"
            | "grip_force" | "tolerance" | "force" | "insert",
        ) => positive(),
        (
            _,
            "base_yaw_deg" | "yaw_deg" | "height" | "vx" | "vy" | "yaw_rate" | "incline"
            | "press_above" | "yaw" | "roll" | "pitch" | "angle_deg" | "max_tilt_deg" | "elbow_out"
            | "squeeze",
        ) => num(),
        ("steps", k) if crate::ARM_JOINT_KEYS.contains(&k) => {
            json!({"type": "number", "minimum": -3.2, "maximum": 3.2})
        }
        (_, "policy") => one_of_strings(&["homie", "amo"]),
        (_, "arm") => one_of_strings(&["left", "right"]),
        (_, "strategy") => one_of_strings(&["force", "position"]),
        (_, "at") => one_of_strings(&["front", "side"]),
        (_, "approach") => one_of_strings(&["over", "direct"]),
        (_, "frame") => one_of_strings(&["world", "pelvis", "heading"]),
        (_, "pre_pre_grasp" | "level" | "home" | "track_velocity") => json!({"type": "boolean"}),
        (_, "until") => one_of_strings(&["settled", "contact"]),
        _ => return None,
    })
}

/// Keys a kind cannot do without (the parser rejects the table otherwise).
fn required(section: &str, kind: &str) -> &'static [&'static str] {
    match (section, kind) {
        ("steps", "hold" | "stand" | "wait") => &["duration"],
        (
            "steps",
            "gripper_grasp" | "wrist_torso_hold" | "under_arm_hold" | "under_arm_retrieve",
        ) => &["object", "arm"],
        ("steps", "gripper_place") => &["object", "arm", "target"],
        ("steps", "turn") => &["angle_deg"],
        ("steps", "release" | "handover") => &["object"],
        ("steps", "arm") => &["arm"],
        ("props", _) => &["name", "size", "pos"],
        ("success", "on" | "inside") => &["object", "prop"],
        ("success", "near") => &["object", "pos"],
        ("success", _) => &["object"],
        _ => &[],
    }
}

/// A table of `keys` (`kind` fixed to `kind` if given). Panics on a key without a type: the
/// schema test runs this, so a new key without one fails the build's tests.
fn table(section: &str, keys: &[&str], kind: Option<&str>, req: &[&str]) -> Value {
    let mut props = Map::new();
    for &k in keys {
        let t = if k == "kind" {
            match kind {
                Some(name) => json!({"const": name}),
                None => json!({"type": "string"}),
            }
        } else {
            key_type(section, k).unwrap_or_else(|| {
                panic!("schema: no type for key `{k}` of [{section}]; add it to key_type")
            })
        };
        props.insert(k.to_string(), t);
    }
    let mut required: Vec<&str> = req.to_vec();
    if kind.is_some() {
        required.insert(0, "kind");
    }
    json!({
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false
    })
}

fn kinds<'a>(section: &str, defs: impl Iterator<Item = (&'a str, &'a [&'a str])>) -> Value {
    let variants: Vec<Value> = defs
        .map(|(name, keys)| table(section, keys, Some(name), required(section, name)))
        .collect();
    json!({"type": "array", "items": {"oneOf": variants}})
}

/// The task file's JSON Schema.
pub fn json_schema() -> Value {
    let mut root = Map::new();
    root.insert("task".into(), table("task", TASK_KEYS, None, &["name"]));
    root.insert("robot".into(), table("robot", ROBOT_KEYS, None, &[]));
    root.insert("sim".into(), table("sim", SIM_KEYS, None, &[]));
    root.insert(
        "objects".into(),
        json!({"type": "array", "items": table(
            "objects", OBJECT_KEYS, None, &["name", "shape", "size", "mass", "pos"]
        )}),
    );
    root.insert(
        "props".into(),
        kinds("props", PROP_KINDS.iter().map(|d| (d.name, d.keys))),
    );
    let mut steps = kinds("steps", STEP_KINDS.iter().map(|d| (d.name, d.keys)));
    steps["minItems"] = json!(1);
    root.insert("steps".into(), steps);
    root.insert(
        "success".into(),
        kinds("success", CRITERIA.iter().map(|(n, k)| (*n, *k))),
    );
    debug_assert!(ROOT_KEYS.iter().all(|k| root.contains_key(*k)));
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": SCHEMA_TITLE,
        "description": "A wbhold task: scene (robot, objects, props), [[steps]] and [[success]] \
                        criteria. Reference: crates/task/README.md.",
        "type": "object",
        "properties": root,
        "required": ["task", "steps"],
        "additionalProperties": false
    })
}

/// The schema as the pretty-printed text shipped in `schemas/task.schema.json`.
pub fn json_schema_text() -> String {
    serde_json::to_string_pretty(&json_schema()).unwrap_or_default() + "\n"
}
