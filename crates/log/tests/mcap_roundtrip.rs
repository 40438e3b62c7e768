//! Writes synthetic runs and reads them back with the `mcap` crate (and the Python validator).

mod common;

use common::{DT, PER_SNAPSHOT, T0, TOPICS};
use foxglove::messages::{FrameTransforms, JointStates, Log, SceneUpdate, log::Level as FoxLevel};
use prost::Message as _;
use wbhold_log::{DEFAULT_EPOCH_NS, LogError, McapLogger, Snapshot};

const SNAPSHOTS: usize = 200;
const EVENTS: usize = 3;

fn ns(time: f64) -> u64 {
    DEFAULT_EPOCH_NS + (time * 1e9).round() as u64
}

fn stamp_ns(ts: Option<foxglove::messages::Timestamp>) -> u64 {
    let ts = ts.expect("timestamp set");
    u64::from(ts.sec()) * 1_000_000_000 + u64::from(ts.nsec())
}

fn write_full_run(name: &str) -> (std::path::PathBuf, wbhold_log::LogStats) {
    let path = common::tmp_path(name);
    let mut logger = McapLogger::create(&path, common::setup()).expect("create");
    common::log_run(&mut logger, SNAPSHOTS, true);
    let stats = logger.finish().expect("finish");
    (path, stats)
}

