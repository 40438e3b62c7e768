//! The environment's hands: a helper (a person, in the paper's tasks) holds objects still where
//! it put them, until the robot holds them. Applied inside the tick, before the controllers.
use crate::index::Object;
use wbhold_kin::frames::{quat_conj, quat_mul};
use wbhold_kin::mat_from_quat;
use wbhold_sim::Sim;

/// Stiffness of a helper's hand holding an object (N/m; critically damped for the object's
/// mass): soft enough for the robot to push the object into place.
pub const HELPER_STIFFNESS: f64 = 40.0;
/// Its rotational stiffness (N·m/rad) and damping (N·m·s/rad).
pub const HELPER_ROT_STIFFNESS: f64 = 0.1;
pub const HELPER_ROT_DAMPING: f64 = 0.01;

/// An object a helper's hand holds, and the world pose it holds it at.
#[derive(Debug, Clone, Copy)]
struct Presented {
    /// Index in the model index's objects.
    index: usize,
    pos: [f64; 3],
    /// Orientation `[w, x, y, z]`.
    quat: [f64; 4],
}

/// The objects helpers hold now.
#[derive(Debug, Clone, Default)]
pub struct Helper {
    presented: Vec<Presented>,
}

impl Helper {
    pub fn with_capacity(n: usize) -> Helper {
        Helper {
            presented: Vec::with_capacity(n),
        }
    }

    /// A helper's hand takes object `index` to a world pose and holds it there (see
    /// [`crate::Robot::present`]): the object is put there at rest now.
    pub fn present(
        &mut self,
        sim: &mut Sim,
        index: usize,
        object: &Object,
        pos: [f64; 3],
        quat: [f64; 4],
    ) {
        self.presented.retain(|h| h.index != index);
        self.presented.push(Presented { index, pos, quat });
        let (qa, da) = (object.qpos, object.dof);
        sim.qpos_mut()[qa..qa + 3].copy_from_slice(&pos);
        sim.qpos_mut()[qa + 3..qa + 7].copy_from_slice(&quat);
        sim.qvel_mut()[da..da + 6].fill(0.0);
        sim.forward();
    }

    /// The helper lets go of object `index` (if it held it): physics alone takes it from here.
    pub fn let_go(&mut self, sim: &mut Sim, index: usize, object: &Object) {
        if self.presented.iter().any(|h| h.index == index) {
            sim.set_external_wrench(object.body, [0.0; 3], [0.0; 3]);
        }
        self.presented.retain(|h| h.index != index);
    }

    /// Whether a helper holds object `index`.
    pub fn holds(&self, index: usize) -> bool {
        self.presented.iter().any(|h| h.index == index)
    }

    /// The helpers' wrench on each object they hold: a spring–damper to its pose plus its
    /// weight carried. Allocation-free.
    pub fn apply(&self, sim: &mut Sim, objects: &[Object]) {
        for h in &self.presented {
            let Presented {
                index,
                pos: target,
                quat: tq,
            } = *h;
            let object = &objects[index];
            let body = object.body;
            let da = object.dof;
            let m = object.spec.mass;
            let x = sim.xpos(body);
            let q = sim.xquat(body);
            let v = &sim.qvel()[da..da + 6];
            let k = HELPER_STIFFNESS;
            let c = 2.0 * (k * m).sqrt();
            let g = sim.gravity();
            let mut f = [0.0; 3];
            for a in 0..3 {
                // The spring–damper, and the object's weight carried.
                f[a] = k * (target[a] - x[a]) - c * v[a] - m * g[a];
            }
            // Orientation: the rotation vector of target · q⁻¹ (world frame), and the angular
            // velocity (the free joint's is in the body frame).
            let e = quat_mul(tq, quat_conj(q));
            let s = if e[0] < 0.0 { -2.0 } else { 2.0 };
            let r = mat_from_quat(q);
            let mut t = [0.0; 3];
            for a in 0..3 {
                let w = r[3 * a] * v[3] + r[3 * a + 1] * v[4] + r[3 * a + 2] * v[5];
                t[a] = HELPER_ROT_STIFFNESS * s * e[a + 1] - HELPER_ROT_DAMPING * w;
            }
            sim.set_external_wrench(body, f, t);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.presented.is_empty()
    }
}
