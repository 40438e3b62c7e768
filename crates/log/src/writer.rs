//! The writer thread: owns the MCAP writer and encodes every message.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender};

use foxglove::Encode;
use foxglove::messages::{
    ArrowPrimitive, Color, FrameTransform, FrameTransforms, JointState, JointStates, Log, Pose,
    PosesInFrame, Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3, log::Level as FoxLevel,
};
use mcap::records::MessageHeader;

use crate::scene::{self, WORLD_FRAME};
use crate::{Event, Level, LogError, LogSetup, LogStats, Msg, Snapshot, Tap, TapChannel};

/// Name of the MCAP metadata record holding the run description.
pub(crate) const METADATA_NAME: &str = "wbhold";
/// Schema name of the JSON `/touch` channel.
pub(crate) const TOUCH_SCHEMA_NAME: &str = "wbhold.Touch";
const TOUCH_SCHEMA: &str = r#"{
  "title": "wbhold.Touch",
  "description": "Touch sensor readings; force[i] belongs to names[i]",
  "type": "object",
  "properties": {
    "time": {"type": "number", "description": "simulation time [s]"},
    "names": {"type": "array", "items": {"type": "string"}},
    "force": {"type": "array", "items": {"type": "number"}, "description": "normal force [N]"}
  },
  "required": ["time", "names", "force"]
}"#;
const BASE_VELOCITY_SCHEMA: &str = r##"{
  "title": "wbhold.BaseVelocity",
  "description": "Pelvis velocity in its heading frame (x forward, y left) against the walking command",
  "type": "object",
  "properties": {
    "time": {"type": "number", "description": "simulation time [s]"},
    "measured": {"$ref": "#/$defs/twist"},
    "command": {"$ref": "#/$defs/twist"}
  },
  "$defs": {"twist": {"type": "object", "properties": {
    "vx": {"type": "number", "description": "[m/s]"},
    "vy": {"type": "number", "description": "[m/s]"},
    "yaw_rate": {"type": "number", "description": "[rad/s]"}}}},
  "required": ["time", "measured", "command"]
}"##;
const TRACKING_ERROR_SCHEMA: &str = r##"{
  "title": "wbhold.TrackingError",
  "description": "Joint reference minus measured position; error[i] belongs to names[i]",
  "type": "object",
  "properties": {
    "time": {"type": "number", "description": "simulation time [s]"},
    "names": {"type": "array", "items": {"type": "string"}},
    "error": {"type": "array", "items": {"type": "number"}, "description": "[rad]"},
    "max_abs": {"type": "number", "description": "largest |error| [rad]"},
    "rms": {"type": "number", "description": "root mean square of error [rad]"}
  },
  "required": ["time", "names", "error", "max_abs", "rms"]
}"##;
const WRIST_FORCE_SCHEMA: &str = r##"{
  "title": "wbhold.WristForce",
  "description": "Per arm: the measured press force of the wrist and its target (null when not pressing)",
  "type": "object",
  "properties": {
    "time": {"type": "number", "description": "simulation time [s]"},
    "left": {"$ref": "#/$defs/side"},
    "right": {"$ref": "#/$defs/side"}
  },
  "$defs": {"side": {"type": "object", "properties": {
    "force": {"type": ["number", "null"], "description": "[N]"},
    "target": {"type": ["number", "null"], "description": "[N]"},
    "offset": {"type": ["number", "null"], "description": "admittance offset of the pressing frame, positive away from the contact (null when not pressing) [m]"}}}},
  "required": ["time", "left", "right"]
}"##;
const OBJECTS_SCHEMA: &str = r##"{
  "title": "wbhold.Objects",
  "description": "Per task object: where it is and how it moves relative to the torso, and what touches it",
  "type": "object",
  "properties": {
    "time": {"type": "number", "description": "simulation time [s]"},
    "objects": {"type": "array", "items": {"type": "object", "properties": {
      "name": {"type": "string"},
      "in_torso": {"type": "array", "items": {"type": "number"}, "description": "centre in the torso_link frame [m]"},
      "slip": {"type": "array", "items": {"type": "number"}, "description": "velocity relative to the torso, torso frame, from consecutive snapshots [m/s]"},
      "slip_speed": {"type": "number", "description": "|slip| [m/s]"},
      "tilt_deg": {"type": "number", "description": "object z axis from the world vertical [deg]"},
      "contacts": {"type": "array", "items": {"type": "object", "properties": {
        "body": {"type": "string", "description": "the touching body"},
        "points": {"type": "integer"},
        "normal": {"type": "number", "description": "summed normal force [N]"},
        "friction": {"type": "number", "description": "magnitude of the summed friction force [N]"},
        "cone": {"type": "number", "description": "largest |friction| / (mu * normal) over the points; 1 = sliding"}}}}}}}
  },
  "required": ["time", "objects"]
}"##;
const BUF_WRITER_CAPACITY: usize = 256 * 1024;
/// Arrow length per newton of contact force on `/contacts` (m/N), and the longest arrow (m).
const ARROW_M_PER_N: f64 = 0.002;
const ARROW_MAX_M: f64 = 0.6;
/// Number of [`Topic`]s.
const TOPICS: usize = 11;