#[test]
fn full_run_round_trips() {
    let (path, stats) = write_full_run("roundtrip.mcap");
    let bytes = std::fs::read(&path).expect("read file");

    // LogStats.
    let expected_messages = (PER_SNAPSHOT * SNAPSHOTS + 1 + EVENTS) as u64;
    assert_eq!(stats.path, path);
    assert_eq!(stats.snapshots, SNAPSHOTS as u64);
    assert_eq!(stats.events, EVENTS as u64);
    assert_eq!(stats.messages, expected_messages);
    assert_eq!(stats.bytes, bytes.len() as u64);

    // Summary: statistics, chunk indexes, channels, metadata.
    let summary = mcap::Summary::read(&bytes)
        .expect("summary readable")
        .expect("summary present");
    let st = summary.stats.as_ref().expect("statistics");
    assert_eq!(st.message_count, expected_messages);
    assert_eq!(st.channel_count as usize, TOPICS.len());
    assert_eq!(st.metadata_count, 1);
    assert!(st.chunk_count >= 1);
    assert_eq!(summary.chunk_indexes.len(), st.chunk_count as usize);
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd"),
        "chunks are zstd-compressed"
    );
    let mut topics: Vec<&str> = summary.channels.values().map(|c| &*c.topic).collect();
    topics.sort_unstable();
    let mut want = TOPICS.to_vec();
    want.sort_unstable();
    assert_eq!(topics, want);
    for ch in summary.channels.values() {
        let schema = ch.schema.as_ref().expect("every channel has a schema");
        let (enc, schema_name) = match &*ch.topic {
            "/tf" => ("protobuf", "foxglove.FrameTransforms"),
            "/scene" => ("protobuf", "foxglove.SceneUpdate"),
            "/joint_states" => ("protobuf", "foxglove.JointStates"),
            "/events" => ("protobuf", "foxglove.Log"),
            "/touch" => ("json", "wbhold.Touch"),
            "/contacts" => ("protobuf", "foxglove.SceneUpdate"),
            "/ik_targets" => ("protobuf", "foxglove.PosesInFrame"),
            "/base_velocity" => ("json", "wbhold.BaseVelocity"),
            "/tracking_error" => ("json", "wbhold.TrackingError"),
            "/wrist_force" => ("json", "wbhold.WristForce"),
            "/objects" => ("json", "wbhold.Objects"),
            other => panic!("unexpected topic {other}"),
        };
        assert_eq!(ch.message_encoding, enc, "{}", ch.topic);
        assert_eq!(schema.name, schema_name, "{}", ch.topic);
        let count = st.channel_message_counts.get(&ch.id).copied();
        let want = match &*ch.topic {
            "/scene" => 1,
            "/events" => EVENTS as u64,
            _ => SNAPSHOTS as u64,
        };
        assert_eq!(count, Some(want), "message count of {}", ch.topic);
    }
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).expect("metadata");
    assert_eq!(meta.name, "wbhold");
    assert_eq!(
        meta.metadata.get("task").map(String::as_str),
        Some("synthetic")
    );
    assert_eq!(meta.metadata.get("seed").map(String::as_str), Some("7"));
    assert_eq!(
        meta.metadata.get("policy").map(String::as_str),
        Some("none")
    );

    // Messages: counts, timestamps, order.
    let (msgs, order) = common::read_messages(&bytes);
    for topic in TOPICS {
        let list = &msgs[topic];
        assert!(!list.is_empty(), "{topic} has messages");
        assert!(
            list.iter().all(|(log, _, _)| *log != 0),
            "{topic}: zero log_time"
        );
        assert!(
            list.iter().all(|(log, publish, _)| log == publish),
            "{topic}"
        );
        assert!(
            list.windows(2).all(|w| w[0].0 <= w[1].0),
            "{topic}: log_time not monotonic"
        );
    }
    assert_eq!(msgs["/tf"].len(), SNAPSHOTS);
    assert_eq!(msgs["/joint_states"].len(), SNAPSHOTS);
    assert_eq!(msgs["/touch"].len(), SNAPSHOTS);
    assert_eq!(msgs["/events"].len(), EVENTS);
    assert_eq!(msgs["/scene"].len(), 1);
    assert_eq!(msgs["/tf"][0].0, ns(T0), "epoch + sim time");
    assert_eq!(msgs["/tf"][150].0, ns(T0 + 150.0 * DT));
    assert_eq!(
        msgs["/scene"][0].0,
        ns(T0),
        "scene at the first snapshot's time"
    );
    assert_eq!(order[0], "/scene", "scene comes first");
    // The "slip" event follows snapshot 100's messages and precedes snapshot 101's.
    let event_positions: Vec<usize> = order
        .iter()
        .enumerate()
        .filter(|(_, t)| *t == "/events")
        .map(|(i, _)| i)
        .collect();
    assert_eq!(
        event_positions,
        [
            1 + PER_SNAPSHOT,
            1 + PER_SNAPSHOT * 101 + 1,
            1 + PER_SNAPSHOT * 200 + 2
        ]
    );

    // /tf decodes with prost and round-trips the values.
    let mut expected = Snapshot {
        body_pos: vec![[0.0; 3]; 3],
        body_quat: vec![[1.0, 0.0, 0.0, 0.0]; 3],
        joint_pos: vec![0.0; 2],
        joint_vel: vec![0.0; 2],
        joint_torque: vec![0.0; 2],
        touch: vec![0.0; 2],
        time: 0.0,
        ..Default::default()
    };
    common::fill(&mut expected, 150);
    let tf = FrameTransforms::decode(&msgs["/tf"][150].2[..]).expect("decode /tf");
    assert_eq!(tf.transforms.len(), 2, "one transform per non-world body");
    let names: Vec<&str> = tf.transforms.iter().map(|t| &*t.child_frame_id).collect();
    assert_eq!(names, ["pelvis", "box"]);
    for (i, t) in tf.transforms.iter().enumerate() {
        assert_eq!(t.parent_frame_id, "world");
        assert_eq!(stamp_ns(t.timestamp), msgs["/tf"][150].0);
        let tr = t.translation.expect("translation");
        assert_eq!([tr.x, tr.y, tr.z], expected.body_pos[i + 1]);
        let r = t.rotation.expect("rotation");
        assert_eq!([r.w, r.x, r.y, r.z], expected.body_quat[i + 1]);
    }

    // /joint_states.
    let js = JointStates::decode(&msgs["/joint_states"][150].2[..]).expect("decode joints");
    assert_eq!(stamp_ns(js.timestamp), msgs["/joint_states"][150].0);
    let names: Vec<&str> = js.joints.iter().map(|j| &*j.name).collect();
    assert_eq!(names, ["hip", "knee"]);
    for (j, joint) in js.joints.iter().enumerate() {
        assert_eq!(joint.position, Some(expected.joint_pos[j]));
        assert_eq!(joint.velocity, Some(expected.joint_vel[j]));
        assert_eq!(joint.effort, Some(expected.joint_torque[j]));
        assert_eq!(joint.acceleration, None);
    }

    // /touch is JSON matching its schema.
    let touch: serde_json::Value =
        serde_json::from_slice(&msgs["/touch"][150].2).expect("touch is JSON");
    assert_eq!(
        touch["names"],
        serde_json::json!(["left_foot", "right_foot"])
    );
    assert_eq!(touch["force"], serde_json::json!(expected.touch));
    assert_eq!(touch["time"].as_f64(), Some(expected.time));

    // /events.
    let levels: Vec<(i32, String, String)> = msgs["/events"]
        .iter()
        .map(|(log_time, _, data)| {
            let log = Log::decode(&data[..]).expect("decode log");
            assert_eq!(stamp_ns(log.timestamp), *log_time);
            (log.level, log.name, log.message)
        })
        .collect();
    assert_eq!(
        levels,
        [
            (FoxLevel::Info as i32, "step_start".into(), "step 0".into()),
            (
                FoxLevel::Warning as i32,
                "slip".into(),
                "left foot slipping".into()
            ),
            (
                FoxLevel::Error as i32,
                "fall".into(),
                "pelvis below 0.3 m".into()
            ),
        ]
    );
    assert_eq!(msgs["/events"][1].0, ns(T0 + 100.0 * DT));

    // /scene: one frame-locked entity per body with geoms, primitives per shape.
    let scene = SceneUpdate::decode(&msgs["/scene"][0].2[..]).expect("decode scene");
    let ids: Vec<&str> = scene.entities.iter().map(|e| &*e.id).collect();
    assert_eq!(ids, ["world", "pelvis", "box"]);
    for e in &scene.entities {
        assert_eq!(e.frame_id, e.id);
        assert!(e.frame_locked);
        assert_eq!(stamp_ns(e.timestamp), ns(T0));
        let lifetime = e.lifetime.expect("lifetime");
        assert_eq!((lifetime.sec(), lifetime.nsec()), (0, 0));
    }
    let [world, pelvis, body] = &scene.entities[..] else {
        panic!("three entities");
    };
    // Plane: infinite -> 20 m thin cube whose top face is the plane (z = 0 in the geom).
    assert_eq!(world.cubes.len(), 1);
    let plane = world.cubes[0];
    let size = plane.size.expect("size");
    assert_eq!([size.x, size.y], [20.0, 20.0]);
    assert!(size.z > 0.0 && size.z <= 0.001);
    let top = plane.pose.and_then(|p| p.position).expect("pos").z + size.z / 2.0;
    assert!(top.abs() < 1e-12);
    // Pelvis: sphere + capsule (cylinder + 2 spheres) + cylinder.
    assert_eq!(pelvis.spheres.len(), 3);
    assert_eq!(pelvis.cylinders.len(), 2);
    let head = pelvis.spheres[0].size.expect("size");
    assert_eq!([head.x, head.y, head.z], [0.2; 3]);
    let thigh = pelvis.cylinders[0].size.expect("size");
    assert_eq!([thigh.x, thigh.y, thigh.z], [0.1, 0.1, 0.4]);
    let can = pelvis.cylinders[1];
    let can_size = can.size.expect("size");
    assert_eq!([can_size.x, can_size.y, can_size.z], [0.06, 0.06, 0.12]);
    assert_eq!((can.bottom_scale, can.top_scale), (1.0, 1.0));
    let cap_z: Vec<f64> = pelvis.spheres[1..]
        .iter()
        .map(|s| s.pose.and_then(|p| p.position).expect("pos").z)
        .collect();
    assert!((cap_z[0] - 0.3).abs() < 1e-12 && (cap_z[1] + 0.1).abs() < 1e-12);
    let color = pelvis.spheres[0].color.expect("color");
    assert_eq!(
        [color.r, color.g, color.b, color.a],
        [0.2f32, 0.4, 0.6, 1.0].map(f64::from)
    );
    // Box body: ellipsoid (sphere), box (cube), mesh (indexed triangle list).
    assert_eq!(body.spheres.len(), 1);
    let egg = body.spheres[0].size.expect("size");
    assert_eq!([egg.x, egg.y, egg.z], [0.2, 0.4, 0.6]);
    let crate_size = body.cubes[0].size.expect("size");
    assert_eq!([crate_size.x, crate_size.y, crate_size.z], [0.2, 0.4, 0.6]);
    assert_eq!(body.triangles.len(), 1);
    let mesh = &body.triangles[0];
    assert_eq!(mesh.points.len(), 4);
    assert_eq!(mesh.indices, [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]);
    assert!((mesh.points[3].z - 0.1).abs() < 1e-7);
    let mesh_pos = mesh.pose.and_then(|p| p.position).expect("pos");
    assert!((mesh_pos.z - 0.2).abs() < 1e-12, "mesh keeps the geom pose");
}

