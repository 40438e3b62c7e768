//! Who moves the legs: the standing controller, or a learned walking policy with its velocity
//! and base-height command. Policies are loaded on first use, each once per robot.
use crate::RobotError;
use wbhold_policy::{
    Manifest, ManifestError, OnnxPolicy, Policy, PolicyDir, PolicyError, PolicyLegs,
};
use wbhold_sim::Sim;
use wbhold_task::PolicyName;

/// The manifest wbhold ships for `policy` (`policies/<name>.toml`).
pub fn shipped_manifest(policy: PolicyName) -> Result<Manifest, ManifestError> {
    match policy {
        PolicyName::Homie => Manifest::homie(),
        PolicyName::Amo => Manifest::amo(),
    }
}

/// The walking policies and the command they follow.
#[derive(Default)]
pub struct Locomotion {
    /// Policies loaded so far.
    policies: Vec<(PolicyName, PolicyLegs)>,
    /// The policy driving the legs; `None`: the standing controller does.
    walking: Option<PolicyName>,
    /// Base-height command for the policies (m); `None`: the policy's default.
    height: Option<f64>,
    /// The velocity command sent last (vx, vy, yaw rate).
    velocity: [f64; 3],
}

impl Locomotion {
    /// The policy walking now, if any.
    pub fn walking(&self) -> Option<PolicyName> {
        self.walking
    }

    /// The walking velocity command (vx, vy, yaw rate); zero while the standing controller
    /// has the legs.
    pub fn command(&self) -> [f64; 3] {
        match self.walking {
            Some(_) => self.velocity,
            None => [0.0; 3],
        }
    }

    /// The base-height command (m), if one is set.
    pub fn height(&self) -> Option<f64> {
        self.height
    }

    /// The walking policy's legs, if a policy walks.
    pub fn walker(&mut self) -> Option<&mut PolicyLegs> {
        let name = self.walking?;
        self.policies
            .iter_mut()
            .find(|(n, _)| *n == name)
            .map(|(_, l)| l)
    }

    fn legs(&mut self, sim: &Sim, name: PolicyName) -> Result<&mut PolicyLegs, RobotError> {
        if let Some(i) = self.policies.iter().position(|(n, _)| *n == name) {
            return Ok(&mut self.policies[i].1);
        }
        let manifest = shipped_manifest(name).map_err(PolicyError::from)?;
        let policy = OnnxPolicy::load(&manifest, &PolicyDir::locate())?;
        let legs = PolicyLegs::new(sim, policy)?;
        self.policies.push((name, legs));
        let last = self.policies.len() - 1;
        Ok(&mut self.policies[last].1)
    }

    /// Loads `names` now (each once), so that a missing or wrong weights file is found before
    /// the first tick instead of at the first walk.
    pub fn preload(&mut self, sim: &Sim, names: &[PolicyName]) -> Result<(), RobotError> {
        for &name in names {
            self.legs(sim, name)?;
        }
        Ok(())
    }

    /// Sets the walking policy's velocity command (heading frame), switching to the policy
    /// (with a fresh history) if the standing controller had the legs.
    pub fn set_command(
        &mut self,
        sim: &Sim,
        name: PolicyName,
        vx: f64,
        vy: f64,
        yaw_rate: f64,
    ) -> Result<(), RobotError> {
        let switching = self.walking != Some(name);
        let height = self.height;
        self.velocity = [vx, vy, yaw_rate];
        let legs = self.legs(sim, name)?;
        let mut cmd = legs.policy().manifest().default_command();
        cmd.vx = vx;
        cmd.vy = vy;
        cmd.yaw_rate = yaw_rate;
        if let Some(h) = height {
            cmd.height = h;
        }
        legs.set_command(cmd)?;
        if switching {
            legs.reset();
        }
        self.walking = Some(name);
        Ok(())
    }

    /// Sets the policies' base-height command (m; `None`: their default) and applies it now
    /// if a policy is walking.
    pub fn set_height(&mut self, sim: &Sim, height: Option<f64>) -> Result<(), RobotError> {
        self.height = height;
        if let Some(name) = self.walking {
            let [vx, vy, w] = self.velocity;
            self.set_command(sim, name, vx, vy, w)?;
        }
        Ok(())
    }

    /// Back to the policies' default base height (applied with the next command).
    pub fn clear_height(&mut self) {
        self.height = None;
    }

    /// The standing controller takes the legs; `true` if a policy had them.
    pub fn stop_walking(&mut self) -> bool {
        self.walking.take().is_some()
    }
}
