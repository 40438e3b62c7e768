//! Shared test helpers: the composed model of `tasks/stand.toml` with the robot standing, and a
//! small deterministic RNG (no extra dependency).
#![allow(dead_code)]
use std::path::Path;
use wbhold_control::{StandConfig, StandingController, place_robot};
use wbhold_sim::{Assets, Model, Sim};

/// SplitMix64.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The stand task's scene with the robot placed standing as `wbhold run` does; returns the sim
/// (for its model) and the start qpos.
pub fn standing() -> (Sim, Vec<f64>) {
    let task = wbhold_task::parse_task_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tasks/stand.toml"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let assets = Assets::locate().unwrap_or_else(|e| panic!("{e}"));
    let mut sim = wbhold_sim::build(&assets, &task.scene()).unwrap_or_else(|e| panic!("{e}"));
    let legs =
        StandingController::new(&sim, StandConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let pose = legs.pose_by_name();
    place_robot(
        &mut sim,
        &pose,
        [task.robot.base_pos[0], task.robot.base_pos[1]],
        task.robot.base_yaw_deg.to_radians(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let q = sim.qpos().to_vec();
    (sim, q)
}

pub fn model_and_start() -> (Model, Vec<f64>) {
    let (sim, q) = standing();
    (sim.model().clone(), q)
}

/// Uniform random values of the configuration's IK joints, `shrink` of each range kept clear
/// of both limits.
pub fn sample_joints(cfg: &wbhold_kin::Configuration, rng: &mut Rng, shrink: f64) -> Vec<f64> {
    cfg.joints()
        .iter()
        .map(|j| {
            let [lo, hi] = j.range.expect("every G1 upper-body joint is limited");
            let m = shrink * (hi - lo);
            rng.range(lo + m, hi - m)
        })
        .collect()
}

/// The rotation vector of a small rotation R ≈ I + [ω]× (accurate to O(θ³)).
pub fn small_rotation_vector(r: &[f64; 9]) -> [f64; 3] {
    [
        0.5 * (r[7] - r[5]),
        0.5 * (r[2] - r[6]),
        0.5 * (r[3] - r[1]),
    ]
}

/// a · bᵀ for row-major 3 × 3 matrices.
pub fn mul_transpose(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut m = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            m[3 * i + j] = (0..3).map(|k| a[3 * i + k] * b[3 * j + k]).sum();
        }
    }
    m
}