#[derive(Debug, Clone, Copy)]
enum Topic {
    Tf = 0,
    Scene = 1,
    Joints = 2,
    Touch = 3,
    Events = 4,
    Contacts = 5,
    IkTargets = 6,
    BaseVelocity = 7,
    TrackingError = 8,
    WristForce = 9,
    Objects = 10,
}

pub(crate) struct WriterState {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    epoch_ns: u64,
    /// MCAP channel id per [`Topic`].
    channels: [u16; TOPICS],
    /// Next sequence number per [`Topic`].
    sequence: [u32; TOPICS],
    tf: FrameTransforms,
    joints: JointStates,
    log: Log,
    contacts: SceneUpdate,
    ik_targets: PosesInFrame,
    /// JSON array of the tracked joint names, escaped once.
    tracked_names_json: String,
    /// Each logged object's name and each body's (frame) name, JSON-escaped once.
    object_names_json: Vec<String>,
    body_names_json: Vec<String>,
    /// Added to every time (s): see `McapLogger::set_time_offset`.
    time_offset: f64,
    tap: Option<Box<dyn Tap>>,
    /// Written (and then dropped) right before the first message.
    scene: Option<SceneUpdate>,
    /// JSON array of the touch sensor names, escaped once.
    touch_names_json: String,
    json: String,
    buf: Vec<u8>,
    last_snapshot_ns: u64,
    last_event_ns: u64,
    snapshots: u64,
    events: u64,
}

/// How wbhold writes MCAP: zstd chunks of [`CHUNK_SIZE`](crate::CHUNK_SIZE), compressed on the
/// writing thread; `role` (e.g. `"recover "`) goes into the library field after the version.
pub(crate) fn write_options(role: &str) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        // zstd's fastest level, not its default 3: the writer thread's share of a run's CPU
        // drops from 11.4 % to 7.1 % (`tasks/place.toml`), a one-core `four.toml` run takes
        // 0.971× the time, and the file grows 3 %.
        .compression_level(1)
        // The writer thread is already off the simulation thread; on small machines extra
        // zstd workers would only compete with the simulation.
        .compression_threads(0)
        .chunk_size(Some(crate::CHUNK_SIZE))
        .library(format!(
            "wbhold-log/{} {role}{}",
            env!("CARGO_PKG_VERSION"),
            mcap::LIBRARY_IDENTIFIER
        ))
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> LogError + '_ {
    move |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn mcap_err(path: &Path) -> impl FnOnce(mcap::McapError) -> LogError + '_ {
    move |source| LogError::Mcap {
        path: path.to_path_buf(),
        source,
    }
}

/// Nanoseconds since the Unix epoch as a foxglove timestamp (saturating in 2106).
fn timestamp(ns: u64) -> Timestamp {
    let sec = ns / 1_000_000_000;
    let nsec = (ns % 1_000_000_000) as u32;
    u32::try_from(sec)
        .ok()
        .and_then(|sec| Timestamp::new_checked(sec, nsec))
        .unwrap_or(Timestamp::MAX)
}

