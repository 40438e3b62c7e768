//! [`PolicyLegs`]: a policy in the 1 kHz loop — the observation read from the simulation, the
//! policy every `decimation` ticks, joint PD torques for the policy's action joints every tick.
use crate::error::PolicyError;
use crate::math;
use crate::policy::{Command, OnnxPolicy, Policy, PolicyInput};
use wbhold_sim::Sim;

/// One action joint, resolved by name in the simulated model.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatedJoint {
    pub name: String,
    pub qpos: usize,
    pub dof: usize,
    pub actuator: usize,
    pub kp: f64,
    pub kd: f64,
    /// min(manifest torque limit, the model's actuator/joint limit), N·m.
    pub tau_max: f64,
    pub default: f64,
}

/// The lower body under a learned policy. Drop-in for `StandingController::compute`: it writes
/// only the actuators of the policy's action joints (for AMO the waist too: call it after the
/// upper-body controller, or leave the waist out of that one, see
/// [`PolicyLegs::commands_joint`]).
pub struct PolicyLegs<P: Policy = OnnxPolicy> {
    policy: P,
    decimation: u64,
    tick: u64,
    base_dof: usize,
    body: usize,
    imu_site: usize,
    /// (qpos, dof) of every policy joint, policy order.
    observed: Vec<(usize, usize)>,
    actuated: Vec<ActuatedJoint>,
    /// Joint targets (rad), action order.
    targets: Vec<f64>,
    input: PolicyInput,
    command: Command,
}

impl<P: Policy> std::fmt::Debug for PolicyLegs<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolicyLegs")
            .field("policy", &self.policy.manifest().name)
            .field("decimation", &self.decimation)
            .field("tick", &self.tick)
            .field("actuated", &self.actuated)
            .finish()
    }
}

