//! `wbhold serve`: the simulation paced to real time (× a rate), streamed live over Foxglove's
//! WebSocket protocol (the foxglove SDK's server) while the MCAP log is recorded, and steered by
//! clients: a walking velocity on a client-published topic (the Teleop panel's
//! `geometry_msgs/Twist` JSON on `/cmd_vel`) and services (start the task, pause, resume, reset,
//! stand, set the walk command).
//!
//! Threads: the simulation thread owns the robot and runs [`Runner`] one tick at a time; the log
//! writer thread encodes every message once, writes it to the MCAP and hands it to a [`Tap`]
//! that queues it (bounded, dropped and counted when full) for a forwarder thread, which gives it
//! to the SDK; the SDK keeps a bounded queue per client and drops a slow client's oldest
//! messages. Server callbacks only validate a request and push a [`Command`] into a bounded
//! channel the simulation thread drains between ticks, so no client can block the 1 kHz loop.
mod bridge;
mod commands;
mod pacing;
mod reports;

pub use bridge::{CLIENT_BACKLOG, service_names};
pub use commands::{Command, TELEOP_TIMEOUT, TELEOP_TOPIC, parse_twist, parse_walk_request};

use bridge::{
    LIVE_CAPACITY, Listener, LiveTap, forward, register_sdk_sink, services, unregister_sdk_sink,
};
use commands::{COMMAND_CAPACITY, Commands, Counters};
use foxglove::websocket::Capability;
use foxglove::{Context, WebSocketServer, WebSocketServerHandle};
use pacing::Pacer;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use wbhold_behavior::Sequencer;
use wbhold_log::Level;
use wbhold_runtime::{RunError, Runner, StopReason, default_mcap_path};
use wbhold_task::{PolicyName, TaskFile};

/// How long stopping waits for the server's connections to close.
const SHUTDOWN_WAIT: Duration = Duration::from_secs(2);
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
    /// Send/receive errors on clients' connections (each client gone without closing its
    /// connection causes one per message still queued for it).
    pub connection_errors: u64,
    /// Reports (stderr and `/events`) counted but not shown: more than 20 a second.
    pub reports_suppressed: u64,
    /// Reports for `/events` lost to a full command queue.
    pub notes_dropped: u64,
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
             reports: {} connection errors of clients gone without closing (one shown per \
             client), {} reports not shown (over 20 a second), {} lost (queue full)\n\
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
            self.connection_errors,
            self.reports_suppressed,
            self.notes_dropped,
            self.live_messages,
            self.live_dropped,
            self.mcap,
            self.mcap_messages
        )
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
    runner: Runner<Sequencer>,
    server: Option<WebSocketServerHandle>,
    commands: Receiver<Command>,
    counters: Arc<Counters>,
    forwarder: Option<JoinHandle<()>>,
    sdk_sink: u64,
    port: u16,
}

/// The slowest `--rate`: a millisecond tick then takes a wall second.
pub const MIN_RATE: f64 = 0.001;
/// The fastest `--rate`.
pub const MAX_RATE: f64 = 100.0;

