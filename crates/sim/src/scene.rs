//! Composing the wbhold scene with MuJoCo's model-editing API (MjSpec).
//!
//! A G1 body (menagerie's 29-DoF or Unitree's 23-DoF) + an end-effector on each arm's hand link
//! (2F-85, Allegro or none; the body's own rubber hand is dropped for a mounted one), pinch
//! sites, torque-motor actuators with the G1's torque limits, touch sensors on site zones, a
//! floor, the task's objects and static props.
use crate::cache::ZoneCache;
pub use crate::desc::SceneOptions;
use crate::desc::{PropKind, SceneDesc, Shape, Side};
use crate::g1::{G1_LEG_JOINTS, G1_UPPER_JOINTS};
use crate::variant::{BodyDesc, GRIP_CONDIM, Robot, touch_sensor};
use crate::{Assets, SimError};
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_editing::{MjsBody, MjsSite};
use mujoco_rs::wrappers::mj_model::{MjtGeomBase, MjtObjBase};
use std::path::Path;

/// Where the 2F-85's pinch point sits on the 29-DoF's wrist_yaw_link (+x, metres): the mount
/// offset (0.0415, where menagerie puts the rubber hand) plus its base_mount→pinch distance
/// (0.007 + 0.0038 + 0.145).
pub const PINCH_OFFSET_X: f64 = 0.0415 + 0.007 + 0.0038 + 0.145;

/// A touch zone: a box site enclosing (part of) a body's collision geometry, and the touch sensor
/// reading the normal force of the contacts inside it.
#[derive(Debug, Clone, PartialEq)]
pub struct TouchZone {
    /// Sensor name (`touch_<zone>`); the site is `<sensor>_site`.
    pub sensor: String,
    pub body: String,
    /// Keep only the part of the body with y > 0 (`Some(true)`) or y < 0 (`Some(false)`).
    pub lateral: Option<bool>,
}

/// The touch zones of the paper's Fig. 1b for a robot: lateral torso, upper arms, forearms,
/// the links between forearm and hand (the body's wrist zones), and the hand's own zones
/// (mount, pads or fingertips). A touch sensor only counts contacts on its own body, so every
/// link a held object can touch gets one.
pub fn touch_zones(robot: &Robot) -> Vec<TouchZone> {
    let zone = |sensor: String, body: String, lateral| TouchZone {
        sensor,
        body,
        lateral,
    };
    let mut zones = vec![
        zone("touch_torso_left".into(), "torso_link".into(), Some(true)),
        zone("touch_torso_right".into(), "torso_link".into(), Some(false)),
    ];
    for side in Side::BOTH {
        let (s, side) = (side.index(), side.as_str());
        zones.push(zone(
            touch_sensor(side, "upper_arm"),
            format!("{side}_shoulder_yaw_link"),
            None,
        ));
        zones.push(zone(
            touch_sensor(side, "forearm"),
            format!("{side}_elbow_link"),
            None,
        ));
        for z in robot.body.wrist_zones {
            zones.push(zone(
                touch_sensor(side, z.zone),
                format!("{side}_{}", z.body),
                None,
            ));
        }
        let hand = robot.hands[s];
        for z in hand.zones {
            zones.push(zone(
                touch_sensor(side, z.zone),
                hand.name(side, z.body),
                None,
            ));
        }
    }
    zones
}

/// Margin added around a touch zone's geometry (m), so contacts on the surface are inside.
const TOUCH_MARGIN: f64 = 0.006;
/// Upper edge of the lateral torso zones in the torso frame (the shoulder joints sit at 0.248).
const LATERAL_TOP_Z: f64 = 0.22;

/// Builds the composed scene. The returned spec compiles with [`compile`].
pub fn compose(assets: &Assets, desc: &SceneDesc) -> Result<MjSpec, SimError> {
    compose_with(assets, desc, SceneOptions::default())
}

