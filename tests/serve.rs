//! `wbhold serve`: a plain WebSocket client speaking `foxglove.sdk.v1` subscribes, receives
//! `/tf` at the log rate, steers the walk over `/cmd_vel`, sends garbage that changes nothing,
//! uses the services; after SIGTERM the daemon's MCAP is complete and valid. Physics and HOMIE
//! weights (WBHOLD_POLICIES); run in release.
mod common;

use foxglove::Decode;
use foxglove::messages::{FrameTransforms, JointStates, Log, PosesInFrame, SceneUpdate};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};
use wbhold::serve::{Serve, ServeOptions, ServeSummary};

/// Generous bound on how long any phase may take on a loaded machine (never asserted as a
/// timing: exceeding it fails the test as hung).
const PATIENCE: Duration = Duration::from_secs(180);

/// One message received on a subscription.
#[derive(Debug, Clone)]
struct Received {
    topic: String,
    log_time: u64,
    data: Vec<u8>,
}

/// A minimal `foxglove.sdk.v1` client.
struct Client {
    ws: WebSocket<TcpStream>,
    /// Server channels by topic: id.
    channels: HashMap<String, u64>,
    /// Services by name: id.
    services: HashMap<String, u64>,
    /// Subscription id: topic.
    subscriptions: HashMap<u32, String>,
    next_sub: u32,
    /// Text messages (status, service failures) seen.
    texts: Vec<serde_json::Value>,
    /// Service responses: (call id, payload).
    responses: Vec<(u32, Vec<u8>)>,
    next_call: u32,
}

impl Client {
    fn connect(port: u16) -> Client {
        let mut req = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .expect("request");
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.sdk.v1".parse().expect("header"),
        );
        let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect");
        let config = WebSocketConfig::default()
            .max_message_size(None)
            .max_frame_size(None);
        let (ws, resp) =
            tungstenite::client::client_with_config(req, stream, Some(config)).expect("handshake");
        assert_eq!(
            resp.headers()
                .get("Sec-WebSocket-Protocol")
                .and_then(|v| v.to_str().ok()),
            Some("foxglove.sdk.v1")
        );
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_millis(50)))
            .expect("timeout");
        Client {
            ws,
            channels: HashMap::new(),
            services: HashMap::new(),
            subscriptions: HashMap::new(),
            next_sub: 1,
            texts: Vec::new(),
            responses: Vec::new(),
            next_call: 1,
        }
    }

    /// Reads for up to ~50 ms; returns the subscribed messages.
    fn poll(&mut self) -> Vec<Received> {
        let mut out = Vec::new();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(50) {
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let v: serde_json::Value = serde_json::from_str(&t).expect("server JSON");
                    match v["op"].as_str() {
                        Some("advertise") => {
                            for c in v["channels"].as_array().into_iter().flatten() {
                                if let (Some(t), Some(id)) = (c["topic"].as_str(), c["id"].as_u64())
                                {
                                    self.channels.insert(t.to_string(), id);
                                }
                            }
                        }
                        Some("advertiseServices") => {
                            for s in v["services"].as_array().into_iter().flatten() {
                                if let (Some(n), Some(id)) = (s["name"].as_str(), s["id"].as_u64())
                                {
                                    self.services.insert(n.to_string(), id);
                                }
                            }
                        }
                        _ => self.texts.push(v),
                    }
                }
                Ok(Message::Binary(b)) => match b.first() {
                    Some(1) if b.len() >= 13 => {
                        let sub = u32::from_le_bytes(b[1..5].try_into().expect("4"));
                        let log_time = u64::from_le_bytes(b[5..13].try_into().expect("8"));
                        if let Some(topic) = self.subscriptions.get(&sub) {
                            out.push(Received {
                                topic: topic.clone(),
                                log_time,
                                data: b[13..].to_vec(),
                            });
                        }
                    }
                    Some(3) if b.len() >= 13 => {
                        let call = u32::from_le_bytes(b[5..9].try_into().expect("4"));
                        let enc = u32::from_le_bytes(b[9..13].try_into().expect("4")) as usize;
                        self.responses.push((call, b[13 + enc..].to_vec()));
                    }
                    _ => {}
                },
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return out;
                }
                Err(e) => panic!("WebSocket read: {e}"),
            }
        }
        out
    }

    fn send_text(&mut self, text: &str) {
        self.ws.send(Message::text(text)).expect("send text");
    }

    fn send_binary(&mut self, data: Vec<u8>) {
        self.ws.send(Message::binary(data)).expect("send binary");
    }

    /// Waits until the server advertised these topics and services.
    fn wait_for(&mut self, topics: &[&str], services: &[&str]) {
        let t0 = Instant::now();
        while !(topics.iter().all(|t| self.channels.contains_key(*t))
            && services.iter().all(|s| self.services.contains_key(*s)))
        {
            assert!(
                t0.elapsed() < PATIENCE,
                "not advertised: {topics:?} {services:?}"
            );
            self.poll();
        }
    }

    fn subscribe(&mut self, topics: &[&str]) {
        self.wait_for(topics, &[]);
        let mut subs = Vec::new();
        for t in topics {
            let id = self.next_sub;
            self.next_sub += 1;
            self.subscriptions.insert(id, t.to_string());
            subs.push(serde_json::json!({"id": id, "channelId": self.channels[*t]}));
        }
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
        self.send_text(&msg.to_string());
    }

    /// Advertises a client channel `id` on `topic` (JSON).
    fn advertise(&mut self, id: u32, topic: &str, schema: &str) {
        let msg = serde_json::json!({"op": "advertise", "channels": [
            {"id": id, "topic": topic, "encoding": "json", "schemaName": schema}]});
        self.send_text(&msg.to_string());
    }

    fn publish(&mut self, channel: u32, payload: &[u8]) {
        let mut b = vec![1u8];
        b.extend_from_slice(&channel.to_le_bytes());
        b.extend_from_slice(payload);
        self.send_binary(b);
    }

    /// Calls a service with a JSON payload; returns the call id.
    fn call(&mut self, service: &str, payload: &str) -> u32 {
        self.wait_for(&[], &[service]);
        let call = self.next_call;
        self.next_call += 1;
        let mut b = vec![2u8];
        b.extend_from_slice(&(self.services[service] as u32).to_le_bytes());
        b.extend_from_slice(&call.to_le_bytes());
        b.extend_from_slice(&4u32.to_le_bytes());
        b.extend_from_slice(b"json");
        b.extend_from_slice(payload.as_bytes());
        self.send_binary(b);
        call
    }

    /// Waits for the answer to a call: `Ok(response JSON)` or `Err(failure message)`.
    fn answer(&mut self, call: u32) -> Result<serde_json::Value, String> {
        let t0 = Instant::now();
        loop {
            if let Some((_, p)) = self.responses.iter().find(|(c, _)| *c == call) {
                return Ok(serde_json::from_slice(p).expect("response JSON"));
            }
            if let Some(f) = self.texts.iter().find(|v| {
                v["op"] == "serviceCallFailure" && v["callId"].as_u64() == Some(u64::from(call))
            }) {
                return Err(f["message"].as_str().unwrap_or_default().to_string());
            }
            assert!(t0.elapsed() < PATIENCE, "no answer to call {call}");
            self.poll();
        }
    }
}

