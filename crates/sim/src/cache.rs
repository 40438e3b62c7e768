//! The on-disk caches: compiled models (start-up without MuJoCo's mesh processing) and each
//! robot variant's touch-zone boxes (a new scene compiled once, not twice).
//!
//! Compiling the composed scene is most of a run's start-up (decoding the G1's meshes, their
//! convex hulls and bounding-volume hierarchies: ≈ 1 s), and
//! the same task and seed always compose the same model. So a compiled model is kept as MuJoCo's
//! own binary format (MJB, `mj_saveModel`), and a later build of the same scene loads it
//! (`mj_loadModelBuffer`) instead of composing and compiling: the loaded model is the compiled
//! one, array for array, so runs step bit for bit alike either way (tested).
//!
//! **Key.** An entry is named by the sha256 of everything the compiled model depends on: the
//! MuJoCo version, a hash of this crate's own source (the composition code, computed by
//! `build.rs`), the asset manifest (the files' expected hashes), the asset folder, the scene
//! description and the composition options. Anything else changed makes another key; stale
//! entries are left to the pruning.
//!
//! **Where.** `WBHOLD_CACHE` names the folder (`off` turns the cache off); else
//! `$XDG_CACHE_HOME/wbhold`, else `$HOME/.cache/wbhold`. The cache is best effort: a folder that
//! cannot be written, a full disk or a damaged entry only costs the compile (an entry carries the
//! length and CRC-32 of its bytes, checked before MuJoCo sees them: hashing its ≈ 80 MB with
//! sha256 took a fifth of a warm start-up). At most [`MAX_BYTES`] of models are
//! kept; the least recently used go first.
use crate::SimError;
pub use crate::cache_dir::cache_root;
use crate::cache_dir::write_atomically;
use crate::desc::{SceneDesc, SceneOptions};
use mujoco_rs::prelude::MjModel;
use sha2::{Digest, Sha256};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// Bytes of models kept in the cache folder (an entry of the 29-DoF G1 with two 2F-85 is
/// ≈ 83 MB, most of it the meshes' bounding-volume hierarchies: 2 GiB keep about 25 scenes).
pub const MAX_BYTES: u64 = 2 << 30;

/// The first bytes of an entry: a format tag, then the CRC-32 and the length of the MJB bytes
/// that follow (little endian).
const MAGIC: &[u8; 8] = b"WBHMJB2\n";
const HEADER: usize = MAGIC.len() + 4 + 8;
/// A hash of this crate's source files, computed by `build.rs`.
const SOURCE_HASH: &str = env!("WBHOLD_SIM_SOURCE_HASH");

/// Where a model came from.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum ModelOrigin {
    /// Composed and compiled (the default of a model built by hand).
    #[default]
    Compiled,
    /// Composed and compiled, then written to the cache.
    CompiledAndCached,
    /// Composed and compiled; writing it to the cache failed (the reason). The run is unaffected.
    CompiledNotCached(String),
    /// Loaded from the cache.
    Cached,
}

/// The compiled-model cache: a folder, or off.
#[derive(Debug, Clone)]
pub struct ModelCache {
    dir: Option<PathBuf>,
}

impl ModelCache {
    /// The cache in the folder the environment names ([`cache_root`]`/models`).
    pub fn from_env() -> ModelCache {
        ModelCache {
            dir: cache_root().map(|d| d.join("models")),
        }
    }

    /// The cache in `dir`.
    pub fn at(dir: impl Into<PathBuf>) -> ModelCache {
        ModelCache {
            dir: Some(dir.into()),
        }
    }

    /// No cache: every build compiles.
    pub fn off() -> ModelCache {
        ModelCache { dir: None }
    }

    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// The entry name of a scene: the hex sha256 of what its compiled model depends on.
    pub fn key(assets_root: &Path, desc: &SceneDesc, opts: &SceneOptions) -> String {
        // Debug prints every f64 in its shortest exact form: distinct values, distinct keys.
        key_of(
            "wbhold compiled model v1",
            assets_root,
            &format!("desc {desc:?}\nopts {opts:?}\n"),
        )
    }

