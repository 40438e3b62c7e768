//! The bridge to the foxglove SDK's WebSocket server: the server's callbacks (validate, then
//! queue a command), the services, the log writer's tap and the forwarder thread that hands
//! logged messages to the SDK, and the SDK's own error reports.
use super::commands::{
    Command, Commands, Counters, TELEOP_TOPIC, parse_empty, parse_twist, parse_walk_request,
};
use foxglove::websocket::service::{Request, Service, ServiceSchema};
use foxglove::websocket::{ChannelView, Client, ClientChannel, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, SinkId};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use wbhold_log::{Level, Tap, TapChannel};

/// Capacity of the live queue between the log writer and the forwarder thread (messages).
pub(crate) const LIVE_CAPACITY: usize = 512;
/// Per-client message backlog of the SDK's server (messages; the oldest are dropped).
pub const CLIENT_BACKLOG: usize = 1024;

/// The server's callbacks: validate, then queue for the simulation thread.
pub(crate) struct Listener {
    pub(crate) commands: Commands,
    /// Clients that subscribed to `/scene` and must be sent the (already written) scene.
    pub(crate) scene_requests: SyncSender<SinkId>,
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
        self.commands
            .report(Level::Info, "client", "a client connected".into());
    }

    fn on_client_disconnect(&self) {
        self.commands
            .report(Level::Info, "client", "a client disconnected".into());
    }
}

/// A message for the forwarder thread.
pub(crate) enum Live {
    Channels(Vec<Arc<RawChannel>>),
    Data {
        channel: usize,
        time: u64,
        data: Vec<u8>,
    },
}

/// The log writer's tap: creates the live channels, then queues every message that has a
/// subscriber (and `/scene` always, to send it to clients that subscribe later).
pub(crate) struct LiveTap {
    pub(crate) ctx: Arc<Context>,
    pub(crate) tx: SyncSender<Live>,
    pub(crate) channels: Vec<Arc<RawChannel>>,
    pub(crate) scene: Option<usize>,
    pub(crate) counters: Arc<Counters>,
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
pub(crate) fn forward(
    rx: Receiver<Live>,
    scene_requests: Receiver<SinkId>,
    counters: Arc<Counters>,
) {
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
        let level = if record.level() == log::Level::Error {
            Level::Error
        } else {
            Level::Warning
        };
        let connection = connection_error_client(&message);
        if let Ok(sinks) = SDK_SINKS.lock() {
            for (_, c) in sinks.iter() {
                match connection {
                    // A client gone without closing: the SDK logs once per message still
                    // queued for it. Counted; reported once per client.
                    Some(client) => {
                        c.counters.connection_errors.fetch_add(1, Ordering::Relaxed);
                        if !c.counters.reports.first_for(client) {
                            continue;
                        }
                    }
                    None if level == Level::Error => {
                        c.counters.sdk_errors.fetch_add(1, Ordering::Relaxed);
                    }
                    None => {}
                }
                c.report(level, "client_error", format!("foxglove server: {message}"));
            }
        }
    }

    fn flush(&self) {}
}

/// The client of an SDK report about its connection failing (a send or receive error), e.g.
/// `Error sending message to client 127.0.0.1:4711: IO error: Broken pipe (os error 32)`.
fn connection_error_client(message: &str) -> Option<&str> {
    [
        "Error sending message to client ",
        "Error receiving from client ",
    ]
    .iter()
    .find_map(|p| message.strip_prefix(p))
    .and_then(|rest| rest.split(": ").next())
}

/// Registers a session for the SDK's reports; the returned id unregisters it.
pub(crate) fn register_sdk_sink(c: Commands) -> u64 {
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

pub(crate) fn unregister_sdk_sink(id: u64) {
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
pub(crate) fn services(commands: &Commands) -> Vec<Service> {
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
    let mut out = Vec::new();
    for (name, cmd) in TRIGGERS {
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
        Service::builder(SET_WALK, schema("wbhold.SetWalk", WALK_SCHEMA)).handler_fn(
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

/// The services without arguments, and the command each queues.
const TRIGGERS: [(&str, Command); 5] = [
    ("/start_task", Command::StartTask),
    ("/pause", Command::Pause),
    ("/resume", Command::Resume),
    ("/reset", Command::Reset),
    ("/stand", Command::Stand),
];

/// The service that sets a walk command (`{"vx", "vy", "yaw_rate"}`).
const SET_WALK: &str = "/set_walk";

/// Every service `wbhold serve` advertises (the shipped layout has a button for each).
pub fn service_names() -> Vec<&'static str> {
    TRIGGERS
        .iter()
        .map(|(name, _)| *name)
        .chain([SET_WALK])
        .collect()
}