/// An in-process daemon on a free port.
struct Daemon {
    port: u16,
    stop: Arc<AtomicBool>,
    thread: JoinHandle<ServeSummary>,
    mcap: PathBuf,
}

impl Daemon {
    fn start(name: &str, rate: f64) -> Daemon {
        let dir = common::scratch(name);
        let mcap = dir.join("serve.mcap");
        let stop = Arc::new(AtomicBool::new(false));
        let opts = ServeOptions {
            task_path: None,
            host: "127.0.0.1".into(),
            port: 0,
            rate,
            mcap: Some(mcap.clone()),
            stop: stop.clone(),
        };
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let serve = Serve::start(opts).expect("serve starts");
            tx.send(serve.port()).expect("port");
            serve.run().expect("serve runs")
        });
        let port = rx.recv().expect("the daemon started");
        Daemon {
            port,
            stop,
            thread,
            mcap,
        }
    }

    fn stop(self) -> (ServeSummary, PathBuf) {
        self.stop.store(true, Ordering::Relaxed);
        (self.thread.join().expect("serve thread"), self.mcap)
    }
}

fn json(r: &Received) -> serde_json::Value {
    serde_json::from_slice(&r.data).expect("JSON message")
}

fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// Receives until `done` says so (given everything so far).
fn collect(c: &mut Client, mut done: impl FnMut(&[Received]) -> bool) -> Vec<Received> {
    let t0 = Instant::now();
    let mut all = Vec::new();
    while !done(&all) {
        assert!(t0.elapsed() < PATIENCE, "timed out waiting for messages");
        all.extend(c.poll());
    }
    all
}