/// [`compose`] with extra options.
pub fn compose_with(
    assets: &Assets,
    desc: &SceneDesc,
    opts: SceneOptions,
) -> Result<MjSpec, SimError> {
    let robot = Robot::of(desc.body, desc.end_effectors);
    // The touch zones are sized on the compiled robot: from the cache when this variant was
    // sized before, else on a probe spec compiled for it (the scene's own spec is compiled once,
    // so it gives the same model either way: tested by every fixture).
    let wanted = touch_zones(&robot);
    let sensors: Vec<String> = wanted.iter().map(|z| z.sensor.clone()).collect();
    let cache = ZoneCache::from_env(
        assets.root(),
        &format!("{:?} {:?}", desc.body, desc.end_effectors),
    );
    let zones = match cache.load(&sensors) {
        Some(boxes) => wanted
            .into_iter()
            .zip(boxes)
            .map(|(zone, (_, c, h))| (zone, c, h))
            .collect(),
        None => {
            let mut probe = compose_base(
                assets,
                &robot,
                &SceneDesc {
                    objects: Vec::new(),
                    props: Vec::new(),
                    ..desc.clone()
                },
            )?;
            let model = compile(&mut probe)?;
            let zones = size_touch_zones(&model, wanted)?;
            let boxes: Vec<_> = zones
                .iter()
                .map(|(z, c, h)| (z.sensor.clone(), *c, *h))
                .collect();
            cache.store(&boxes);
            zones
        }
    };
    let mut spec = compose_base(assets, &robot, desc)?;
    add_touch_sensors(&mut spec, zones)?;
    compose_rest(spec, &robot, opts)
}

fn compose_base(assets: &Assets, robot: &Robot, desc: &SceneDesc) -> Result<MjSpec, SimError> {
    let body_dir = assets.verified_dir(robot.body.dir)?;
    let mut spec = load_spec(&body_dir.join(robot.body.file))?;
    spec.set_modelname(&format!(
        "wbhold_{}_{}_{}",
        robot.body.body.as_str(),
        robot.hands[0].effector.as_str(),
        robot.hands[1].effector.as_str()
    ));

    {
        // The 2F-85 and the Allegro need an elliptic cone and impratio 10 for stable grasps
        // (their own scenes set them); setting them before attaching avoids an attach conflict.
        let opt = spec.option_mut();
        opt.timestep = desc.timestep;
        opt.cone = mujoco_rs::mujoco_c::mjtCone::mjCONE_ELLIPTIC as i32;
        opt.impratio = 10.0;
        opt.integrator = mujoco_rs::mujoco_c::mjtIntegrator::mjINT_IMPLICITFAST as i32;
        // On a bad acceleration MuJoCo would reset the state to the model's and carry on;
        // wbhold stops the run there instead (`Sim::step2`), and reports the state it failed
        // in, not the reset one.
        opt.disableflags |= mujoco_rs::mujoco_c::mjtDisableBit::mjDSBL_AUTORESET as i32;
    }
    delete_all_keys(&mut spec)?;
    for (name, body, pos) in robot.body.extra_sites {
        let site = body_mut(&mut spec, body)?.add_site();
        site.with_pos(*pos).with_size([0.01, 0.0, 0.0]);
        site.set_name(name)
            .map_err(|e| SimError::spec(format!("adding the site {name}"), e))?;
    }
    for side in Side::BOTH {
        let (s, side) = (side.index(), side.as_str());
        mount_hand(assets, &mut spec, robot, s, side)?;
    }
    motorize_g1(&mut spec)?;
    add_floor_and_lights(&mut spec)?;
    add_objects(&mut spec, desc)?;
    add_props(&mut spec, desc)?;
    Ok(spec)
}

