//! Conversion of [`GeomVisual`]s into a Foxglove `SceneUpdate`, and frame naming.

use std::collections::HashSet;

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, Duration, KeyValuePair, Point3, Pose, Quaternion,
    SceneEntity, SceneUpdate, SpherePrimitive, TriangleListPrimitive, Vector3,
};

use crate::{GeomShape, GeomVisual, LogError};

/// Frame id of body 0 and parent of every `/tf` transform.
pub(crate) const WORLD_FRAME: &str = "world";
/// Full width drawn for an infinite (half size 0) plane.
const INFINITE_PLANE_SIZE: f64 = 20.0;
/// Thickness of the cube drawn for a plane; its top face is the plane.
const PLANE_THICKNESS: f64 = 0.001;

/// `name`, unless empty or already taken: then `<prefix>_<index>` (made unique).
fn pick(name: &str, index: usize, prefix: &str, taken: &mut HashSet<String>) -> String {
    let mut chosen = if name.is_empty() || taken.contains(name) {
        format!("{prefix}_{index}")
    } else {
        name.to_string()
    };
    while taken.contains(&chosen) {
        chosen.push('_');
    }
    taken.insert(chosen.clone());
    chosen
}

/// Names as given, except that empty or duplicate ones become `<prefix>_<index>`.
pub(crate) fn unique_names(names: &[String], prefix: &str) -> Vec<String> {
    let mut taken = HashSet::new();
    names
        .iter()
        .enumerate()
        .map(|(i, name)| pick(name, i, prefix, &mut taken))
        .collect()
}

/// Frame ids for the bodies: body 0 is always `world`, the others keep their names unless
/// empty or duplicate (then `body_<index>`).
pub(crate) fn frame_names(bodies: &[String]) -> Vec<String> {
    let mut taken = HashSet::from([WORLD_FRAME.to_string()]);
    bodies
        .iter()
        .enumerate()
        .map(|(i, name)| {
            if i == 0 {
                WORLD_FRAME.to_string()
            } else {
                pick(name, i, "body", &mut taken)
            }
        })
        .collect()
}

fn color(rgba: [f32; 4]) -> Color {
    Color {
        r: f64::from(rgba[0]),
        g: f64::from(rgba[1]),
        b: f64::from(rgba[2]),
        a: f64::from(rgba[3]),
    }
}

fn vec3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

/// Normalised w, x, y, z quaternion (identity if degenerate).
fn normalize(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if n.is_finite() && n > 1e-12 {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// Rotates `v` by the unit quaternion `q` (w, x, y, z).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let u = [x, y, z];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [
        v[0] + w * t[0] + ut[0],
        v[1] + w * t[1] + ut[1],
        v[2] + w * t[2] + ut[2],
    ]
}

fn pose(pos: [f64; 3], q: [f64; 4]) -> Pose {
    Pose {
        position: Some(vec3(pos)),
        orientation: Some(Quaternion {
            x: q[1],
            y: q[2],
            z: q[3],
            w: q[0],
        }),
    }
}

/// Position of a point at `offset` (geom-local) from the geom origin, in the body frame.
fn offset(geom: &GeomVisual, q: [f64; 4], local: [f64; 3]) -> [f64; 3] {
    let d = rotate(q, local);
    [geom.pos[0] + d[0], geom.pos[1] + d[1], geom.pos[2] + d[2]]
}

fn check_finite(geom: &GeomVisual, values: &[f64]) -> Result<(), LogError> {
    if values.iter().all(|v| v.is_finite() && *v >= 0.0) {
        Ok(())
    } else {
        Err(LogError::InvalidSetup(format!(
            "geom {:?}: sizes must be finite and non-negative, got {values:?}",
            geom.name
        )))
    }
}

fn add_geom(entity: &mut SceneEntity, geom: &GeomVisual) -> Result<(), LogError> {
    let q = normalize(geom.quat);
    let color = Some(color(geom.rgba));
    let center = pose(geom.pos, q);
    match &geom.shape {
        GeomShape::Plane { half_size } => {
            check_finite(geom, half_size)?;
            let side = |h: f64| {
                if h > 0.0 {
                    2.0 * h
                } else {
                    INFINITE_PLANE_SIZE
                }
            };
            entity.cubes.push(CubePrimitive {
                pose: Some(pose(offset(geom, q, [0.0, 0.0, -PLANE_THICKNESS / 2.0]), q)),
                size: Some(vec3([
                    side(half_size[0]),
                    side(half_size[1]),
                    PLANE_THICKNESS,
                ])),
                color,
            });
        }
        GeomShape::Sphere { radius } => {
            check_finite(geom, &[*radius])?;
            entity.spheres.push(SpherePrimitive {
                pose: Some(center),
                size: Some(vec3([2.0 * radius; 3])),
                color,
            });
        }
        GeomShape::Ellipsoid { radii } => {
            check_finite(geom, radii)?;
            entity.spheres.push(SpherePrimitive {
                pose: Some(center),
                size: Some(vec3(radii.map(|r| 2.0 * r))),
                color,
            });
        }
        GeomShape::Box { half_size } => {
            check_finite(geom, half_size)?;
            entity.cubes.push(CubePrimitive {
                pose: Some(center),
                size: Some(vec3(half_size.map(|h| 2.0 * h))),
                color,
            });
        }
        GeomShape::Cylinder {
            radius,
            half_length,
        } => {
            check_finite(geom, &[*radius, *half_length])?;
            entity.cylinders.push(CylinderPrimitive {
                pose: Some(center),
                size: Some(vec3([2.0 * radius, 2.0 * radius, 2.0 * half_length])),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            });
        }
        GeomShape::Capsule {
            radius,
            half_length,
        } => {
            check_finite(geom, &[*radius, *half_length])?;
            entity.cylinders.push(CylinderPrimitive {
                pose: Some(center),
                size: Some(vec3([2.0 * radius, 2.0 * radius, 2.0 * half_length])),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            });
            for sign in [1.0, -1.0] {
                entity.spheres.push(SpherePrimitive {
                    pose: Some(pose(offset(geom, q, [0.0, 0.0, sign * half_length]), q)),
                    size: Some(vec3([2.0 * radius; 3])),
                    color,
                });
            }
        }
        GeomShape::Mesh { vertices, faces } => {
            let n = vertices.len();
            if let Some(bad) = faces.iter().flatten().find(|&&i| i as usize >= n) {
                return Err(LogError::InvalidSetup(format!(
                    "mesh geom {:?}: face index {bad} out of range for {n} vertices",
                    geom.name
                )));
            }
            entity.triangles.push(TriangleListPrimitive {
                pose: Some(center),
                points: vertices
                    .iter()
                    .map(|v| Point3 {
                        x: f64::from(v[0]),
                        y: f64::from(v[1]),
                        z: f64::from(v[2]),
                    })
                    .collect(),
                color,
                colors: Vec::new(),
                indices: faces.iter().flatten().copied().collect(),
            });
        }
    }
    Ok(())
}

