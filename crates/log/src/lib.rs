//! wbhold MCAP logging with Foxglove schemas, written off the simulation thread.
//!
//! [`McapLogger::create`] opens the file and spawns a writer thread that owns the MCAP
//! writer. The simulation thread only fills [`Snapshot`] buffers (recycled through
//! [`McapLogger::snapshot_buffer`]) and hands them over a bounded channel; it never does
//! I/O itself. Snapshots and events share one channel, so their relative order is kept in
//! the file.
//!
//! Topics (all protobuf, schemas from the `foxglove` crate, except `/touch`):
//!
//! | topic | schema | content |
//! | --- | --- | --- |
//! | `/tf` | `foxglove.FrameTransforms` | one transform `world` → body per body (body 0 excluded) |
//! | `/scene` | `foxglove.SceneUpdate` | written once; one frame-locked entity per body with geoms |
//! | `/joint_states` | `foxglove.JointStates` | name, position, velocity, effort per joint |
//! | `/touch` | JSON (`jsonschema` `wbhold.Touch`) | `{"time": s, "names": [...], "force": [...]}` |
//! | `/events` | `foxglove.Log` | level, name = event name, message |
//! | `/contacts` | `foxglove.SceneUpdate` | one entity `contacts` in `world`: an arrow per contact (force on geom 2) |
//! | `/ik_targets` | `foxglove.PosesInFrame` | in `world`: the left and right pinch-site reference poses |
//! | `/base_velocity` | JSON `wbhold.BaseVelocity` | `{"time", "measured": {vx, vy, yaw_rate}, "command": {...}}` |
//! | `/tracking_error` | JSON `wbhold.TrackingError` | `{"time", "names", "error", "max_abs", "rms"}` (rad) |
//! | `/wrist_force` | JSON `wbhold.WristForce` | `{"time", "left": {"force", "target", "offset"}, "right": {...}}` (N, m) |
//! | `/objects` | JSON `wbhold.Objects` | per task object: pose and slip velocity in the torso's frame, tilt, contacts per touching body (normal, friction, friction-cone use) |
//!
//! A [`Tap`] given to [`McapLogger::create_with_tap`] sees every message the writer thread
//! writes (topic, time, encoded bytes), e.g. to stream them live.
//!
//! Every timestamp (log time, publish time and the in-message timestamps) is
//! `epoch_ns + round(sim_time * 1e9)`, clamped so that it never decreases per stream.
//! An MCAP metadata record named `"wbhold"` holds `task` plus [`LogSetup::metadata`].

mod recover;
mod scene;
mod writer;

pub use recover::{Recovered, recover};

use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// 2025-01-01T00:00:00Z in nanoseconds since the Unix epoch: the default origin of sim time.
pub const DEFAULT_EPOCH_NS: u64 = 1_735_689_600_000_000_000;

/// Most contacts a snapshot carries (more are left out of `/contacts`).
pub const MAX_CONTACTS: usize = 64;
/// Most touching bodies logged per object on `/objects` (more are left out).
pub const MAX_OBJECT_CONTACTS: usize = 16;

/// Capacity of the bounded channel between the simulation thread and the writer thread.
const CHANNEL_CAPACITY: usize = 64;
/// Uncompressed bytes of messages per MCAP chunk: a log cut short (SIGKILL, a full disk)
/// loses at most the chunk being filled, and [`recover`] keeps everything before it.
pub const CHUNK_SIZE: u64 = 1024 * 1024;
/// Snapshot buffers allocated up front: more than can be in flight at once (queue plus the
/// one the writer holds), so `snapshot_buffer` never has to allocate when the caller only
/// logs buffers it got from it.
const POOL_SIZE: usize = CHANNEL_CAPACITY + 2;
/// Capacity of the channel that returns used snapshot buffers; larger than the pool, so
/// returning never blocks or drops in normal use.
const RETURN_CAPACITY: usize = 2 * CHANNEL_CAPACITY;