/// Appends `v` as a JSON number (`null` if not finite).
fn push_json_number(out: &mut String, v: f64) {
    if v.is_finite() {
        // Debug formatting is the shortest round-trip form and valid JSON (e.g. 1e-7, 0.5).
        let _ = write!(out, "{v:?}");
    } else {
        out.push_str("null");
    }
}

fn push_json_array(out: &mut String, v: &[f64]) {
    out.push('[');
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        push_json_number(out, *x);
    }
    out.push(']');
}

/// The rotation taking +x to the unit vector `d` (foxglove arrows point along +x).
fn x_axis_to(d: [f64; 3]) -> Quaternion {
    // Half-way quaternion: (1 + x·d, x × d), normalised; opposite vectors turn about z.
    let w = 1.0 + d[0];
    let (x, y, z) = (0.0, -d[2], d[1]);
    let n = (w * w + x * x + y * y + z * z).sqrt();
    if n < 1e-9 {
        return Quaternion {
            x: 0.0,
            y: 0.0,
            z: 1.0,
            w: 0.0,
        };
    }
    Quaternion {
        x: x / n,
        y: y / n,
        z: z / n,
        w: w / n,
    }
}

fn encode<M: Encode>(msg: &M, what: &'static str, buf: &mut Vec<u8>) -> Result<(), LogError> {
    buf.clear();
    msg.encode(buf).map_err(|e| LogError::Encode {
        what,
        message: e.to_string(),
    })
}

impl WriterState {
    /// Opens the file and writes header, schemas, channels and metadata (on the caller's
    /// thread, so that setup errors surface from `McapLogger::create`).
    pub(crate) fn open(
        path: &Path,
        setup: LogSetup,
        mut tap: Option<Box<dyn Tap>>,
    ) -> Result<WriterState, LogError> {
        let frames = scene::frame_names(&setup.bodies);
        let scene = scene::build_scene(&setup.geoms, &frames)?;
        let joint_names = scene::unique_names(&setup.joints, "joint");
        let escape = |names: &[String], what: &'static str| -> Result<Vec<String>, LogError> {
            names
                .iter()
                .map(|n| {
                    serde_json::to_string(n).map_err(|e| LogError::Encode {
                        what,
                        message: e.to_string(),
                    })
                })
                .collect()
        };
        let object_names_json = escape(&setup.objects, "object names")?;
        let body_names_json = escape(&frames, "body names")?;
        let touch_names = scene::unique_names(&setup.touch_sensors, "touch");
        let touch_names_json =
            serde_json::to_string(&touch_names).map_err(|e| LogError::Encode {
                what: "touch sensor names",
                message: e.to_string(),
            })?;
        let tracked_names_json =
            serde_json::to_string(&scene::unique_names(&setup.tracked_joints, "joint")).map_err(
                |e| LogError::Encode {
                    what: "tracked joint names",
                    message: e.to_string(),
                },
            )?;

        if let Some(parent) = path.parent()
            && !parent.as_os_str().is_empty()
        {
            std::fs::create_dir_all(parent).map_err(io_err(parent))?;
        }
        let file = File::create(path).map_err(io_err(path))?;
        let mut writer = write_options("")
            .create(BufWriter::with_capacity(BUF_WRITER_CAPACITY, file))
            .map_err(mcap_err(path))?;

