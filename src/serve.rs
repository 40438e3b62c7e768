//! `wbhold serve`: the simulation paced to real time (× a rate), streamed live over Foxglove's
//! WebSocket protocol (the foxglove SDK's server) while the MCAP log is recorded, and steered by
//! clients: a walking velocity on a client-published topic (the Teleop panel's
//! `geometry_msgs/Twist` JSON on `/cmd_vel`) and services (start the task, pause, resume, reset,
//! stand, set the walk command).
//!
//! Threads: the simulation thread owns the world and runs [`Runner`] one tick at a time; the log
//! writer thread encodes every message once, writes it to the MCAP and hands it to a [`Tap`]
//! that queues it (bounded, dropped and counted when full) for a forwarder thread, which gives it
//! to the SDK; the SDK keeps a bounded queue per client and drops a slow client's oldest
//! messages. Server callbacks only validate a request and push a [`Command`] into a bounded
//! channel the simulation thread drains between ticks, so no client can block the 1 kHz loop.
use crate::run::{RunError, Runner, StopReason, default_mcap_path};
use crate::sequencer::Sequencer;
use foxglove::websocket::service::{Request, Service, ServiceSchema};
use foxglove::websocket::{Capability, ChannelView, Client, ClientChannel, ServerListener};
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, SinkId, WebSocketServer,
    WebSocketServerHandle,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use wbhold_log::{Event, Level, Tap, TapChannel};
use wbhold_task::{PolicyName, TaskFile};

/// The topic the Teleop panel publishes on.
pub const TELEOP_TOPIC: &str = "/cmd_vel";
/// A Teleop command holds this long (wall time) unless renewed; then the robot stops.
pub const TELEOP_TIMEOUT: Duration = Duration::from_millis(500);
/// Capacity of the command channel from server callbacks to the simulation thread.
const COMMAND_CAPACITY: usize = 64;
/// Capacity of the live queue between the log writer and the forwarder thread (messages).
const LIVE_CAPACITY: usize = 512;
/// Per-client message backlog of the SDK's server (messages; the oldest are dropped).
const CLIENT_BACKLOG: usize = 1024;
/// How long stopping waits for the server's connections to close.
const SHUTDOWN_WAIT: Duration = Duration::from_secs(2);
/// Largest walking command accepted from clients (|vx| m/s, |vy| m/s, |yaw rate| rad/s).
const MAX_COMMAND: [f64; 3] = [1.5, 1.0, 2.0];
/// Served when no task is given: the robot standing on an open floor.
const DEFAULT_TASK: &str = r#"
[task]
name = "serve"
description = "G1 standing on an open floor, steered live"

[robot]
body = "g1_29dof"
end_effector = "robotiq_2f85"
base_pos = [0.0, 0.0, 0.793]
base_yaw_deg = 0.0

[sim]
timestep = 0.001
seed = 0
log_rate_hz = 100

[[steps]]
kind = "hold"
duration = 1.0
"#;

/// Errors of `wbhold serve` (the CLI wraps them with anyhow).
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("the Foxglove WebSocket server: {0}")]
    Server(String),
    #[error("{0}")]
    Task(String),
    #[error("invalid option: {0}")]
    Option(String),
}

/// Options of `wbhold serve`.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The task to serve; `None`: stand on an open floor.
    pub task_path: Option<PathBuf>,
    /// Address to bind (default 127.0.0.1) and port (0 picks a free one).
    pub host: String,
    pub port: u16,
    /// Simulated seconds per wall-clock second.
    pub rate: f64,
    /// MCAP output; `None` picks `runs/<task>-<time>.mcap`.
    pub mcap: Option<PathBuf>,
    /// Set asynchronously (Ctrl-C, SIGTERM) to stop cleanly.
    pub stop: Arc<AtomicBool>,
}