/// Shape of one visual geom. Capsule and cylinder axes are local z (MuJoCo convention);
/// a plane lies in the local x-y plane; mesh vertices are in the geom's local frame.
#[derive(Debug, Clone, PartialEq)]
pub enum GeomShape {
    /// Plane with half sizes in x and y; 0 means infinite (drawn 20 m wide).
    Plane {
        half_size: [f64; 2],
    },
    Sphere {
        radius: f64,
    },
    Capsule {
        radius: f64,
        half_length: f64,
    },
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    Ellipsoid {
        radii: [f64; 3],
    },
    Box {
        half_size: [f64; 3],
    },
    Mesh {
        vertices: Vec<[f32; 3]>,
        faces: Vec<[u32; 3]>,
    },
}

/// One geom to draw in `/scene`.
#[derive(Debug, Clone, PartialEq)]
pub struct GeomVisual {
    /// Index into [`LogSetup::bodies`].
    pub body: usize,
    /// Position relative to the body frame.
    pub pos: [f64; 3],
    /// Orientation relative to the body frame, w, x, y, z.
    pub quat: [f64; 4],
    pub rgba: [f32; 4],
    pub shape: GeomShape,
    pub name: String,
}

/// Static description of what is logged; fixes the sizes of every [`Snapshot`].
#[derive(Debug, Clone, PartialEq)]
pub struct LogSetup {
    pub task: String,
    /// Body names; body 0 is the world (frame `"world"`). Empty or duplicate names are
    /// replaced by `body_<index>` so that every frame id is unique.
    pub bodies: Vec<String>,
    /// Joint names (empty names become `joint_<index>`).
    pub joints: Vec<String>,
    /// Touch sensor names (empty names become `touch_<index>`).
    pub touch_sensors: Vec<String>,
    /// Joints whose reference tracking error is logged on `/tracking_error`.
    pub tracked_joints: Vec<String>,
    /// Task objects logged on `/objects`, in the order of [`Snapshot::objects`].
    pub objects: Vec<String>,
    pub geoms: Vec<GeomVisual>,
    /// Written as the MCAP metadata record `"wbhold"` (together with `task`).
    pub metadata: Vec<(String, String)>,
    /// Timestamps are `epoch_ns + sim time`.
    pub epoch_ns: u64,
}

impl Default for LogSetup {
    fn default() -> Self {
        Self {
            task: String::new(),
            bodies: vec!["world".to_string()],
            joints: Vec::new(),
            touch_sensors: Vec::new(),
            tracked_joints: Vec::new(),
            objects: Vec::new(),
            geoms: Vec::new(),
            metadata: Vec::new(),
            epoch_ns: DEFAULT_EPOCH_NS,
        }
    }
}

/// State of the simulation at one instant. Vector lengths must match the [`LogSetup`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// Sim time in seconds.
    pub time: f64,
    /// World-frame body positions, one per body (including world).
    pub body_pos: Vec<[f64; 3]>,
    /// World-frame body orientations, w, x, y, z, one per body (including world).
    pub body_quat: Vec<[f64; 4]>,
    pub joint_pos: Vec<f64>,
    pub joint_vel: Vec<f64>,
    pub joint_torque: Vec<f64>,
    pub touch: Vec<f64>,
    /// Measured base velocity in the heading frame: vx, vy (m/s), yaw rate (rad/s).
    pub base_velocity: [f64; 3],
    /// Commanded walking velocity, same frame and units (zero while standing).
    pub base_command: [f64; 3],
    /// Reference minus measured position (rad), one per [`LogSetup::tracked_joints`].
    pub tracking_error: Vec<f64>,
    /// Per side (left, right): measured wrist press force and its target (N; NaN: none), and
    /// the admittance offset of the pressing frame (m, positive away from the contact; NaN:
    /// not pressing).
    pub wrist_force: [[f64; 3]; 2],
    /// One per [`LogSetup::objects`].
    pub objects: Vec<ObjectState>,
    /// Contacts with their world-frame force, at most [`MAX_CONTACTS`] (keep the buffer's
    /// capacity: `clear` and `push`, so filling it allocates nothing).
    pub contacts: Vec<ContactForce>,
    /// IK targets (world): left and right pinch-site reference poses; `None`: not known.
    pub ik_targets: [Option<PoseW>; 2],
}

/// A task object's state as `/objects` logs it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectState {
    /// Centre in the torso's frame (m).
    pub in_torso: [f64; 3],
    /// Velocity relative to the torso, in its frame (m/s): the change of `in_torso` since the
    /// previous snapshot over the time between them (0 in the first).
    pub slip: [f64; 3],
    /// Angle of the object's z axis from the world vertical (deg).
    pub tilt_deg: f64,
    /// The bodies touching it, at most [`MAX_OBJECT_CONTACTS`] (keep the capacity: `clear`
    /// and `push`).
    pub contacts: Vec<BodyContact>,
}