fn compose_rest(mut spec: MjSpec, robot: &Robot, opts: SceneOptions) -> Result<MjSpec, SimError> {
    if let Some(kg) = opts.pinch_load_kg.filter(|kg| *kg > 0.0) {
        // A welded child body (the wrist links carry explicit inertials, so a geom's mass would
        // be ignored): a 3 cm solid sphere of the given mass.
        let r: f64 = 0.03;
        let i = 0.4 * kg * r * r;
        for side in Side::BOTH {
            let (s, side) = (side.index(), side.as_str());
            let pinch = pinch_on_link(robot, s);
            let wrist = body_mut(&mut spec, &format!("{side}_{}", robot.body.hand_link))?;
            let load = wrist.add_body();
            load.with_pos(pinch).with_inertia([i, i, i]);
            load.set_mass(kg);
            load.set_explicitinertial(true);
            load.set_name(&format!("{side}_pinch_load"))
                .map_err(|e| SimError::spec("pinch load", e))?;
            let g = load.add_geom();
            g.set_type(MjtGeomBase::mjGEOM_SPHERE);
            g.with_size([r, 0.0, 0.0]).with_rgba([0.9, 0.8, 0.1, 1.0]);
            g.set_mass(0.0);
            g.set_contype(0);
            g.set_conaffinity(0);
        }
    }
    if let Some(p) = opts.weld_pelvis {
        let eq = spec.add_equality();
        eq.set_type(mujoco_rs::mujoco_c::mjtEq::mjEQ_WELD);
        eq.set_objtype(MjtObjBase::mjOBJ_BODY);
        eq.set_name1("pelvis");
        // data: anchor (3), pose of body2 (the world) in body1's frame (pos 3, quat 4), torque
        // scale.
        let data = eq.data_mut();
        data[..11].copy_from_slice(&[0.0, 0.0, 0.0, -p[0], -p[1], -p[2], 1.0, 0.0, 0.0, 0.0, 1.0]);
        eq.with_solref([0.002, 1.0]);
    }
    Ok(spec)
}

/// Compiles a composed spec.
pub fn compile(spec: &mut MjSpec) -> Result<MjModel, SimError> {
    spec.compile()
        .map_err(|e| SimError::Compile(format!("{e}")))
}

/// Writes the composed model as MJCF (mj_saveXML) that MuJoCo's viewer and Python bindings load.
/// Mesh files are absolute paths into the asset folder.
pub fn save_xml(spec: &mut MjSpec, path: &Path) -> Result<(), SimError> {
    // mj_saveXML needs a compiled spec.
    compile(spec)?;
    spec.save_xml(path)
        .map_err(|e| SimError::spec(format!("saving {}", path.display()), e))
}

fn load_spec(path: &Path) -> Result<MjSpec, SimError> {
    let mut spec = MjSpec::from_xml(path)
        .map_err(|e| SimError::spec(format!("loading {}", path.display()), e))?;
    // Make mesh paths absolute so the spec compiles (and saves) independently of where it came
    // from, also after it is attached into another spec.
    let base = path.parent().unwrap_or(Path::new("."));
    let meshdir = base.join(spec.compiler().meshdir());
    for mesh in spec.mesh_iter_mut() {
        let file = mesh.file().to_string();
        if !file.is_empty() && !Path::new(&file).is_absolute() {
            let abs = meshdir.join(&file);
            let abs = abs.canonicalize().unwrap_or(abs);
            mesh.set_file(&abs.to_string_lossy());
        }
    }
    spec.compiler_mut().set_meshdir("");
    Ok(spec)
}

fn body_mut<'a>(spec: &'a mut MjSpec, name: &str) -> Result<&'a mut MjsBody, SimError> {
    spec.body_mut(name).ok_or_else(|| SimError::MissingName {
        kind: "body",
        name: name.to_string(),
    })
}

/// Removes the body's own (passive) hand from one arm: the geoms whose mesh name is
/// `<side><own_hand_mesh>`, and the mesh.
fn drop_own_hand(spec: &mut MjSpec, body: &BodyDesc, side: &str) -> Result<(), SimError> {
    let mesh_name = format!("{side}{}", body.own_hand_mesh);
    while let Some(geom) = spec.geom_iter_mut().find(|g| g.meshname() == mesh_name) {
        // SAFETY: the handle is live and deleted once; no other handle is kept.
        unsafe { geom.delete() }.map_err(|e| SimError::spec("dropping the own hand", e))?;
    }
    if let Some(mesh) = spec.mesh_mut(&mesh_name) {
        // SAFETY: as above.
        unsafe { mesh.delete() }.map_err(|e| SimError::spec("dropping a hand mesh", e))?;
    }
    Ok(())
}

