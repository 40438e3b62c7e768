//! The regression guard: every shipped task's default-seed run, as a user runs it, against its
//! recorded fixture (`tests/fixtures/<task>.json`) — the run summary without its wall-clock
//! fields, and per MCAP topic the message count and a SHA-256 over every message's log time and
//! payload, in file order. Runs are deterministic for a task file and seed, so any difference is
//! a changed trajectory or a changed log.
//!
//! **Platforms.** The last bits of floating point depend on the machine in two places: glibc
//! picks its math functions' implementations (SSE2, AVX, FMA) from the CPU, and tract picks its
//! matrix kernels from the CPU's vendor and instruction set. The fixture runs pin the first to
//! the SSE2 code every x86-64 machine has (`GLIBC_TUNABLES`) and the second to the
//! vendor-neutral kernels (`TRACT_X86_KIND=other`); what remains is tract's instruction-set tier
//! (AVX-512, AVX2 + FMA, or neither), which names the platform a record belongs to. On a
//! platform with its record the run must match it exactly. On one without, the test runs the
//! task twice and checks that the two runs are identical (determinism), and says so, with the
//! outcome beside the recorded one (a task marginal at its default seed may end differently on
//! another platform's last bits, which says nothing about the change under test).
//!
//! A change that alters a trajectory on purpose re-records the fixtures in a commit of its own
//! that says why: `WBHOLD_RECORD_FIXTURES=1 cargo test --release --test fixtures` (it records
//! the current platform's entry). Without that variable a missing fixture fails the test.
mod common;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Summary fields that depend on the wall clock or the output path.
const UNSTABLE_FIELDS: [&str; 6] = wbhold_runtime::Summary::WALL_CLOCK_FIELDS;

/// The environment of a fixture run: glibc's math on its SSE2 code, tract's kernels without
/// a vendor's cost model.
const PINNED_ENV: [(&str, &str); 2] = [
    ("GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-FMA4"),
    ("TRACT_X86_KIND", "other"),
];

/// The platform a record is exact for: the architecture and tract's instruction-set tier.
fn platform() -> String {
    #[cfg(target_arch = "x86_64")]
    let tier = if std::arch::is_x86_feature_detected!("avx512f") {
        "avx512"
    } else if std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("avx2")
    {
        "fma"
    } else {
        "generic"
    };
    #[cfg(not(target_arch = "x86_64"))]
    let tier = "generic";
    format!("{}-{tier}", std::env::consts::ARCH)
}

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

/// Runs `tasks/<task>` at its default seed with the CLI (in the pinned environment) and returns
/// what a record holds.
fn observe(task: &str, run: &str) -> serde_json::Value {
    let dir = common::scratch(&format!("fixture-{task}-{run}"));
    let mcap = dir.join("run.mcap");
    let summary = dir.join("summary.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args([
            "run",
            &format!("tasks/{task}"),
            "--quiet",
            "--out",
            mcap.to_str().expect("utf-8 path"),
            "--summary",
            summary.to_str().expect("utf-8 path"),
        ])
        .envs(PINNED_ENV)
        .current_dir(common::repo())
        .output()
        .expect("spawn wbhold");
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

/// The verdicts of a run: success, how it stopped, each step's kind and verdict, each
/// criterion's, and what is held at the end.
fn outcome(record: &serde_json::Value) -> serde_json::Value {
    let s = &record["summary"];
    let pick = |list: &serde_json::Value, keys: &[&str]| -> serde_json::Value {
        list.as_array()
            .map(|a| {
                a.iter()
                    .map(|x| keys.iter().map(|k| x[*k].clone()).collect::<Vec<_>>())
                    .collect::<Vec<_>>()
            })
            .map_or(serde_json::Value::Null, |v| serde_json::json!(v))
    };
    serde_json::json!({
        "success": s["success"],
        "fell": s["fell"],
        "stop_reason": s["stop_reason"],
        "steps": pick(&s["steps"], &["kind", "ok"]),
        "criteria": pick(&s["criteria"], &["kind", "object", "ok"]),
        "held": pick(&s["held"], &["object", "kind"]),
    })
}

fn check(task: &str) {
    let platform = platform();
    let path = fixture_path(task);
    let mut fixture: serde_json::Value = match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).expect("fixture is JSON"),
        Err(_) => serde_json::json!({ "platforms": {} }),
    };
    let got = observe(task, "a");
    if std::env::var_os("WBHOLD_RECORD_FIXTURES").is_some() {
        std::fs::create_dir_all(path.parent().expect("fixtures folder")).expect("mkdir");
        fixture["platforms"][&platform] = got;
        let text = serde_json::to_string_pretty(&fixture).expect("JSON") + "\n";
        std::fs::write(&path, text).expect("write the fixture");
        return;
    }
    let records = fixture["platforms"]
        .as_object()
        .cloned()
        .unwrap_or_default();
    let Some(any) = records.values().next() else {
        panic!(
            "{}: no record; record it with WBHOLD_RECORD_FIXTURES=1 cargo test --release \
             --test fixtures",
            path.display()
        )
    };
    let Some(want) = records.get(&platform) else {
        // No record for this platform: the run is deterministic here.
        let again = observe(task, "b");
        assert_eq!(got, again, "tasks/{task}: two runs differ on {platform}");
        let (recorded, here) = (outcome(any), outcome(&got));
        eprintln!(
            "tasks/{task}: no record for platform {platform} (recorded: {:?}); checked that two \
             runs are identical; outcome {}",
            records.keys().collect::<Vec<_>>(),
            if recorded == here {
                "as recorded".to_string()
            } else {
                format!("differs: recorded {recorded}, here {here}")
            }
        );
        return;
    };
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
        let stem = name.trim_end_matches(".toml");
        if name.ends_with(".toml") && !src.contains(&format!("fixture!({stem}, \"{name}\")")) {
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
fixture!(three_side, "three_side.toml");
fixture!(under_arm_walk, "under_arm_walk.toml");
fixture!(walk, "walk.toml");
fixture!(walk_23dof_bare, "walk_23dof_bare.toml");
fixture!(wrist_hold, "wrist_hold.toml");
