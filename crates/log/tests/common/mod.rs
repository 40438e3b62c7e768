//! Shared fixtures for the wbhold-log integration tests.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use wbhold_log::{Event, GeomShape, GeomVisual, Level, LogSetup, McapLogger, Snapshot};

pub const DT: f64 = 0.002;
pub const T0: f64 = 0.001;

pub const TOPICS: [&str; 11] = [
    "/tf",
    "/scene",
    "/joint_states",
    "/touch",
    "/events",
    "/contacts",
    "/ik_targets",
    "/base_velocity",
    "/tracking_error",
    "/wrist_force",
    "/objects",
];
/// Messages written per snapshot (every topic but /scene and /events).
pub const PER_SNAPSHOT: usize = 9;

/// A fresh path under the cargo target tmpdir (removed first if it exists).
pub fn tmp_path(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("wbhold-log")
        .join(name);
    let _ = std::fs::remove_file(&path);
    path
}

fn geom(body: usize, name: &str, shape: GeomShape) -> GeomVisual {
    GeomVisual {
        body,
        pos: [0.0, 0.0, 0.1 * body as f64],
        quat: [1.0, 0.0, 0.0, 0.0],
        rgba: [0.2, 0.4, 0.6, 1.0],
        shape,
        name: name.to_string(),
    }
}

/// 3 bodies (incl. world), 2 joints, 2 touch sensors and one geom of every shape.
pub fn setup() -> LogSetup {
    LogSetup {
        task: "synthetic".to_string(),
        bodies: vec!["world".into(), "pelvis".into(), "box".into()],
        joints: vec!["hip".into(), "knee".into()],
        touch_sensors: vec!["left_foot".into(), "right_foot".into()],
        geoms: vec![
            geom(
                0,
                "floor",
                GeomShape::Plane {
                    half_size: [0.0, 0.0],
                },
            ),
            geom(1, "head", GeomShape::Sphere { radius: 0.1 }),
            geom(
                1,
                "thigh",
                GeomShape::Capsule {
                    radius: 0.05,
                    half_length: 0.2,
                },
            ),
            geom(
                1,
                "can",
                GeomShape::Cylinder {
                    radius: 0.03,
                    half_length: 0.06,
                },
            ),
            geom(
                2,
                "egg",
                GeomShape::Ellipsoid {
                    radii: [0.1, 0.2, 0.3],
                },
            ),
            geom(
                2,
                "crate",
                GeomShape::Box {
                    half_size: [0.1, 0.2, 0.3],
                },
            ),
            geom(
                2,
                "tetra",
                GeomShape::Mesh {
                    vertices: vec![
                        [0.0, 0.0, 0.0],
                        [0.1, 0.0, 0.0],
                        [0.0, 0.1, 0.0],
                        [0.0, 0.0, 0.1],
                    ],
                    faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                },
            ),
        ],
        metadata: vec![
            ("seed".into(), "7".into()),
            ("policy".into(), "none".into()),
        ],
        objects: vec!["box".into()],
        ..LogSetup::default()
    }
}

/// Deterministic snapshot `k` (time T0 + k*DT) written into `snap`.
pub fn fill(snap: &mut Snapshot, k: usize) {
    let kf = k as f64;
    snap.time = T0 + kf * DT;
    for (b, (p, q)) in snap
        .body_pos
        .iter_mut()
        .zip(snap.body_quat.iter_mut())
        .enumerate()
    {
        *p = [b as f64, 0.01 * kf, 0.5 + 0.001 * kf];
        let angle = 0.01 * kf * b as f64;
        *q = [(angle / 2.0).cos(), 0.0, 0.0, (angle / 2.0).sin()];
    }
    for (j, ((p, v), t)) in snap
        .joint_pos
        .iter_mut()
        .zip(snap.joint_vel.iter_mut())
        .zip(snap.joint_torque.iter_mut())
        .enumerate()
    {
        *p = 0.1 * kf + j as f64;
        *v = -0.5 * kf;
        *t = 2.0 * j as f64 + 0.25;
    }
    for (s, f) in snap.touch.iter_mut().enumerate() {
        *f = if k % 2 == s { 100.0 + kf } else { 0.0 };
    }
    for o in &mut snap.objects {
        o.in_torso = [0.1, 0.0, 0.01 * kf];
        o.slip = [0.0, 0.0, 0.01];
        o.contacts.clear();
        for body in 1..(1 + k % 3) {
            o.contacts.push(wbhold_log::BodyContact {
                body,
                points: 1,
                normal: kf,
                friction: 0.5 * kf,
                cone: 0.5,
            });
        }
    }
}

/// The events written by [`write_run`], keyed by the snapshot index they follow.
pub fn events() -> Vec<(usize, Event)> {
    vec![
        (
            0,
            Event {
                time: T0,
                level: Level::Info,
                name: "step_start".into(),
                message: "step 0".into(),
            },
        ),
        (
            100,
            Event {
                time: T0 + 100.0 * DT,
                level: Level::Warning,
                name: "slip".into(),
                message: "left foot slipping".into(),
            },
        ),
        (
            199,
            Event {
                time: T0 + 199.0 * DT,
                level: Level::Error,
                name: "fall".into(),
                message: "pelvis below 0.3 m".into(),
            },
        ),
    ]
}

/// Logs `n` snapshots (and, if `with_events`, the events of [`events`] after their
/// snapshot) into an open logger.
pub fn log_run(logger: &mut McapLogger, n: usize, with_events: bool) {
    let events = if with_events { events() } else { Vec::new() };
    for k in 0..n {
        let mut snap = logger.snapshot_buffer();
        fill(&mut snap, k);
        logger.log(snap).expect("log snapshot");
        for (_, ev) in events.iter().filter(|(after, _)| *after == k) {
            logger.event(ev.clone()).expect("log event");
        }
    }
}

/// Per-topic (log_time, publish_time, data) in file order.
pub type Messages = BTreeMap<String, Vec<(u64, u64, Vec<u8>)>>;

/// Every message of the file in file order, grouped by topic, plus the file-order topic list.
pub fn read_messages(bytes: &[u8]) -> (Messages, Vec<String>) {
    let mut by_topic = Messages::new();
    let mut order = Vec::new();
    for msg in mcap::MessageStream::new(bytes).expect("message stream") {
        let msg = msg.expect("message");
        order.push(msg.channel.topic.clone());
        by_topic
            .entry(msg.channel.topic.clone())
            .or_default()
            .push((msg.log_time, msg.publish_time, msg.data.into_owned()));
    }
    (by_topic, order)
}

/// `.deps/venv/bin/python` of the workspace; panics (never skips) when it is missing.
pub fn venv_python() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let python = root.join(".deps/venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run `python3 scripts/setup.py` from the repository root to create the \
         validation venv",
        python.display()
    );
    python
}

pub fn validator_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/validate_mcap.py")
}

/// Runs the Python validator on `path`; returns (exit success, stdout + stderr).
pub fn run_validator(path: &Path, extra: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(venv_python())
        .arg(validator_script())
        .arg(path)
        .args(extra)
        .output()
        .expect("run validator");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}