/// The grasp point in the hand link's frame.
fn pinch_on_link(robot: &Robot, side: usize) -> [f64; 3] {
    let p = robot.hands[side].pinch[side];
    [robot.body.mount_x + p[0], p[1], p[2]]
}

/// Mounts one arm's end-effector on its hand link (replacing the body's own hand), with the
/// pinch site and the wrist force sensor.
fn mount_hand(
    assets: &Assets,
    spec: &mut MjSpec,
    robot: &Robot,
    s: usize,
    side: &str,
) -> Result<(), SimError> {
    let hand = robot.hands[s];
    let link_name = format!("{side}_{}", robot.body.hand_link);
    if let Some(dir) = hand.dir {
        drop_own_hand(spec, robot.body, side)?;
        if let Some((radius, length)) = robot.body.wrist_capsule {
            let link = body_mut(spec, &link_name)?;
            let g = link.add_geom();
            g.set_type(MjtGeomBase::mjGEOM_CAPSULE);
            g.with_fromto([0.0, 0.0, 0.0, length, 0.0, 0.0])
                .with_size([radius, 0.0, 0.0])
                .with_rgba([0.7, 0.7, 0.7, 1.0]);
            g.set_mass(0.0);
        }
        let mut model = load_spec(&assets.verified_dir(dir)?.join(hand.files[s]))?;
        let link = body_mut(spec, &link_name)?;
        let frame = link.add_frame();
        let m = hand.mount_pos[s];
        frame
            .with_pos([robot.body.mount_x + m[0], m[1], m[2]])
            .with_quat(hand.mount_quat[s]);
        frame
            .attach_by_deep_copy(&mut model, &format!("{side}_{}", hand.prefix), "")
            .map_err(|e| {
                SimError::spec(
                    format!("attaching {} to {link_name}", hand.effector.as_str()),
                    e,
                )
            })?;
    }
    for pad in hand.pad_geoms {
        let name = hand.name(side, pad);
        let geom = spec.geom_mut(&name).ok_or_else(|| SimError::MissingName {
            kind: "geom",
            name: name.clone(),
        })?;
        geom.set_condim(GRIP_CONDIM);
    }
    let link = body_mut(spec, &link_name)?;
    let site = link.add_site();
    site.with_pos(pinch_on_link(robot, s))
        .with_size([0.006, 0.0, 0.0])
        .with_rgba([0.9, 0.1, 0.1, 1.0]);
    site.set_group(4);
    site.set_name(&format!("{side}_pinch"))
        .map_err(|e| SimError::spec("naming the pinch site", e))?;
    // A wrist force/torque sensor between the wrist and the hand (the load a placed object
    // takes off the hand): 3-axis force in the mount frame.
    let ft_body = match hand.ft_body {
        Some(b) => hand.name(side, b),
        None => link_name,
    };
    let ft = body_mut(spec, &ft_body)?.add_site();
    ft.with_size([0.005, 0.0, 0.0]);
    ft.set_group(4);
    let ft_site = format!("{side}_wrist_ft_site");
    ft.set_name(&ft_site)
        .map_err(|e| SimError::spec("naming the wrist F/T site", e))?;
    let sensor = spec.add_sensor();
    sensor.set_type(mujoco_rs::mujoco_c::mjtSensor::mjSENS_FORCE);
    sensor.set_objtype(MjtObjBase::mjOBJ_SITE);
    sensor.set_objname(&ft_site);
    sensor
        .set_name(&format!("{side}_wrist_force"))
        .map_err(|e| SimError::spec("naming the wrist force sensor", e))?;
    Ok(())
}