/// What a client asked for, validated, waiting for the simulation thread.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Walk at (vx, vy, yaw rate); `teleop`: expires after [`TELEOP_TIMEOUT`] unless renewed.
    Walk {
        cmd: [f64; 3],
        teleop: bool,
    },
    /// The standing controller takes the legs.
    Stand,
    /// Reset and run the task's steps from the start.
    StartTask,
    Pause,
    Resume,
    /// A fresh world (the task's initial state), idle.
    Reset,
    /// Something to write to `/events` (a rejected message, a client coming or going).
    Note {
        level: Level,
        name: String,
        message: String,
    },
}

/// Counters shared by the callbacks, the tap, the forwarder and the simulation thread.
#[derive(Debug, Default)]
struct Counters {
    /// Messages handed to the SDK.
    live_sent: AtomicU64,
    /// Messages dropped because the live queue was full.
    live_dropped: AtomicU64,
    /// Client messages and service calls rejected as malformed or invalid.
    rejected: AtomicU64,
    /// Commands dropped because the command channel was full.
    commands_dropped: AtomicU64,
    /// Errors the SDK reported about client messages (protocol-level garbage).
    sdk_errors: AtomicU64,
    clients_connected: AtomicU64,
}

/// How a serve session ended.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ServeSummary {
    pub task: String,
    /// Simulated seconds in all (over resets).
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub commands_applied: u64,
    pub commands_rejected: u64,
    /// Commands lost because the simulation thread's queue was full.
    pub commands_dropped: u64,
    /// Protocol errors the SDK reported (in a process serving several sessions, every
    /// session hears of them: the SDK does not say whose client it was).
    pub sdk_errors: u64,
    pub clients_connected: u64,
    /// Messages handed to the WebSocket server, and those dropped before it (full live queue).
    pub live_messages: u64,
    pub live_dropped: u64,
    pub mcap: String,
    pub mcap_messages: u64,
}

impl ServeSummary {
    /// One screen of text.
    pub fn render(&self) -> String {
        format!(
            "serve `{}`: {:.1} s simulated in {:.1} s wall\n\
             commands: {} applied, {} rejected, {} dropped (queue full); protocol errors: {}; \
             clients connected: {}\n\
             live: {} messages sent, {} dropped (live queue full; the server also drops a slow \
             client's oldest messages beyond {CLIENT_BACKLOG})\n\
             mcap: {} ({} messages)\n",
            self.task,
            self.sim_time_s,
            self.wall_time_s,
            self.commands_applied,
            self.commands_rejected,
            self.commands_dropped,
            self.sdk_errors,
            self.clients_connected,
            self.live_messages,
            self.live_dropped,
            self.mcap,
            self.mcap_messages
        )
    }
}

/// Hands messages to the simulation thread without ever blocking.
#[derive(Clone)]
struct Commands {
    tx: SyncSender<Command>,
    counters: Arc<Counters>,
}