#[test]
fn python_validator_accepts_the_log() {
    let (path, _) = write_full_run("validated.mcap");
    let (ok, out) = common::run_validator(&path, &["--expect-topics", &TOPICS.join(",")]);
    assert!(ok, "validator rejected {}:\n{out}", path.display());
    let line = out.lines().last().expect("output");
    let report: serde_json::Value = serde_json::from_str(line).expect("JSON summary line");
    assert_eq!(report["ok"], serde_json::json!(true));
    assert_eq!(
        report["messages"],
        serde_json::json!(PER_SNAPSHOT * SNAPSHOTS + 1 + EVENTS)
    );
    assert_eq!(report["topics"]["/tf"], serde_json::json!(SNAPSHOTS));
    assert_eq!(report["topics"]["/events"], serde_json::json!(EVENTS));
}

#[test]
fn python_validator_rejects_damaged_logs() {
    let (path, _) = write_full_run("damaged-source.mcap");
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("summary present");

    // A flipped byte inside the first chunk's compressed records breaks its CRC.
    let chunk = &summary.chunk_indexes[0];
    let mut corrupt = bytes.clone();
    let at = (chunk.chunk_start_offset + chunk.chunk_length / 2) as usize;
    corrupt[at] ^= 0x55;
    let corrupt_path = common::tmp_path("damaged-crc.mcap");
    std::fs::write(&corrupt_path, &corrupt).expect("write");
    let (ok, out) = common::run_validator(&corrupt_path, &[]);
    assert!(!ok, "validator accepted a corrupted chunk:\n{out}");

    // A file cut before its summary.
    let truncated_path = common::tmp_path("damaged-truncated.mcap");
    std::fs::write(&truncated_path, &bytes[..bytes.len() / 2]).expect("write");
    let (ok, out) = common::run_validator(&truncated_path, &[]);
    assert!(!ok, "validator accepted a truncated file:\n{out}");

    // A topic that is not there.
    let (ok, out) = common::run_validator(&path, &["--expect-topics", "/tf,/nonexistent"]);
    assert!(!ok, "validator accepted a missing topic:\n{out}");
    assert!(out.contains("/nonexistent"), "{out}");
}