/// The contacts between an object and one body, summed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyContact {
    /// Index into [`LogSetup::bodies`].
    pub body: usize,
    /// Contact points.
    pub points: u32,
    /// Sum of the normal forces (N).
    pub normal: f64,
    /// Magnitude of the summed friction force (N).
    pub friction: f64,
    /// Friction-cone use: the largest |friction| / (μ · normal) over the points (1: sliding).
    pub cone: f64,
}

/// One contact point and the force acting there (world frame, N).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    pub pos: [f64; 3],
    pub force: [f64; 3],
}

/// A world-frame pose: position and orientation w, x, y, z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseW {
    pub pos: [f64; 3],
    pub quat: [f64; 4],
}

/// Severity of an [`Event`] (maps to `foxglove.Log` INFO / WARNING / ERROR).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Level {
    Info,
    Warning,
    Error,
}

/// A discrete event written to `/events`.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Sim time in seconds.
    pub time: f64,
    pub level: Level,
    /// Short machine-friendly name, e.g. `"step_start"`.
    pub name: String,
    pub message: String,
}

/// Where events go: the MCAP log, or (experiments, tests) a list in memory.
pub trait EventSink {
    fn event(&mut self, ev: Event) -> Result<(), LogError>;
}

impl EventSink for McapLogger {
    fn event(&mut self, ev: Event) -> Result<(), LogError> {
        McapLogger::event(self, ev)
    }
}

impl EventSink for Vec<Event> {
    fn event(&mut self, ev: Event) -> Result<(), LogError> {
        self.push(ev);
        Ok(())
    }
}

/// What a finished log contains.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogStats {
    pub path: PathBuf,
    /// MCAP messages on all topics.
    pub messages: u64,
    pub snapshots: u64,
    pub events: u64,
    /// File size in bytes.
    pub bytes: u64,
}

/// Errors of the MCAP logger.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("MCAP error on {}: {source}", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("recovering {} into itself: name another output file", path.display())]
    RecoverIntoItself { path: PathBuf },
    #[error("{} is not an MCAP file: {source}", path.display())]
    NotMcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("encoding {what} failed: {message}")]
    Encode { what: &'static str, message: String },
    #[error("invalid log setup: {0}")]
    InvalidSetup(String),
    #[error("snapshot field {field} has {got} entries, the log setup expects {expected}")]
    SnapshotShape {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("the MCAP writer thread is gone (it failed earlier or panicked)")]
    WriterGone,
}

// Snapshots travel by value: boxing them would allocate on the simulation thread per log call
// (the pool recycles snapshots, not boxes); a 400-byte move through the channel is cheap.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Msg {
    Snapshot(Snapshot),
    Event(Event),
    TimeOffset(f64),
}

/// A channel of the log, as told to a [`Tap`].
#[derive(Debug, Clone, PartialEq)]
pub struct TapChannel {
    pub topic: String,
    /// `protobuf` or `json`.
    pub message_encoding: String,
    pub schema_name: String,
    /// `protobuf` (a binary FileDescriptorSet) or `jsonschema`.
    pub schema_encoding: String,
    pub schema: Vec<u8>,
}

/// Sees every message as it is written (on the writer thread, so it must not block for
/// long: a blocking tap stalls the log, and through its bounded queue the simulation).
pub trait Tap: Send {
    /// Called once, before any message, with every channel; `message`'s `channel` indexes it.
    fn channels(&mut self, channels: &[TapChannel]);
    /// One message: its channel, log time (ns since the Unix epoch) and encoded bytes.
    fn message(&mut self, channel: usize, log_time_ns: u64, data: &[u8]);
}

/// Sizes every snapshot must have.
#[derive(Debug, Clone, Copy)]
struct Dims {
    bodies: usize,
    joints: usize,
    touch: usize,
    tracked: usize,
    objects: usize,
}