impl<P: Policy> PolicyLegs<P> {
    /// Resolves every joint, body and site of the policy's manifest by name in `sim`, once.
    /// The command starts at the manifest's defaults, the targets at the default pose.
    pub fn new(sim: &Sim, policy: P) -> Result<PolicyLegs<P>, PolicyError> {
        let m = policy.manifest();
        let unknown =
            |field: String, kind: &'static str, name: &str, extra: &str| PolicyError::UnknownName {
                manifest: m.source.clone(),
                field,
                kind,
                name: name.to_string(),
                extra: extra.to_string(),
            };
        let dt = sim.timestep();
        let ticks = 1.0 / (m.timing.policy_hz * dt);
        let decimation = ticks.round();
        if !(decimation >= 1.0 && (ticks - decimation).abs() < 1e-6) {
            return Err(PolicyError::Timing {
                manifest: m.source.clone(),
                policy_hz: m.timing.policy_hz,
                timestep: dt,
            });
        }
        let base = sim.joint(&m.base.free_joint).map_err(|_| {
            unknown(
                "base.free_joint".into(),
                "joint",
                &m.base.free_joint,
                " (the floating base's free joint)",
            )
        })?;
        // A free joint has 6 dofs and is not a hinge or slide.
        if sim.scalar_joint_names().contains(&m.base.free_joint) || base.dof + 6 > sim.nv() {
            return Err(unknown(
                "base.free_joint".into(),
                "free joint",
                &m.base.free_joint,
                " (that joint is not the floating base's free joint)",
            ));
        }
        let body = sim
            .body_id(&m.base.body)
            .map_err(|_| unknown("base.body".into(), "body", &m.base.body, ""))?;
        let imu_site = sim
            .site_id(&m.base.imu_site)
            .map_err(|_| unknown("base.imu_site".into(), "site", &m.base.imu_site, ""))?;
        let mut observed = Vec::with_capacity(m.joints.len());
        for (i, j) in m.joints.iter().enumerate() {
            let r = sim.joint(&j.name).map_err(|_| {
                unknown(
                    format!("joints[{i}].name"),
                    "joint",
                    &j.name,
                    "; joints are mapped onto the model by name",
                )
            })?;
            observed.push((r.qpos, r.dof));
        }
        let mut actuated = Vec::with_capacity(m.action.joints.len());
        for (k, name) in m.action.joints.iter().enumerate() {
            let field = format!("action.joints[{k}]");
            let i = m
                .joint_index(name)
                .ok_or_else(|| unknown(field.clone(), "policy joint", name, ""))?;
            let spec = &m.joints[i];
            let r = sim
                .joint(name)
                .map_err(|_| unknown(field.clone(), "joint", name, ""))?;
            let actuator = sim.actuator_for_joint(name).map_err(|_| {
                unknown(
                    field.clone(),
                    "actuator for joint",
                    name,
                    " (only joint actuators count)",
                )
            })?;
            let model_limit = sim
                .ctrl_range(actuator)
                .map(|c| c[0].abs().min(c[1].abs()))
                .unwrap_or(f64::INFINITY)
                .min(if r.force_range[1] > r.force_range[0] {
                    r.force_range[0].abs().min(r.force_range[1].abs())
                } else {
                    f64::INFINITY
                });
            let (Some(kp), Some(kd), Some(lim)) = (spec.kp, spec.kd, spec.torque_limit) else {
                return Err(PolicyError::Input(format!(
                    "joints[{i}]: action joint `{name}` needs kp, kd and torque_limit"
                )));
            };
            actuated.push(ActuatedJoint {
                name: name.clone(),
                qpos: r.qpos,
                dof: r.dof,
                actuator,
                kp,
                kd,
                tau_max: lim.min(model_limit),
                default: spec.default,
            });
        }
        let command = m.default_command();
        let mut input = PolicyInput::new(m.joints.len());
        input.command = command;
        Ok(PolicyLegs {
            targets: actuated.iter().map(|a| a.default).collect(),
            decimation: decimation as u64,
            tick: 0,
            base_dof: base.dof,
            body,
            imu_site,
            observed,
            actuated,
            input,
            command,
            policy,
        })
    }

    pub fn policy(&self) -> &P {
        &self.policy
    }

    pub fn policy_mut(&mut self) -> &mut P {
        &mut self.policy
    }

    /// Ticks per policy step.
    pub fn decimation(&self) -> u64 {
        self.decimation
    }

    /// Ticks computed since the start or the last reset.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// Sets the command, used from the next policy step on. Values outside the trained ranges
    /// are passed through (see `Manifest::out_of_range`); non-finite values are refused.
    pub fn set_command(&mut self, cmd: Command) -> Result<(), PolicyError> {
        cmd.check_finite()?;
        self.command = cmd;
        Ok(())
    }

    pub fn command(&self) -> Command {
        self.command
    }

    /// The joints this controller writes torques for (the policy's action joints).
    pub fn actuated(&self) -> &[ActuatedJoint] {
        &self.actuated
    }

    /// Whether this controller drives the named joint (e.g. AMO's waist joints, which the
    /// caller's upper-body controller must then leave alone).
    pub fn commands_joint(&self, name: &str) -> bool {
        self.actuated.iter().any(|a| a.name == name)
    }

    /// The joint position targets of the last policy step (rad), action order.
    pub fn targets(&self) -> &[f64] {
        &self.targets
    }

    /// Restarts the policy (history, previous action, gait) and the tick counter; the targets
    /// go back to the default pose.
    pub fn reset(&mut self) {
        self.policy.reset();
        self.tick = 0;
        for (t, a) in self.targets.iter_mut().zip(&self.actuated) {
            *t = a.default;
        }
    }

    /// The policy's input for the current simulation state (valid after `Sim::step1` or
    /// `Sim::forward`), with the current command. No allocation.
    pub fn read_input(&self, sim: &Sim, input: &mut PolicyInput) {
        let (q, v) = (sim.qpos(), sim.qvel());
        for ((qi, qdi), &(a, d)) in input
            .q
            .iter_mut()
            .zip(input.qd.iter_mut())
            .zip(&self.observed)
        {
            *qi = q[a];
            *qdi = v[d];
        }
        // The free joint's angular velocity is in the body frame; the IMU reads it in its own.
        let rot = sim.site_xmat(self.imu_site);
        let w_body = [
            v[self.base_dof + 3],
            v[self.base_dof + 4],
            v[self.base_dof + 5],
        ];
        let w_world = math::quat_rotate(sim.xquat(self.body), w_body);
        input.imu_rot = rot;
        input.imu_ang_vel = math::mat_t_vec(&rot, w_world);
        input.command = self.command;
    }

    /// One policy step on the current simulation state: reads the input, runs the policy and
    /// sets the joint targets `default + action.scale · action`. [`PolicyLegs::compute`] calls
    /// it every `decimation` ticks.
    pub fn step_policy(&mut self, sim: &Sim) -> Result<(), PolicyError> {
        // Moved out and back so that `read_input` can borrow `self`; the empty placeholder
        // does not allocate.
        let mut input = std::mem::replace(&mut self.input, PolicyInput::new(0));
        self.read_input(sim, &mut input);
        let scale = self.policy.manifest().action.scale;
        let result = match self.policy.step(&input) {
            Ok(action) => {
                for ((t, a), j) in self.targets.iter_mut().zip(action).zip(&self.actuated) {
                    *t = j.default + scale * f64::from(*a);
                }
                Ok(())
            }
            Err(e) => Err(e),
        };
        self.input = input;
        result
    }

    /// One tick: every `decimation` ticks (from the first) the policy runs on the current state
    /// and sets new targets; every tick the action joints get
    /// `τ = kp (q_target − q) − kd q̇`, clipped to ±tau_max, in `cmd` (indexed by actuator).
    /// Other entries of `cmd` are left as they are. On an error the previous targets stay.
    pub fn compute(&mut self, sim: &Sim, cmd: &mut [f64]) -> Result<(), PolicyError> {
        let policy_tick = self.tick.is_multiple_of(self.decimation);
        self.tick += 1;
        let result = if policy_tick {
            self.step_policy(sim)
        } else {
            Ok(())
        };
        let (q, v) = (sim.qpos(), sim.qvel());
        for (j, t) in self.actuated.iter().zip(&self.targets) {
            let tau = j.kp * (t - q[j.qpos]) - j.kd * v[j.dof];
            if let Some(c) = cmd.get_mut(j.actuator) {
                *c = tau.clamp(-j.tau_max, j.tau_max);
            }
        }
        result
    }
}