impl Commands {
    fn push(&self, cmd: Command) -> bool {
        match self.tx.try_send(cmd) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.counters
                    .commands_dropped
                    .fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// A malformed or invalid client request: counted, reported on stderr and `/events`.
    fn reject(&self, what: &str, why: &str) {
        self.counters.rejected.fetch_add(1, Ordering::Relaxed);
        let message = format!("rejected {what}: {why}");
        eprintln!("wbhold serve: {message}");
        self.push(Command::Note {
            level: Level::Error,
            name: "client_error".into(),
            message,
        });
    }
}

/// Parses a `geometry_msgs/Twist`-shaped JSON message into (vx, vy, yaw rate).
pub fn parse_twist(payload: &[u8]) -> Result<[f64; 3], String> {
    let v: serde_json::Value =
        serde_json::from_slice(payload).map_err(|e| format!("not JSON: {e}"))?;
    let part = |key: &str, axis: &str| -> Result<f64, String> {
        let obj = v
            .get(key)
            .and_then(|o| o.as_object())
            .ok_or_else(|| format!("missing object `{key}`"))?;
        match obj.get(axis) {
            None => Ok(0.0),
            Some(x) => x
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{key}.{axis}` is not a finite number")),
        }
    };
    let cmd = [
        part("linear", "x")?,
        part("linear", "y")?,
        part("angular", "z")?,
    ];
    check_command(cmd)?;
    Ok(cmd)
}

/// Parses the `set_walk` service's JSON request `{"vx", "vy", "yaw_rate"}` (missing: 0).
pub fn parse_walk_request(payload: &[u8]) -> Result<[f64; 3], String> {
    let v: serde_json::Value =
        serde_json::from_slice(payload).map_err(|e| format!("not JSON: {e}"))?;
    let obj = v.as_object().ok_or("the request is not a JSON object")?;
    for key in obj.keys() {
        if !["vx", "vy", "yaw_rate"].contains(&key.as_str()) {
            return Err(format!("unknown key `{key}`; allowed: vx, vy, yaw_rate"));
        }
    }
    let get = |key: &str| -> Result<f64, String> {
        match obj.get(key) {
            None => Ok(0.0),
            Some(x) => x
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{key}` is not a finite number")),
        }
    };
    let cmd = [get("vx")?, get("vy")?, get("yaw_rate")?];
    check_command(cmd)?;
    Ok(cmd)
}

fn check_command(cmd: [f64; 3]) -> Result<(), String> {
    for ((v, max), name) in cmd.iter().zip(MAX_COMMAND).zip(["vx", "vy", "yaw_rate"]) {
        if v.abs() > max {
            return Err(format!("{name} = {v} is outside [-{max}, {max}]"));
        }
    }
    Ok(())
}

/// The server's callbacks: validate, then queue for the simulation thread.
struct Listener {
    commands: Commands,
    /// Clients that subscribed to `/scene` and must be sent the (already written) scene.
    scene_requests: SyncSender<SinkId>,
}

impl ServerListener for Listener {
    fn on_message_data(&self, _client: Client, channel: &ClientChannel, payload: &[u8]) {
        let what = format!("message on {}", channel.topic);
        if channel.topic != TELEOP_TOPIC {
            self.commands
                .reject(&what, &format!("the server only reads {TELEOP_TOPIC}"));
            return;
        }
        if channel.encoding != "json" {
            self.commands.reject(
                &what,
                &format!("encoding `{}`; only json is read", channel.encoding),
            );
            return;
        }
        match parse_twist(payload) {
            Ok(cmd) => {
                self.commands.push(Command::Walk { cmd, teleop: true });
            }
            Err(why) => self.commands.reject(&what, &why),
        }
    }

    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if channel.topic() == "/scene"
            && let Some(sink) = client.sink_id()
        {
            let _ = self.scene_requests.try_send(sink);
        }
    }

    fn on_client_connect(&self) {
        self.commands
            .counters
            .clients_connected
            .fetch_add(1, Ordering::Relaxed);
        self.commands.push(Command::Note {
            level: Level::Info,
            name: "client".into(),
            message: "a client connected".into(),
        });
    }

    fn on_client_disconnect(&self) {
        self.commands.push(Command::Note {
            level: Level::Info,
            name: "client".into(),
            message: "a client disconnected".into(),
        });
    }
}

/// A message for the forwarder thread.
enum Live {
    Channels(Vec<Arc<RawChannel>>),
    Data {
        channel: usize,
        time: u64,
        data: Vec<u8>,
    },
}

/// The log writer's tap: creates the live channels, then queues every message that has a
/// subscriber (and `/scene` always, to send it to clients that subscribe later).
struct LiveTap {
    ctx: Arc<Context>,
    tx: SyncSender<Live>,
    channels: Vec<Arc<RawChannel>>,
    scene: Option<usize>,
    counters: Arc<Counters>,
}

impl Tap for LiveTap {
    fn channels(&mut self, channels: &[TapChannel]) {
        for (i, c) in channels.iter().enumerate() {
            let built = ChannelBuilder::new(c.topic.clone())
                .context(&self.ctx)
                .message_encoding(c.message_encoding.clone())
                .schema(Schema::new(
                    c.schema_name.clone(),
                    c.schema_encoding.clone(),
                    c.schema.clone(),
                ))
                .build_raw();
            match built {
                Ok(ch) => {
                    if c.topic == "/scene" {
                        self.scene = Some(i);
                    }
                    self.channels.push(ch);
                }
                Err(e) => {
                    eprintln!("wbhold serve: cannot stream {}: {e}", c.topic);
                    return;
                }
            }
        }
        let _ = self.tx.send(Live::Channels(self.channels.clone()));
    }

