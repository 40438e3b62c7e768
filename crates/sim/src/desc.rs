//! What a scene is made of, as the simulation needs it: the robot variant, the free objects,
//! the static props and the timestep ([`SceneDesc`]), and the composition's options that are
//! not part of a task file ([`SceneOptions`]). The task format (`wbhold-task`) parses its
//! files into these types and converts a task into a [`SceneDesc`]; this crate knows nothing of
//! task files.
use serde::Serialize;

/// An arm of the robot (and its hand). Every per-arm array is indexed by [`Side::index`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// Both sides, in array order.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// 0 for left, 1 for right (the order of every per-side array).
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }

    /// The side of an array index (0 left, anything else right).
    pub fn of_index(i: usize) -> Side {
        if i == 0 { Side::Left } else { Side::Right }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// +1 on the left (the +y side of the robot), −1 on the right.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A G1 body variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize)]
pub enum RobotBody {
    /// Unitree G1, 29 actuated DoF. TOML: `"g1_29dof"`.
    #[default]
    #[serde(rename = "g1_29dof")]
    G1_29dof,
    /// Unitree's own 23-DoF G1 (no waist roll/pitch, no wrist pitch/yaw; its six placeholder
    /// joints on dummy bodies are left out of control). TOML: `"g1_23dof"`.
    #[serde(rename = "g1_23dof")]
    G1_23dof,
}

impl RobotBody {
    /// The task-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            RobotBody::G1_29dof => "g1_29dof",
            RobotBody::G1_23dof => "g1_23dof",
        }
    }
}

/// An end-effector on an arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize)]
pub enum EndEffector {
    /// Robotiq 2F-85 parallel gripper on each wrist. TOML: `"robotiq_2f85"`.
    #[default]
    #[serde(rename = "robotiq_2f85")]
    Robotiq2f85,
    /// Wonik Allegro hand (16 joints; postures open / power / pinch). TOML: `"allegro"`.
    #[serde(rename = "allegro")]
    Allegro,
    /// No end-effector: the bare wrist. TOML: `"none"`.
    #[serde(rename = "none")]
    None,
}

impl EndEffector {
    /// The task-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            EndEffector::Robotiq2f85 => "robotiq_2f85",
            EndEffector::Allegro => "allegro",
            EndEffector::None => "none",
        }
    }
}

/// A free rigid body the robot may carry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectSpec {
    pub name: String,
    pub shape: Shape,
    /// kg, > 0.
    pub mass: f64,
    /// MuJoCo `[sliding, torsional, rolling]`.
    pub friction: [f64; 3],
    /// World position of the body centre at start, metres.
    pub pos: [f64; 3],
    pub yaw_deg: f64,
    pub rgba: [f32; 4],
}

impl ObjectSpec {
    pub const DEFAULT_FRICTION: [f64; 3] = [1.0, 0.005, 0.0001];
    pub const DEFAULT_RGBA: [f32; 4] = [0.8, 0.3, 0.2, 1.0];
}

/// Object geometry (half extents / radii in metres).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    Box { half_size: [f64; 3] },
    Cylinder { radius: f64, half_height: f64 },
    Sphere { radius: f64 },
}

impl Shape {
    /// Half of the vertical extent in an orientation given by the world z row of its rotation
    /// (`rz`: the world z components of the object's x, y and z axes), metres: how far the
    /// lowest point lies below the centre, however the object is turned (e.g. a bottle on its
    /// side).
    pub fn half_height_turned(&self, rz: [f64; 3]) -> f64 {
        match self {
            Shape::Box { half_size } => (0..3).map(|i| rz[i].abs() * half_size[i]).sum(),
            Shape::Cylinder {
                radius,
                half_height,
            } => {
                let c = rz[2].clamp(-1.0, 1.0);
                c.abs() * half_height + (1.0 - c * c).sqrt() * radius
            }
            Shape::Sphere { radius } => *radius,
        }
    }

    /// Half of the vertical extent when upright (yaw only), metres.
    pub fn half_height(&self) -> f64 {
        match self {
            Shape::Box { half_size } => half_size[2],
            Shape::Cylinder { half_height, .. } => *half_height,
            Shape::Sphere { radius } => *radius,
        }
    }