fn delete_all_keys(spec: &mut MjSpec) -> Result<(), SimError> {
    // The G1's `stand` keyframe has the bare robot's qpos size; wbhold sets the initial state.
    while let Some(key) = spec.key_iter_mut().next() {
        // SAFETY: the handle is live and deleted once.
        unsafe { key.delete() }.map_err(|e| SimError::spec("deleting keyframes", e))?;
    }
    Ok(())
}

/// Turns the G1's position actuators into torque motors: ctrl = N·m, range = the joint's limit.
fn motorize_g1(spec: &mut MjSpec) -> Result<(), SimError> {
    let mut ranges = Vec::new();
    for act in spec.actuator_iter() {
        let target = act.target().to_string();
        // Only the body's own joint actuators (attached hands come with their own).
        if G1_UPPER_JOINTS
            .iter()
            .chain(&G1_LEG_JOINTS)
            .any(|j| *j == target)
        {
            let joint = spec.joint(&target).ok_or_else(|| SimError::MissingName {
                kind: "joint",
                name: target.clone(),
            })?;
            let range = *joint.actfrcrange();
            // A joint without a torque limit (the 23-DoF's placeholders) keeps the file's range.
            let range = if range[0] < range[1] {
                range
            } else {
                *act.ctrlrange()
            };
            ranges.push((act.name().to_string(), range));
        }
    }
    for (name, range) in ranges {
        let Some(act) = spec.actuator_mut(&name) else {
            continue;
        };
        act.set_to_motor();
        act.set_inheritrange(0.0);
        *act.gainprm_mut() = [0.0; 10];
        act.gainprm_mut()[0] = 1.0;
        *act.biasprm_mut() = [0.0; 10];
        *act.ctrlrange_mut() = range;
        act.set_ctrllimited(mujoco_rs::mujoco_c::mjtLimited::mjLIMITED_TRUE);
    }
    Ok(())
}

fn add_floor_and_lights(spec: &mut MjSpec) -> Result<(), SimError> {
    let world = spec.world_body_mut();
    let floor = world.add_geom();
    floor
        .with_size([0.0, 0.0, 0.05])
        .with_rgba([0.35, 0.4, 0.45, 1.0]);
    floor.set_type(MjtGeomBase::mjGEOM_PLANE);
    floor
        .set_name("floor")
        .map_err(|e| SimError::spec("floor", e))?;
    let light = world.add_light();
    light.with_pos([0.0, 0.0, 4.0]).with_dir([0.0, 0.0, -1.0]);
    Ok(())
}

fn yaw_quat(yaw_deg: f64) -> [f64; 4] {
    let h = yaw_deg.to_radians() * 0.5;
    [h.cos(), 0.0, 0.0, h.sin()]
}

fn add_objects(spec: &mut MjSpec, desc: &SceneDesc) -> Result<(), SimError> {
    for obj in &desc.objects {
        let world = spec.world_body_mut();
        let body = world.add_body();
        body.with_pos(obj.pos).with_quat(yaw_quat(obj.yaw_deg));
        body.set_name(&obj.name)
            .map_err(|e| SimError::spec(format!("object `{}`", obj.name), e))?;
        body.add_free_joint()
            .set_name(&format!("{}_free", obj.name))
            .map_err(|e| SimError::spec(format!("object `{}`", obj.name), e))?;
        let geom = body.add_geom();
        let (ty, size) = match obj.shape {
            Shape::Box { half_size } => (MjtGeomBase::mjGEOM_BOX, half_size),
            Shape::Cylinder {
                radius,
                half_height,
            } => (MjtGeomBase::mjGEOM_CYLINDER, [radius, half_height, 0.0]),
            Shape::Sphere { radius } => (MjtGeomBase::mjGEOM_SPHERE, [radius, 0.0, 0.0]),
        };
        geom.set_type(ty);
        geom.with_size(size)
            .with_rgba(obj.rgba)
            .with_friction(obj.friction);
        geom.set_mass(obj.mass);
        geom.set_condim(4);
        geom.set_name(&format!("{}_geom", obj.name))
            .map_err(|e| SimError::spec(format!("object `{}`", obj.name), e))?;
    }
    Ok(())
}

