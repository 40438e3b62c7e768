//! Bad input through the CLI: clear errors naming file, line, field and allowed values.
mod common;

fn check(name: &str, body: &str) -> String {
    let dir = common::scratch(&format!("bad_{name}"));
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, body).unwrap();
    let out = common::wbhold(&["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "bad file must be rejected");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        err.contains(path.to_str().unwrap()),
        "error names the file: {err}"
    );
    err
}

const GOOD: &str = "[task]\nname = \"t\"\n\n[[objects]]\nname = \"b\"\nshape = \"box\"\nsize = [0.05, 0.05, 0.05]\nmass = 0.3\npos = [2.0, 0.0, 0.05]\n\n[[steps]]\nkind = \"hold\"\nduration = 1.0\n";

#[test]
fn good_file_checks_ok() {
    let dir = common::scratch("good_check");
    let path = dir.join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    let out = common::wbhold(&["check", path.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("ok"));
}

#[test]
fn unknown_shape_names_line_field_and_allowed_values() {
    let err = check("shape", &GOOD.replace("\"box\"", "\"cube\""));
    assert!(err.contains(":6:9: objects[0].shape"), "{err}");
    assert!(
        err.contains("box") && err.contains("cylinder") && err.contains("sphere"),
        "{err}"
    );
}

#[test]
fn syntax_error_names_line() {
    let err = check("syntax", &GOOD.replace("mass = 0.3", "mass = = 0.3"));
    assert!(err.contains(":8:"), "{err}");
}

#[test]
fn unknown_key_lists_the_valid_keys() {
    let err = check(
        "key",
        &GOOD.replace("mass = 0.3", "mass = 0.3\ncolour = \"red\""),
    );
    assert!(err.contains(":9:1: objects[0].colour"), "{err}");
    assert!(err.contains("friction") && err.contains("rgba"), "{err}");
}

#[test]
fn wrong_type_and_range_are_reported() {
    let err = check("type", &GOOD.replace("mass = 0.3", "mass = \"heavy\""));
    assert!(
        err.contains("objects[0].mass") && err.contains("number"),
        "{err}"
    );
    let err = check("range", &GOOD.replace("mass = 0.3", "mass = -1.0"));
    assert!(
        err.contains("objects[0].mass") && err.contains("[0.001, 100]"),
        "{err}"
    );
}

#[test]
fn missing_field_points_at_its_table() {
    let err = check("missing", &GOOD.replace("mass = 0.3\n", ""));
    assert!(
        err.contains(":4:") && err.contains("objects[0].mass"),
        "{err}"
    );
}

#[test]
fn missing_asset_names_the_path_and_the_fix() {
    let dir = common::scratch("no_assets");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
        .args(["check", "tasks/stand.toml"])
        .current_dir(common::repo())
        .env("WBHOLD_ASSETS", &dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unitree_g1/") && err.contains("missing"),
        "{err}"
    );
    assert!(
        err.contains("WBHOLD_ASSETS") && err.contains("scripts/setup.py"),
        "{err}"
    );
}

#[test]
fn nonexistent_task_file_is_a_clear_error() {
    let out = common::wbhold(&["run", "tasks/does_not_exist.toml", "--quiet"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("tasks/does_not_exist.toml"), "{err}");
}

#[test]
fn zero_worker_threads_are_refused() {
    for args in [
        &[
            "run",
            "tasks/stand.toml",
            "--seeds",
            "1..2",
            "--threads",
            "0",
        ][..],
        &[
            "experiment",
            "reach",
            "--out",
            "/nonexistent",
            "--threads",
            "0",
        ][..],
    ] {
        let out = common::wbhold(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("'0'") && err.contains("--threads"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_task_path_that_is_not_a_regular_file_is_refused_at_once() {
    let dir = common::scratch("not_a_file");
    let fifo = dir.join("pipe.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo");
    assert!(made.success());
    let big = dir.join("big.toml");
    std::fs::write(&big, "# padding\n".repeat(120_000)).expect("write");
    let cases = [
        (dir.clone(), "a directory"),
        (fifo, "a FIFO"),
        ("/dev/zero".into(), "a device"),
        ("/dev/urandom".into(), "a device"),
        (big, "larger than 1048576 bytes"),
    ];
    for (path, why) in cases {
        for cmd in ["check", "run"] {
            let mut args = vec![cmd, path.to_str().expect("utf-8")];
            if cmd == "run" {
                args.push("--quiet");
            }
            let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wbhold"))
                .args(&args)
                .current_dir(common::repo())
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("spawn wbhold");
            let t0 = std::time::Instant::now();
            while child.try_wait().expect("wait").is_none() {
                if t0.elapsed().as_secs() > 10 {
                    let _ = child.kill();
                    panic!("wbhold {cmd} {} still running after 10 s", path.display());
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            let out = child.wait_with_output().expect("output");
            assert_eq!(
                out.status.code(),
                Some(2),
                "{cmd} {}: {out:?}",
                path.display()
            );
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
            assert!(
                err.contains(&path.display().to_string()) && err.contains(why),
                "{cmd} {}: {err}",
                path.display()
            );
        }
    }
}
