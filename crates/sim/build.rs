//! Makes MuJoCo's shared library findable at run time without LD_LIBRARY_PATH.
//!
//! mujoco-rs links `-lmujoco` from MUJOCO_DYNAMIC_LINK_DIR (set by `.cargo/config.toml` to the
//! folder `scripts/setup.py` fills). Cargo only puts link-search folders that lie inside `target/`
//! on the dynamic-library path of `cargo test/run/bench`, so we link the library into OUT_DIR and
//! name that folder too: every test binary of every crate depending on this one then finds it.
//! The `wbhold` binary itself gets an rpath from its own build script.
use std::path::PathBuf;

const SONAME: &str = "libmujoco.so.3.17.0";

fn main() {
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