    fn message(&mut self, channel: usize, log_time_ns: u64, data: &[u8]) {
        let Some(ch) = self.channels.get(channel) else {
            return;
        };
        let live = Live::Data {
            channel,
            time: log_time_ns,
            data: data.to_vec(),
        };
        if self.scene == Some(channel) {
            // Once per session and needed by every later client: never dropped.
            let _ = self.tx.send(live);
            return;
        }
        if !ch.has_sinks() {
            return;
        }
        if self.tx.try_send(live).is_err() {
            self.counters.live_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The forwarder thread: gives queued messages to the SDK and sends the scene to late
/// subscribers.
fn forward(rx: Receiver<Live>, scene_requests: Receiver<SinkId>, counters: Arc<Counters>) {
    let mut channels: Vec<Arc<RawChannel>> = Vec::new();
    let mut scene: Option<(usize, u64, Vec<u8>)> = None;
    // (sink, first asked): the SDK may register a subscription just after telling us.
    let mut pending: Vec<(SinkId, Instant)> = Vec::new();
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(Live::Channels(c)) => channels = c,
            Ok(Live::Data {
                channel,
                time,
                data,
            }) => {
                if let Some(ch) = channels.get(channel) {
                    ch.log_with_meta(&data, PartialMetadata::with_log_time(time));
                    counters.live_sent.fetch_add(1, Ordering::Relaxed);
                    if ch.topic() == "/scene" {
                        scene = Some((channel, time, data));
                        // Everyone subscribed now just got it.
                        pending.clear();
                        while scene_requests.try_recv().is_ok() {}
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return,
        }
        while let Ok(sink) = scene_requests.try_recv() {
            pending.push((sink, Instant::now()));
        }
        if let Some((i, time, data)) = &scene
            && let Some(ch) = channels.get(*i)
        {
            // Give the SDK a moment to register the subscription, then send.
            pending.retain(|(sink, asked)| {
                if asked.elapsed() < Duration::from_millis(100) {
                    return true;
                }
                ch.log_with_meta_to_sink(data, PartialMetadata::with_log_time(*time), Some(*sink));
                counters.live_sent.fetch_add(1, Ordering::Relaxed);
                false
            });
        }
    }
}

/// Forwards the SDK's own error reports (it logs through `tracing`'s `log` bridge: e.g. an
/// unparsable protocol message or data on an unknown channel id) to every running session's
/// `/events` and to stderr.
struct SdkLog;

type SdkSinks = Mutex<Vec<(u64, Commands)>>;
static SDK_SINKS: SdkSinks = Mutex::new(Vec::new());
static SDK_LOG: SdkLog = SdkLog;
static SDK_SINK_ID: AtomicU64 = AtomicU64::new(0);

impl log::Log for SdkLog {
    fn enabled(&self, meta: &log::Metadata) -> bool {
        meta.level() <= log::Level::Warn && meta.target().starts_with("foxglove")
    }

    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let message = format!("{}", record.args());
        eprintln!("wbhold serve: foxglove server: {message}");
        let level = if record.level() == log::Level::Error {
            Level::Error
        } else {
            Level::Warning
        };
        if let Ok(sinks) = SDK_SINKS.lock() {
            for (_, c) in sinks.iter() {
                if level == Level::Error {
                    c.counters.sdk_errors.fetch_add(1, Ordering::Relaxed);
                }
                c.push(Command::Note {
                    level,
                    name: "client_error".into(),
                    message: format!("foxglove server: {message}"),
                });
            }
        }
    }

    fn flush(&self) {}
}

/// Registers a session for the SDK's reports; the returned id unregisters it.
fn register_sdk_sink(c: Commands) -> u64 {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        // Another logger may already be installed (an embedding program): then it gets them.
        if log::set_logger(&SDK_LOG).is_ok() {
            log::set_max_level(log::LevelFilter::Warn);
        }
    });
    let id = SDK_SINK_ID.fetch_add(1, Ordering::Relaxed);
    if let Ok(mut sinks) = SDK_SINKS.lock() {
        sinks.push((id, c));
    }
    id
}

fn unregister_sdk_sink(id: u64) {
    if let Ok(mut sinks) = SDK_SINKS.lock() {
        sinks.retain(|(i, _)| *i != id);
    }
}

const TRIGGER_SCHEMA: &str =
    r#"{"type": "object", "properties": {}, "additionalProperties": false}"#;
const WALK_SCHEMA: &str = r#"{"type": "object", "properties": {
  "vx": {"type": "number", "description": "forward [m/s]"},
  "vy": {"type": "number", "description": "left [m/s]"},
  "yaw_rate": {"type": "number", "description": "[rad/s]"}}, "additionalProperties": false}"#;
