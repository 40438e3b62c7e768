//! A task's success criteria (`[[success]]`), evaluated on the final state of a run.
use crate::holds::Holds;
use serde::Serialize;
use wbhold_kin::frames::{Heading, distance, tilt_deg};
use wbhold_robot::Robot;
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

/// A world point in a prop's horizontal frame (relative to its `pos`, rotated by −yaw).
fn prop_local(p: &PropSpec, x: [f64; 3]) -> [f64; 3] {
    Heading {
        origin: p.pos,
        yaw: p.yaw_deg.to_radians(),
    }
    .from_world(x)
}

/// Evaluates every criterion of the task (in order).
pub fn evaluate(robot: &Robot, task: &TaskFile, holds: &Holds) -> Vec<CriterionResult> {
    task.success
        .iter()
        .map(|c| {
            let (ok, detail) = check(robot, task, holds, c);
            CriterionResult {
                kind: c.kind_name().into(),
                object: c.object().into(),
                ok,
                detail,
            }
        })
        .collect()
}

fn check(robot: &Robot, task: &TaskFile, holds: &Holds, c: &Criterion) -> (bool, String) {
    let object = c.object();
    let (Some(body), Some(spec)) = (
        robot.object(object).map(|o| o.body),
        task.objects.iter().find(|o| o.name == object),
    ) else {
        return (false, format!("no object `{object}` in the scene"));
    };
    let pos = robot.sim().xpos(body);
    // The lowest point below the centre, as the object lies now.
    let half_h = {
        let r = wbhold_kin::mat_from_quat(robot.sim().xquat(body));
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
            let t = tilt_deg(robot.sim().xquat(body));
            (
                t <= *max_tilt_deg,
                format!("tilted {t:.1}° (at most {max_tilt_deg}°)"),
            )
        }
        Criterion::Near {
            pos: p, tolerance, ..
        } => {
            let d = distance(pos, *p);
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
                     bottom {} mm above its surface",
                    l[0],
                    l[1],
                    signed_mm(bottom - surface)
                ),
            )
        }
    }
}

/// Metres as millimetres with one decimal, without a "-0.0" for a value that rounds to zero.
fn signed_mm(m: f64) -> String {
    let mm = (m * 1000.0 * 10.0).round() / 10.0;
    format!("{:.1}", if mm == 0.0 { 0.0 } else { mm })
}

#[cfg(test)]
mod tests {
    use super::signed_mm;

    #[test]
    fn millimetres_that_round_to_zero_have_no_sign() {
        assert_eq!(signed_mm(-0.00004), "0.0");
        assert_eq!(signed_mm(0.00004), "0.0");
        assert_eq!(signed_mm(-0.0012), "-1.2");
        assert_eq!(signed_mm(0.0305), "30.5");
    }
}