    fn path(&self, key: &str) -> Option<PathBuf> {
        self.dir.as_ref().map(|d| d.join(format!("{key}.mjb")))
    }

    /// The cached model of `key`, if there is an intact one.
    pub fn load(&self, key: &str) -> Option<MjModel> {
        let path = self.path(key)?;
        let bytes = std::fs::read(&path).ok()?;
        if bytes.len() <= HEADER || &bytes[..MAGIC.len()] != MAGIC {
            return None;
        }
        let (head, payload) = bytes.split_at(HEADER);
        let crc = u32::from_le_bytes(head[8..12].try_into().ok()?);
        let len = u64::from_le_bytes(head[12..20].try_into().ok()?);
        if len != payload.len() as u64 || crc32fast::hash(payload) != crc {
            return None;
        }
        let model = MjModel::from_buffer(payload).ok()?;
        // Recently used: the pruning keeps it.
        if let Ok(f) = std::fs::File::options().write(true).open(&path) {
            let _ = f.set_modified(SystemTime::now());
        }
        Some(model)
    }

    /// Writes `model` as the entry of `key` (atomically: a reader sees the whole entry or none),
    /// then prunes the folder to [`MAX_BYTES`].
    pub fn store(&self, key: &str, model: &MjModel) -> Result<(), SimError> {
        let (Some(dir), Some(path)) = (self.dir.as_ref(), self.path(key)) else {
            return Ok(());
        };
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| SimError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut payload = vec![0u8; model.size()];
        model
            .save_to_buffer(&mut payload)
            .map_err(|e| SimError::Other(format!("saving the compiled model: {e}")))?;
        write_atomically(&path, |f| {
            f.write_all(MAGIC)?;
            f.write_all(&crc32fast::hash(&payload).to_le_bytes())?;
            f.write_all(&(payload.len() as u64).to_le_bytes())?;
            // No fsync: an entry a crash leaves damaged fails its checksum and is compiled again.
            f.write_all(&payload)
        })
        .map_err(io(&path))?;
        self.prune(dir);
        Ok(())
    }

    /// Removes the least recently used entries until the rest fit in [`MAX_BYTES`].
    fn prune(&self, dir: &Path) {
        let Ok(read) = std::fs::read_dir(dir) else {
            return;
        };
        let now = SystemTime::now();
        let mut entries: Vec<(SystemTime, u64, PathBuf)> = Vec::new();
        for e in read.filter_map(|e| e.ok()) {
            let (path, Ok(meta)) = (e.path(), e.metadata()) else {
                continue;
            };
            let Ok(modified) = meta.modified() else {
                continue;
            };
            match path.extension().and_then(|x| x.to_str()) {
                Some("mjb") => entries.push((modified, meta.len(), path)),
                // A writer that died before its rename, an hour ago or more.
                Some("tmp")
                    if now
                        .duration_since(modified)
                        .is_ok_and(|d| d.as_secs() > 3600) =>
                {
                    let _ = std::fs::remove_file(path);
                }
                _ => {}
            }
        }
        // Newest first: keep while they fit.
        entries.sort_by_key(|e| std::cmp::Reverse(e.0));
        let mut kept = 0u64;
        for (_, len, path) in entries {
            kept += len;
            if kept > MAX_BYTES {
                let _ = std::fs::remove_file(path);
            }
        }
    }
}

