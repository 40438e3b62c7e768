//! What clients may ask of a `wbhold serve` session: the commands, their validation, and the
//! bounded channel that takes them to the simulation thread without ever blocking a callback.
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::time::{Duration, Instant};

use super::reports::{Admit, REPORTS_PER_WINDOW, Reports};
use wbhold_log::Level;

/// The topic the Teleop panel publishes on.
pub const TELEOP_TOPIC: &str = "/cmd_vel";
/// A Teleop command holds this long (wall time) unless renewed; then the robot stops.
pub const TELEOP_TIMEOUT: Duration = Duration::from_millis(500);
/// Capacity of the command channel from server callbacks to the simulation thread.
pub(crate) const COMMAND_CAPACITY: usize = 64;
/// Largest walking command accepted from clients (|vx| m/s, |vy| m/s, |yaw rate| rad/s).
const MAX_COMMAND: [f64; 3] = [1.5, 1.0, 2.0];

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
pub(crate) struct Counters {
    /// Messages handed to the SDK.
    pub(crate) live_sent: AtomicU64,
    /// Messages dropped because the live queue was full.
    pub(crate) live_dropped: AtomicU64,
    /// Client messages and service calls rejected as malformed or invalid.
    pub(crate) rejected: AtomicU64,
    /// Commands dropped because the command channel was full.
    pub(crate) commands_dropped: AtomicU64,
    /// Errors the SDK reported about client messages (protocol-level garbage).
    pub(crate) sdk_errors: AtomicU64,
    /// Send and receive errors on clients' connections (a client gone without closing).
    pub(crate) connection_errors: AtomicU64,
    /// Notes for `/events` lost because the command channel was full.
    pub(crate) notes_dropped: AtomicU64,
    pub(crate) clients_connected: AtomicU64,
    /// The rate limit on reports (stderr and `/events`).
    pub(crate) reports: Reports,
}

/// Hands messages to the simulation thread without ever blocking.
#[derive(Clone)]
pub(crate) struct Commands {
    pub(crate) tx: SyncSender<Command>,
    pub(crate) counters: Arc<Counters>,
}

impl Commands {
    pub(crate) fn push(&self, cmd: Command) -> bool {
        let note = matches!(cmd, Command::Note { .. });
        match self.tx.try_send(cmd) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                let counter = if note {
                    &self.counters.notes_dropped
                } else {
                    &self.counters.commands_dropped
                };
                counter.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// A report for `/events` (and stderr, unless `Info`), within the rate limit: beyond it
    /// the report is only counted, and the next one that goes out says how many were not.
    pub(crate) fn report(&self, level: Level, name: &str, message: String) {
        let after = match self.counters.reports.admit(Instant::now()) {
            Admit::Suppress => return,
            Admit::Report { after } => after,
        };
        let message = if after > 0 {
            format!(
                "{message} (and {after} reports not shown before it: more than \
                 {REPORTS_PER_WINDOW} a second)"
            )
        } else {
            message
        };
        self.push(Command::Note {
            level,
            name: name.into(),
            message,
        });
    }

    /// A malformed or invalid client request: counted, reported on stderr and `/events`.
    pub(crate) fn reject(&self, what: &str, why: &str) {
        self.counters.rejected.fetch_add(1, Ordering::Relaxed);
        self.report(
            Level::Error,
            "client_error",
            format!("rejected {what}: {why}"),
        );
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

/// An empty request: nothing, or a JSON object without keys.
pub(crate) fn parse_empty(payload: &[u8]) -> Result<(), String> {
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
