//! The compiled-model cache: a cached model steps bit for bit as a freshly compiled one, a
//! damaged entry or an unwritable folder costs only the compile, and the assets are still checked.
use wbhold_sim::{
    Assets, ModelCache, ModelOrigin, ObjectSpec, SceneDesc, Shape, Sim, build_cached,
    scene::SceneOptions,
};

fn assets() -> Assets {
    Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("wbhold-cache-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn desc() -> SceneDesc {
    SceneDesc {
        objects: vec![ObjectSpec {
            name: "cube".into(),
            shape: Shape::Box {
                half_size: [0.03; 3],
            },
            mass: 0.2,
            friction: ObjectSpec::DEFAULT_FRICTION,
            pos: [0.4, 0.0, 0.03],
            yaw_deg: 10.0,
            rgba: ObjectSpec::DEFAULT_RGBA,
        }],
        ..SceneDesc::default()
    }
}

/// 300 ticks with a fixed, non-trivial command: the robot collapses and the cube is hit, so
/// contacts, the grippers' constraints and the meshes all take part.
fn trajectory(mut sim: Sim) -> Vec<u64> {
    let mut out = Vec::new();
    for t in 0..300 {
        for (i, c) in sim.ctrl_mut().iter_mut().enumerate() {
            *c = ((i as f64) * 0.7 + f64::from(t) * 0.01).sin() * 5.0;
        }
        sim.step().expect("steps");
        out.extend(sim.qpos().iter().map(|q| q.to_bits()));
    }
    out.extend(sim.state().iter().map(|s| s.to_bits()));
    out
}

#[test]
fn a_cached_model_steps_bit_for_bit_as_the_compiled_one() {
    let dir = scratch("same");
    let cache = ModelCache::at(&dir);
    let opts = SceneOptions::default();
    let fresh = build_cached(&assets(), &desc(), opts, &ModelCache::off()).unwrap();
    assert_eq!(fresh.model().origin(), &ModelOrigin::Compiled);
    let first = build_cached(&assets(), &desc(), opts, &cache).unwrap();
    assert_eq!(first.model().origin(), &ModelOrigin::CompiledAndCached);
    let cached = build_cached(&assets(), &desc(), opts, &cache).unwrap();
    assert_eq!(cached.model().origin(), &ModelOrigin::Cached);
    assert_eq!(cached.nu(), fresh.nu());
    let (a, b) = (trajectory(fresh), trajectory(cached));
    assert_eq!(a.len(), b.len());
    assert!(
        a == b,
        "the cached model's trajectory differs from the compiled one's"
    );
    // Another scene is another entry: a heavier cube is compiled, not taken from the cache.
    let mut heavier = desc();
    heavier.objects[0].mass = 0.25;
    let other = build_cached(&assets(), &heavier, opts, &cache).unwrap();
    assert_eq!(other.model().origin(), &ModelOrigin::CompiledAndCached);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_damaged_entry_is_compiled_again_and_replaced() {
    let dir = scratch("damaged");
    let cache = ModelCache::at(&dir);
    let opts = SceneOptions::default();
    build_cached(&assets(), &desc(), opts, &cache).unwrap();
    let entry = ModelCache::key(assets().root(), &desc(), &opts);
    let path = dir.join(format!("{entry}.mjb"));
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x55;
    std::fs::write(&path, &bytes).unwrap();
    let again = build_cached(&assets(), &desc(), opts, &cache).unwrap();
    assert_eq!(again.model().origin(), &ModelOrigin::CompiledAndCached);
    // Truncated to its header: the same.
    std::fs::write(&path, &bytes[..40]).unwrap();
    let again = build_cached(&assets(), &desc(), opts, &cache).unwrap();
    assert_eq!(again.model().origin(), &ModelOrigin::CompiledAndCached);
    let last = build_cached(&assets(), &desc(), opts, &cache).unwrap();
    assert_eq!(last.model().origin(), &ModelOrigin::Cached);
    assert!(
        wbhold_sim::take_warnings().is_empty(),
        "a damaged entry never reaches MuJoCo's loader"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unwritable_cache_only_costs_the_compile() {
    let dir = scratch("unwritable");
    std::fs::create_dir_all(&dir).unwrap();
    // A file where the cache's folder should be.
    let blocker = dir.join("models");
    std::fs::write(&blocker, b"not a folder").unwrap();
    let sim = build_cached(
        &assets(),
        &desc(),
        SceneOptions::default(),
        &ModelCache::at(&blocker),
    )
    .unwrap();
    match sim.model().origin() {
        ModelOrigin::CompiledNotCached(why) => assert!(why.contains("models"), "{why}"),
        other => panic!("expected CompiledNotCached, got {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn keys_follow_every_input_of_the_model() {
    let root = assets();
    let opts = SceneOptions::default();
    let base = ModelCache::key(root.root(), &desc(), &opts);
    assert_eq!(base, ModelCache::key(root.root(), &desc(), &opts));
    let mut moved = desc();
    moved.objects[0].pos[0] += 1e-12;
    assert_ne!(base, ModelCache::key(root.root(), &moved, &opts));
    let welded = SceneOptions {
        weld_pelvis: Some([0.0, 0.0, 0.79]),
        ..opts
    };
    assert_ne!(base, ModelCache::key(root.root(), &desc(), &welded));
    assert_ne!(
        base,
        ModelCache::key(std::path::Path::new("/elsewhere"), &desc(), &opts)
    );
}

#[test]
fn a_changed_asset_is_caught_even_with_a_cached_model() {
    // A copy of the 2F-85's folder with the G1's: the cache holds the model, then one mesh file
    // changes (same size, new content): the next build names it instead of running.
    let src = assets();
    let dir = scratch("assets");
    std::fs::create_dir_all(&dir).unwrap();
    for sub in ["unitree_g1", "robotiq_2f85"] {
        let status = std::process::Command::new("cp")
            .arg("-r")
            .arg(src.root().join(sub))
            .arg(&dir)
            .status()
            .unwrap();
        assert!(status.success(), "copying {sub}");
    }
    let copy = Assets::at(&dir);
    let cache = ModelCache::at(dir.join("cache"));
    let opts = SceneOptions::default();
    build_cached(&copy, &desc(), opts, &cache).unwrap();
    let cached = build_cached(&copy, &desc(), opts, &cache).unwrap();
    assert_eq!(cached.model().origin(), &ModelOrigin::Cached);
    let file = dir.join("robotiq_2f85/2f85.xml");
    let mut bytes = std::fs::read(&file).unwrap();
    bytes[0] ^= 0x20;
    // A later modification time, whatever the file system's clock granularity.
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(&file, &bytes).unwrap();
    let err = build_cached(&copy, &desc(), opts, &cache).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("2f85.xml") && msg.contains("corrupt"), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}