/// Adds a static box geom to the world body.
fn static_box(
    spec: &mut MjSpec,
    name: String,
    pos: [f64; 3],
    quat: [f64; 4],
    half: [f64; 3],
    rgba: [f32; 4],
) -> Result<(), SimError> {
    let geom = spec.world_body_mut().add_geom();
    geom.set_type(MjtGeomBase::mjGEOM_BOX);
    geom.with_pos(pos)
        .with_quat(quat)
        .with_size(half)
        .with_rgba(rgba);
    geom.set_name(&name)
        .map_err(|e| SimError::spec(name.clone(), e))
}

fn rotate_yaw(yaw_deg: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

fn add_props(spec: &mut MjSpec, desc: &SceneDesc) -> Result<(), SimError> {
    for prop in &desc.props {
        let q = yaw_quat(prop.yaw_deg);
        let at = |local: [f64; 3]| {
            let r = rotate_yaw(prop.yaw_deg, local);
            [prop.pos[0] + r[0], prop.pos[1] + r[1], prop.pos[2] + r[2]]
        };
        match prop.kind {
            PropKind::Table { half_size: h } => {
                // pos is the centre of the top surface; four legs reach the floor.
                static_box(
                    spec,
                    format!("{}_top", prop.name),
                    at([0.0, 0.0, -h[2]]),
                    q,
                    h,
                    prop.rgba,
                )?;
                let leg_h = ((prop.pos[2] - 2.0 * h[2]) * 0.5).max(0.0);
                if leg_h > 0.0 {
                    let leg = [0.025, 0.025, leg_h];
                    for (i, (sx, sy)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
                        .into_iter()
                        .enumerate()
                    {
                        let local = [sx * (h[0] - 0.04), sy * (h[1] - 0.04), -2.0 * h[2] - leg_h];
                        static_box(
                            spec,
                            format!("{}_leg{i}", prop.name),
                            at(local),
                            q,
                            leg,
                            prop.rgba,
                        )?;
                    }
                }
            }
            PropKind::Container { half_size: h, wall } => {
                // pos is the centre of the floor's underside (where the container rests); the
                // walls rise 2·hz from there.
                let t = wall * 0.5;
                static_box(
                    spec,
                    format!("{}_floor", prop.name),
                    at([0.0, 0.0, t]),
                    q,
                    [h[0], h[1], t],
                    prop.rgba,
                )?;
                let walls = [
                    ("wall_px", [h[0] - t, 0.0, h[2]], [t, h[1], h[2]]),
                    ("wall_nx", [-(h[0] - t), 0.0, h[2]], [t, h[1], h[2]]),
                    ("wall_py", [0.0, h[1] - t, h[2]], [h[0], t, h[2]]),
                    ("wall_ny", [0.0, -(h[1] - t), h[2]], [h[0], t, h[2]]),
                ];
                for (suffix, local, half) in walls {
                    static_box(
                        spec,
                        format!("{}_{suffix}", prop.name),
                        at(local),
                        q,
                        half,
                        prop.rgba,
                    )?;
                }
            }
            PropKind::Block { half_size: h } => {
                static_box(
                    spec,
                    format!("{}_block", prop.name),
                    prop.pos,
                    q,
                    h,
                    prop.rgba,
                )?;
            }
        }
    }
    Ok(())
}

/// Axis-aligned box (centre, half size) in a body's frame around its collision geoms.
fn body_collision_box(
    model: &MjModel,
    body: usize,
    lateral: Option<bool>,
) -> Option<([f64; 3], [f64; 3])> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for g in 0..model.ffi().ngeom as usize {
        if model.geom_bodyid()[g] as usize != body {
            continue;
        }
        if model.geom_contype()[g] == 0 && model.geom_conaffinity()[g] == 0 {
            continue;
        }
        let aabb = model.geom_aabb()[g];
        let pos = model.geom_pos()[g];
        let q = model.geom_quat()[g];
        // The 8 corners of the geom-frame box, taken to the body frame.
        for corner in 0..8 {
            let mut p = [0.0; 3];
            for k in 0..3 {
                let sign = if corner >> k & 1 == 1 { 1.0 } else { -1.0 };
                p[k] = aabb[k] + sign * aabb[3 + k];
            }
            let p = quat_rotate(q, p);
            for k in 0..3 {
                let v = p[k] + pos[k];
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
    }
    if !lo[0].is_finite() {
        return None;
    }
    // Lateral zones keep the outer side of the body (|y| above 30 % of its half width) below
    // the shoulders, where an object held against the torso side touches it.
    match lateral {
        Some(true) => {
            lo[1] = lo[1].max(0.3 * hi[1]);
            hi[2] = hi[2].min(LATERAL_TOP_Z);
        }
        Some(false) => {
            hi[1] = hi[1].min(0.3 * lo[1]);
            hi[2] = hi[2].min(LATERAL_TOP_Z);
        }
        None => {}
    }
    let c = [
        (lo[0] + hi[0]) * 0.5,
        (lo[1] + hi[1]) * 0.5,
        (lo[2] + hi[2]) * 0.5,
    ];
    let h = [
        (hi[0] - lo[0]) * 0.5 + TOUCH_MARGIN,
        (hi[1] - lo[1]) * 0.5 + TOUCH_MARGIN,
        (hi[2] - lo[2]) * 0.5 + TOUCH_MARGIN,
    ];
    Some((c, h))
}

/// Rotates v by the unit quaternion q (w, x, y, z).
pub fn quat_rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let t = [
        2.0 * (y * v[2] - z * v[1]),
        2.0 * (z * v[0] - x * v[2]),
        2.0 * (x * v[1] - y * v[0]),
    ];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

/// A touch zone sized from the compiled collision geometry: centre and half size in its body's
/// frame.
type SizedZone = (TouchZone, [f64; 3], [f64; 3]);

/// Sizes each touch zone from the compiled collision geometry.
fn size_touch_zones(model: &MjModel, wanted: Vec<TouchZone>) -> Result<Vec<SizedZone>, SimError> {
    let mut zones = Vec::new();
    for zone in wanted {
        let body = model
            .name_to_id(MjtObjBase::mjOBJ_BODY, &zone.body)
            .ok_or_else(|| SimError::MissingName {
                kind: "body",
                name: zone.body.clone(),
            })?;
        let (c, h) = body_collision_box(model, body, zone.lateral).ok_or_else(|| {
            SimError::Other(format!(
                "touch zone {}: body {} has no collision geometry",
                zone.sensor, zone.body
            ))
        })?;
        zones.push((zone, c, h));
    }
    Ok(zones)
}

/// Adds each sized touch zone's site and sensor.
fn add_touch_sensors(spec: &mut MjSpec, zones: Vec<SizedZone>) -> Result<(), SimError> {
    for (zone, c, h) in zones {
        let site_name = format!("{}_site", zone.sensor);
        let body = body_mut(spec, &zone.body)?;
        let site: &mut MjsSite = body.add_site();
        site.set_type(MjtGeomBase::mjGEOM_BOX);
        site.with_pos(c)
            .with_size(h)
            .with_rgba([1.0, 0.2, 0.2, 0.3]);
        site.set_group(4);
        site.set_name(&site_name)
            .map_err(|e| SimError::spec(format!("site {site_name}"), e))?;
        let sensor = spec.add_sensor();
        sensor.set_type(mujoco_rs::mujoco_c::mjtSensor::mjSENS_TOUCH);
        sensor.set_objtype(MjtObjBase::mjOBJ_SITE);
        sensor.set_objname(&site_name);
        sensor
            .set_name(&zone.sensor)
            .map_err(|e| SimError::spec(format!("sensor {}", zone.sensor), e))?;
    }
    Ok(())
}