const RESPONSE_SCHEMA: &str = r#"{"type": "object", "properties": {
  "ok": {"type": "boolean"}, "message": {"type": "string"}}}"#;

/// The services: `/start_task`, `/pause`, `/resume`, `/reset`, `/stand` (empty JSON object
/// requests) and `/set_walk` (`{"vx", "vy", "yaw_rate"}`). Each answers `{"ok": true,
/// "message"}` once the command is queued, or fails with the reason.
fn services(commands: &Commands) -> Vec<Service> {
    let schema = |name: &str, request: &'static str| {
        ServiceSchema::new(name)
            .with_request(
                "json",
                Schema::new(format!("{name}.Request"), "jsonschema", request.as_bytes()),
            )
            .with_response(
                "json",
                Schema::new(
                    "wbhold.ServiceResponse",
                    "jsonschema",
                    RESPONSE_SCHEMA.as_bytes(),
                ),
            )
    };
    let triggers: [(&str, Command); 5] = [
        ("/start_task", Command::StartTask),
        ("/pause", Command::Pause),
        ("/resume", Command::Resume),
        ("/reset", Command::Reset),
        ("/stand", Command::Stand),
    ];
    let mut out = Vec::new();
    for (name, cmd) in triggers {
        let c = commands.clone();
        let service = name.to_string();
        out.push(
            Service::builder(name, schema("wbhold.Trigger", TRIGGER_SCHEMA)).handler_fn(
                move |req: Request| -> Result<Vec<u8>, String> {
                    let what = format!("call of {service}");
                    if let Err(why) = parse_empty(req.payload()) {
                        c.reject(&what, &why);
                        return Err(why);
                    }
                    queue(&c, cmd.clone(), &service)
                },
            ),
        );
    }
    let c = commands.clone();
    out.push(
        Service::builder("/set_walk", schema("wbhold.SetWalk", WALK_SCHEMA)).handler_fn(
            move |req: Request| -> Result<Vec<u8>, String> {
                match parse_walk_request(req.payload()) {
                    Ok(cmd) => queue(&c, Command::Walk { cmd, teleop: false }, "/set_walk"),
                    Err(why) => {
                        c.reject("call of /set_walk", &why);
                        Err(why)
                    }
                }
            },
        ),
    );
    out
}

/// An empty request: nothing, or a JSON object without keys.
fn parse_empty(payload: &[u8]) -> Result<(), String> {
    if payload.iter().all(u8::is_ascii_whitespace) {
        return Ok(());
    }
    let v: serde_json::Value =
        serde_json::from_slice(payload).map_err(|e| format!("not JSON: {e}"))?;
    match v.as_object() {
        Some(o) if o.is_empty() => Ok(()),
        Some(_) => Err("this service takes no arguments (send {})".into()),
        None => Err("the request is not a JSON object".into()),
    }
}

fn queue(c: &Commands, cmd: Command, service: &str) -> Result<Vec<u8>, String> {
    if c.push(cmd) {
        Ok(
            serde_json::json!({"ok": true, "message": format!("{service} queued")})
                .to_string()
                .into_bytes(),
        )
    } else {
        Err("busy: the simulation's command queue is full, try again".into())
    }
}