#[test]
fn drop_without_finish_still_writes_a_valid_file() {
    let path = common::tmp_path("dropped.mcap");
    {
        let mut logger = McapLogger::create(&path, common::setup()).expect("create");
        common::log_run(&mut logger, 50, true);
        // No finish(): dropped here.
    }
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary readable")
        .expect("summary present");
    let st = summary.stats.expect("statistics");
    // 50 snapshots x their topics + scene + the one event logged after snapshot 0.
    assert_eq!(st.message_count, (50 * PER_SNAPSHOT + 1 + 1) as u64);
    let (msgs, _) = common::read_messages(&bytes);
    assert_eq!(
        msgs["/tf"].len(),
        50,
        "everything queued before the drop is written"
    );
}

#[test]
fn panic_unwinding_still_writes_a_valid_file() {
    let path = common::tmp_path("panicked.mcap");
    let thread_path = path.clone();
    let result = std::thread::spawn(move || {
        let mut logger = McapLogger::create(&thread_path, common::setup()).expect("create");
        common::log_run(&mut logger, 30, false);
        panic!("simulated controller failure");
    })
    .join();
    assert!(result.is_err(), "the thread panicked");
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary readable")
        .expect("summary present");
    assert_eq!(
        summary.stats.expect("statistics").message_count,
        (30 * PER_SNAPSHOT + 1) as u64
    );
}