        let mut channels = [0u16; TOPICS];
        let protobuf_schemas = [
            (Topic::Tf, "/tf", FrameTransforms::get_schema()),
            (Topic::Scene, "/scene", SceneUpdate::get_schema()),
            (Topic::Joints, "/joint_states", JointStates::get_schema()),
            (Topic::Events, "/events", Log::get_schema()),
            (Topic::Contacts, "/contacts", SceneUpdate::get_schema()),
            (Topic::IkTargets, "/ik_targets", PosesInFrame::get_schema()),
        ];
        let mut described: Vec<(Topic, TapChannel)> = Vec::with_capacity(TOPICS);
        for (topic, name, schema) in protobuf_schemas {
            let schema = schema.ok_or_else(|| {
                LogError::InvalidSetup(format!("foxglove provides no schema for {name}"))
            })?;
            described.push((
                topic,
                TapChannel {
                    topic: name.to_string(),
                    message_encoding: "protobuf".to_string(),
                    schema_name: schema.name.clone(),
                    schema_encoding: schema.encoding.clone(),
                    schema: schema.data.to_vec(),
                },
            ));
        }
        let json_schemas = [
            (Topic::Touch, "/touch", TOUCH_SCHEMA_NAME, TOUCH_SCHEMA),
            (
                Topic::BaseVelocity,
                "/base_velocity",
                "wbhold.BaseVelocity",
                BASE_VELOCITY_SCHEMA,
            ),
            (
                Topic::TrackingError,
                "/tracking_error",
                "wbhold.TrackingError",
                TRACKING_ERROR_SCHEMA,
            ),
            (
                Topic::WristForce,
                "/wrist_force",
                "wbhold.WristForce",
                WRIST_FORCE_SCHEMA,
            ),
            (Topic::Objects, "/objects", "wbhold.Objects", OBJECTS_SCHEMA),
        ];
        for (topic, name, schema_name, schema) in json_schemas {
            described.push((
                topic,
                TapChannel {
                    topic: name.to_string(),
                    message_encoding: "json".to_string(),
                    schema_name: schema_name.to_string(),
                    schema_encoding: "jsonschema".to_string(),
                    schema: schema.as_bytes().to_vec(),
                },
            ));
        }
        described.sort_by_key(|(t, _)| *t as usize);
        for (topic, c) in &described {
            let schema_id = writer
                .add_schema(&c.schema_name, &c.schema_encoding, &c.schema)
                .map_err(mcap_err(path))?;
            channels[*topic as usize] = writer
                .add_channel(schema_id, &c.topic, &c.message_encoding, &BTreeMap::new())
                .map_err(mcap_err(path))?;
        }
        if let Some(tap) = tap.as_mut() {
            let list: Vec<TapChannel> = described.into_iter().map(|(_, c)| c).collect();
            tap.channels(&list);
        }

