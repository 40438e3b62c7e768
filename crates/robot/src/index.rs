//! The model index: every body, site and sensor the robot's layers read, looked up by name
//! once when the robot is built.
use crate::frame::{ArmFrame, SensorSum};
use wbhold_sim::{ObjectSpec, Side, Sim, SimError};

/// A task object in the model: its specification and where it lives in the state.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub name: String,
    pub spec: ObjectSpec,
    /// Body id.
    pub body: usize,
    /// Free-joint addresses: first qpos and first dof.
    pub qpos: usize,
    pub dof: usize,
}

/// A touch zone: the sensor(s) reading its force and its site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    pub sensors: SensorSum,
    pub site: usize,
}

/// Ids resolved once.
#[derive(Debug, Clone)]
pub struct ModelIndex {
    pub pelvis: usize,
    /// The torso body (`torso_link`): the arms' root.
    pub torso_body: usize,
    /// The floating base's first velocity address (linear velocity, world frame).
    pub base_dof: usize,
    /// Shoulder (pitch link) body of each arm.
    pub shoulders: [usize; 2],
    /// Wrist force sensor (sensordata address) and its site, per side.
    wrist_force: [(usize, usize); 2],
    /// The touch zones of each arm frame, per side, in [`ArmFrame::ALL`] order.
    zones: [[Zone; 4]; 2],
    /// The torso's touch zones (sensordata address, site), per side.
    torso: [(usize, usize); 2],
    /// The task objects, in the task's order.
    pub objects: Vec<Object>,
}

impl ModelIndex {
    pub fn new(sim: &Sim, objects: &[ObjectSpec]) -> Result<ModelIndex, SimError> {
        let objects = objects
            .iter()
            .map(|o| {
                let j = sim.joint(&format!("{}_free", o.name))?;
                Ok(Object {
                    name: o.name.clone(),
                    spec: o.clone(),
                    body: sim.body_id(&o.name)?,
                    qpos: j.qpos,
                    dof: j.dof,
                })
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        let per_side = |f: &dyn Fn(Side) -> Result<(usize, usize), SimError>| {
            Ok::<_, SimError>([f(Side::Left)?, f(Side::Right)?])
        };
        let wrist_force = per_side(&|s| {
            Ok((
                sim.sensor(&format!("{s}_wrist_force"))?.adr,
                sim.site_id(&format!("{s}_wrist_ft_site"))?,
            ))
        })?;
        let torso = per_side(&|s| {
            let name = format!("touch_torso_{s}");
            Ok((
                sim.sensor(&name)?.adr,
                sim.site_id(&format!("{name}_site"))?,
            ))
        })?;
        let zone = |side: Side, f: ArmFrame| -> Result<Zone, SimError> {
            Ok(Zone {
                sensors: SensorSum::new(sim, &f.sensors(sim.robot(), side))?,
                site: sim.site_id(&f.site(side))?,
            })
        };
        let frames = |side: Side| -> Result<[Zone; 4], SimError> {
            Ok([
                zone(side, ArmFrame::Pinch)?,
                zone(side, ArmFrame::Wrist)?,
                zone(side, ArmFrame::Forearm)?,
                zone(side, ArmFrame::UpperArm)?,
            ])
        };
        Ok(ModelIndex {
            pelvis: sim.body_id("pelvis")?,
            torso_body: sim.body_id("torso_link")?,
            base_dof: sim.joint("floating_base_joint")?.dof,
            shoulders: [
                sim.body_id("left_shoulder_pitch_link")?,
                sim.body_id("right_shoulder_pitch_link")?,
            ],
            wrist_force,
            zones: [frames(Side::Left)?, frames(Side::Right)?],
            torso,
            objects,
        })
    }

    /// The index of a task object, by name.
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }

    /// A task object, by name.
    pub fn object(&self, name: &str) -> Option<&Object> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// The touch zone of an arm frame.
    pub fn zone(&self, side: Side, frame: ArmFrame) -> Zone {
        self.zones[side.index()][frame as usize]
    }

    /// The torso's touch zone on a side: sensordata address and site.
    pub fn torso_zone(&self, side: Side) -> (usize, usize) {
        self.torso[side.index()]
    }

    /// The wrist force sensor of a side: sensordata address and site.
    pub fn wrist_force(&self, side: Side) -> (usize, usize) {
        self.wrist_force[side.index()]
    }
}