#[test]
fn empty_run_still_has_scene_and_summary() {
    let path = common::tmp_path("empty.mcap");
    let logger = McapLogger::create(&path, common::setup()).expect("create");
    let stats = logger.finish().expect("finish");
    assert_eq!((stats.messages, stats.snapshots, stats.events), (1, 0, 0));
    let bytes = std::fs::read(&path).expect("read");
    let (msgs, _) = common::read_messages(&bytes);
    assert_eq!(msgs["/scene"][0].0, DEFAULT_EPOCH_NS);
}

#[test]
fn wrong_snapshot_shape_is_an_error() {
    let path = common::tmp_path("shape.mcap");
    let mut logger = McapLogger::create(&path, common::setup()).expect("create");
    let mut snap = logger.snapshot_buffer();
    snap.joint_vel.pop();
    match logger.log(snap) {
        Err(LogError::SnapshotShape {
            field,
            expected,
            got,
        }) => {
            assert_eq!((field, expected, got), ("joint_vel", 2, 1));
        }
        other => panic!("expected SnapshotShape, got {other:?}"),
    }
    // The logger keeps working after a rejected snapshot.
    let mut snap = logger.snapshot_buffer();
    common::fill(&mut snap, 0);
    logger.log(snap).expect("valid snapshot");
    assert_eq!(logger.finish().expect("finish").snapshots, 1);
}

#[test]
fn invalid_setup_and_unwritable_path_are_errors() {
    let mut setup = common::setup();
    setup.geoms[0].body = 9;
    let err = McapLogger::create(&common::tmp_path("bad-setup.mcap"), setup)
        .expect_err("geom on a missing body");
    assert!(matches!(err, LogError::InvalidSetup(_)), "{err}");

    // A path below a regular file cannot be created.
    let file = common::tmp_path("not-a-dir");
    std::fs::create_dir_all(file.parent().expect("parent")).expect("mkdir");
    std::fs::write(&file, b"x").expect("write");
    let err =
        McapLogger::create(&file.join("run.mcap"), common::setup()).expect_err("parent is a file");
    assert!(matches!(err, LogError::Io { .. }), "{err}");
    assert!(err.to_string().contains("not-a-dir"), "{err}");
}

#[test]
fn timestamps_never_decrease_even_if_sim_time_does() {
    let path = common::tmp_path("backwards.mcap");
    let mut setup = common::setup();
    setup.epoch_ns = 0;
    let mut logger = McapLogger::create(&path, setup).expect("create");
    for time in [0.0, 0.5, 0.25, f64::NAN, 1.0] {
        let mut snap = logger.snapshot_buffer();
        common::fill(&mut snap, 0);
        snap.time = time;
        logger.log(snap).expect("log");
    }
    logger.finish().expect("finish");
    let bytes = std::fs::read(&path).expect("read");
    let (msgs, _) = common::read_messages(&bytes);
    let times: Vec<u64> = msgs["/tf"].iter().map(|m| m.0).collect();
    assert_eq!(
        times,
        [1, 500_000_000, 500_000_000, 500_000_000, 1_000_000_000]
    );
    // Non-finite numbers become JSON null rather than invalid JSON.
    let touch: serde_json::Value = serde_json::from_slice(&msgs["/touch"][3].2).expect("json");
    assert!(touch["time"].is_null());
}