        let mut metadata = BTreeMap::new();
        metadata.insert("task".to_string(), setup.task.clone());
        metadata.insert("epoch_ns".to_string(), setup.epoch_ns.to_string());
        metadata.extend(setup.metadata.iter().cloned());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: METADATA_NAME.to_string(),
                metadata,
            })
            .map_err(mcap_err(path))?;

        let tf = FrameTransforms {
            transforms: frames
                .iter()
                .skip(1)
                .map(|child| FrameTransform {
                    timestamp: None,
                    parent_frame_id: WORLD_FRAME.to_string(),
                    child_frame_id: child.clone(),
                    translation: None,
                    rotation: None,
                })
                .collect(),
        };
        let joints = JointStates {
            timestamp: None,
            joints: joint_names
                .into_iter()
                .map(|name| JointState {
                    name,
                    ..Default::default()
                })
                .collect(),
        };

        Ok(WriterState {
            path: path.to_path_buf(),
            writer,
            epoch_ns: setup.epoch_ns,
            channels,
            sequence: [0; TOPICS],
            tf,
            joints,
            log: Log::default(),
            contacts: SceneUpdate {
                deletions: Vec::new(),
                entities: vec![SceneEntity {
                    frame_id: WORLD_FRAME.to_string(),
                    id: "contacts".to_string(),
                    ..Default::default()
                }],
            },
            ik_targets: PosesInFrame {
                timestamp: None,
                frame_id: WORLD_FRAME.to_string(),
                poses: Vec::new(),
            },
            tracked_names_json,
            object_names_json,
            body_names_json,
            time_offset: 0.0,
            tap,
            scene: Some(scene),
            touch_names_json,
            json: String::new(),
            buf: Vec::new(),
            last_snapshot_ns: 0,
            last_event_ns: 0,
            snapshots: 0,
            events: 0,
        })
    }

    /// The writer thread's body: writes messages until every sender is gone, then closes
    /// the file. On error it returns at once (the MCAP writer's own drop still tries to
    /// close the file), which makes the next `log`/`event` call report the error.
    pub(crate) fn run(
        mut self,
        rx: Receiver<Msg>,
        recycle: SyncSender<Snapshot>,
    ) -> Result<LogStats, LogError> {
        while let Ok(msg) = rx.recv() {
            match msg {
                Msg::Snapshot(snap) => {
                    self.write_snapshot(&snap)?;
                    crate::recycle(&recycle, snap);
                }
                Msg::Event(ev) => self.write_event(&ev)?,
                Msg::TimeOffset(offset) => {
                    if offset.is_finite() {
                        self.time_offset = offset;
                    }
                }
            }
        }
        drop(rx);
        self.finish()
    }

    /// `epoch_ns + round(time * 1e9)`, at least 1, and never below `last`.
    fn stamp(&self, time: f64, last: u64) -> u64 {
        let time = time + self.time_offset;
        let offset = if time.is_finite() && time > 0.0 {
            // `as` saturates for huge values.
            (time * 1e9).round() as u64
        } else {
            0
        };
        self.epoch_ns.saturating_add(offset).max(last).max(1)
    }

    fn write_buf(&mut self, topic: Topic, log_time: u64) -> Result<(), LogError> {
        let i = topic as usize;
        self.sequence[i] = self.sequence[i].wrapping_add(1);
        let header = MessageHeader {
            channel_id: self.channels[i],
            sequence: self.sequence[i],
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(mcap_err(&self.path))?;
        if let Some(tap) = self.tap.as_mut() {
            tap.message(i, log_time, &self.buf);
        }
        Ok(())
    }

    fn ensure_scene(&mut self, ns: u64) -> Result<(), LogError> {
        if let Some(mut scene) = self.scene.take() {
            let ts = Some(timestamp(ns));
            for entity in &mut scene.entities {
                entity.timestamp = ts;
            }
            encode(&scene, "/scene", &mut self.buf)?;
            self.write_buf(Topic::Scene, ns)?;
        }
        Ok(())
    }

    fn write_snapshot(&mut self, snap: &Snapshot) -> Result<(), LogError> {
        let ns = self.stamp(snap.time, self.last_snapshot_ns);
        self.last_snapshot_ns = ns;
        self.ensure_scene(ns)?;
        let ts = Some(timestamp(ns));

        let poses = snap.body_pos.iter().zip(&snap.body_quat).skip(1);
        for (tf, (p, q)) in self.tf.transforms.iter_mut().zip(poses) {
            tf.timestamp = ts;
            tf.translation = Some(Vector3 {
                x: p[0],
                y: p[1],
                z: p[2],
            });
            tf.rotation = Some(Quaternion {
                x: q[1],
                y: q[2],
                z: q[3],
                w: q[0],
            });
        }
        encode(&self.tf, "/tf", &mut self.buf)?;
        self.write_buf(Topic::Tf, ns)?;

        self.joints.timestamp = ts;
        let values = snap
            .joint_pos
            .iter()
            .zip(&snap.joint_vel)
            .zip(&snap.joint_torque);
        for (joint, ((p, v), t)) in self.joints.joints.iter_mut().zip(values) {
            joint.position = Some(*p);
            joint.velocity = Some(*v);
            joint.effort = Some(*t);
        }
        encode(&self.joints, "/joint_states", &mut self.buf)?;
        self.write_buf(Topic::Joints, ns)?;

        self.json.clear();
        self.json.push_str("{\"time\":");
        push_json_number(&mut self.json, snap.time);
        self.json.push_str(",\"names\":");
        self.json.push_str(&self.touch_names_json);
        self.json.push_str(",\"force\":[");
        for (i, f) in snap.touch.iter().enumerate() {
            if i > 0 {
                self.json.push(',');
            }
            push_json_number(&mut self.json, *f);
        }
        self.json.push_str("]}");
        self.buf.clear();
        self.buf.extend_from_slice(self.json.as_bytes());
        self.write_buf(Topic::Touch, ns)?;

        self.write_extras(snap, ns)?;
        self.snapshots += 1;
        Ok(())
    }

    /// `/contacts`, `/ik_targets`, `/base_velocity`, `/tracking_error`, `/wrist_force`,
    /// `/objects`.
    fn write_extras(&mut self, snap: &Snapshot, ns: u64) -> Result<(), LogError> {
        let ts = Some(timestamp(ns));
        if let Some(entity) = self.contacts.entities.first_mut() {
            entity.timestamp = ts;
            entity.arrows.clear();
            for c in &snap.contacts {
                let f = c.force;
                let n = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                if !(n.is_finite() && n > 1e-6) {
                    continue;
                }
                let len = (n * ARROW_M_PER_N).min(ARROW_MAX_M);
                let head = (len / 3.0).min(0.03);
                entity.arrows.push(ArrowPrimitive {
                    pose: Some(Pose {
                        position: Some(Vector3 {
                            x: c.pos[0],
                            y: c.pos[1],
                            z: c.pos[2],
                        }),
                        orientation: Some(x_axis_to([f[0] / n, f[1] / n, f[2] / n])),
                    }),
                    shaft_length: len - head,
                    shaft_diameter: 0.008,
                    head_length: head,
                    head_diameter: 0.02,
                    color: Some(Color {
                        r: 1.0,
                        g: 0.35,
                        b: 0.1,
                        a: 1.0,
                    }),
                });
            }
        }
        encode(&self.contacts, "/contacts", &mut self.buf)?;
        self.write_buf(Topic::Contacts, ns)?;

        self.ik_targets.timestamp = ts;
        self.ik_targets.poses.clear();
        for p in snap.ik_targets.iter().flatten() {
            self.ik_targets.poses.push(Pose {
                position: Some(Vector3 {
                    x: p.pos[0],
                    y: p.pos[1],
                    z: p.pos[2],
                }),
                orientation: Some(Quaternion {
                    x: p.quat[1],
                    y: p.quat[2],
                    z: p.quat[3],
                    w: p.quat[0],
                }),
            });
        }
        encode(&self.ik_targets, "/ik_targets", &mut self.buf)?;
        self.write_buf(Topic::IkTargets, ns)?;

        self.json.clear();
        self.json.push_str("{\"time\":");
        push_json_number(&mut self.json, snap.time);
        for (key, v) in [
            ("measured", snap.base_velocity),
            ("command", snap.base_command),
        ] {
            let _ = write!(self.json, ",\"{key}\":{{\"vx\":");
            push_json_number(&mut self.json, v[0]);
            self.json.push_str(",\"vy\":");
            push_json_number(&mut self.json, v[1]);
            self.json.push_str(",\"yaw_rate\":");
            push_json_number(&mut self.json, v[2]);
            self.json.push('}');
        }
        self.json.push('}');
        self.write_json(Topic::BaseVelocity, ns)?;

        self.json.clear();
        self.json.push_str("{\"time\":");
        push_json_number(&mut self.json, snap.time);
        self.json.push_str(",\"names\":");
        self.json.push_str(&self.tracked_names_json);
        self.json.push_str(",\"error\":[");
        let (mut max_abs, mut sq) = (0.0f64, 0.0);
        for (i, e) in snap.tracking_error.iter().enumerate() {
            if i > 0 {
                self.json.push(',');
            }
            push_json_number(&mut self.json, *e);
            max_abs = max_abs.max(e.abs());
            sq += e * e;
        }
        let rms = if snap.tracking_error.is_empty() {
            0.0
        } else {
            (sq / snap.tracking_error.len() as f64).sqrt()
        };
        self.json.push_str("],\"max_abs\":");
        push_json_number(&mut self.json, max_abs);
        self.json.push_str(",\"rms\":");
        push_json_number(&mut self.json, rms);
        self.json.push('}');
        self.write_json(Topic::TrackingError, ns)?;

        self.json.clear();
        self.json.push_str("{\"time\":");
        push_json_number(&mut self.json, snap.time);
        for (key, [force, target, offset]) in [
            ("left", snap.wrist_force[0]),
            ("right", snap.wrist_force[1]),
        ] {
            let _ = write!(self.json, ",\"{key}\":{{\"force\":");
            push_json_number(&mut self.json, force);
            self.json.push_str(",\"target\":");
            push_json_number(&mut self.json, target);
            self.json.push_str(",\"offset\":");
            push_json_number(&mut self.json, offset);
            self.json.push('}');
        }
        self.json.push('}');
        self.write_json(Topic::WristForce, ns)?;
        self.write_objects(snap, ns)
    }

    /// `/objects`: per object its pose and slip relative to the torso and its contacts.
    fn write_objects(&mut self, snap: &Snapshot, ns: u64) -> Result<(), LogError> {
        self.json.clear();
        self.json.push_str("{\"time\":");
        push_json_number(&mut self.json, snap.time);
        self.json.push_str(",\"objects\":[");
        for (i, (o, name)) in snap.objects.iter().zip(&self.object_names_json).enumerate() {
            if i > 0 {
                self.json.push(',');
            }
            let _ = write!(self.json, "{{\"name\":{name},\"in_torso\":");
            push_json_array(&mut self.json, &o.in_torso);
            self.json.push_str(",\"slip\":");
            push_json_array(&mut self.json, &o.slip);
            self.json.push_str(",\"slip_speed\":");
            let [a, b, c] = o.slip;
            push_json_number(&mut self.json, (a * a + b * b + c * c).sqrt());
            self.json.push_str(",\"tilt_deg\":");
            push_json_number(&mut self.json, o.tilt_deg);
            self.json.push_str(",\"contacts\":[");
            for (k, c) in o.contacts.iter().enumerate() {
                if k > 0 {
                    self.json.push(',');
                }
                let body = self
                    .body_names_json
                    .get(c.body)
                    .map_or("null", |s| s.as_str());
                let _ = write!(
                    self.json,
                    "{{\"body\":{body},\"points\":{},\"normal\":",
                    c.points
                );
                push_json_number(&mut self.json, c.normal);
                self.json.push_str(",\"friction\":");
                push_json_number(&mut self.json, c.friction);
                self.json.push_str(",\"cone\":");
                push_json_number(&mut self.json, c.cone);
                self.json.push('}');
            }
            self.json.push_str("]}");
        }
        self.json.push_str("]}");
        self.write_json(Topic::Objects, ns)
    }

    fn write_json(&mut self, topic: Topic, ns: u64) -> Result<(), LogError> {
        self.buf.clear();
        self.buf.extend_from_slice(self.json.as_bytes());
        self.write_buf(topic, ns)
    }

    fn write_event(&mut self, ev: &Event) -> Result<(), LogError> {
        let ns = self.stamp(ev.time, self.last_event_ns);
        self.last_event_ns = ns;
        self.ensure_scene(ns)?;
        self.log.timestamp = Some(timestamp(ns));
        self.log.level = match ev.level {
            Level::Info => FoxLevel::Info,
            Level::Warning => FoxLevel::Warning,
            Level::Error => FoxLevel::Error,
        } as i32;
        self.log.name.clone_from(&ev.name);
        self.log.message.clone_from(&ev.message);
        encode(&self.log, "/events", &mut self.buf)?;
        self.write_buf(Topic::Events, ns)?;
        self.events += 1;
        Ok(())
    }

    fn finish(mut self) -> Result<LogStats, LogError> {
        // A run that logged nothing still gets its scene, so every topic is present.
        self.ensure_scene(self.epoch_ns.max(1))?;
        let summary = self.writer.finish().map_err(mcap_err(&self.path))?;
        let messages = summary.stats.map_or(0, |s| s.message_count);
        let file = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|e| LogError::Io {
                path: self.path.clone(),
                source: e.into_error(),
            })?;
        let meta = file.metadata().map_err(io_err(&self.path))?;
        // A device or pipe (`--out /dev/null`) has nothing to sync (and refuses to).
        if meta.is_file() {
            file.sync_all().map_err(io_err(&self.path))?;
        }
        let bytes = meta.len();
        Ok(LogStats {
            path: self.path,
            messages,
            snapshots: self.snapshots,
            events: self.events,
            bytes,
        })
    }
}