#[test]
fn live_tf_at_the_log_rate_and_teleop_walks() {
    let d = Daemon::start("serve_live", 1.0);
    let mut c = Client::connect(d.port);
    c.subscribe(&["/tf", "/base_velocity", "/scene"]);

    // Three simulated seconds of /tf (count against the messages' own sim-time stamps).
    let got = collect(&mut c, |m| {
        m.iter().filter(|r| r.topic == "/tf").count() >= 301
    });
    let tf: Vec<&Received> = got.iter().filter(|r| r.topic == "/tf").collect();
    let span = secs(tf[tf.len() - 1].log_time - tf[0].log_time);
    let rate = (tf.len() - 1) as f64 / span;
    eprintln!(
        "/tf: {} messages over {span:.2} s of sim: {rate:.1} Hz",
        tf.len()
    );
    assert!(
        (70.0..=130.0).contains(&rate),
        "/tf at {rate} Hz, log rate 100 Hz"
    );
    let frames = FrameTransforms::decode(&tf[0].data[..]).expect("/tf decodes");
    assert!(
        frames
            .transforms
            .iter()
            .any(|t| t.child_frame_id == "pelvis"),
        "pelvis in /tf"
    );
    // The scene was written before this client subscribed: it is sent to late subscribers.
    let scene = match got.iter().find(|r| r.topic == "/scene") {
        Some(s) => s.clone(),
        None => collect(&mut c, |m| m.iter().any(|r| r.topic == "/scene"))
            .into_iter()
            .find(|r| r.topic == "/scene")
            .expect("scene"),
    };
    let scene = SceneUpdate::decode(&scene.data[..]).expect("/scene decodes");
    assert!(
        scene.entities.len() > 10,
        "the robot's bodies are in /scene"
    );

    // Teleop: the Teleop panel's geometry_msgs/Twist JSON on /cmd_vel, renewed at 10 Hz.
    c.advertise(1, "/cmd_vel", "geometry_msgs/Twist");
    let twist = br#"{"linear":{"x":0.5,"y":0.0,"z":0.0},"angular":{"x":0.0,"y":0.0,"z":0.0}}"#;
    let mut last_pub = Instant::now() - Duration::from_secs(1);
    let mut first_cmd_time: Option<f64> = None;
    let mut vx: Vec<(f64, f64)> = Vec::new();
    let t0 = Instant::now();
    loop {
        assert!(t0.elapsed() < PATIENCE, "walking did not get going");
        if last_pub.elapsed() >= Duration::from_millis(100) {
            c.publish(1, twist);
            last_pub = Instant::now();
        }
        for r in c.poll() {
            if r.topic != "/base_velocity" {
                continue;
            }
            let v = json(&r);
            let t = v["time"].as_f64().expect("time");
            if first_cmd_time.is_none() && v["command"]["vx"].as_f64() == Some(0.5) {
                first_cmd_time = Some(t);
            }
            if let Some(t1) = first_cmd_time {
                vx.push((t - t1, v["measured"]["vx"].as_f64().expect("vx")));
            }
        }
        // Four simulated seconds after the command took effect.
        if vx.last().is_some_and(|(t, _)| *t >= 4.0) {
            break;
        }
    }
    let (summary, mcap) = d.stop();
    eprintln!("{}", summary.render());
    for (t, v) in vx.iter().step_by(50) {
        eprintln!("  t {t:.2} s after the command: vx {v:.3} m/s");
    }
    let tail: Vec<f64> = vx.iter().filter(|(t, _)| *t >= 3.0).map(|v| v.1).collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    eprintln!("measured vx over the 4th second of teleop at 0.5 m/s: {mean:.3} m/s");
    assert!(
        mean > 0.3,
        "the base follows the teleop command: {mean} m/s"
    );
    assert!(summary.commands_applied >= 10, "{summary:?}");
    assert_eq!(summary.commands_rejected, 0, "{summary:?}");
    assert!(summary.live_messages > 300);
    let bytes = std::fs::read(&mcap).expect("mcap");
    assert!(mcap::Summary::read(&bytes).expect("summary").is_some());
}

