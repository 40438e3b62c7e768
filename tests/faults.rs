//! The fault suite (#22): a disk that fills mid-run, a run killed with SIGKILL, and what the
//! user gets back from each: an exit code, one line on stderr, a summary, a log that reads or
//! is recoverable with `wbhold log recover`.
mod common;

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `wbhold args…` with every file it writes limited to `limit_kib` KiB (the shell's
/// `ulimit -f`; SIGXFSZ ignored, so a write past the limit fails with EFBIG as on a full disk).
fn wbhold_with_file_limit(limit_kib: u64, args: &[&str]) -> Output {
    // bash's `ulimit -f` counts 1024-byte blocks.
    let script = format!("trap '' XFSZ; ulimit -f {limit_kib}; exec \"$0\" \"$@\"");
    Command::new("bash")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_wbhold"))
        .args(args)
        .current_dir(common::repo())
        .output()
        .expect("spawn bash")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The messages of an MCAP file read strictly (summary, CRCs, every record).
fn strict_message_count(path: &std::path::Path) -> Result<usize, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())?;
    let mut n = 0;
    for m in stream {
        m.map_err(|e| e.to_string())?;
        n += 1;
    }
    mcap::Summary::read(&bytes)
        .map_err(|e| e.to_string())?
        .ok_or("no summary")?;
    Ok(n)
}

/// `wbhold log recover IN OUT`: checks it succeeded and that OUT reads strictly and passes
/// the Python validator; returns what it printed and OUT's message count.
fn recover_checked(input: &std::path::Path, output: &std::path::Path) -> (String, usize) {
    let rec = common::wbhold(&[
        "log",
        "recover",
        input.to_str().expect("utf-8"),
        output.to_str().expect("utf-8"),
    ]);
    assert!(rec.status.success(), "{}", stderr(&rec));
    let said = String::from_utf8_lossy(&rec.stdout).into_owned();
    let messages = strict_message_count(output).expect("recovered log reads");
    let report = common::validate_mcap_py(output);
    assert_eq!(report["ok"], true);
    (said, messages)
}

#[test]
fn a_disk_that_fills_mid_run_stops_it_with_one_line_a_summary_and_a_recoverable_log() {
    let dir = common::scratch("fault-disk-full");
    let mcap = dir.join("run.mcap");
    let summary = dir.join("summary.json");
    // 12 MiB: the header and the 4.4 MB /scene fit, the 40 s run (about 25 MB) does not.
    let out = wbhold_with_file_limit(
        12 * 1024,
        &[
            "run",
            "tasks/stand.toml",
            "--duration",
            "40",
            "--quiet",
            "--out",
            mcap.to_str().expect("utf-8 path"),
            "--summary",
            summary.to_str().expect("utf-8 path"),
        ],
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "stderr:\n{err}");
    // One line, naming the file and the cause, and what to do.
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "stderr:\n{err}");
    let line = lines[0];
    assert!(line.starts_with("error: the run stopped at "), "{line}");
    assert!(line.contains("run.mcap"), "{line}");
    assert!(line.contains("File too large"), "{line}");
    assert!(line.contains("wbhold log recover"), "{line}");

    // The summary is complete and says why the run stopped, before its 40 s.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("summary written"))
            .expect("summary is JSON");
    assert_eq!(s["stop_reason"], "log failed");
    assert_eq!(s["success"], false);
    let t = s["sim_time_s"].as_f64().expect("sim time");
    assert!(t > 0.5 && t < 39.0, "stopped at {t} s");
    assert!(
        s["log_error"]
            .as_str()
            .expect("log_error")
            .contains("run.mcap"),
        "{s}"
    );
    assert!(std::fs::metadata(&mcap).expect("log").len() <= 12 * 1024 * 1024);

    // The log as left is cut; recovered, it reads strictly and covers the run up to near
    // the failure (at most one 1 MiB chunk, well under 2 s of this task, is lost).
    assert!(
        strict_message_count(&mcap).is_err(),
        "the cut log reads whole"
    );
    let (said, messages) = recover_checked(&mcap, &dir.join("recovered.mcap"));
    assert!(messages > 1000, "{messages} messages");
    let span: f64 = said
        .split("spanning ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no span in {said}"));
    assert!(
        span > t - 2.0 && span <= t + 0.01,
        "recovered {span} s of {t} s: {said}"
    );
}

