//! The folder of wbhold's caches (where the environment puts it) and how an entry is written
//! into it: the part of the caches that the asset check ([`crate::assets`]) and the model and
//! touch-zone caches ([`crate::cache`]) share.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The folder of wbhold's caches, from the environment: `WBHOLD_CACHE` (`off` turns the caches
/// off), else `$XDG_CACHE_HOME/wbhold`, else `$HOME/.cache/wbhold`; `None`: off.
pub fn cache_root() -> Option<PathBuf> {
    match std::env::var_os("WBHOLD_CACHE") {
        Some(v) if v.is_empty() || v == "off" => None,
        Some(v) => Some(PathBuf::from(v)),
        None => std::env::var_os("XDG_CACHE_HOME")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME")
                    .filter(|v| !v.is_empty())
                    .map(|h| PathBuf::from(h).join(".cache"))
            })
            .map(|d| d.join("wbhold")),
    }
}

/// Writes `path` (its folder created if need be) through `write` into a temporary file beside it
/// that no other writer (thread or process) uses, then renames it into place: a reader sees the
/// old file, the whole new one, or none. The temporary file is removed when anything fails.
pub(crate) fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    static SERIAL: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map_or_else(|| "entry".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| write(&mut f))
        .and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}
