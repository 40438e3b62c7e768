//! A task's success criteria (`[[success]]`), evaluated on the final state of a run.
use crate::holds::Holds;
use crate::run::World;
use serde::Serialize;
use wbhold_task::{Criterion, PropKind, PropSpec, TaskFile};

/// How far (m) above a surface an object's bottom may float and still rest on it (contact
/// penetration and tilt).
pub const RESTING_GAP: f64 = 0.02;

/// One criterion's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CriterionResult {
    pub kind: String,
    pub object: String,
    pub ok: bool,
    /// What was measured.
    pub detail: String,
}

/// The tilt (degrees) of a body's z axis from the world's vertical.
pub fn tilt_deg(q: [f64; 4]) -> f64 {
    let zz = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
    zz.clamp(-1.0, 1.0).acos().to_degrees()
}

/// A world point in a prop's horizontal frame (relative to its `pos`, rotated by −yaw).
fn prop_local(p: &PropSpec, x: [f64; 3]) -> [f64; 3] {
    let (s, c) = p.yaw_deg.to_radians().sin_cos();
    let d = [x[0] - p.pos[0], x[1] - p.pos[1], x[2] - p.pos[2]];
    [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]
}

/// Evaluates every criterion of the task (in order).
pub fn evaluate(world: &World, task: &TaskFile, holds: &Holds) -> Vec<CriterionResult> {
    task.success
        .iter()
        .map(|c| {
            let (ok, detail) = check(world, task, holds, c);
            CriterionResult {
                kind: c.kind_name().into(),
                object: c.object().into(),
                ok,
                detail,
            }
        })
        .collect()
}

fn check(world: &World, task: &TaskFile, holds: &Holds, c: &Criterion) -> (bool, String) {
    let object = c.object();
    let (Some(body), Some(spec)) = (
        world.object_body(object),
        task.objects.iter().find(|o| o.name == object),
    ) else {
        return (false, format!("no object `{object}` in the scene"));
    };
    let pos = world.sim.xpos(body);
    // The lowest point below the centre, as the object lies now.
    let half_h = {
        let r = wbhold_kin::mat_from_quat(world.sim.xquat(body));
        spec.shape.half_height_turned([r[6], r[7], r[8]])
    };
    let at = format!("at ({:.3}, {:.3}, {:.3})", pos[0], pos[1], pos[2]);
    let prop = |name: &str| task.props.iter().find(|p| p.name == name);
    match c {
        Criterion::Held { .. } => match holds.get(object) {
            Some(h) => (true, format!("{}, {at}", h.describe())),
            None => (false, format!("not held, {at}")),
        },
        Criterion::Upright { max_tilt_deg, .. } => {
            let t = tilt_deg(world.sim.xquat(body));
            (
                t <= *max_tilt_deg,
                format!("tilted {t:.1}° (at most {max_tilt_deg}°)"),
            )
        }
        Criterion::Near {
            pos: p, tolerance, ..
        } => {
            let d = (0..3).map(|k| (pos[k] - p[k]).powi(2)).sum::<f64>().sqrt();
            (
                d <= *tolerance,
                format!(
                    "{:.0} mm from the target (at most {:.0} mm)",
                    d * 1e3,
                    tolerance * 1e3
                ),
            )
        }
        Criterion::On { prop: name, .. } | Criterion::Inside { prop: name, .. } => {
            let Some(p) = prop(name) else {
                return (false, format!("no prop `{name}` in the scene"));
            };
            let l = prop_local(p, pos);
            // Footprint half extents, and the surface height relative to `pos`.
            let (hx, hy, surface, top) = match p.kind {
                PropKind::Table { half_size } | PropKind::Block { half_size }
                    if matches!(c, Criterion::On { .. }) =>
                {
                    let surface = if matches!(p.kind, PropKind::Table { .. }) {
                        0.0
                    } else {
                        half_size[2]
                    };
                    (half_size[0], half_size[1], surface, f64::INFINITY)
                }
                PropKind::Container { half_size, wall } => (
                    half_size[0] - wall,
                    half_size[1] - wall,
                    wall,
                    2.0 * half_size[2],
                ),
                _ => return (false, format!("`{name}` is not a container")),
            };
            let inside_xy = l[0].abs() <= hx && l[1].abs() <= hy;
            let bottom = l[2] - half_h;
            let ok = match c {
                Criterion::Inside { .. } => {
                    inside_xy && bottom >= surface - RESTING_GAP && l[2] < top
                }
                _ => inside_xy && (bottom - surface).abs() <= RESTING_GAP,
            };
            (
                ok,
                format!(
                    "{at}: {:.3}, {:.3} m from `{name}`'s centre (footprint ±{hx:.3}, ±{hy:.3}), \
                     bottom {:.3} m above its surface",
                    l[0],
                    l[1],
                    bottom - surface
                ),
            )
        }
    }
}