impl Serve {
    /// Parses the task, starts the WebSocket server (the port is bound when this returns),
    /// builds the robot and opens the MCAP log.
    pub fn start(opts: ServeOptions) -> Result<Serve, ServeError> {
        return_large_buffers_to_the_system();
        if !(opts.rate.is_finite() && (MIN_RATE..=MAX_RATE).contains(&opts.rate)) {
            return Err(ServeError::Option(format!(
                "--rate must be in [{MIN_RATE}, {MAX_RATE}] simulated seconds per wall second, got {}",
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
        let runner =
            match Runner::for_task(&task, task.sim.seed, Some((&mcap, Some(Box::new(tap))))) {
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
        self.runner.note(level, name, message)
    }

    /// Ends the running step (if any) as failed for `why`.
    fn abort_step(&mut self, why: &str) -> Result<(), RunError> {
        let mut events = Vec::new();
        let (robot, seq) = self.runner.parts();
        seq.abort(robot, &mut events, why)?;
        events.into_iter().try_for_each(|e| self.runner.event(e))
    }

    /// A fresh robot of `task` (its steps run from now); log times continue.
    fn reset_to(&mut self, with_steps: bool, offset: &mut f64) -> Result<(), RunError> {
        self.abort_step("reset by a client")?;
        *offset += self.runner.robot().time();
        let task = if with_steps { &self.task } else { &self.idle };
        let task = task.clone();
        self.runner.reset(&task, *offset)
    }

    /// Runs until the stop flag is set; then finalises the MCAP and stops the server.
    pub fn run(mut self) -> Result<ServeSummary, ServeError> {
        let wall = Instant::now();
        let mut applied = 0u64;
        let mut offset = 0.0f64;
        let mut mode = Mode::Running;
        let mut teleop_until: Option<Instant> = None;
        let mut last_busy_note: Option<Instant> = None;
        let rate = self.opts.rate;
        let mut pacer = Pacer::new(rate, self.runner.robot().time());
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
                    let running_task = self.runner.driver().current().is_some();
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
                            match self.runner.robot_mut().set_walk_command(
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
                            self.runner.robot_mut().stand();
                            self.note(Level::Info, "command", "stand".into())?;
                        }
                        Command::Pause => {
                            applied += 1;
                            mode = Mode::Paused;
                            self.note(Level::Info, "command", "paused".into())?;
                        }
                        Command::Resume => {
                            applied += 1;
                            if self.runner.fell() {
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
                    pacer.reanchor(self.runner.robot().time());
                }

                if mode == Mode::Paused {
                    std::thread::sleep(Duration::from_millis(5));
                    pacer.reanchor(self.runner.robot().time());
                    continue;
                }
                if pacer.wait(self.runner.robot().time()) {
                    continue;
                }
                if teleop_until.is_some_and(|t| Instant::now() > t) {
                    teleop_until = None;
                    self.runner.robot_mut().keep_still()?;
                }

                if let Some(reason) = self.runner.step(true, false)? {
                    // The log cannot be written (a full disk): serving without it would lose
                    // what the user asked to keep.
                    if let StopReason::LogFailed(why) = reason {
                        return Err(RunError::LogFailed(why));
                    }
                    // The task's steps are over (they failed, or the robot fell).
                    *self.runner.driver_mut() = Sequencer::new(&[]);
                    let stuck = matches!(reason, StopReason::Fell | StopReason::Unstable(_));
                    let message = if stuck {
                        mode = Mode::Paused;
                        format!("{}: paused; call /reset", reason.label())
                    } else {
                        format!("task ended: {}; standing", reason.label())
                    };
                    self.note(Level::Error, "failure", message)?;
                }
            }
            Ok(())
        })();

        let sim_time = offset + self.runner.robot().time();
        let result = result.and_then(|()| {
            // A step still running ends here (failed: it was cut off).
            self.abort_step("serve stopped")?;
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
            connection_errors: counters.connection_errors.load(Ordering::Relaxed),
            reports_suppressed: counters.reports.suppressed(),
            notes_dropped: counters.notes_dropped.load(Ordering::Relaxed),
            clients_connected: counters.clients_connected.load(Ordering::Relaxed),
            live_messages: counters.live_sent.load(Ordering::Relaxed),
            live_dropped: counters.live_dropped.load(Ordering::Relaxed),
            mcap: end
                .stats
                .as_ref()
                .map_or(String::new(), |s| s.path.display().to_string()),
            mcap_messages: end.stats.as_ref().map_or(0, |s| s.messages),
        })
    }
}

/// Each client is sent its own copy of the 12 MB `/scene` and has its own message queue. glibc
/// serves such large buffers from mmap only below a threshold that it raises after each one
/// is freed; above it they come from the heap, which it keeps: a process that served many
/// clients kept their memory after they left. A fixed threshold (which also stops the
/// raising) keeps every buffer of 1 MiB or more in mmap, returned when freed.
fn return_large_buffers_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const THRESHOLD: libc::c_int = 1 << 20;
        // SAFETY: mallopt only sets an allocator parameter; it is called before the server's
        // threads start and is safe to call at any time in any case.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD);
        }
    }
}
