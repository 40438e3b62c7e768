//! Shared helpers of the policy tests: the composed scene on a flat floor, the robot placed the
//! way `World::new` places it, HOMIE and the AMO stand-in, and a 1 kHz loop.
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use wbhold_control::{Grippers, StandConfig, StandingController, UpperBodyController, Variant};
use wbhold_policy::standin::{MlpSpec, write_mlp};
use wbhold_policy::{Manifest, OnnxPolicy, PolicyDir, PolicyLegs, math};
use wbhold_sim::Sim;

/// A flat floor with nothing on it (the shipped stand.toml has a table 0.8 m ahead).
pub const FLAT_TASK: &str = r#"
[task]
name = "policy-flat"

[[steps]]
kind = "hold"
duration = 30.0
"#;

pub fn assets() -> wbhold_sim::Assets {
    wbhold_sim::Assets::locate().expect("assets: set WBHOLD_ASSETS or run python3 scripts/setup.py")
}

/// The composed G1 + 2F-85 scene at qpos0 (not placed).
pub fn sim() -> Sim {
    let task = wbhold_task::parse_task_str(FLAT_TASK, Path::new("policy-flat.toml"))
        .expect("flat task parses");
    wbhold_sim::build(&assets(), &task.scene()).expect("scene builds")
}

/// The composed scene with the robot standing at the default leg pose, feet on the floor, like
/// `World::new` (HOMIE's default legs: `StandConfig::default()`).
pub fn placed_sim() -> Sim {
    let mut sim = sim();
    let stand = StandingController::new(&sim, StandConfig::default()).expect("standing");
    let pose = stand.pose_by_name();
    wbhold_control::place_robot(&mut sim, &pose, [0.0, 0.0], 0.0).expect("place");
    sim
}

pub fn policies() -> PolicyDir {
    PolicyDir::locate()
}

pub fn homie() -> OnnxPolicy {
    OnnxPolicy::load(&Manifest::homie().expect("homie.toml"), &policies())
        .expect("HOMIE loads: run scripts/setup.py or set WBHOLD_POLICIES")
}

/// The AMO manifest with its main network replaced by a random-weight stand-in of the same
/// signature, written once per test binary under the cargo target tmpdir.
pub fn amo_standin_manifest() -> Manifest {
    static FILE: OnceLock<(PathBuf, String)> = OnceLock::new();
    let (path, sha) = FILE.get_or_init(|| {
        let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("amo-standin-{}", env!("CARGO_CRATE_NAME")))
            .join("amo_policy.onnx");
        let sha = write_mlp(&MlpSpec::amo(7), &path).expect("write the stand-in");
        (path, sha)
    });
    let mut m = Manifest::amo().expect("amo.toml");
    m.network.file = path.clone();
    m.network.sha256 = Some(sha.clone());
    m
}

pub fn amo_standin() -> OnnxPolicy {
    OnnxPolicy::load(&amo_standin_manifest(), &policies()).expect("AMO stand-in loads")
}

/// Heading-frame (yaw-only) linear velocity of the pelvis.
pub fn heading_velocity(sim: &Sim) -> [f64; 3] {
    let base = sim.joint("floating_base_joint").expect("free joint");
    let v = sim.qvel();
    let (_, yaw) = base_state(sim);
    let (s, c) = yaw.sin_cos();
    let (x, y) = (v[base.dof], v[base.dof + 1]);
    [c * x + s * y, -s * x + c * y, v[base.dof + 2]]
}