fn shape_name(shape: &GeomShape) -> &'static str {
    match shape {
        GeomShape::Plane { .. } => "plane",
        GeomShape::Sphere { .. } => "sphere",
        GeomShape::Capsule { .. } => "capsule",
        GeomShape::Cylinder { .. } => "cylinder",
        GeomShape::Ellipsoid { .. } => "ellipsoid",
        GeomShape::Box { .. } => "box",
        GeomShape::Mesh { .. } => "mesh",
    }
}

/// One frame-locked, never-expiring entity per body that has geoms, in body order.
/// Timestamps are left unset; the writer stamps them when it writes the update.
pub(crate) fn build_scene(
    geoms: &[GeomVisual],
    frames: &[String],
) -> Result<SceneUpdate, LogError> {
    let mut entities: Vec<Option<SceneEntity>> = vec![None; frames.len()];
    for geom in geoms {
        let Some(slot) = entities.get_mut(geom.body) else {
            return Err(LogError::InvalidSetup(format!(
                "geom {:?} refers to body {} but there are {} bodies",
                geom.name,
                geom.body,
                frames.len()
            )));
        };
        let frame = &frames[geom.body];
        let entity = slot.get_or_insert_with(|| SceneEntity {
            frame_id: frame.clone(),
            id: frame.clone(),
            lifetime: Some(Duration::new(0, 0)),
            frame_locked: true,
            ..Default::default()
        });
        let key = format!("geom_{}", entity.metadata.len());
        let value = if geom.name.is_empty() {
            shape_name(&geom.shape).to_string()
        } else {
            format!("{} ({})", geom.name, shape_name(&geom.shape))
        };
        entity.metadata.push(KeyValuePair { key, value });
        add_geom(entity, geom)?;
    }
    Ok(SceneUpdate {
        deletions: Vec::new(),
        entities: entities.into_iter().flatten().collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotate_quarter_turn_about_x_maps_z_to_minus_y() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let r = rotate([h, h, 0.0, 0.0], [0.0, 0.0, 1.0]);
        assert!((r[0]).abs() < 1e-12 && (r[1] + 1.0).abs() < 1e-12 && r[2].abs() < 1e-12);
    }

    #[test]
    fn frame_names_are_unique_and_world_first() {
        let names: Vec<String> = ["world", "a", "", "a", "world"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let frames = frame_names(&names);
        assert_eq!(frames, ["world", "a", "body_2", "body_3", "body_4"]);
    }

    #[test]
    fn capsule_is_cylinder_plus_two_end_spheres() {
        let geom = GeomVisual {
            body: 1,
            pos: [1.0, 0.0, 0.0],
            quat: [1.0, 0.0, 0.0, 0.0],
            rgba: [1.0, 0.0, 0.0, 1.0],
            shape: GeomShape::Capsule {
                radius: 0.1,
                half_length: 0.5,
            },
            name: "cap".into(),
        };
        let scene = build_scene(&[geom], &["world".into(), "b".into()]).expect("scene");
        assert_eq!(scene.entities.len(), 1);
        let e = &scene.entities[0];
        assert_eq!(e.frame_id, "b");
        assert_eq!(e.cylinders.len(), 1);
        assert_eq!(e.spheres.len(), 2);
        let z: Vec<f64> = e
            .spheres
            .iter()
            .filter_map(|s| s.pose.and_then(|p| p.position).map(|p| p.z))
            .collect();
        assert_eq!(z, [0.5, -0.5]);
    }

    #[test]
    fn bad_body_index_and_mesh_index_are_rejected() {
        let mut geom = GeomVisual {
            body: 5,
            pos: [0.0; 3],
            quat: [1.0, 0.0, 0.0, 0.0],
            rgba: [1.0; 4],
            shape: GeomShape::Sphere { radius: 0.1 },
            name: String::new(),
        };
        let frames = ["world".to_string()];
        assert!(build_scene(std::slice::from_ref(&geom), &frames).is_err());
        geom.body = 0;
        geom.shape = GeomShape::Mesh {
            vertices: vec![[0.0; 3]; 3],
            faces: vec![[0, 1, 3]],
        };
        assert!(build_scene(&[geom], &frames).is_err());
    }
}