/// The hex sha256 of `what`, the MuJoCo version, this crate's source, the asset manifest, the
/// asset folder and `rest`: a cache entry's name.
fn key_of(what: &str, assets_root: &Path, rest: &str) -> String {
    let root = assets_root
        .canonicalize()
        .unwrap_or_else(|_| assets_root.to_path_buf());
    let mut h = Sha256::new();
    h.update(format!("{what}\n"));
    h.update(format!("mujoco {}\n", crate::MUJOCO_VERSION));
    h.update(format!("source {SOURCE_HASH}\n"));
    h.update(Sha256::digest(crate::assets::MANIFEST.as_bytes()));
    h.update(format!("\nassets {}\n{rest}", root.display()));
    hex(&h.finalize())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The touch zones' boxes of a robot variant (centre and half size in the body's frame, per
/// sensor), kept in `zones/` of the cache folder: sizing them needs the compiled collision
/// geometry, so without them a scene is compiled twice. One small file per variant, keyed like a
/// model by the MuJoCo version, this crate's source, the asset manifest and folder.
pub(crate) struct ZoneCache {
    file: Option<PathBuf>,
}

/// A sized zone as the cache keeps it: sensor name, centre, half size.
pub(crate) type ZoneBox = (String, [f64; 3], [f64; 3]);

impl ZoneCache {
    pub(crate) fn from_env(assets_root: &Path, robot: &str) -> ZoneCache {
        let key = key_of(
            "wbhold touch zones v1",
            assets_root,
            &format!("robot {robot}\n"),
        );
        ZoneCache {
            file: cache_root().map(|d| d.join("zones").join(format!("{key}.tsv"))),
        }
    }

    /// The boxes of exactly these sensors, in this order, if the file holds them.
    pub(crate) fn load(&self, sensors: &[String]) -> Option<Vec<ZoneBox>> {
        let text = std::fs::read_to_string(self.file.as_ref()?).ok()?;
        let rows: Vec<ZoneBox> = text
            .lines()
            .map(|l| {
                let f: Vec<&str> = l.split('\t').collect();
                let [name, rest @ ..] = f.as_slice() else {
                    return None;
                };
                let v: Vec<f64> = rest
                    .iter()
                    .map(|x| u64::from_str_radix(x, 16).ok().map(f64::from_bits))
                    .collect::<Option<_>>()?;
                let [c0, c1, c2, h0, h1, h2] = v.as_slice() else {
                    return None;
                };
                Some((name.to_string(), [*c0, *c1, *c2], [*h0, *h1, *h2]))
            })
            .collect::<Option<_>>()?;
        let same = rows.len() == sensors.len() && rows.iter().zip(sensors).all(|(r, s)| &r.0 == s);
        same.then_some(rows)
    }

    /// Keeps the boxes (exact: every f64 as its bits), atomically; best effort.
    pub(crate) fn store(&self, zones: &[ZoneBox]) {
        let Some(file) = self.file.as_ref() else {
            return;
        };
        let text: String = zones
            .iter()
            .map(|(name, c, h)| {
                let bits: Vec<String> = c
                    .iter()
                    .chain(h)
                    .map(|x| format!("{:016x}", x.to_bits()))
                    .collect();
                format!("{name}\t{}\n", bits.join("\t"))
            })
            .collect();
        // Best effort: without the file the next build sizes the zones again.
        let _ = write_atomically(file, |f| f.write_all(text.as_bytes()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zone_boxes_round_trip_bit_for_bit_and_only_for_the_same_sensors() {
        let dir = std::env::temp_dir().join(format!("wbhold-zones-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cache = ZoneCache {
            file: Some(dir.join("zones").join("v.tsv")),
        };
        let sensors = vec!["touch_a".to_string(), "touch_b".to_string()];
        assert!(cache.load(&sensors).is_none(), "nothing stored yet");
        let boxes = vec![
            (
                "touch_a".to_string(),
                [0.1, -1e-17, 0.3],
                [1.0 / 3.0, 0.02, 5e-324],
            ),
            (
                "touch_b".to_string(),
                [-0.0, 2.5, f64::MIN_POSITIVE],
                [0.04, 0.05, 0.06],
            ),
        ];
        cache.store(&boxes);
        let back = cache.load(&sensors).expect("stored");
        for (a, b) in boxes.iter().zip(&back) {
            assert_eq!(a.0, b.0);
            for (x, y) in a.1.iter().chain(&a.2).zip(b.1.iter().chain(&b.2)) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
        // Another variant's sensors, or another order: not these boxes.
        assert!(cache.load(&sensors[..1]).is_none());
        assert!(
            cache
                .load(&[sensors[1].clone(), sensors[0].clone()])
                .is_none()
        );
        // A damaged file is no boxes.
        std::fs::write(dir.join("zones").join("v.tsv"), "touch_a\t3ff0\tzz\n").unwrap();
        assert!(cache.load(&sensors).is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