/// Base-frame (pelvis-frame) linear velocity and world yaw of the pelvis.
pub fn base_state(sim: &Sim) -> ([f64; 3], f64) {
    let base = sim.joint("floating_base_joint").expect("free joint");
    let v = sim.qvel();
    let vw = [v[base.dof], v[base.dof + 1], v[base.dof + 2]];
    let q = sim.xquat(sim.body_id("pelvis").expect("pelvis"));
    let vb = math::quat_rotate([q[0], -q[1], -q[2], -q[3]], vw);
    let yaw = (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
    (vb, yaw)
}

/// Pelvis below 0.5 m or tilted more than 45° (the run loop's fall test).
pub fn fallen(sim: &Sim) -> bool {
    let pelvis = sim.body_id("pelvis").expect("pelvis");
    let p = sim.xpos(pelvis);
    let q = sim.xquat(pelvis);
    let zz = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    p[2] < 0.5 || zz.clamp(-1.0, 1.0).acos().to_degrees() > 45.0
}

/// The robot under a policy: legs (or legs + waist) from the policy, the rest of the upper
/// body held by wbhold's upper-body controller at its start pose, grippers open.
pub struct Rig {
    pub sim: Sim,
    pub legs: PolicyLegs,
    pub upper: UpperBodyController,
    pub grippers: Grippers,
    pub cmd: Vec<f64>,
}

impl Rig {
    pub fn new(policy: OnnxPolicy) -> Rig {
        let sim = placed_sim();
        let legs = PolicyLegs::new(&sim, policy).expect("policy legs");
        let upper = UpperBodyController::new(&sim, Variant::Full).expect("upper body");
        let grippers = Grippers::new(&sim).expect("grippers");
        let cmd = vec![0.0; sim.nu()];
        Rig {
            sim,
            legs,
            upper,
            grippers,
            cmd,
        }
    }

    /// One 1 kHz tick. The policy runs after the upper-body controller, so that for AMO its
    /// waist torques replace the upper-body controller's.
    pub fn tick(&mut self) {
        self.sim.step1();
        self.upper.compute(&self.sim, &mut self.cmd);
        self.legs
            .compute(&self.sim, &mut self.cmd)
            .expect("policy step");
        self.grippers.compute(&self.sim, &mut self.cmd);
        self.sim.ctrl_mut().copy_from_slice(&self.cmd);
        self.sim.step2().expect("stable simulation");
    }

    pub fn time(&self) -> f64 {
        self.sim.time()
    }
}

/// Velocity tracking over a window, sampled at 50 Hz.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tracking {
    pub mean_vx: f64,
    pub mean_vy: f64,
    pub mean_abs_dvx: f64,
    pub mean_abs_dvy: f64,
    /// The same two in the heading (yaw-only) frame.
    pub heading_abs_dvx: f64,
    pub heading_abs_dvy: f64,
    /// Mean yaw rate from the unwrapped yaw at the window's ends (rad/s).
    pub yaw_rate: f64,
    pub fell: bool,
}

/// Runs `seconds`, statistics over the last `window` seconds against the command (vx, vy).
pub fn walk(rig: &mut Rig, seconds: f64, window: f64, cmd_v: [f64; 2]) -> Tracking {
    let dt = rig.sim.timestep();
    let ticks = (seconds / dt).round() as u64;
    let start = ((seconds - window) / dt).round() as u64;
    let every = (0.02 / dt).round() as u64;
    let (mut n, mut sx, mut sy, mut adx, mut ady) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut hdx, mut hdy) = (0.0, 0.0);
    let (mut yaw_prev, mut yaw_acc) = (None::<f64>, 0.0);
    let (mut t_first, mut t_last) = (0.0, 0.0);
    for t in 0..ticks {
        rig.tick();
        if fallen(&rig.sim) {
            return Tracking {
                fell: true,
                ..Default::default()
            };
        }
        if t + 1 >= start && (t + 1 - start).is_multiple_of(every) {
            let (v, yaw) = base_state(&rig.sim);
            n += 1.0;
            sx += v[0];
            sy += v[1];
            adx += (v[0] - cmd_v[0]).abs();
            ady += (v[1] - cmd_v[1]).abs();
            let h = heading_velocity(&rig.sim);
            hdx += (h[0] - cmd_v[0]).abs();
            hdy += (h[1] - cmd_v[1]).abs();
            if let Some(p) = yaw_prev {
                yaw_acc += math::wrap_pi(yaw - p);
            } else {
                t_first = rig.time();
            }
            t_last = rig.time();
            yaw_prev = Some(yaw);
        }
    }
    let span = t_last - t_first;
    Tracking {
        mean_vx: sx / n,
        mean_vy: sy / n,
        mean_abs_dvx: adx / n,
        mean_abs_dvy: ady / n,
        heading_abs_dvx: hdx / n,
        heading_abs_dvy: hdy / n,
        yaw_rate: if span > 0.0 { yaw_acc / span } else { 0.0 },
        fell: false,
    }
}