#[test]
fn loggers_run_in_parallel() {
    let handles: Vec<_> = (0..4)
        .map(|i| {
            std::thread::spawn(move || {
                let path = common::tmp_path(&format!("parallel-{i}.mcap"));
                let mut logger = McapLogger::create(&path, common::setup()).expect("create");
                common::log_run(&mut logger, 100 + i, false);
                logger.finish().expect("finish")
            })
        })
        .collect();
    for (i, h) in handles.into_iter().enumerate() {
        let stats = h.join().expect("thread");
        assert_eq!(stats.snapshots, (100 + i) as u64);
        assert_eq!(stats.messages, (PER_SNAPSHOT * (100 + i) + 1) as u64);
    }
}

/// A full disk is reported with the path (the header, schemas and metadata are written
/// and flushed by `create`, so the error surfaces there).
#[cfg(target_os = "linux")]
#[test]
fn disk_full_is_an_error_with_the_path() {
    let full = std::path::Path::new("/dev/full");
    assert!(full.exists(), "/dev/full is needed for this test");
    let err = McapLogger::create(full, common::setup()).expect_err("/dev/full is full");
    assert!(
        matches!(err, LogError::Mcap { .. } | LogError::Io { .. }),
        "expected an I/O error, got {err:?}"
    );
    assert!(err.to_string().contains("/dev/full"), "{err}");
}

#[test]
fn public_types_are_send() {
    fn assert_send<T: Send + 'static>() {}
    assert_send::<McapLogger>();
    assert_send::<Snapshot>();
    assert_send::<LogError>();
    assert_send::<wbhold_log::LogSetup>();
}

/// What a tap saw: channel topics, and (channel, log time, bytes) per message.
type Seen = (Vec<String>, Vec<(usize, u64, Vec<u8>)>);

/// Records what a tap sees.
#[derive(Clone, Default)]
struct Recorder(std::sync::Arc<std::sync::Mutex<Seen>>);

impl wbhold_log::Tap for Recorder {
    fn channels(&mut self, channels: &[wbhold_log::TapChannel]) {
        let mut g = self.0.lock().expect("lock");
        g.0 = channels.iter().map(|c| c.topic.clone()).collect();
    }
    fn message(&mut self, channel: usize, log_time_ns: u64, data: &[u8]) {
        let mut g = self.0.lock().expect("lock");
        g.1.push((channel, log_time_ns, data.to_vec()));
    }
}