/// Whether the simulation advances.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Running,
    /// Paused by a client, or after a fall or an unstable step (then only a reset helps).
    Paused,
}

/// A running `wbhold serve` session (see the module documentation).
pub struct Serve {
    task: TaskFile,
    /// The served task without steps (what a reset starts from).
    idle: TaskFile,
    opts: ServeOptions,
    runner: Runner,
    server: Option<WebSocketServerHandle>,
    commands: Receiver<Command>,
    counters: Arc<Counters>,
    forwarder: Option<JoinHandle<()>>,
    sdk_sink: u64,
    port: u16,
}

impl Serve {
    /// Parses the task, starts the WebSocket server (the port is bound when this returns),
    /// builds the world and opens the MCAP log.
    pub fn start(opts: ServeOptions) -> Result<Serve, ServeError> {
        if !(opts.rate.is_finite() && opts.rate > 0.0 && opts.rate <= 100.0) {
            return Err(ServeError::Option(format!(
                "--rate must be in (0, 100], got {}",
                opts.rate
            )));
        }
        let task = match &opts.task_path {
            Some(p) => {
                wbhold_task::parse_task_file(p).map_err(|e| ServeError::Task(e.to_string()))?
            }
            None => {
                let mut t = wbhold_task::parse_task_str(
                    DEFAULT_TASK,
                    std::path::Path::new("<serve default>"),
                )
                .map_err(|e| ServeError::Task(e.to_string()))?;
                t.steps.clear();
                t
            }
        };
        let mut idle = task.clone();
        idle.steps.clear();

        let counters = Arc::new(Counters::default());
        let (cmd_tx, cmd_rx) = mpsc::sync_channel(COMMAND_CAPACITY);
        let commands = Commands {
            tx: cmd_tx,
            counters: counters.clone(),
        };
        let (scene_tx, scene_rx) = mpsc::sync_channel(64);
        let ctx = Context::new();
        let server = WebSocketServer::new()
            .name(format!("wbhold {}", task.task.name))
            .bind(opts.host.clone(), opts.port)
            .context(&ctx)
            .capabilities([Capability::ClientPublish])
            .supported_encodings(["json"])
            .message_backlog_size(CLIENT_BACKLOG)
            .services(services(&commands))
            .listener(Arc::new(Listener {
                commands: commands.clone(),
                scene_requests: scene_tx,
            }))
            .start_blocking()
            .map_err(|e| ServeError::Server(e.to_string()))?;
        let port = server.port();
        let sdk_sink = register_sdk_sink(commands.clone());

        let (live_tx, live_rx) = mpsc::sync_channel(LIVE_CAPACITY);
        let fwd_counters = counters.clone();
        let forwarder = std::thread::Builder::new()
            .name("wbhold-live".into())
            .spawn(move || forward(live_rx, scene_rx, fwd_counters))
            .map_err(|e| ServeError::Server(format!("starting the forwarder thread: {e}")))?;
        let tap = LiveTap {
            ctx,
            tx: live_tx,
            channels: Vec::new(),
            scene: None,
            counters: counters.clone(),
        };
        let mcap = opts
            .mcap
            .clone()
            .unwrap_or_else(|| default_mcap_path(&task.task.name));
        let runner = match Runner::new(&task, task.sim.seed, &mcap, Some(Box::new(tap))) {
            Ok(r) => r,
            Err(e) => {
                unregister_sdk_sink(sdk_sink);
                server.stop().detach_all();
                return Err(e.into());
            }
        };
        Ok(Serve {
            task,
            idle,
            opts,
            runner,
            server: Some(server),
            commands: cmd_rx,
            counters,
            forwarder: Some(forwarder),
            sdk_sink,
            port,
        })
    }

    /// The bound port.
    pub fn port(&self) -> u16 {
        self.port
    }

    fn note(&mut self, level: Level, name: &str, message: String) -> Result<(), RunError> {
        if level != Level::Info {
            eprintln!("wbhold serve: {message}");
        }
        self.runner.logger.event(Event {
            time: self.runner.world.sim.time(),
            level,
            name: name.into(),
            message,
        })?;
        Ok(())
    }

