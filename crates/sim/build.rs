//! Makes MuJoCo's shared library findable at run time without LD_LIBRARY_PATH.
//!
//! mujoco-rs links `-lmujoco` from MUJOCO_DYNAMIC_LINK_DIR (set by `.cargo/config.toml` to the
//! folder `scripts/setup.py` fills). Cargo only puts link-search folders that lie inside `target/`
//! on the dynamic-library path of `cargo test/run/bench`, so we link the library into OUT_DIR and
//! name that folder too: every test binary of every crate depending on this one then finds it.
//! The `wbhold` binary itself gets an rpath from its own build script.
//!
//! It also hashes this crate's source (`WBHOLD_SIM_SOURCE_HASH`): part of the compiled-model
//! cache's key (`src/cache.rs`), so that a change to the composition code never loads a model
//! the old code composed.
use std::path::{Path, PathBuf};

const SONAME: &str = "libmujoco.so.3.17.0";

/// Every file under `dir`, sorted, so the hash does not depend on the directory order.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// FNV-1a (64 bit) over the paths and contents of `src/`, `build.rs`, `Cargo.toml` and the
/// workspace's `Cargo.lock` (mujoco-rs's version): a build identity of the composition code
/// (collisions are no concern among one project's versions).
fn source_hash() -> String {
    let mut list = Vec::new();
    files(Path::new("src"), &mut list);
    list.push(PathBuf::from("build.rs"));
    list.push(PathBuf::from("Cargo.toml"));
    list.push(PathBuf::from("../../Cargo.lock"));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in &list {
        let bytes = std::fs::read(p).unwrap_or_default();
        for b in p.to_string_lossy().as_bytes().iter().chain(&bytes) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

fn main() {
    println!("cargo::rerun-if-changed=src");
    println!("cargo::rerun-if-changed=Cargo.toml");
    println!("cargo::rerun-if-changed=../../Cargo.lock");
    println!("cargo::rustc-env=WBHOLD_SIM_SOURCE_HASH={}", source_hash());
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let Some(dir) = std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") else {
        println!(
            "cargo::warning=MUJOCO_DYNAMIC_LINK_DIR is not set: run `python3 scripts/setup.py` first"
        );
        return;
    };
    let src = PathBuf::from(dir).join(SONAME);
    if !src.exists() {
        println!(
            "cargo::error={} is missing: run `python3 scripts/setup.py` (it unpacks MuJoCo 3.17.0 from the PyPI wheel)",
            src.display()
        );
        return;
    }
    println!("cargo::rerun-if-changed={}", src.display());
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("mjlib");
    std::fs::create_dir_all(&out).expect("create OUT_DIR/mjlib");
    let dst = out.join(SONAME);
    let _ = std::fs::remove_file(&dst);
    std::os::unix::fs::symlink(&src, &dst).expect("link libmujoco into OUT_DIR");
    println!("cargo::rustc-link-search=native={}", out.display());
}