#[test]
fn tap_sees_every_message_and_the_new_topics_carry_the_snapshot() {
    use foxglove::messages::PosesInFrame;
    let path = common::tmp_path("tap.mcap");
    let mut setup = common::setup();
    setup.tracked_joints = vec!["hip".into(), "knee".into()];
    let rec = Recorder::default();
    let mut logger =
        McapLogger::create_with_tap(&path, setup, Some(Box::new(rec.clone()))).expect("create");
    for k in 0..20 {
        if k == 10 {
            // After a reset sim time restarts at 0; the offset keeps log times increasing.
            logger.set_time_offset(5.0).expect("offset");
        }
        let mut snap = logger.snapshot_buffer();
        common::fill(&mut snap, k);
        if k >= 10 {
            snap.time = 0.01 * (k - 10) as f64;
        }
        snap.base_velocity = [0.4, -0.1, 0.2];
        snap.base_command = [0.5, 0.0, 0.0];
        snap.tracking_error = vec![0.03, -0.04];
        snap.wrist_force = [[4.5, 5.0, -0.02], [0.25, f64::NAN, f64::NAN]];
        let o = &mut snap.objects[0];
        o.contacts.clear();
        o.in_torso = [0.1, 0.05, 0.04];
        o.slip = [0.0, 0.003, -0.004];
        o.tilt_deg = 7.5;
        o.contacts.push(wbhold_log::BodyContact {
            body: 1,
            points: 2,
            normal: 12.0,
            friction: 3.0,
            cone: 0.25,
        });
        snap.contacts.push(wbhold_log::ContactForce {
            pos: [0.1, 0.2, 0.0],
            force: [0.0, 0.0, 100.0],
        });
        snap.ik_targets[0] = Some(wbhold_log::PoseW {
            pos: [0.3, 0.2, 0.9],
            quat: [1.0, 0.0, 0.0, 0.0],
        });
        logger.log(snap).expect("log");
    }
    let stats = logger.finish().expect("finish");
    let bytes = std::fs::read(&path).expect("read");
    let (msgs, order) = common::read_messages(&bytes);

    // The tap saw the channels in a fixed order and exactly the file's messages.
    let g = rec.0.lock().expect("lock");
    let mut topics = g.0.clone();
    topics.sort_unstable();
    let mut want = TOPICS.to_vec();
    want.sort_unstable();
    assert_eq!(topics, want);
    assert_eq!(g.1.len() as u64, stats.messages);
    let tapped: Vec<&str> = g.1.iter().map(|(c, _, _)| g.0[*c].as_str()).collect();
    assert_eq!(tapped, order.iter().map(String::as_str).collect::<Vec<_>>());
    let file_tf: Vec<u64> = msgs["/tf"].iter().map(|m| m.0).collect();
    let tap_tf: Vec<u64> =
        g.1.iter()
            .filter(|(c, _, _)| g.0[*c] == "/tf")
            .map(|m| m.1)
            .collect();
    assert_eq!(file_tf, tap_tf);
    assert_eq!(
        msgs["/tf"][10].0,
        ns(5.0),
        "offset + the restarted sim time"
    );
    assert!(file_tf.windows(2).all(|w| w[0] < w[1]));

    let j = |t: &str, i: usize| -> serde_json::Value {
        serde_json::from_slice(&msgs[t][i].2).expect("JSON")
    };
    let bv = j("/base_velocity", 3);
    assert_eq!(bv["measured"]["vx"], 0.4);
    assert_eq!(bv["command"]["vx"], 0.5);
    let te = j("/tracking_error", 3);
    assert_eq!(te["names"], serde_json::json!(["hip", "knee"]));
    assert_eq!(te["max_abs"], 0.04);
    assert!((te["rms"].as_f64().expect("rms") - 0.035355).abs() < 1e-5);
    let wf = j("/wrist_force", 3);
    assert_eq!(wf["left"]["target"], 5.0);
    assert!(wf["right"]["target"].is_null(), "NaN target is null");
    assert_eq!(wf["left"]["offset"], -0.02);
    let mut ob = j("/objects", 3);
    let speed = ob["objects"][0]["slip_speed"].take();
    assert!((speed.as_f64().expect("slip_speed") - 0.005).abs() < 1e-12);
    ob["objects"][0]
        .as_object_mut()
        .expect("an object")
        .remove("slip_speed");
    assert_eq!(
        ob["objects"],
        serde_json::json!([{
            "name": "box",
            "in_torso": [0.1, 0.05, 0.04],
            "slip": [0.0, 0.003, -0.004],
            "tilt_deg": 7.5,
            "contacts": [{"body": "pelvis", "points": 2, "normal": 12.0, "friction": 3.0, "cone": 0.25}]
        }])
    );

    let contacts = SceneUpdate::decode(&msgs["/contacts"][3].2[..]).expect("contacts");
    let arrows = &contacts.entities[0].arrows;
    assert_eq!(arrows.len(), 1);
    let a = &arrows[0];
    assert!(
        ((a.shaft_length + a.head_length) - 0.2).abs() < 1e-9,
        "2 mm/N"
    );
    let q = a
        .pose
        .as_ref()
        .and_then(|p| p.orientation)
        .expect("orientation");
    // +x turned onto +z: a quarter turn about -y.
    assert!((q.w - 0.5f64.sqrt()).abs() < 1e-9 && (q.y + 0.5f64.sqrt()).abs() < 1e-9);
    let poses = PosesInFrame::decode(&msgs["/ik_targets"][3].2[..]).expect("poses");
    assert_eq!(poses.frame_id, "world");
    assert_eq!(poses.poses.len(), 1, "only the known target");
    let logged: Vec<&str> = TOPICS.iter().copied().filter(|t| *t != "/events").collect();
    let (ok, out) = common::run_validator(&path, &["--expect-topics", &logged.join(",")]);
    assert!(ok, "validator rejected {}:\n{out}", path.display());
}
