//! The running simulation: one MjData owned by one thread, name lookups done once at start-up.
use crate::SimError;
use crate::model::Model;
use mujoco_rs::prelude::*;
use std::sync::Arc;

/// What [`Sim::state`] holds: everything `mj_step` reads (MuJoCo's "integration" state: time,
/// qpos, qvel, act, ctrl, applied forces, mocap, the solver's warm start), so a restored state
/// steps exactly as the original did.
const STATE_SPEC: u32 = mujoco_rs::mujoco_c::mjtState::mjSTATE_INTEGRATION as u32;

/// MuJoCo's version this build is bound to.
pub const MUJOCO_VERSION: &str = "3.17.0";

/// Checks the linked MuJoCo library's version string.
pub fn check_mujoco_version() -> Result<(), SimError> {
    // Every path to a simulation passes here first: MuJoCo's messages go to our handler.
    crate::messages::install_handler();
    // SAFETY: mj_versionString returns a static NUL-terminated string.
    let found = unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) }
        .to_string_lossy()
        .into_owned();
    if found != MUJOCO_VERSION {
        return Err(SimError::MujocoVersion {
            found,
            expected: MUJOCO_VERSION.to_string(),
        });
    }
    Ok(())
}

/// One contact (see [`Sim::contacts`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactInfo {
    pub geoms: [usize; 2],
    pub pos: [f64; 3],
    pub normal: [f64; 3],
    pub normal_force: f64,
}

/// One contact as [`Sim::for_each_contact_detail`] reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactDetail {
    pub geoms: [usize; 2],
    /// World position (m).
    pub pos: [f64; 3],
    /// Unit normal, from the first geom toward the second (world frame).
    pub normal: [f64; 3],
    /// Normal force (N, ≥ 0 while pressing).
    pub normal_force: f64,
    /// The tangential (friction) force on the second geom, world frame (N).
    pub tangential: [f64; 3],
    /// The whole contact force on the second geom, world frame (N).
    pub force: [f64; 3],
    /// The contact's sliding friction coefficient.
    pub mu: f64,
}

/// The simulation.
pub struct Sim {
    model: Model,
    data: MjData<Arc<MjModel>>,
    warnings_seen: [i32; 8],
    /// Wall time spent in MuJoCo's stepping ([`Sim::physics_time`]).
    physics: std::time::Duration,
}

impl std::fmt::Debug for Sim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim")
            .field("nq", &self.nq())
            .field("nv", &self.nv())
            .field("nu", &self.nu())
            .field("time", &self.time())
            .finish()
    }
}

impl std::ops::Deref for Sim {
    type Target = Model;
    fn deref(&self) -> &Model {
        &self.model
    }
}

impl Sim {
    /// Wraps a compiled model; the state starts at qpos0.
    pub fn new(model: MjModel) -> Result<Sim, SimError> {
        check_mujoco_version()?;
        let model = Model::new(model);
        let mut data = MjData::new(model.inner.clone());
        data.forward();
        Ok(Sim {
            model,
            data,
            warnings_seen: [0; 8],
            physics: std::time::Duration::ZERO,
        })
    }

    /// Records the variant the model was composed as ([`crate::build`] does).
    pub fn with_robot(mut self, robot: crate::variant::Robot) -> Sim {
        self.model.robot = robot;
        self
    }