    /// A fresh world of `task` (its steps run from now); log times continue.
    fn reset_to(&mut self, with_steps: bool, offset: &mut f64) -> Result<(), RunError> {
        let reason = "reset by a client";
        self.runner
            .seq
            .abort(&self.runner.world, &mut self.runner.logger, reason)?;
        *offset += self.runner.world.sim.time();
        self.runner.logger.set_time_offset(*offset)?;
        let task = if with_steps { &self.task } else { &self.idle };
        let task = task.clone();
        self.runner.reset(&task)
    }

    /// Runs until the stop flag is set; then finalises the MCAP and stops the server.
    pub fn run(mut self) -> Result<ServeSummary, ServeError> {
        let wall = Instant::now();
        let mut applied = 0u64;
        let mut offset = 0.0f64;
        let mut mode = Mode::Running;
        let mut teleop_until: Option<Instant> = None;
        let mut last_busy_note: Option<Instant> = None;
        // Pacing: simulated time since `anchor_sim` runs `rate` times the wall time since
        // `anchor_wall`; re-anchored after pauses, resets and when far behind.
        let mut anchor_wall = Instant::now();
        let mut anchor_sim = self.runner.world.sim.time();
        let rate = self.opts.rate;
        self.note(
            Level::Info,
            "serve",
            format!(
                "serving `{}` on ws://{}:{} at {rate}x real time",
                self.task.task.name, self.opts.host, self.port
            ),
        )?;

        let result: Result<(), RunError> = (|| {
            while !self.opts.stop.load(Ordering::Relaxed) {
                // Commands, between ticks.
                while let Ok(cmd) = self.commands.try_recv() {
                    let running_task = self.runner.seq.current().is_some();
                    match cmd {
                        Command::Note {
                            level,
                            name,
                            message,
                        } => self.note(level, &name, message)?,
                        Command::Walk { cmd, teleop } => {
                            if running_task {
                                self.counters.rejected.fetch_add(1, Ordering::Relaxed);
                                if last_busy_note
                                    .is_none_or(|t| t.elapsed() > Duration::from_secs(1))
                                {
                                    last_busy_note = Some(Instant::now());
                                    self.note(
                                        Level::Warning,
                                        "client_error",
                                        "rejected a walk command: a task step is running \
                                         (call /reset or wait for the task to end)"
                                            .into(),
                                    )?;
                                }
                                continue;
                            }
                            match self.runner.world.set_walk_command(
                                PolicyName::Homie,
                                cmd[0],
                                cmd[1],
                                cmd[2],
                            ) {
                                Ok(()) => {
                                    applied += 1;
                                    teleop_until = teleop.then(|| Instant::now() + TELEOP_TIMEOUT);
                                    if !teleop {
                                        self.note(
                                            Level::Info,
                                            "command",
                                            format!(
                                                "walk vx {} vy {} yaw rate {}",
                                                cmd[0], cmd[1], cmd[2]
                                            ),
                                        )?;
                                    }
                                }
                                Err(e) => {
                                    self.counters.rejected.fetch_add(1, Ordering::Relaxed);
                                    self.note(
                                        Level::Error,
                                        "client_error",
                                        format!("rejected a walk command: {e}"),
                                    )?;
                                }
                            }
                        }
                        Command::Stand => {
                            applied += 1;
                            teleop_until = None;
                            self.runner.world.stand();
                            self.note(Level::Info, "command", "stand".into())?;
                        }
                        Command::Pause => {
                            applied += 1;
                            mode = Mode::Paused;
                            self.note(Level::Info, "command", "paused".into())?;
                        }
                        Command::Resume => {
                            applied += 1;
                            if self.runner.fell {
                                self.note(
                                    Level::Warning,
                                    "command",
                                    "not resumed: the robot fell; call /reset".into(),
                                )?;
                            } else {
                                mode = Mode::Running;
                                self.note(Level::Info, "command", "resumed".into())?;
                            }
                        }
                        Command::Reset | Command::StartTask => {
                            applied += 1;
                            let steps = cmd == Command::StartTask;
                            self.reset_to(steps, &mut offset)?;
                            teleop_until = None;
                            mode = Mode::Running;
                            let what = if steps {
                                format!("task `{}` started", self.task.task.name)
                            } else {
                                "reset".to_string()
                            };
                            self.note(Level::Info, "command", what)?;
                        }
                    }
                    anchor_wall = Instant::now();
                    anchor_sim = self.runner.world.sim.time();
                }

                if mode == Mode::Paused {
                    std::thread::sleep(Duration::from_millis(5));
                    anchor_wall = Instant::now();
                    anchor_sim = self.runner.world.sim.time();
                    continue;
                }
                if teleop_until.is_some_and(|t| Instant::now() > t) {
                    teleop_until = None;
                    self.runner.world.hold_still()?;
                }

                if let Some(reason) = self.runner.step(true, false)? {
                    // The task's steps are over (they failed, or the robot fell).
                    self.runner.seq = Sequencer::new(&[]);
                    let stuck = matches!(reason, StopReason::Fell | StopReason::Unstable(_));
                    let message = if stuck {
                        mode = Mode::Paused;
                        format!("{}: paused; call /reset", reason.label())
                    } else {
                        format!("task ended: {}; standing", reason.label())
                    };
                    self.note(Level::Error, "failure", message)?;
                }

                // Pacing.
                let sim_ahead = (self.runner.world.sim.time() - anchor_sim) / rate;
                let wall_s = anchor_wall.elapsed().as_secs_f64();
                if sim_ahead > wall_s + 0.002 {
                    std::thread::sleep(Duration::from_secs_f64(sim_ahead - wall_s));
                } else if wall_s - sim_ahead > 0.25 {
                    // Far behind (a slow machine): do not race to catch up.
                    anchor_wall = Instant::now();
                    anchor_sim = self.runner.world.sim.time();
                }
            }
            Ok(())
        })();

        let sim_time = offset + self.runner.world.sim.time();
        let result = result.and_then(|()| {
            // A step still running ends here (failed: it was cut off).
            self.runner
                .seq
                .abort(&self.runner.world, &mut self.runner.logger, "serve stopped")?;
            self.note(Level::Info, "serve", "stopped".into())
        });
        let Serve {
            runner,
            server,
            forwarder,
            counters,
            sdk_sink,
            task,
            ..
        } = self;
        unregister_sdk_sink(sdk_sink);
        let end = runner.finish(&StopReason::Completed, result);
        // The tap (and with it the live queue) is gone once the log is closed.
        if let Some(f) = forwarder {
            let _ = f.join();
        }
        if let Some(s) = server {
            // Bounded: a client that stopped reading can keep its connection task busy.
            let shutdown = s.stop();
            let (done_tx, done_rx) = mpsc::channel();
            let waiter = std::thread::Builder::new()
                .name("wbhold-ws-stop".into())
                .spawn(move || {
                    shutdown.wait_blocking();
                    let _ = done_tx.send(());
                });
            if waiter.is_ok() && done_rx.recv_timeout(SHUTDOWN_WAIT).is_err() {
                eprintln!(
                    "wbhold serve: a client did not disconnect within {} s; leaving it",
                    SHUTDOWN_WAIT.as_secs()
                );
            }
        }
        let end = end?;
        Ok(ServeSummary {
            task: task.task.name.clone(),
            sim_time_s: sim_time,
            wall_time_s: wall.elapsed().as_secs_f64(),
            commands_applied: applied,
            commands_rejected: counters.rejected.load(Ordering::Relaxed),
            commands_dropped: counters.commands_dropped.load(Ordering::Relaxed),
            sdk_errors: counters.sdk_errors.load(Ordering::Relaxed),
            clients_connected: counters.clients_connected.load(Ordering::Relaxed),
            live_messages: counters.live_sent.load(Ordering::Relaxed),
            live_dropped: counters.live_dropped.load(Ordering::Relaxed),
            mcap: end.stats.path.display().to_string(),
            mcap_messages: end.stats.messages,
        })
    }
}
