//! Locating the robot assets and checking them against `models/assets.sha256`.
//!
//! The project never ships the menagerie files. They live in the folder named by `WBHOLD_ASSETS`
//! (CI points it at its read-only copy), or in `.deps/assets/` of the checkout, which
//! `scripts/setup.py` fills from upstream at the pinned commits.
use crate::SimError;
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The manifest: one `sha256  bytes  path  source` row per file.
pub const MANIFEST: &str = include_str!("../../../models/assets.sha256");

const HINT: &str = "run `python3 scripts/setup.py` to fetch the pinned files into .deps/assets, \
or set WBHOLD_ASSETS to a folder laid out like models/assets.sha256 lists them (unitree_g1/, \
robotiq_2f85/, ...)";

/// One manifest row.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ManifestEntry {
    pub sha256: String,
    pub bytes: u64,
    pub path: String,
}

/// Parses [`MANIFEST`].
pub fn manifest() -> Vec<ManifestEntry> {
    MANIFEST
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let sha256 = it.next()?.to_string();
            let bytes = it.next()?.parse().ok()?;
            let path = it.next()?.to_string();
            Some(ManifestEntry {
                sha256,
                bytes,
                path,
            })
        })
        .collect()
}

/// A verified asset folder.
#[derive(Debug, Clone)]
pub struct Assets {
    root: PathBuf,
}

/// The stamps of files known to match, loaded from the cache folder on first use.
static VERIFIED: Mutex<Option<HashMap<PathBuf, Stamp>>> = Mutex::new(None);

impl Assets {
    /// `WBHOLD_ASSETS`, else `.deps/assets` in the current folder, else in the checkout this
    /// binary was built from.
    pub fn locate() -> Result<Assets, SimError> {
        if let Some(dir) = std::env::var_os("WBHOLD_ASSETS") {
            let root = PathBuf::from(dir);
            if !root.is_dir() {
                return Err(SimError::AssetMissing {
                    path: root,
                    hint: format!("WBHOLD_ASSETS names no folder; {HINT}"),
                });
            }
            return Ok(Assets { root });
        }
        let mut candidates = vec![PathBuf::from(".deps/assets")];
        if let Some(repo) = option_env!("WBHOLD_REPO_DIR") {
            candidates.push(Path::new(repo).join(".deps/assets"));
        }
        for c in &candidates {
            if c.is_dir() {
                return Ok(Assets { root: c.clone() });
            }
        }
        Err(SimError::AssetMissing {
            path: candidates.pop().unwrap_or_default(),
            hint: HINT.to_string(),
        })
    }

    /// An asset folder at an explicit path (not yet verified).
    pub fn at(root: impl Into<PathBuf>) -> Assets {
        Assets { root: root.into() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Checks every manifest file under `prefix` (e.g. `unitree_g1/`) and returns the folder.
    /// A file is hashed once while its size and modification time stay as they were when it
    /// matched: within a process, and across processes through `verified-assets.tsv` in the
    /// cache folder ([`crate::cache_dir::cache_root`]), so a warm start-up reads no asset.
    pub fn verified_dir(&self, prefix: &str) -> Result<PathBuf, SimError> {
        let mut guard = VERIFIED.lock().unwrap_or_else(|p| p.into_inner());
        let known = guard.get_or_insert_with(load_stamps);
        let mut learned = false;
        for entry in manifest().iter().filter(|e| e.path.starts_with(prefix)) {
            learned |= self.verify_file(entry, known)?;
        }
        if learned {
            save_stamps(known);
        }
        Ok(self.root.join(prefix))
    }

    /// Checks one file; `Ok(true)` when it had to be hashed (a new stamp in `known`).
    fn verify_file(
        &self,
        entry: &ManifestEntry,
        known: &mut HashMap<PathBuf, Stamp>,
    ) -> Result<bool, SimError> {
        let path = self.root.join(&entry.path);
        let meta = match std::fs::metadata(&path) {
            Ok(m) if m.is_file() => m,
            _ => {
                return Err(SimError::AssetMissing {
                    path,
                    hint: HINT.to_string(),
                });
            }
        };
        let key = path.canonicalize().unwrap_or_else(|_| path.clone());
        let stamp = Stamp {
            sha256: entry.sha256.clone(),
            len: meta.len(),
            mtime_ns: mtime_ns(&meta),
        };
        if known.get(&key) == Some(&stamp) {
            return Ok(false);
        }
        let actual = sha256_file(&path)?;
        if actual != entry.sha256 {
            return Err(SimError::AssetCorrupt {
                path,
                expected: entry.sha256.clone(),
                actual,
                hint: HINT.to_string(),
            });
        }
        known.insert(key, stamp);
        Ok(true)
    }
}

/// A file as it was when it matched its manifest hash.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Stamp {
    sha256: String,
    len: u64,
    mtime_ns: u128,
}

fn mtime_ns(meta: &std::fs::Metadata) -> u128 {
    meta.modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos())
}

