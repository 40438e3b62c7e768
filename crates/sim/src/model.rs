//! The compiled model and the name lookups shared by [`crate::Sim`] and [`crate::Kinematics`].
//! Joints, bodies, sites and sensors are looked up by name once at start-up; everything
//! downstream keeps the indices.
use crate::SimError;
use crate::variant::Robot;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::{MjtGeomBase, MjtObjBase};
use std::sync::Arc;

/// A hinge/slide joint of the model, resolved by name.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRef {
    pub name: String,
    pub id: usize,
    pub qpos: usize,
    pub dof: usize,
    /// Position limits, if the joint is limited.
    pub range: Option<[f64; 2]>,
    /// Actuator force limits (N·m).
    pub force_range: [f64; 2],
}
/// A sensor's slice in `sensordata`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SensorRef {
    pub id: usize,
    pub adr: usize,
    pub dim: usize,
}
/// Static description of a geom, for visualisation (see [`Sim::geometry`]).
#[derive(Debug, Clone)]
pub struct GeomInfo {
    pub name: String,
    pub body: usize,
    pub kind: GeomKind,
    pub pos: [f64; 3],
    pub quat: [f64; 4],
    pub rgba: [f32; 4],
}
/// Geometry of a geom in its own frame.
#[derive(Debug, Clone)]
pub enum GeomKind {
    Plane {
        half_size: [f64; 2],
    },
    Sphere {
        radius: f64,
    },
    Capsule {
        radius: f64,
        half_length: f64,
    },
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    Ellipsoid {
        radii: [f64; 3],
    },
    Box {
        half_size: [f64; 3],
    },
    Mesh {
        vertices: Vec<[f32; 3]>,
        faces: Vec<[u32; 3]>,
    },
}

/// A compiled model, shared (cheaply clonable) between the simulation and scratch data.
#[derive(Clone)]
pub struct Model {
    pub(crate) inner: Arc<MjModel>,
    /// The variant it was composed as (body and end-effectors).
    pub(crate) robot: Robot,
    /// Compiled here or loaded from the compiled-model cache.
    pub(crate) origin: crate::ModelOrigin,
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("nq", &self.nq())
            .field("nv", &self.nv())
            .field("nu", &self.nu())
            .finish()
    }
}

impl Model {
    pub fn new(model: MjModel) -> Model {
        Model {
            inner: Arc::new(model),
            robot: Robot::default(),
            origin: crate::ModelOrigin::default(),
        }
    }

    /// Whether the model was compiled for this build or loaded from the cache.
    pub fn origin(&self) -> &crate::ModelOrigin {
        &self.origin
    }

    /// The variant this model was composed as.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// A joint that exists only to keep the 29-motor layout (the 23-DoF's placeholders on dummy
    /// bodies hung from the world): not on the pelvis's kinematic tree. Such joints get no
    /// torque and are not moved by the IK.
    pub fn is_placeholder_joint(&self, name: &str) -> Result<bool, SimError> {
        let j = self.id(MjtObjBase::mjOBJ_JOINT, "joint", name)?;
        let pelvis = self.body_id("pelvis")?;
        let m = &*self.inner;
        let body = m.jnt_bodyid()[j] as usize;
        Ok(m.body_rootid()[body] != m.body_rootid()[pelvis])
    }

    pub fn raw(&self) -> &MjModel {
        &self.inner
    }
    pub fn nq(&self) -> usize {
        self.inner.ffi().nq as usize
    }
    pub fn nv(&self) -> usize {
        self.inner.ffi().nv as usize
    }
    pub fn nu(&self) -> usize {
        self.inner.ffi().nu as usize
    }
    pub fn nbody(&self) -> usize {
        self.inner.ffi().nbody as usize
    }
    pub fn ngeom(&self) -> usize {
        self.inner.ffi().ngeom as usize
    }
    pub fn timestep(&self) -> f64 {
        self.inner.opt().timestep
    }
    /// Gravitational acceleration (m/s², world frame).
    pub fn gravity(&self) -> [f64; 3] {
        self.inner.opt().gravity
    }

    fn id(&self, ty: MjtObjBase, kind: &'static str, name: &str) -> Result<usize, SimError> {
        self.inner
            .name_to_id(ty, name)
            .ok_or_else(|| SimError::MissingName {
                kind,
                name: name.to_string(),
            })
    }