impl Dims {
    fn new_snapshot(&self) -> Snapshot {
        Snapshot {
            time: 0.0,
            body_pos: vec![[0.0; 3]; self.bodies],
            body_quat: vec![[1.0, 0.0, 0.0, 0.0]; self.bodies],
            joint_pos: vec![0.0; self.joints],
            joint_vel: vec![0.0; self.joints],
            joint_torque: vec![0.0; self.joints],
            touch: vec![0.0; self.touch],
            base_velocity: [0.0; 3],
            base_command: [0.0; 3],
            tracking_error: vec![0.0; self.tracked],
            wrist_force: [[0.0, f64::NAN, f64::NAN]; 2],
            objects: (0..self.objects)
                .map(|_| ObjectState {
                    contacts: Vec::with_capacity(MAX_OBJECT_CONTACTS),
                    ..Default::default()
                })
                .collect(),
            contacts: Vec::with_capacity(MAX_CONTACTS),
            ik_targets: [None; 2],
        }
    }

    fn fit(&self, snap: &mut Snapshot) {
        snap.time = 0.0;
        snap.body_pos.resize(self.bodies, [0.0; 3]);
        snap.body_quat.resize(self.bodies, [1.0, 0.0, 0.0, 0.0]);
        snap.joint_pos.resize(self.joints, 0.0);
        snap.joint_vel.resize(self.joints, 0.0);
        snap.joint_torque.resize(self.joints, 0.0);
        snap.touch.resize(self.touch, 0.0);
        snap.tracking_error.resize(self.tracked, 0.0);
        snap.objects.resize_with(self.objects, || ObjectState {
            contacts: Vec::with_capacity(MAX_OBJECT_CONTACTS),
            ..Default::default()
        });
        for o in &mut snap.objects {
            o.contacts.clear();
        }
        snap.contacts.clear();
        snap.ik_targets = [None; 2];
    }

    fn check(&self, snap: &Snapshot) -> Result<(), LogError> {
        if snap.contacts.len() > MAX_CONTACTS {
            return Err(LogError::SnapshotShape {
                field: "contacts (at most)",
                expected: MAX_CONTACTS,
                got: snap.contacts.len(),
            });
        }
        if let Some(o) = snap
            .objects
            .iter()
            .find(|o| o.contacts.len() > MAX_OBJECT_CONTACTS)
        {
            return Err(LogError::SnapshotShape {
                field: "objects[].contacts (at most)",
                expected: MAX_OBJECT_CONTACTS,
                got: o.contacts.len(),
            });
        }
        let fields: [(&'static str, usize, usize); 8] = [
            ("body_pos", self.bodies, snap.body_pos.len()),
            ("body_quat", self.bodies, snap.body_quat.len()),
            ("joint_pos", self.joints, snap.joint_pos.len()),
            ("joint_vel", self.joints, snap.joint_vel.len()),
            ("joint_torque", self.joints, snap.joint_torque.len()),
            ("touch", self.touch, snap.touch.len()),
            ("tracking_error", self.tracked, snap.tracking_error.len()),
            ("objects", self.objects, snap.objects.len()),
        ];
        for (field, expected, got) in fields {
            if expected != got {
                return Err(LogError::SnapshotShape {
                    field,
                    expected,
                    got,
                });
            }
        }
        Ok(())
    }
}

/// Writes one run to an MCAP file from a dedicated writer thread.
///
/// Dropping it without [`McapLogger::finish`] (error path, panic unwinding) still drains the
/// queue and closes the file with its summary, so the file stays valid MCAP.
pub struct McapLogger {
    path: PathBuf,
    dims: Dims,
    tx: Option<SyncSender<Msg>>,
    recycled: Receiver<Snapshot>,
    /// Buffers not handed out yet.
    spare: Vec<Snapshot>,
    handle: Option<JoinHandle<Result<LogStats, LogError>>>,
}

impl std::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.path)
            .field("dims", &self.dims)
            .field("running", &self.handle.is_some())
            .finish_non_exhaustive()
    }
}

impl McapLogger {
    /// Creates the file (and its parent directories; an existing file is replaced), writes
    /// the header, schemas, channels and the `"wbhold"` metadata record, and spawns the
    /// writer thread. `/scene` is written once, at the time of the first logged message.
    pub fn create(path: &Path, setup: LogSetup) -> Result<McapLogger, LogError> {
        McapLogger::create_with_tap(path, setup, None)
    }