fn stamps_file() -> Option<PathBuf> {
    crate::cache_dir::cache_root().map(|d| d.join("verified-assets.tsv"))
}

/// The stamps of earlier processes (none if there is no cache or no readable file).
fn load_stamps() -> HashMap<PathBuf, Stamp> {
    let Some(text) = stamps_file().and_then(|f| std::fs::read_to_string(f).ok()) else {
        return HashMap::new();
    };
    text.lines()
        .filter_map(|l| {
            let mut it = l.splitn(4, '\t');
            let sha256 = it.next()?.to_string();
            let len = it.next()?.parse().ok()?;
            let mtime_ns = it.next()?.parse().ok()?;
            let path = PathBuf::from(it.next()?);
            Some((
                path,
                Stamp {
                    sha256,
                    len,
                    mtime_ns,
                },
            ))
        })
        .collect()
}

/// Writes the stamps for later processes, atomically; best effort (a read-only or full disk
/// only means hashing again next time).
fn save_stamps(known: &HashMap<PathBuf, Stamp>) {
    let Some(file) = stamps_file() else {
        return;
    };
    let mut rows: Vec<String> = known
        .iter()
        // Files that are gone (a test's scratch copy) are forgotten.
        .filter(|(p, _)| p.is_file())
        .filter_map(|(p, s)| {
            let p = p.to_str().filter(|p| !p.contains(['\t', '\n']))?;
            Some(format!("{}\t{}\t{}\t{p}\n", s.sha256, s.len, s.mtime_ns))
        })
        .collect();
    rows.sort();
    let _ = crate::cache_dir::write_atomically(&file, |f| {
        std::io::Write::write_all(f, rows.concat().as_bytes())
    });
}

/// Hex sha256 of a file.
pub fn sha256_file(path: &Path) -> Result<String, SimError> {
    let io = |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_parses_every_row() {
        let m = manifest();
        assert_eq!(m.len(), 126);
        assert!(m.iter().any(|e| e.path == "unitree_g1/g1.xml"));
        assert!(m.iter().all(|e| e.sha256.len() == 64));
    }

    #[test]
    fn corrupt_and_missing_files_are_named() {
        let dir = std::env::temp_dir().join(format!("wbhold-assets-{}", std::process::id()));
        let g1 = dir.join("robotiq_2f85");
        std::fs::create_dir_all(&g1).unwrap();
        std::fs::write(g1.join("2f85.xml"), b"not the real file").unwrap();
        let err = Assets::at(&dir).verified_dir("robotiq_2f85/").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("2f85.xml") && msg.contains("corrupt"), "{msg}");
        assert!(msg.contains("WBHOLD_ASSETS"), "{msg}");
        std::fs::remove_file(g1.join("2f85.xml")).unwrap();
        let msg = Assets::at(&dir)
            .verified_dir("robotiq_2f85/")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("2f85.xml") && msg.contains("missing"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
