//! The regression guard: every shipped task's default-seed run, as a user sees it, against its
//! recorded fixture (`tests/fixtures/<task>.json`) — the run summary without its wall-clock
//! fields, and per MCAP topic the message count and a SHA-256 over every message's log time and
//! payload, in file order. Runs are deterministic for a task file and seed, so any difference is
//! a changed trajectory or a changed log.
//!
//! A change that alters a trajectory on purpose re-records the fixtures in a commit of its own
//! that says why: `WBHOLD_RECORD_FIXTURES=1 cargo test --release --test fixtures`. Without that
//! variable a missing fixture fails the test (it is never written silently).
mod common;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Summary fields that depend on the wall clock or the output path.
const UNSTABLE_FIELDS: [&str; 3] = ["wall_time_s", "real_time_factor", "mcap"];

fn fixture_path(task: &str) -> PathBuf {
    let stem = task.trim_end_matches(".toml");
    common::repo()
        .join("tests/fixtures")
        .join(format!("{stem}.json"))
}

/// Per topic: message count and the SHA-256 of (log time, payload length, payload) of each
/// message in file order.
fn topic_digests(mcap: &Path) -> serde_json::Value {
    let bytes = std::fs::read(mcap).expect("read the MCAP");
    let mut topics: BTreeMap<String, (u64, Sha256)> = BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).expect("an MCAP stream") {
        let msg = msg.expect("message decodes (CRC checked)");
        let (n, h) = topics
            .entry(msg.channel.topic.clone())
            .or_insert_with(|| (0, Sha256::new()));
        *n += 1;
        h.update(msg.log_time.to_le_bytes());
        h.update((msg.data.len() as u64).to_le_bytes());
        h.update(&msg.data);
    }
    let map = topics
        .into_iter()
        .map(|(topic, (n, h))| {
            let hex: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
            (topic, serde_json::json!({ "messages": n, "sha256": hex }))
        })
        .collect::<serde_json::Map<_, _>>();
    serde_json::Value::Object(map)
}

/// Runs `tasks/<task>` at its default seed with the CLI and returns what the fixture holds.
fn observe(task: &str) -> serde_json::Value {
    let dir = common::scratch(&format!("fixture-{task}"));
    let mcap = dir.join("run.mcap");
    let summary = dir.join("summary.json");
    let out = common::wbhold(&[
        "run",
        &format!("tasks/{task}"),
        "--quiet",
        "--out",
        mcap.to_str().expect("utf-8 path"),
        "--summary",
        summary.to_str().expect("utf-8 path"),
    ]);
    // Exit 0 or 1 (a task that fails its criteria still has a fixture); 2 is an error.
    assert!(
        out.status.code().is_some_and(|c| c <= 1),
        "wbhold run tasks/{task}: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&summary).expect("summary written");
    let mut s: serde_json::Value = serde_json::from_str(&text).expect("summary is JSON");
    let o = s.as_object_mut().expect("summary is an object");
    for k in UNSTABLE_FIELDS {
        o.remove(k);
    }
    serde_json::json!({ "summary": s, "topics": topic_digests(&mcap) })
}

fn check(task: &str) {
    let got = observe(task);
    let path = fixture_path(task);
    if std::env::var_os("WBHOLD_RECORD_FIXTURES").is_some() {
        std::fs::create_dir_all(path.parent().expect("fixtures folder")).expect("mkdir");
        let text = serde_json::to_string_pretty(&got).expect("JSON") + "\n";
        std::fs::write(&path, text).expect("write the fixture");
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; record it with WBHOLD_RECORD_FIXTURES=1 cargo test --release --test \
             fixtures",
            path.display()
        )
    });
    let want: serde_json::Value = serde_json::from_str(&text).expect("fixture is JSON");
    assert_eq!(
        want["summary"], got["summary"],
        "tasks/{task}: the run summary changed"
    );
    let (w, g) = (&want["topics"], &got["topics"]);
    let wt = w.as_object().expect("topics");
    let gt = g.as_object().expect("topics");
    assert_eq!(
        wt.keys().collect::<Vec<_>>(),
        gt.keys().collect::<Vec<_>>(),
        "tasks/{task}: the MCAP's topics changed"
    );
    let changed: Vec<&String> = wt.keys().filter(|k| wt[*k] != gt[*k]).collect();
    assert!(
        changed.is_empty(),
        "tasks/{task}: MCAP messages changed on {changed:?}:\nwant {w}\ngot  {g}"
    );
}

/// Every task file in `tasks/` has a test below (a new task needs its fixture too).
#[test]
fn every_shipped_task_has_a_fixture_test() {
    let src = std::fs::read_to_string(common::repo().join("tests/fixtures.rs")).expect("source");
    let mut missing = Vec::new();
    for e in std::fs::read_dir(common::repo().join("tasks")).expect("tasks/") {
        let name = e.expect("entry").file_name().to_string_lossy().into_owned();
        if name.ends_with(".toml")
            && !src.contains(&format!(
                "fixture!({}, \"{name}\")",
                name.trim_end_matches(".toml")
            ))
        {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "tasks without a fixture test: {missing:?}"
    );
}

macro_rules! fixture {
    ($name:ident, $file:literal) => {
        #[test]
        fn $name() {
            check($file);
        }
    };
}

fixture!(four, "four.toml");
fixture!(hold_walk, "hold_walk.toml");
fixture!(place, "place.toml");
fixture!(place_23dof, "place_23dof.toml");
fixture!(place_23dof_allegro, "place_23dof_allegro.toml");
fixture!(place_allegro, "place_allegro.toml");
fixture!(side_hold, "side_hold.toml");
fixture!(stand, "stand.toml");
fixture!(three, "three.toml");
fixture!(walk, "walk.toml");
fixture!(walk_23dof_bare, "walk_23dof_bare.toml");
fixture!(wrist_hold, "wrist_hold.toml");