    /// [`McapLogger::create`] with a [`Tap`]: it is told the channels here (on the caller's
    /// thread) and then sees every message the writer thread writes.
    pub fn create_with_tap(
        path: &Path,
        setup: LogSetup,
        tap: Option<Box<dyn Tap>>,
    ) -> Result<McapLogger, LogError> {
        let dims = Dims {
            bodies: setup.bodies.len(),
            joints: setup.joints.len(),
            touch: setup.touch_sensors.len(),
            tracked: setup.tracked_joints.len(),
            objects: setup.objects.len(),
        };
        let state = writer::WriterState::open(path, setup, tap)?;
        let (tx, rx) = mpsc::sync_channel::<Msg>(CHANNEL_CAPACITY);
        let (recycle_tx, recycled) = mpsc::sync_channel::<Snapshot>(RETURN_CAPACITY);
        let handle = std::thread::Builder::new()
            .name("wbhold-mcap".to_string())
            .spawn(move || state.run(rx, recycle_tx))
            .map_err(|source| LogError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(McapLogger {
            path: path.to_path_buf(),
            dims,
            tx: Some(tx),
            recycled,
            spare: (0..POOL_SIZE).map(|_| dims.new_snapshot()).collect(),
            handle: Some(handle),
        })
    }

    /// Path of the file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Returns a snapshot buffer sized from the setup: one the writer thread has finished
    /// with, or one of a pool allocated by [`create`], so logging allocates nothing as long
    /// as every logged snapshot came from here. Its contents are stale (time is reset to 0):
    /// overwrite every field.
    ///
    /// [`create`]: McapLogger::create
    pub fn snapshot_buffer(&mut self) -> Snapshot {
        let mut snap = match self.recycled.try_recv() {
            Ok(snap) => snap,
            Err(_) => match self.spare.pop() {
                Some(snap) => snap,
                None => return self.dims.new_snapshot(),
            },
        };
        self.dims.fit(&mut snap);
        snap
    }

    /// Queues a snapshot for writing (blocks while the queue is full, so nothing is lost).
    pub fn log(&mut self, snap: Snapshot) -> Result<(), LogError> {
        self.dims.check(&snap)?;
        self.send(Msg::Snapshot(snap))
    }

    /// From now on, every message is stamped `epoch + offset + time` instead of
    /// `epoch + time` (e.g. after a reset restarted simulation time at 0). Ordered with the
    /// snapshots and events around it.
    pub fn set_time_offset(&mut self, offset_s: f64) -> Result<(), LogError> {
        self.send(Msg::TimeOffset(offset_s))
    }

    /// Queues an event for writing, after every snapshot logged before it.
    pub fn event(&mut self, ev: Event) -> Result<(), LogError> {
        self.send(Msg::Event(ev))
    }

    fn send(&mut self, msg: Msg) -> Result<(), LogError> {
        let Some(tx) = &self.tx else {
            return Err(LogError::WriterGone);
        };
        if tx.send(msg).is_ok() {
            return Ok(());
        }
        // The writer thread stopped early: report why, once.
        self.tx = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(Err(err))) => Err(err),
            _ => Err(LogError::WriterGone),
        }
    }

    /// Writes everything still queued, closes the MCAP (summary, statistics and indexes),
    /// joins the writer thread and returns what the file contains.
    pub fn finish(mut self) -> Result<LogStats, LogError> {
        self.tx = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            _ => Err(LogError::WriterGone),
        }
    }
}

impl Drop for McapLogger {
    fn drop(&mut self) {
        // Closing the channel makes the writer drain the queue and finish the file.
        self.tx = None;
        if let Some(handle) = self.handle.take() {
            match handle.join() {
                Ok(Ok(_)) => {}
                Ok(Err(err)) => eprintln!("wbhold-log: closing {}: {err}", self.path.display()),
                Err(_) => eprintln!(
                    "wbhold-log: MCAP writer thread for {} panicked",
                    self.path.display()
                ),
            }
        }
    }
}

/// Used by the writer to hand buffers back without ever blocking.
pub(crate) fn recycle(tx: &SyncSender<Snapshot>, snap: Snapshot) {
    // Full (the caller builds its own snapshots) or disconnected: just drop the buffer.
    let _: Result<(), TrySendError<Snapshot>> = tx.try_send(snap);
}
