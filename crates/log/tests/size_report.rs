//! File size / throughput report for a G1-sized setup. Not a check; run it with
//! `cargo test -p wbhold-log --release --test size_report -- --ignored --nocapture`.

mod common;

use std::time::Instant;

use wbhold_log::{GeomShape, GeomVisual, LogSetup, McapLogger};

fn g1_like(bodies: usize, joints: usize, touch: usize) -> LogSetup {
    LogSetup {
        task: "size_report".into(),
        bodies: std::iter::once("world".to_string())
            .chain((1..bodies).map(|i| format!("link_{i:02}_with_a_typical_name")))
            .collect(),
        joints: (0..joints).map(|j| format!("joint_{j:02}_joint")).collect(),
        touch_sensors: (0..touch).map(|s| format!("touch_{s}")).collect(),
        geoms: (1..bodies)
            .map(|b| GeomVisual {
                body: b,
                pos: [0.0; 3],
                quat: [1.0, 0.0, 0.0, 0.0],
                rgba: [0.7, 0.7, 0.7, 1.0],
                shape: GeomShape::Capsule {
                    radius: 0.04,
                    half_length: 0.1,
                },
                name: String::new(),
            })
            .collect(),
        ..LogSetup::default()
    }
}

#[test]
#[ignore = "report, not a check"]
fn size_report() {
    for (bodies, joints, snapshots) in [(3, 2, 200), (40, 29, 10_000), (40, 29, 50_000)] {
        let path = common::tmp_path(&format!("size-{bodies}-{snapshots}.mcap"));
        let mut logger = McapLogger::create(&path, g1_like(bodies, joints, 4)).expect("create");
        let start = Instant::now();
        for k in 0..snapshots {
            let t = k as f64 * 0.002;
            let mut snap = logger.snapshot_buffer();
            snap.time = t;
            for (b, (p, q)) in snap
                .body_pos
                .iter_mut()
                .zip(snap.body_quat.iter_mut())
                .enumerate()
            {
                let phase = t * 2.0 + b as f64 * 0.3;
                *p = [
                    0.3 * t + 0.01 * phase.sin(),
                    0.05 * phase.cos(),
                    0.8 - 0.02 * b as f64,
                ];
                let a = 0.2 * phase.sin();
                *q = [(a / 2.0).cos(), (a / 2.0).sin(), 0.0, 0.0];
            }
            for (j, p) in snap.joint_pos.iter_mut().enumerate() {
                *p = (t * 3.0 + j as f64).sin();
            }
            for (j, v) in snap.joint_vel.iter_mut().enumerate() {
                *v = 3.0 * (t * 3.0 + j as f64).cos();
            }
            for (j, e) in snap.joint_torque.iter_mut().enumerate() {
                *e = 20.0 * (t * 5.0 + j as f64).sin();
            }
            for (s, f) in snap.touch.iter_mut().enumerate() {
                *f = (300.0 * (t * 4.0 + s as f64).sin()).max(0.0);
            }
            logger.log(snap).expect("log");
        }
        let queued = start.elapsed();
        let stats = logger.finish().expect("finish");
        let total = start.elapsed();
        println!(
            "bodies={bodies} joints={joints} snapshots={snapshots}: {} bytes ({:.0} B/snapshot), \
             {} messages, log() loop {:.3} s, incl. finish {:.3} s ({:.1} us/snapshot)",
            stats.bytes,
            stats.bytes as f64 / snapshots as f64,
            stats.messages,
            queued.as_secs_f64(),
            total.as_secs_f64(),
            total.as_secs_f64() * 1e6 / snapshots as f64
        );
        let (ok, out) = common::run_validator(
            &path,
            &["--expect-topics", "/tf,/scene,/joint_states,/touch"],
        );
        assert!(ok, "{out}");
    }
}
