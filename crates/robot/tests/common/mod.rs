//! Shared helpers of the robot tests.
#![allow(dead_code)]
use std::path::{Path, PathBuf};

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn task_path(name: &str) -> PathBuf {
    repo().join("tasks").join(name)
}

pub fn load_task(name: &str) -> wbhold_task::TaskFile {
    wbhold_task::parse_task_file(&task_path(name)).expect("shipped task parses")
}

pub fn parse(src: &str) -> wbhold_task::TaskFile {
    wbhold_task::parse_task_str(src, Path::new("test.toml")).expect("the task parses")
}

pub fn assets() -> wbhold_sim::Assets {
    wbhold_sim::Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}