    fn name_of(&self, ty: MjtObjBase, id: usize) -> String {
        self.inner.id_to_name(ty, id).unwrap_or("").to_string()
    }

    pub fn body_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(MjtObjBase::mjOBJ_BODY, "body", name)
    }
    pub fn site_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(MjtObjBase::mjOBJ_SITE, "site", name)
    }
    pub fn geom_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(MjtObjBase::mjOBJ_GEOM, "geom", name)
    }
    pub fn body_name(&self, id: usize) -> String {
        self.name_of(MjtObjBase::mjOBJ_BODY, id)
    }
    /// A geom's name, or `geom<id>` for an unnamed one.
    pub fn geom_name(&self, id: usize) -> String {
        let n = self.name_of(MjtObjBase::mjOBJ_GEOM, id);
        if n.is_empty() {
            let body = self
                .inner
                .geom_bodyid()
                .get(id)
                .copied()
                .unwrap_or(-1)
                .max(0) as usize;
            format!("geom{id}@{}", self.body_name(body))
        } else {
            n
        }
    }
    /// Names of the mesh assets.
    pub fn mesh_names(&self) -> Vec<String> {
        (0..self.inner.ffi().nmesh as usize)
            .map(|i| self.name_of(MjtObjBase::mjOBJ_MESH, i))
            .collect()
    }

    pub fn body_names(&self) -> Vec<String> {
        (0..self.nbody()).map(|i| self.body_name(i)).collect()
    }

    pub fn joint(&self, name: &str) -> Result<JointRef, SimError> {
        let id = self.id(MjtObjBase::mjOBJ_JOINT, "joint", name)?;
        let m = &*self.inner;
        let limited = m.jnt_limited()[id];
        Ok(JointRef {
            name: name.to_string(),
            id,
            qpos: m.jnt_qposadr()[id] as usize,
            dof: m.jnt_dofadr()[id] as usize,
            range: limited.then(|| m.jnt_range()[id]),
            force_range: m.jnt_actfrcrange()[id],
        })
    }

    /// Names of the hinge and slide joints (everything but free and ball joints), in model order.
    pub fn scalar_joint_names(&self) -> Vec<String> {
        let m = &*self.inner;
        (0..m.ffi().njnt as usize)
            .filter(|&j| {
                let t = m.jnt_type()[j] as i32;
                t == mujoco_rs::mujoco_c::mjtJoint::mjJNT_HINGE as i32
                    || t == mujoco_rs::mujoco_c::mjtJoint::mjJNT_SLIDE as i32
            })
            .map(|j| self.name_of(MjtObjBase::mjOBJ_JOINT, j))
            .collect()
    }

    /// The actuator whose transmission is the named joint (only joint actuators count: the
    /// grippers' tendon actuators never match a G1 joint).
    pub fn actuator_for_joint(&self, joint: &str) -> Result<usize, SimError> {
        let j = self.id(MjtObjBase::mjOBJ_JOINT, "joint", joint)?;
        let m = &*self.inner;
        (0..self.nu())
            .find(|&a| {
                m.actuator_trntype()[a] as i32 == mujoco_rs::mujoco_c::mjtTrn::mjTRN_JOINT as i32
                    && m.actuator_trnid()[a][0] as usize == j
            })
            .ok_or_else(|| SimError::MissingName {
                kind: "actuator for joint",
                name: joint.to_string(),
            })
    }

    pub fn actuator_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(MjtObjBase::mjOBJ_ACTUATOR, "actuator", name)
    }

    pub fn actuator_names(&self) -> Vec<String> {
        (0..self.nu())
            .map(|a| self.name_of(MjtObjBase::mjOBJ_ACTUATOR, a))
            .collect()
    }

    /// Control range of an actuator, if limited.
    pub fn ctrl_range(&self, actuator: usize) -> Option<[f64; 2]> {
        (self.inner.actuator_ctrllimited()[actuator])
            .then(|| self.inner.actuator_ctrlrange()[actuator])
    }

    pub fn sensor(&self, name: &str) -> Result<SensorRef, SimError> {
        let id = self.id(MjtObjBase::mjOBJ_SENSOR, "sensor", name)?;
        Ok(SensorRef {
            id,
            adr: self.inner.sensor_adr()[id] as usize,
            dim: self.inner.sensor_dim()[id] as usize,
        })
    }

    pub fn sensor_names(&self) -> Vec<String> {
        (0..self.inner.ffi().nsensor as usize)
            .map(|s| self.name_of(MjtObjBase::mjOBJ_SENSOR, s))
            .collect()
    }

    pub fn site_names(&self) -> Vec<String> {
        (0..self.inner.ffi().nsite as usize)
            .map(|s| self.name_of(MjtObjBase::mjOBJ_SITE, s))
            .collect()
    }

    /// Position address of a free joint's 7 values (pos, quat).
    pub fn free_joint_qpos(&self, joint: &str) -> Result<usize, SimError> {
        let id = self.id(MjtObjBase::mjOBJ_JOINT, "joint", joint)?;
        Ok(self.inner.jnt_qposadr()[id] as usize)
    }

    /// The body a geom belongs to.
    pub fn geom_body(&self, geom: usize) -> usize {
        self.inner.geom_bodyid()[geom] as usize
    }
    pub fn site_size(&self, site: usize) -> [f64; 3] {
        self.inner.site_size()[site]
    }
    pub fn geom_size(&self, geom: usize) -> [f64; 3] {
        self.inner.geom_size()[geom]
    }
    /// Geoms of a body that take part in collisions.
    pub fn collision_geoms(&self, body: usize) -> Vec<usize> {
        let m = &*self.inner;
        (0..m.ffi().ngeom as usize)
            .filter(|&g| m.geom_bodyid()[g] as usize == body)
            .filter(|&g| m.geom_contype()[g] != 0 || m.geom_conaffinity()[g] != 0)
            .collect()
    }
    /// Total mass of the model.
    pub fn total_mass(&self) -> f64 {
        self.inner.body_subtreemass()[0]
    }
    pub fn subtree_mass(&self, body: usize) -> f64 {
        self.inner.body_subtreemass()[body]
    }

    /// Describes every visible geom for the logger (mesh vertices from the compiled model).
    pub fn geometry(&self) -> Vec<GeomInfo> {
        let m = &*self.inner;
        let mut out = Vec::new();
        for g in 0..m.ffi().ngeom as usize {
            // Visual geoms of menagerie models are group 2 (collision duplicates are group 3);
            // our own geoms (floor, objects, props) are group 0.
            let group = m.geom_group()[g];
            if group == 3 {
                continue;
            }
            let size = m.geom_size()[g];
            let kind = match m.geom_type()[g] {
                MjtGeomBase::mjGEOM_PLANE => GeomKind::Plane {
                    half_size: [size[0], size[1]],
                },
                MjtGeomBase::mjGEOM_SPHERE => GeomKind::Sphere { radius: size[0] },
                MjtGeomBase::mjGEOM_CAPSULE => GeomKind::Capsule {
                    radius: size[0],
                    half_length: size[1],
                },
                MjtGeomBase::mjGEOM_CYLINDER => GeomKind::Cylinder {
                    radius: size[0],
                    half_length: size[1],
                },
                MjtGeomBase::mjGEOM_ELLIPSOID => GeomKind::Ellipsoid { radii: size },
                MjtGeomBase::mjGEOM_BOX => GeomKind::Box { half_size: size },
                MjtGeomBase::mjGEOM_MESH => {
                    let mesh = m.geom_dataid()[g];
                    if mesh < 0 {
                        continue;
                    }
                    let mesh = mesh as usize;
                    let va = m.mesh_vertadr()[mesh] as usize;
                    let vn = m.mesh_vertnum()[mesh] as usize;
                    let fa = m.mesh_faceadr()[mesh] as usize;
                    let fnum = m.mesh_facenum()[mesh] as usize;
                    let vertices = m.mesh_vert()[va..va + vn].to_vec();
                    let faces = m.mesh_face()[fa..fa + fnum]
                        .iter()
                        .map(|f| [f[0] as u32, f[1] as u32, f[2] as u32])
                        .collect();
                    GeomKind::Mesh { vertices, faces }
                }
                _ => continue,
            };
            let mat = m.geom_matid()[g];
            let rgba = if mat >= 0 {
                m.mat_rgba()[mat as usize]
            } else {
                m.geom_rgba()[g]
            };
            out.push(GeomInfo {
                name: self.name_of(MjtObjBase::mjOBJ_GEOM, g),
                body: m.geom_bodyid()[g] as usize,
                kind,
                pos: m.geom_pos()[g],
                quat: m.geom_quat()[g],
                rgba,
            });
        }
        out
    }
}