    /// Records where the model came from ([`crate::build_cached`] does).
    pub(crate) fn with_origin(mut self, origin: crate::ModelOrigin) -> Sim {
        self.model.origin = origin;
        self
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn time(&self) -> f64 {
        self.data.time()
    }
    /// Scratch kinematics data on this model, at the simulation's current configuration.
    pub fn kinematics(&self) -> crate::Kinematics {
        let mut k = crate::Kinematics::new(&self.model);
        k.qpos_mut().copy_from_slice(self.data.qpos());
        k.qvel_mut().copy_from_slice(self.data.qvel());
        k.update();
        k
    }

    // ---- state ----
    pub fn qpos(&self) -> &[f64] {
        self.data.qpos()
    }
    pub fn qpos_mut(&mut self) -> &mut [f64] {
        self.data.qpos_mut()
    }
    pub fn qvel(&self) -> &[f64] {
        self.data.qvel()
    }
    pub fn qvel_mut(&mut self) -> &mut [f64] {
        self.data.qvel_mut()
    }
    pub fn ctrl(&self) -> &[f64] {
        self.data.ctrl()
    }
    pub fn ctrl_mut(&mut self) -> &mut [f64] {
        self.data.ctrl_mut()
    }
    /// Bias forces C(q, q̇)q̇ + G(q) at the current state (valid after [`Sim::step1`]/forward).
    pub fn qfrc_bias(&self) -> &[f64] {
        self.data.qfrc_bias()
    }
    /// Net actuator force on each dof.
    pub fn qfrc_actuator(&self) -> &[f64] {
        self.data.qfrc_actuator()
    }
    pub fn sensordata(&self) -> &[f64] {
        self.data.sensordata()
    }
    pub fn xpos(&self, body: usize) -> [f64; 3] {
        self.data.xpos()[body]
    }
    pub fn xquat(&self, body: usize) -> [f64; 4] {
        self.data.xquat()[body]
    }
    pub fn body_xpos_all(&self) -> &[[f64; 3]] {
        self.data.xpos()
    }
    pub fn body_xquat_all(&self) -> &[[f64; 4]] {
        self.data.xquat()
    }
    pub fn site_xpos(&self, site: usize) -> [f64; 3] {
        self.data.site_xpos()[site]
    }
    /// World rotation matrix of a site, row-major.
    pub fn site_xmat(&self, site: usize) -> [f64; 9] {
        self.data.site_xmat()[site]
    }
    /// Centre of mass of the subtree rooted at `body` (valid after step1/forward).
    pub fn subtree_com(&self, body: usize) -> [f64; 3] {
        self.data.subtree_com()[body]
    }
    pub fn geom_xpos(&self, geom: usize) -> [f64; 3] {
        self.data.geom_xpos()[geom]
    }
    pub fn ncon(&self) -> usize {
        self.data.ffi().ncon.max(0) as usize
    }

    /// The two geoms of contact `i` (< [`Sim::ncon`]); allocation-free, for per-tick checks.
    pub fn contact_geoms(&self, i: usize) -> [usize; 2] {
        let c = &self.data.contact()[i];
        [c.geom1.max(0) as usize, c.geom2.max(0) as usize]
    }

    /// Sets the external force and torque (world frame, at the body's CoM) on a body, kept until
    /// changed (MuJoCo's xfrc_applied).
    pub fn set_external_wrench(&mut self, body: usize, force: [f64; 3], torque: [f64; 3]) {
        let w = &mut self.data.xfrc_applied_mut()[body];
        w[..3].copy_from_slice(&force);
        w[3..].copy_from_slice(&torque);
    }

    /// The current contacts: geoms, world position, normal (first row of the contact frame) and
    /// normal force (N). Allocates: for tests, diagnostics and per-step (not per-tick) checks.
    pub fn contacts(&self) -> Vec<ContactInfo> {
        self.data
            .contact()
            .iter()
            .enumerate()
            .map(|(i, c)| ContactInfo {
                geoms: [c.geom1.max(0) as usize, c.geom2.max(0) as usize],
                pos: c.pos,
                normal: [c.frame[0], c.frame[1], c.frame[2]],
                normal_force: self.data.contact_force(i)[0],
            })
            .collect()
    }

    /// Calls `f(pos, force)` for every current contact: its world position and the contact
    /// force on the second geom in world coordinates (N). Allocation-free (for logging).
    pub fn for_each_contact_force(&self, mut f: impl FnMut([f64; 3], [f64; 3])) {
        self.for_each_contact_detail(|c| f(c.pos, c.force));
    }

    /// Calls `f` for every current contact with its force, also split into normal and
    /// tangential parts, and its friction coefficient. Allocation-free (for logging).
    pub fn for_each_contact_detail(&self, mut f: impl FnMut(&ContactDetail)) {
        for (i, c) in self.data.contact().iter().enumerate() {
            let Ok(l) = self.data.try_contact_force(i) else {
                continue;
            };
            // contact_force is in the contact frame, whose rows are the normal and tangents.
            let r = &c.frame;
            f(&ContactDetail {
                geoms: [c.geom1.max(0) as usize, c.geom2.max(0) as usize],
                pos: c.pos,
                normal: [r[0], r[1], r[2]],
                normal_force: l[0],
                tangential: std::array::from_fn(|k| l[1] * r[3 + k] + l[2] * r[6 + k]),
                force: std::array::from_fn(|k| l[0] * r[k] + l[1] * r[3 + k] + l[2] * r[6 + k]),
                mu: c.friction[0],
            });
        }
    }

    // ---- stepping ----
    /// Recomputes everything derived from the current state (mj_forward).
    pub fn forward(&mut self) {
        self.data.forward();
    }

    /// First half of a step: kinematics, CoM, bias forces for the current state. Controllers
    /// read the state between [`Sim::step1`] and [`Sim::step2`].
    pub fn step1(&mut self) {
        let t0 = std::time::Instant::now();
        self.data.step1();
        self.physics += t0.elapsed();
    }

    /// Second half of a step: dynamics with the current ctrl, integration. Returns an error when
    /// the state is no longer finite or MuJoCo raised a warning (bad qacc, full contact buffer…).
    pub fn step2(&mut self) -> Result<(), SimError> {
        let t0 = std::time::Instant::now();
        self.data.step2();
        self.physics += t0.elapsed();
        self.check_stable()
    }

    /// step1 + step2 with the ctrl already in place.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t0 = std::time::Instant::now();
        self.data.step();
        self.physics += t0.elapsed();
        self.check_stable()
    }