    /// Half extent along a horizontal world direction `d` (unit) of the shape turned `yaw`
    /// (rad) about the vertical.
    pub fn half_extent_along(&self, yaw: f64, d: [f64; 2]) -> f64 {
        match self {
            Shape::Box { half_size } => {
                let (s, c) = yaw.sin_cos();
                // The object's axes in the world.
                let ax = [c, s];
                let ay = [-s, c];
                half_size[0] * (ax[0] * d[0] + ax[1] * d[1]).abs()
                    + half_size[1] * (ay[0] * d[0] + ay[1] * d[1]).abs()
            }
            Shape::Cylinder { radius, .. } => *radius,
            Shape::Sphere { radius } => *radius,
        }
    }
}

/// Static scenery.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PropSpec {
    pub name: String,
    pub kind: PropKind,
    /// See [`PropKind`] for which point of the prop this is.
    pub pos: [f64; 3],
    pub yaw_deg: f64,
    pub rgba: [f32; 4],
}

impl PropSpec {
    pub const DEFAULT_RGBA: [f32; 4] = [0.6, 0.6, 0.6, 1.0];
    pub const DEFAULT_CONTAINER_WALL: f64 = 0.01;
}

/// Prop geometry (half extents in metres).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PropKind {
    /// Table top slab `half_size`; `pos` is the centre of the top surface.
    /// Legs down to the floor are the simulator's business.
    Table { half_size: [f64; 3] },
    /// Open-topped box with outer half extents `half_size` and wall/floor
    /// thickness `wall`; `pos` is the centre of the (outer) floor underside.
    Container { half_size: [f64; 3], wall: f64 },
    /// Static box; `pos` is its centre.
    Block { half_size: [f64; 3] },
}

/// Everything the composition needs to build a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneDesc {
    /// Physics timestep (s).
    pub timestep: f64,
    pub body: RobotBody,
    /// The end-effector of each arm (left, right).
    pub end_effectors: [EndEffector; 2],
    pub objects: Vec<ObjectSpec>,
    pub props: Vec<PropSpec>,
}

impl Default for SceneDesc {
    /// The default robot on an open floor at a 1 ms timestep.
    fn default() -> Self {
        SceneDesc {
            timestep: 0.001,
            body: RobotBody::default(),
            end_effectors: [EndEffector::default(); 2],
            objects: Vec::new(),
            props: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_round_trip() {
        for s in Side::BOTH {
            assert_eq!(Side::of_index(s.index()), s);
            assert_eq!(s.other().other(), s);
            assert_eq!(s.sign(), -s.other().sign());
        }
        assert_eq!(Side::Left.to_string(), "left");
    }

    #[test]
    fn a_tipped_bottle_is_lower() {
        let bottle = Shape::Cylinder {
            radius: 0.03,
            half_height: 0.1,
        };
        assert!((bottle.half_height_turned([0.0, 0.0, 1.0]) - 0.1).abs() < 1e-12);
        // On its side: its radius below the centre.
        assert!((bottle.half_height_turned([0.0, 1.0, 0.0]) - 0.03).abs() < 1e-12);
    }

    #[test]
    fn half_extent_of_a_turned_box() {
        let b = Shape::Box {
            half_size: [0.1, 0.05, 0.2],
        };
        assert!((b.half_extent_along(0.0, [1.0, 0.0]) - 0.1).abs() < 1e-12);
        let q = std::f64::consts::FRAC_PI_2;
        assert!((b.half_extent_along(q, [1.0, 0.0]) - 0.05).abs() < 1e-12);
    }
}

/// Options of the composition that are not part of a task file (tests, experiments).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SceneOptions {
    /// Weld the pelvis, upright, to this world position: isolates the upper body from balance
    /// in controller tests.
    pub weld_pelvis: Option<[f64; 3]>,
    /// A payload rigidly at each pinch point (kg per hand): a small non-colliding sphere on
    /// each wrist_yaw_link, for the load experiments.
    pub pinch_load_kg: Option<f64>,
}