#[test]
fn garbage_from_a_client_changes_nothing_and_services_work() {
    let d = Daemon::start("serve_garbage", 1.0);
    let mut bad = Client::connect(d.port);
    let mut good = Client::connect(d.port);
    good.subscribe(&["/tf", "/events", "/base_velocity"]);
    collect(&mut good, |m| m.iter().any(|r| r.topic == "/tf"));
    bad.wait_for(&["/tf"], &["/set_walk", "/pause"]);

    // Protocol garbage (handled by the SDK) and payload garbage (handled by us).
    bad.send_text("this is not JSON");
    bad.send_text(r#"{"op": "no_such_op"}"#);
    bad.send_text(r#"{"op": "subscribe", "subscriptions": [{"id": 7, "channelId": 99999}]}"#);
    bad.send_binary(vec![0xff, 1, 2, 3]);
    bad.send_binary(vec![1, 42, 0, 0, 0, b'{']); // data on a channel never advertised
    bad.advertise(1, "/cmd_vel", "geometry_msgs/Twist");
    bad.advertise(2, "/not_a_topic", "");
    bad.poll();
    bad.publish(1, b"not json");
    bad.publish(1, br#"{"linear": "fast"}"#);
    bad.publish(1, br#"{"linear":{"x":1e9},"angular":{"z":0}}"#);
    bad.publish(1, br#"{"linear":{"x":"0.5"},"angular":{}}"#);
    bad.publish(2, br#"{"linear":{"x":0.5},"angular":{}}"#);
    let c1 = bad.call("/set_walk", r#"{"vx": "fast"}"#);
    let c2 = bad.call("/pause", "not json");
    let c3 = bad.call("/set_walk", r#"{"vx": 0.3, "jump": true}"#);
    for call in [c1, c2, c3] {
        let r = bad.answer(call);
        assert!(r.is_err(), "a malformed call fails: {r:?}");
    }

    // The simulation goes on, unchanged: two more simulated seconds of /tf, zero command.
    let before = good.poll();
    let t_start = before
        .iter()
        .filter(|r| r.topic == "/tf")
        .map(|r| r.log_time)
        .max()
        .unwrap_or(0);
    let after = collect(&mut good, |m| {
        m.iter()
            .any(|r| r.topic == "/tf" && secs(r.log_time.saturating_sub(t_start)) > 2.0)
    });
    let events: Vec<Log> = before
        .iter()
        .chain(&after)
        .filter(|r| r.topic == "/events")
        .map(|r| Log::decode(&r.data[..]).expect("/events decodes"))
        .collect();
    let rejected = events
        .iter()
        .filter(|l| l.name == "client_error" && l.message.contains("rejected"))
        .count();
    eprintln!("client_error events: {rejected}");
    assert!(
        rejected >= 5,
        "each malformed message is logged: {events:?}"
    );
    let last_vel = after
        .iter()
        .rev()
        .find(|r| r.topic == "/base_velocity")
        .map(json)
        .expect("base velocity");
    assert_eq!(
        last_vel["command"]["vx"].as_f64(),
        Some(0.0),
        "no command got through"
    );

    // Services: pause stops the simulation, resume restarts it, reset restarts at the
    // initial state with log times still increasing.
    let call = good.call("/pause", "{}");
    assert_eq!(good.answer(call).expect("pause")["ok"], true);
    std::thread::sleep(Duration::from_millis(300));
    let settled = good.poll();
    let paused_at = settled
        .iter()
        .filter(|r| r.topic == "/tf")
        .map(|r| r.log_time)
        .max();
    std::thread::sleep(Duration::from_millis(700));
    let while_paused: Vec<Received> = good.poll();
    let advanced = while_paused
        .iter()
        .filter(|r| r.topic == "/tf" && paused_at.is_some_and(|p| r.log_time > p))
        .count();
    assert!(
        advanced <= 5,
        "paused: {advanced} /tf messages later than the pause"
    );
    let call = good.call("/resume", "{}");
    assert_eq!(good.answer(call).expect("resume")["ok"], true);
    let last = while_paused
        .iter()
        .chain(&settled)
        .filter(|r| r.topic == "/tf")
        .map(|r| r.log_time)
        .max()
        .unwrap_or(0);
    collect(&mut good, |m| {
        m.iter()
            .any(|r| r.topic == "/tf" && secs(r.log_time.saturating_sub(last)) > 0.5)
    });
    for service in ["/stand", "/start_task", "/reset"] {
        let call = good.call(service, "{}");
        assert_eq!(good.answer(call).expect(service)["ok"], true);
    }
    let call = good.call("/set_walk", r#"{"vx": 0.0, "vy": 0.0, "yaw_rate": 0.0}"#);
    assert_eq!(good.answer(call).expect("set_walk")["ok"], true);
    let done = collect(&mut good, |m| {
        m.iter().any(|r| {
            r.topic == "/events"
                && Log::decode(&r.data[..]).is_ok_and(|l| l.message.starts_with("walk vx 0"))
        })
    });
    let reset_seen = done
        .iter()
        .filter(|r| r.topic == "/events")
        .filter_map(|r| Log::decode(&r.data[..]).ok())
        .any(|l| l.message == "reset");
    assert!(reset_seen, "the reset is logged");
    let tf_times: Vec<u64> = done
        .iter()
        .filter(|r| r.topic == "/tf")
        .map(|r| r.log_time)
        .collect();
    assert!(
        tf_times.windows(2).all(|w| w[0] <= w[1]),
        "log times keep increasing over the reset"
    );

    let (summary, _) = d.stop();
    eprintln!("{}", summary.render());
    assert!(summary.commands_rejected >= 8, "{summary:?}");
}

/// Decodes every message of an MCAP by its schema; returns the count per topic.
fn check_mcap(path: &std::path::Path) -> HashMap<String, usize> {
    let bytes = std::fs::read(path).expect("read mcap");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary readable")
        .expect("summary present");
    let stats = summary.stats.as_ref().expect("statistics");
    let mut counts: HashMap<String, usize> = HashMap::new();
    let mut n = 0u64;
    for msg in mcap::MessageStream::new(&bytes).expect("stream") {
        let msg = msg.expect("message reads (CRCs checked)");
        n += 1;
        let schema = msg.channel.schema.as_ref().expect("schema");
        let d = &msg.data[..];
        let ok = match schema.name.as_str() {
            "foxglove.FrameTransforms" => FrameTransforms::decode(d).is_ok(),
            "foxglove.SceneUpdate" => SceneUpdate::decode(d).is_ok(),
            "foxglove.JointStates" => JointStates::decode(d).is_ok(),
            "foxglove.Log" => Log::decode(d).is_ok(),
            "foxglove.PosesInFrame" => PosesInFrame::decode(d).is_ok(),
            _ if msg.channel.message_encoding == "json" => {
                serde_json::from_slice::<serde_json::Value>(d).is_ok()
            }
            other => panic!("unexpected schema {other}"),
        };
        assert!(ok, "a {} message does not decode", msg.channel.topic);
        *counts.entry(msg.channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(n, stats.message_count, "statistics count every message");
    counts
}

/// `wbhold serve --port 0 --rate RATE --out MCAP`, with its stdout and the first line read.
fn spawn_daemon(
    rate: &str,
    mcap: &std::path::Path,
) -> (
    std::process::Child,
    BufReader<std::process::ChildStdout>,
    String,
) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args(["serve", "--port", "0", "--rate", rate, "--out"])
        .arg(mcap)
        .current_dir(common::repo())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn wbhold serve");
    let mut out = BufReader::new(child.stdout.take().expect("stdout"));
    let mut line = String::new();
    out.read_line(&mut line).expect("first line");
    (child, out, line)
}

/// The port in the daemon's first line (`… listening on ws://127.0.0.1:PORT …`).
fn port_in(line: &str) -> u16 {
    line.trim()
        .rsplit_once(':')
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {line:?}"))
}

/// Sends SIGTERM and waits for the exit, failing if it takes longer than `within`.
fn terminate(child: &mut std::process::Child, within: Duration) -> std::process::ExitStatus {
    let status = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let t0 = Instant::now();
    loop {
        if let Some(code) = child.try_wait().expect("wait") {
            return code;
        }
        assert!(
            t0.elapsed() < within,
            "the daemon did not stop within {within:?} of SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn sigterm_stops_the_daemon_with_a_valid_mcap() {
    let dir = common::scratch("serve_sigterm");
    let mcap = dir.join("daemon.mcap");
    let (mut child, mut out, line) = spawn_daemon("2", &mcap);
    let port = port_in(&line);

    let mut c = Client::connect(port);
    c.subscribe(&["/tf"]);
    collect(&mut c, |m| m.len() >= 100);
    drop(c);

    let code = terminate(&mut child, PATIENCE);
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut out, &mut rest).expect("stdout");
    eprintln!("{line}{rest}");
    assert!(code.success(), "exit status {code}");
    assert!(rest.contains("mcap:"), "the summary is printed: {rest}");

    let counts = check_mcap(&mcap);
    eprintln!("{counts:?}");
    for topic in [
        "/tf",
        "/joint_states",
        "/touch",
        "/contacts",
        "/ik_targets",
        "/base_velocity",
        "/tracking_error",
        "/wrist_force",
    ] {
        assert!(
            counts.get(topic).copied().unwrap_or(0) >= 100,
            "{topic}: {counts:?}"
        );
    }
    assert_eq!(counts.get("/scene"), Some(&1));
    assert!(counts.get("/events").copied().unwrap_or(0) >= 2);
    let report = common::validate_mcap_py(&mcap);
    assert_eq!(report["ok"], true);

    // The shipped layout shows only topics the log has (and the Teleop panel's /cmd_vel).
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(common::repo().join("foxglove/layout.json")).expect("layout"),
    )
    .expect("layout is JSON");
    let mut refs = Vec::new();
    for (id, panel) in layout["configById"].as_object().expect("configById") {
        for p in panel["paths"].as_array().into_iter().flatten() {
            let v = p["value"].as_str().expect("path");
            refs.push((id.clone(), v.split('.').next().unwrap_or(v).to_string()));
        }
        for key in ["topicToRender", "topic"] {
            if let Some(t) = panel[key].as_str() {
                refs.push((id.clone(), t.to_string()));
            }
        }
        for t in panel["topics"].as_object().into_iter().flatten() {
            refs.push((id.clone(), t.0.clone()));
        }
    }
    assert!(refs.len() >= 10, "{refs:?}");
    for (panel, topic) in refs {
        assert!(
            counts.contains_key(&topic) || topic == wbhold::serve::TELEOP_TOPIC,
            "{panel} shows {topic}, which the log does not have"
        );
    }
}

#[test]
fn a_stalled_client_holds_up_neither_the_simulation_nor_other_clients() {
    let d = Daemon::start("serve_stalled", 1.0);
    let mut stalled = Client::connect(d.port);
    stalled.subscribe(&[
        "/scene",
        "/tf",
        "/joint_states",
        "/touch",
        "/contacts",
        "/tracking_error",
    ]);
    // From here on `stalled` never reads: its socket buffers and the server's queue for it
    // fill up (the 12 MB /scene alone fills the socket).
    let mut good = Client::connect(d.port);
    good.subscribe(&["/tf"]);
    let wall = Instant::now();
    let got = collect(&mut good, |m| m.len() >= 501);
    let wall = wall.elapsed().as_secs_f64();
    let span = secs(got[got.len() - 1].log_time - got[0].log_time);
    let rate = (got.len() - 1) as f64 / span;
    eprintln!(
        "/tf to the other client while one stalls: {rate:.1} Hz over {span:.2} s of sim in \
         {wall:.2} s of wall time"
    );
    assert!((70.0..=130.0).contains(&rate), "/tf at {rate} Hz");
    // And the simulation kept pace with the wall clock (--rate 1): a loop held up by the
    // stalled client would fall behind (a generous bound: the machine runs it ~5x real time).
    assert!(
        span / wall > 0.5,
        "{span:.2} s simulated in {wall:.2} s of wall time while a client stalls"
    );
    let (summary, mcap) = d.stop();
    eprintln!("{}", summary.render());
    drop(stalled);
    // The log misses nothing: one /tf per 10 ms of simulated time.
    let counts = check_mcap(&mcap);
    let tf = counts.get("/tf").copied().unwrap_or(0) as f64;
    assert!(
        (tf - summary.sim_time_s * 100.0).abs() <= 2.0,
        "{tf} /tf messages for {} s",
        summary.sim_time_s
    );
}

/// The pelvis position in a `/tf` message.
fn pelvis(r: &Received) -> Option<[f64; 3]> {
    let tf = FrameTransforms::decode(&r.data[..]).ok()?;
    let t = tf
        .transforms
        .iter()
        .find(|t| t.child_frame_id == "pelvis")?
        .translation
        .as_ref()?;
    Some([t.x, t.y, t.z])
}

#[test]
fn reset_restores_the_initial_state() {
    let d = Daemon::start("serve_reset", 2.0);
    let mut c = Client::connect(d.port);
    c.subscribe(&["/tf", "/events"]);
    // A second of standing first: the stretch the motion after the reset is compared with.
    let start = collect(&mut c, |m| {
        m.iter().filter(|r| r.topic == "/tf").count() >= 100
    });
    let p0 = start
        .iter()
        .find_map(|r| (r.topic == "/tf").then(|| pelvis(r)).flatten())
        .expect("pelvis on /tf");
    // Walk forward until the pelvis is 0.3 m ahead, then reset.
    let call = c.call("/set_walk", r#"{"vx": 0.4}"#);
    assert_eq!(c.answer(call).expect("set_walk")["ok"], true);
    collect(&mut c, |m| {
        m.iter()
            .filter(|r| r.topic == "/tf")
            .filter_map(pelvis)
            .any(|p| p[0] - p0[0] > 0.3)
    });
    let call = c.call("/reset", "{}");
    assert_eq!(c.answer(call).expect("reset")["ok"], true);
    collect(&mut c, |m| {
        let reset = m.iter().position(|r| {
            r.topic == "/events" && Log::decode(&r.data[..]).is_ok_and(|l| l.message == "reset")
        });
        reset.is_some_and(|i| m[i..].iter().filter(|r| r.topic == "/tf").count() >= 250)
    });
    let (summary, mcap) = d.stop();
    eprintln!("{}", summary.render());

    // In the log: the session's start (until the walk command) and the same stretch after the
    // reset are the same motion, pose for pose: the reset starts the same world from the same
    // state.
    // The log's /tf in file order, and how many of them came before the walk command and
    // before the reset (the reset's event shares its log time with the last /tf before it, so
    // file order, not time, tells them apart).
    let bytes = std::fs::read(&mcap).expect("read mcap");
    let mut tf: Vec<[f64; 3]> = Vec::new();
    let mut reset_at = None;
    let mut walk_at = None;
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let r = Received {
            topic: m.channel.topic.clone(),
            log_time: m.log_time,
            data: m.data.into_owned(),
        };
        match r.topic.as_str() {
            "/tf" => tf.extend(pelvis(&r)),
            "/events" => {
                let message = Log::decode(&r.data[..]).expect("/events decodes").message;
                if message == "reset" && reset_at.is_none() {
                    reset_at = Some(tf.len());
                }
                if message.starts_with("walk vx") && walk_at.is_none() {
                    walk_at = Some(tf.len());
                }
            }
            _ => {}
        }
    }
    let reset_at = reset_at.expect("the reset is logged");
    let walk_at = walk_at.expect("the walk command is logged");
    let first = &tf[..walk_at];
    assert!(first.len() >= 100, "{} /tf before the walk", first.len());
    let again: Vec<[f64; 3]> = tf[reset_at..].iter().take(first.len()).copied().collect();
    assert_eq!(again.len(), first.len(), "as long logged after the reset");
    let walked = tf[..reset_at]
        .iter()
        .map(|p| p[0] - first[0][0])
        .fold(f64::MIN, f64::max);
    assert!(walked > 0.3, "it walked {walked:.3} m before the reset");
    let worst = first
        .iter()
        .zip(&again)
        .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    eprintln!(
        "pelvis over the {} /tf after the reset vs the session's start: at most {worst:.2e} m \
         apart",
        first.len()
    );
    assert!(
        worst == 0.0,
        "the pelvis after the reset is {worst:.2e} m off its first run"
    );
}

#[test]
fn the_shipped_layout_has_a_button_for_every_service_and_none_other() {
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(common::repo().join("foxglove/layout.json")).expect("layout"),
    )
    .expect("layout is JSON");
    let mut buttons: Vec<String> = Vec::new();
    for (id, panel) in layout["configById"].as_object().expect("configById") {
        if !id.starts_with("CallService!") {
            continue;
        }
        let name = panel["serviceName"].as_str().expect("serviceName");
        let request = panel["requestPayload"].as_str().expect("requestPayload");
        // Each button's request is one its service accepts.
        if name == "/set_walk" {
            let cmd = wbhold::serve::parse_walk_request(request.as_bytes())
                .unwrap_or_else(|e| panic!("{id}: {e}"));
            assert!(cmd[0] > 0.0, "{id} walks forward: {cmd:?}");
        } else {
            assert_eq!(request.trim(), "{}", "{id}");
        }
        // And the panel is placed in the layout, not only configured.
        assert!(
            layout["layout"].to_string().contains(&format!("\"{id}\"")),
            "{id} is configured but not in the layout tree"
        );
        buttons.push(name.to_string());
    }
    buttons.sort();
    let mut services: Vec<String> = wbhold::serve::service_names()
        .into_iter()
        .map(str::to_string)
        .collect();
    services.sort();
    assert_eq!(buttons, services);
}

#[test]
fn the_slowest_rate_still_stops_on_sigterm_and_an_absurd_one_is_refused() {
    // At --rate 0.001 one simulated millisecond takes a wall second: the loop must not sleep
    // through the signal.
    let dir = common::scratch("serve_slow");
    let mcap = dir.join("slow.mcap");
    let (mut child, _out, line) = spawn_daemon("0.001", &mcap);
    assert!(line.contains("listening"), "{line}");
    std::thread::sleep(Duration::from_millis(1500));
    let code = terminate(&mut child, Duration::from_secs(10));
    assert!(code.success(), "exit status {code}");
    // A second and a half is 1.5 ms of simulation: before the first 10 ms snapshot, so the
    // finalised log holds the scene and the events.
    let check = std::process::Command::new(common::venv_python())
        .arg(common::repo().join("tests/validate_mcap.py"))
        .arg(&mcap)
        .args(["--expect-topics", "/scene,/events"])
        .output()
        .expect("run validate_mcap.py");
    assert!(check.status.success(), "{check:?}");

    for rate in ["1e-308", "0.0009", "0", "101", "nan"] {
        let out = common::wbhold(&["serve", "--port", "0", "--rate", rate]);
        assert_eq!(out.status.code(), Some(2), "--rate {rate}: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        assert!(err.contains("--rate must be in [0.001, 100]"), "{err}");
    }
}

/// Resident memory of process `pid` (kB), from /proc.
fn rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .expect("VmRSS in /proc/<pid>/status")
}

/// Every `/events` message of an MCAP file.
fn logged_events(path: &std::path::Path) -> Vec<String> {
    let bytes = std::fs::read(path).expect("read mcap");
    mcap::MessageStream::new(&bytes)
        .expect("stream")
        .filter_map(|m| {
            let m = m.expect("message");
            (m.channel.topic == "/events")
                .then(|| Log::decode(&m.data[..]).expect("/events decodes").message)
        })
        .collect()
}

#[test]
fn dead_clients_cost_bounded_memory_returned_when_they_go_and_are_counted_honestly() {
    // A daemon of its own, so that its memory and the SDK's reports are this test's alone.
    let dir = common::scratch("serve_dead_clients");
    let mcap = dir.join("daemon.mcap");
    let summary_path = dir.join("summary.json");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args(["serve", "--port", "0", "--out"])
        .arg(&mcap)
        .arg("--summary")
        .arg(&summary_path)
        .current_dir(common::repo())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn wbhold serve");
    let stderr = child.stderr.take().expect("stderr");
    let stderr_lines = std::thread::spawn(move || BufReader::new(stderr).lines().count());
    let mut out = BufReader::new(child.stdout.take().expect("stdout"));
    let mut line = String::new();
    out.read_line(&mut line).expect("first line");
    let port = port_in(&line);
    let pid = child.id();

    let mut good = Client::connect(port);
    good.subscribe(&["/tf"]);
    collect(&mut good, |m| m.len() >= 100);
    let before = rss_kb(pid);
    const DEAD: usize = 30;
    let topics = [
        "/scene",
        "/tf",
        "/joint_states",
        "/touch",
        "/contacts",
        "/ik_targets",
        "/tracking_error",
        "/base_velocity",
        "/wrist_force",
        "/events",
    ];
    let mut dead: Vec<Client> = (0..DEAD)
        .map(|_| {
            let mut c = Client::connect(port);
            c.subscribe(&topics);
            c
        })
        .collect();
    // They never read; 4 s on, each one's server queue (1024 messages, 1.3 s of every topic)
    // is full and it has its copy of the 12 MB scene.
    let got = collect(&mut good, |m| m.len() >= 400);
    let with_dead = rss_kb(pid);
    // They go without closing: the SDK then fails one send per message still queued.
    dead.clear();
    let after_got = collect(&mut good, |m| m.len() >= 400);
    let after = rss_kb(pid);
    drop(good);
    let code = terminate(&mut child, PATIENCE);
    assert!(code.success(), "exit status {code}");
    let stderr_lines = stderr_lines.join().expect("stderr reader");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary_path).expect("summary written"))
            .expect("summary JSON");
    eprintln!("{summary}");
    let per_client_mb = (with_dead as f64 - before as f64) / DEAD as f64 / 1024.0;
    let returned = (with_dead as f64 - after as f64) / (with_dead as f64 - before as f64);
    eprintln!(
        "RSS: {before} kB before, {with_dead} kB with {DEAD} dead clients ({per_client_mb:.1} MB \
         each), {after} kB after they went ({:.0} % returned); {stderr_lines} stderr lines",
        returned * 100.0
    );
    // Bounded: the scene and the queue, no more; and given back.
    assert!(
        per_client_mb < 20.0,
        "{per_client_mb:.1} MB per dead client"
    );
    assert!(returned > 0.7, "only {:.0} % returned", returned * 100.0);
    // The live client was served at the log rate throughout.
    for g in [&got, &after_got] {
        let span = secs(g[g.len() - 1].log_time - g[0].log_time);
        let rate = (g.len() - 1) as f64 / span;
        assert!((70.0..=130.0).contains(&rate), "/tf at {rate} Hz");
    }
    // Counted honestly: nobody sent a command or a malformed message.
    let n = |k: &str| {
        summary[k]
            .as_u64()
            .unwrap_or_else(|| panic!("{k} in {summary}"))
    };
    assert_eq!(n("clients_connected"), DEAD as u64 + 1);
    assert_eq!(n("commands_dropped"), 0);
    assert_eq!(n("sdk_errors"), 0, "no protocol errors were made");
    assert_eq!(n("notes_dropped"), 0);
    assert!(n("connection_errors") >= DEAD as u64, "{summary}");
    // Reported once per client, not once per queued message, on /events and stderr.
    let events = logged_events(&mcap);
    let sdk = events
        .iter()
        .filter(|e| e.starts_with("foxglove server:"))
        .count();
    assert!((1..=DEAD).contains(&sdk), "{sdk} SDK reports on /events");
    assert!(
        stderr_lines <= 2 * DEAD + 10,
        "{stderr_lines} lines on stderr"
    );
}