    /// Wall time spent inside MuJoCo's stepping (`mj_step`, `mj_step1`, `mj_step2`) since this
    /// `Sim` was made: what a run's physics cost, beside everything else it did. Two clock
    /// reads per call (≈ 40 ns against a step of 0.1–0.3 ms); not part of the simulated state.
    pub fn physics_time(&self) -> std::time::Duration {
        self.physics
    }

    fn check_stable(&mut self) -> Result<(), SimError> {
        let time = self.data.time();
        let warn = self.data.warning();
        let names = [
            "inertia",
            "contact buffer full",
            "constraint buffer full",
            "bad qpos",
            "bad qvel",
            "bad qacc (unstable)",
            "bad ctrl",
            "",
        ];
        for (i, name) in names.iter().enumerate().take(7) {
            let n = warn[i].number;
            if n > self.warnings_seen[i] {
                self.warnings_seen[i] = n;
                // The inertia warning is reported at compile time for massless bodies; only
                // runtime instabilities stop a run.
                if i >= 1 {
                    return Err(SimError::Unstable {
                        time,
                        reason: format!("MuJoCo warning: {name}"),
                    });
                }
            }
        }
        if self
            .data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .any(|v| !v.is_finite())
        {
            return Err(SimError::Unstable {
                time,
                reason: "non-finite state (NaN or inf)".into(),
            });
        }
        Ok(())
    }

    /// A full copy of the physical state (time, qpos, qvel, act, …) for determinism checks and
    /// resets.
    pub fn state(&self) -> Box<[f64]> {
        self.data.state(STATE_SPEC)
    }

    /// Puts back a state taken with [`Sim::state`] (of this model): benches restart from a
    /// saved mid-task snapshot with it.
    pub fn set_state(&mut self, state: &[f64]) -> Result<(), SimError> {
        self.data
            .set_state(state, STATE_SPEC)
            .map_err(|e| SimError::Other(format!("restoring a saved state: {e:?}")))
    }
}