#[test]
fn a_summary_that_cannot_be_written_leaves_no_partial_file() {
    let dir = common::scratch("fault-summary-full");
    let summary = dir.join("summary.json");
    std::fs::write(&summary, "{\"old\": true}\n").expect("write");
    // The log goes where there is room; the summary's folder is a file, so it cannot be made.
    let blocked = dir.join("not-a-dir");
    std::fs::write(&blocked, "x").expect("write");
    let out = common::wbhold(&[
        "run",
        "tasks/stand.toml",
        "--duration",
        "0.2",
        "--quiet",
        "--out",
        dir.join("run.mcap").to_str().expect("utf-8"),
        "--summary",
        blocked.join("summary.json").to_str().expect("utf-8"),
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("not-a-dir/summary.json"), "{err}");

    // A summary that does not fit (no file may grow at all): nothing partial is left, and
    // the old summary stays.
    let out = wbhold_with_file_limit(
        12 * 1024,
        &[
            "run",
            "tasks/stand.toml",
            "--duration",
            "0.2",
            "--quiet",
            "--out",
            "/dev/null",
            "--summary",
            summary.to_str().expect("utf-8"),
        ],
    );
    // /dev/null is not limited, the summary is small: this one succeeds and replaces it.
    assert!(out.status.success(), "{}", stderr(&out));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).expect("read")).expect("json");
    assert_eq!(s["stop_reason"], "completed");
    std::fs::write(&summary, "{\"old\": true}\n").expect("write");
    let out = wbhold_with_file_limit(
        0,
        &[
            "run",
            "tasks/stand.toml",
            "--duration",
            "0.2",
            "--quiet",
            "--out",
            "/dev/null",
            "--summary",
            summary.to_str().expect("utf-8"),
        ],
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("summary.json") && err.contains("File too large"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(&summary).expect("read"),
        "{\"old\": true}\n",
        "the old summary stays"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_run_killed_with_sigkill_is_recovered_up_to_its_last_chunk() {
    let dir = common::scratch("fault-sigkill");
    let mcap = dir.join("killed.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args([
            "run",
            "tasks/stand.toml",
            "--duration",
            "600",
            "--quiet",
            "--out",
        ])
        .arg(&mcap)
        .current_dir(common::repo())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    // Well past the scene (4.4 MB): several seconds of the run are in complete chunks.
    let t0 = Instant::now();
    while std::fs::metadata(&mcap).map(|m| m.len()).unwrap_or(0) < 9_000_000 {
        assert!(
            t0.elapsed() < Duration::from_secs(180),
            "the run never logged 9 MB"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().expect("SIGKILL");
    child.wait().expect("wait");
    assert!(
        strict_message_count(&mcap).is_err(),
        "a killed log reads whole"
    );

    let recovered = dir.join("recovered.mcap");
    let (said, messages) = recover_checked(&mcap, &recovered);
    // Killed inside a chunk, reading stops at the cut one; killed just after a chunk was
    // written whole (it happens), the file simply ends before its data-end record. Either way
    // it is not a complete log.
    assert!(
        said.contains("reading stopped at") || said.contains("ends without its data-end record"),
        "{said}"
    );
    assert!(messages > 1000, "{messages}: {said}");
    let report = common::validate_mcap_py(&recovered);
    assert_eq!(report["ok"], true);
    for topic in ["/scene", "/tf", "/joint_states", "/events"] {
        assert!(
            report["topics"].get(topic).is_some(),
            "{topic} missing: {report}"
        );
    }

    // Recovering the recovered file copies it whole.
    let (said, again) = recover_checked(&recovered, &dir.join("again.mcap"));
    assert!(said.contains("the log was complete"), "{said}");
    assert_eq!(again, messages);

    // What is not a log is refused in one line.
    let text = dir.join("notes.txt");
    std::fs::write(&text, "not a log\n").expect("write");
    let rec = common::wbhold(&[
        "log",
        "recover",
        text.to_str().expect("utf-8"),
        dir.join("x.mcap").to_str().expect("utf-8"),
    ]);
    assert_eq!(rec.status.code(), Some(2));
    let err = stderr(&rec);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("notes.txt is not an MCAP file"), "{err}");
}

#[test]
fn signals_at_random_moments_always_leave_a_valid_log_or_none() {
    use std::os::unix::process::ExitStatusExt;
    let dir = common::scratch("fault-signals");
    // Fixed-seed moments from 0 to 2.5 s: during start-up (parsing, composing, the scene
    // written) and in the loop.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut moments = Vec::new();
    for _ in 0..8 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        moments.push(x % 2500);
    }
    moments.extend([0, 5]);
    let mut logged = 0;
    for (i, ms) in moments.iter().enumerate() {
        let (sig, name) = if i % 2 == 0 {
            ("-TERM", 15)
        } else {
            ("-INT", 2)
        };
        let mcap = dir.join(format!("run-{i}.mcap"));
        let summary = dir.join(format!("summary-{i}.json"));
        let child = Command::new(env!("CARGO_BIN_EXE_wbhold"))
            .args([
                "run",
                "tasks/stand.toml",
                "--duration",
                "30",
                "--quiet",
                "--out",
            ])
            .arg(&mcap)
            .arg("--summary")
            .arg(&summary)
            .current_dir(common::repo())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        std::thread::sleep(Duration::from_millis(*ms));
        let kill = Command::new("kill")
            .args([sig, &child.id().to_string()])
            .status()
            .expect("kill");
        assert!(kill.success());
        let out = child.wait_with_output().expect("wait");
        let what = format!("SIG{} after {ms} ms", &sig[1..]);
        match out.status.code() {
            // Caught: the run stopped as interrupted, its log finalised, the summary written.
            Some(1) => {
                let s: serde_json::Value = serde_json::from_str(
                    &std::fs::read_to_string(&summary).expect("summary written"),
                )
                .expect("summary JSON");
                assert_eq!(s["stop_reason"], "interrupted", "{what}: {s}");
                let n = strict_message_count(&mcap)
                    .unwrap_or_else(|e| panic!("{what}: the log does not read: {e}"));
                assert!(n >= 1, "{what}: {n} messages");
                logged += 1;
            }
            // Before the handler was installed: the default action, and nothing written.
            None => {
                assert_eq!(out.status.signal(), Some(name), "{what}");
                assert!(!mcap.exists(), "{what}: a log was begun before the handler");
            }
            Some(code) => panic!("{what}: exit {code}: {}", stderr(&out)),
        }
    }
    assert!(
        logged >= 6,
        "only {logged} of {} runs got as far as their log",
        moments.len()
    );
}
