//! Task file v0: walk the spanned TOML tree and build a [`TaskFile`].

use crate::{
    Approach, BodyHold, Criterion, GripperGrasp, GripperPlace, HoldAt, Strategy, TargetFrame,
    UnderArmHold,
};
use std::ops::Range;
use std::path::Path;

use toml::de::DeTable;

use crate::error::{Ctx, Diagnostic};
use crate::value::{
    Check, R, SValue, Table, array_of_tables, enum_value, number, numbers, one_of, quote, string,
    uint,
};
use crate::{
    EndEffector, ObjectSpec, PolicyName, PropKind, PropSpec, RobotBody, RobotOptions, Shape, Side,
    SimOptions, Step, TaskFile, TaskMeta, UpperController, WaitUntil, Walk, WalkUntil,
};

pub(crate) const ROOT_KEYS: &[&str] = &[
    "task", "robot", "sim", "objects", "props", "steps", "success",
];
pub(crate) const TASK_KEYS: &[&str] = &["name", "description"];
pub(crate) const ROBOT_KEYS: &[&str] = &[
    "body",
    "end_effector",
    "left_end_effector",
    "right_end_effector",
    "base_pos",
    "base_yaw_deg",
    "upper_controller",
];
pub(crate) const SIM_KEYS: &[&str] = &["timestep", "seed", "log_rate_hz"];

/// Object sizes (m) MuJoCo can simulate with the robot: from a millimetre (far above its
/// mjMINVAL) to 10 m.
const MIN_SIZE: f64 = 0.001;
const MAX_SIZE: f64 = 10.0;
const SIZE: Check = Check::InRange(MIN_SIZE, MAX_SIZE);
/// Object masses (kg): from a gram to 100 kg.
const MASS: Check = Check::InRange(0.001, 100.0);
const MASS_ALLOWED: &str = "a number in [0.001, 100] (kg)";
/// Durations and timeouts (s): up to a day, so that sums of them stay finite.
const SECONDS: Check = Check::PositiveAtMost(86_400.0);
const SECONDS_ALLOWED: &str = "a number in (0, 86400] (seconds)";
pub(crate) const OBJECT_KEYS: &[&str] = &[
    "name", "shape", "size", "mass", "friction", "pos", "yaw_deg", "rgba",
];

pub(crate) const ROBOT_BODIES: &[(&str, RobotBody)] = &[
    ("g1_29dof", RobotBody::G1_29dof),
    ("g1_23dof", RobotBody::G1_23dof),
];
pub(crate) const END_EFFECTORS: &[(&str, EndEffector)] = &[
    ("robotiq_2f85", EndEffector::Robotiq2f85),
    ("allegro", EndEffector::Allegro),
    ("none", EndEffector::None),
];

const NAME_ALLOWED: &str = "a non-empty string of letters, digits, '_' and '-'";
const SCENE_NAME_ALLOWED: &str = "a non-empty string of letters, digits, '_' and '-', \
     not world, floor, pelvis, waist_*, left_*, right_* or *_link (the scene's and the robot's)";
/// Names of the scene's own parts (MuJoCo's world body, the floor) and of the robot's bodies
/// in every variant: pelvis, waist_*, left_* / right_* (limbs, grippers, hands), *_link.
const RESERVED_NAMES: [&str; 3] = ["world", "floor", "pelvis"];
const RESERVED_PREFIXES: [&str; 3] = ["waist_", "left_", "right_"];
const RESERVED_SUFFIX: &str = "_link";

/// Whether `name` is one the scene or the robot uses (see [`RESERVED_NAMES`]).
fn is_reserved_name(name: &str) -> bool {
    RESERVED_NAMES.contains(&name)
        || RESERVED_PREFIXES.iter().any(|p| name.starts_with(p))
        || name.ends_with(RESERVED_SUFFIX)
}
const POS_ALLOWED: &str = "an array of 3 numbers in [-1000, 1000] [x, y, z] (m)";
/// Positions of the robot, objects and props (m): within a kilometre of the origin (1e11 made
/// MuJoCo's first step fail with "bad qpos").
const POS: Check = Check::InRange(-1000.0, 1000.0);
const RGBA_ALLOWED: &str = "an array of 4 numbers in [0, 1] [r, g, b, a]";
const FRICTION_ALLOWED: &str = "a number in [0, 10] (sliding) or an array of 3 numbers in \
     [0, 10] [sliding, torsional, rolling]";
/// MuJoCo friction coefficients: 10 grips like glue (rubber on rubber is about 1); 1e160 and
/// more made the contact solver overflow ("bad qacc").
const FRICTION: Check = Check::InRange(0.0, 10.0);
const DEG_ALLOWED: &str = "a finite number (degrees)";

pub(crate) fn parse(src: &str, path: &Path) -> Result<TaskFile, Box<Diagnostic>> {
    let ctx = Ctx { src, path };
    let doc = DeTable::parse(src).map_err(|e| syntax_error(&ctx, &e))?;
    let root = Table::from_table(doc.span(), String::new(), doc.get_ref());
    document(&ctx, &root)
}

fn syntax_error(ctx: &Ctx<'_>, e: &toml::de::Error) -> Box<Diagnostic> {
    let span = e.span().unwrap_or(0..0);
    let raw = e.message();
    let (message, allowed) = match raw.split_once(", expected ") {
        Some((m, a)) if a != "nothing" => (format!("TOML syntax error: {m}"), Some(a.to_owned())),
        Some((m, _)) => (format!("TOML syntax error: {m}"), None),
        None => (format!("TOML syntax error: {raw}"), None),
    };
    let allowed = allowed.or_else(|| {
        Some(
            "valid TOML: `key = value` lines, [table] and [[array]] headers (https://toml.io)"
                .to_owned(),
        )
    });
    let field = syntax_field(ctx.src, span.start);
    ctx.diag(span, field, message, allowed)
}

/// Best-effort field path for a syntax error at byte `offset`: the last
/// table header before it plus the key on the offending line, if any.
fn syntax_field(src: &str, offset: usize) -> String {
    let mut header = String::new();
    let mut array_counts: Vec<(String, usize)> = Vec::new();
    let mut pos = 0usize;
    for line in src.split_inclusive('\n') {
        let start = pos;
        pos = pos.saturating_add(line.len());
        let t = line.trim();
        let on_error_line = offset >= start && offset < pos;
        if on_error_line {
            if t.starts_with('[') {
                return header_name(t).map_or_else(String::new, |(name, _)| name);
            }
            return match leading_key(t) {
                Some(k) => crate::value::join(&header, k),
                None => header,
            };
        }
        if let Some((name, is_array)) = header_name(t) {
            header = if is_array {
                let n = match array_counts.iter_mut().find(|(k, _)| *k == name) {
                    Some((_, c)) => {
                        *c += 1;
                        *c
                    }
                    None => {
                        array_counts.push((name.clone(), 0));
                        0
                    }
                };
                format!("{name}[{n}]")
            } else {
                name
            };
        }
    }
    header
}

fn is_bare_key_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.'
}

/// `[name]` / `[[name]]` on a trimmed line -> (name, is_array).
fn header_name(t: &str) -> Option<(String, bool)> {
    let (rest, is_array) = if let Some(r) = t.strip_prefix("[[") {
        (r, true)
    } else if let Some(r) = t.strip_prefix('[') {
        (r, false)
    } else {
        return None;
    };
    let name: String = rest
        .trim_start()
        .chars()
        .take_while(|&c| is_bare_key_char(c))
        .collect();
    if name.is_empty() {
        None
    } else {
        Some((name, is_array))
    }
}

/// `key = ...` on a trimmed line -> key.
fn leading_key(t: &str) -> Option<&str> {
    let end = t
        .char_indices()
        .find(|&(_, c)| !is_bare_key_char(c))
        .map_or(t.len(), |(i, _)| i);
    let key = t.get(..end)?;
    let rest = t.get(end..)?.trim_start();
    (!key.is_empty() && rest.starts_with('=')).then_some(key)
}

fn document(ctx: &Ctx<'_>, root: &Table<'_, '_>) -> R<TaskFile> {
    root.deny_unknown(ctx, ROOT_KEYS, None)?;

    let task = match root.get("task") {
        Some(v) => task_meta(ctx, v)?,
        None => {
            return Err(ctx.diag(
                root.span.clone(),
                "task",
                "missing required [task] table",
                Some("a [task] table with name = \"...\"".to_owned()),
            ));
        }
    };
    let robot = root
        .opt("robot", |f, v| robot(ctx, f, v))?
        .unwrap_or_default();
    let sim = root.opt("sim", |f, v| sim(ctx, f, v))?.unwrap_or_default();

    let mut names: Vec<NameUse> = Vec::new();
    let mut objects = Vec::new();
    if let Some(v) = root.get("objects") {
        for t in array_of_tables(ctx, "objects", v)? {
            let (o, span) = object(ctx, &t)?;
            names.push(NameUse {
                name: o.name.clone(),
                span,
                field: t.child("name"),
            });
            objects.push(o);
        }
    }
    let mut props = Vec::new();
    if let Some(v) = root.get("props") {
        for t in array_of_tables(ctx, "props", v)? {
            let (p, span) = prop(ctx, &t)?;
            names.push(NameUse {
                name: p.name.clone(),
                span,
                field: t.child("name"),
            });
            props.push(p);
        }
    }
    check_unique_names(ctx, names)?;

    let steps_allowed = format!(
        "at least one [[steps]] table with kind = {}",
        one_of(&step_kind_names())
    );
    let steps = match root.get("steps") {
        Some(v) => {
            let tables = array_of_tables(ctx, "steps", v)?;
            if tables.is_empty() {
                return Err(ctx.diag(
                    v.span(),
                    "steps",
                    "no steps: at least one step is required",
                    Some(steps_allowed),
                ));
            }
            let object_names: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
            let mut steps = Vec::with_capacity(tables.len());
            for t in &tables {
                let s = step(ctx, t, &object_names)?;
                // `with` may name a prop too: props are known here.
                if let Step::Wait {
                    until: Some(WaitUntil::Contact { with: Some(w), .. }),
                    ..
                } = &s
                    && !object_names.contains(w)
                    && !props.iter().any(|p| &p.name == w)
                {
                    let names: Vec<&str> = object_names
                        .iter()
                        .map(String::as_str)
                        .chain(props.iter().map(|p| p.name.as_str()))
                        .collect();
                    let span = t.get("with").map_or(t.span.clone(), |v| v.span());
                    return Err(ctx.diag(
                        span,
                        t.child("with"),
                        format!("no prop or object named {}", crate::value::quote(w)),
                        Some(one_of(&names)),
                    ));
                }
                if let Step::UnderArmHold(UnderArmHold { object, .. }) = &s
                    && let Some(o) = objects.iter().find(|o| &o.name == object)
                    && let Err(why) = UnderArmHold::object_fits(o)
                {
                    let span = t.get("object").map_or(t.span.clone(), |v| v.span());
                    return Err(ctx.diag(
                        span,
                        t.child("object"),
                        why,
                        Some(format!(
                            "an [[objects]] box with half size x in [{}, {}], y ≤ {}, z ≤ {} m",
                            UnderArmHold::MIN_HALF_LENGTH,
                            UnderArmHold::MAX_HALF_LENGTH,
                            UnderArmHold::MAX_HALF_WIDTH,
                            UnderArmHold::MAX_HALF_HEIGHT
                        )),
                    ));
                }
                if let Some(why) = robot.cannot_run(&s) {
                    let span = t.get("kind").map_or(t.span.clone(), |v| v.span());
                    return Err(ctx.diag(
                        span,
                        t.child("kind"),
                        format!(
                            "this robot cannot run a `{}` step like this: {why}",
                            s.kind_name()
                        ),
                        Some(format!(
                            "steps that robot.body = \"{}\" with these end-effectors can run",
                            robot.body.as_str()
                        )),
                    ));
                }
                steps.push(s);
            }
            steps
        }
        None => {
            return Err(ctx.diag(
                root.span.clone(),
                "steps",
                "missing required [[steps]]: at least one step is required",
                Some(steps_allowed),
            ));
        }
    };

    let object_names: Vec<String> = objects.iter().map(|o| o.name.clone()).collect();
    let prop_names: Vec<(String, bool)> = props
        .iter()
        .map(|p| (p.name.clone(), matches!(p.kind, PropKind::Container { .. })))
        .collect();
    let success = match root.get("success") {
        Some(v) => array_of_tables(ctx, "success", v)?
            .iter()
            .map(|t| criterion(ctx, t, &object_names, &prop_names))
            .collect::<R<Vec<_>>>()?,
        None => Vec::new(),
    };

    Ok(TaskFile {
        task,
        robot,
        sim,
        objects,
        props,
        steps,
        success,
    })
}

fn task_meta(ctx: &Ctx<'_>, v: &SValue<'_>) -> R<TaskMeta> {
    let t = Table::from_value(ctx, "task".into(), v, "a table ([task] section)")?;
    t.deny_unknown(ctx, TASK_KEYS, None)?;
    let (name, _) = t.req(ctx, "name", NAME_ALLOWED, |f, v| name(ctx, f, v))?;
    let description = t.opt("description", |f, v| {
        string(ctx, f, v, "a string").map(str::to_owned)
    })?;
    Ok(TaskMeta { name, description })
}

fn robot(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>) -> R<RobotOptions> {
    let t = Table::from_value(ctx, field.into(), v, "a table ([robot] section)")?;
    t.deny_unknown(ctx, ROBOT_KEYS, None)?;
    let d = RobotOptions::default();
    let effector = |key: &str| t.opt(key, |f, v| enum_value(ctx, f, v, END_EFFECTORS));
    let both = effector("end_effector")?;
    let mut end_effectors = d.end_effectors;
    for (side, key) in ["left_end_effector", "right_end_effector"]
        .into_iter()
        .enumerate()
    {
        if let Some(e) = effector(key)?.or(both) {
            end_effectors[side] = e;
        }
    }
    Ok(RobotOptions {
        body: t
            .opt("body", |f, v| enum_value(ctx, f, v, ROBOT_BODIES))?
            .unwrap_or(d.body),
        end_effectors,
        base_pos: t
            .opt("base_pos", |f, v| numbers::<3>(ctx, f, v, POS, POS_ALLOWED))?
            .unwrap_or(d.base_pos),
        base_yaw_deg: t
            .opt("base_yaw_deg", |f, v| number(ctx, f, v, Check::Finite))?
            .unwrap_or(d.base_yaw_deg),
        upper_controller: t
            .opt("upper_controller", |f, v| {
                enum_value(
                    ctx,
                    f,
                    v,
                    &[
                        ("full", UpperController::Full),
                        ("no_vel_pid", UpperController::NoVelPid),
                        ("pd", UpperController::Pd),
                    ],
                )
            })?
            .unwrap_or(d.upper_controller),
    })
}

fn sim(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>) -> R<SimOptions> {
    let t = Table::from_value(ctx, field.into(), v, "a table ([sim] section)")?;
    t.deny_unknown(ctx, SIM_KEYS, None)?;
    let d = SimOptions::default();
    Ok(SimOptions {
        timestep: t
            .opt("timestep", |f, v| {
                number(
                    ctx,
                    f,
                    v,
                    Check::InRange(SimOptions::MIN_TIMESTEP, SimOptions::MAX_TIMESTEP),
                )
            })?
            .unwrap_or(d.timestep),
        seed: t.opt("seed", |f, v| uint(ctx, f, v))?.unwrap_or(d.seed),
        log_rate_hz: t
            .opt("log_rate_hz", |f, v| {
                number(
                    ctx,
                    f,
                    v,
                    Check::PositiveAtMost(SimOptions::MAX_LOG_RATE_HZ),
                )
            })?
            .unwrap_or(d.log_rate_hz),
    })
}

/// An object/prop name and the span of its value.
fn name(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>) -> R<(String, Range<usize>)> {
    let s = string(ctx, field, v, NAME_ALLOWED)?;
    if s.is_empty() {
        return Err(ctx.diag(
            v.span(),
            field,
            "name must not be empty",
            Some(NAME_ALLOWED.to_owned()),
        ));
    }
    if let Some(bad) = s
        .chars()
        .find(|&c| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
    {
        return Err(ctx.diag(
            v.span(),
            field,
            format!("name {} contains invalid character {bad:?}", quote(s)),
            Some(NAME_ALLOWED.to_owned()),
        ));
    }
    Ok((s.to_owned(), v.span()))
}

/// An object or prop name: a [`name`] that is not [reserved](is_reserved_name).
fn scene_name(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>) -> R<(String, Range<usize>)> {
    let (s, span) = name(ctx, field, v)?;
    if is_reserved_name(&s) {
        return Err(ctx.diag(
            span,
            field,
            format!(
                "name {} is reserved: the scene or the robot has a part named so",
                quote(&s)
            ),
            Some(SCENE_NAME_ALLOWED.to_owned()),
        ));
    }
    Ok((s, span))
}

fn yaw(ctx: &Ctx<'_>, t: &Table<'_, '_>, key: &str) -> R<f64> {
    Ok(t.opt(key, |f, v| {
        crate::value::number_with(ctx, f, v, Check::Finite, Some(DEG_ALLOWED))
    })?
    .unwrap_or(0.0))
}

fn rgba(ctx: &Ctx<'_>, t: &Table<'_, '_>, default: [f32; 4]) -> R<[f32; 4]> {
    Ok(t.opt("rgba", |f, v| {
        numbers::<4>(ctx, f, v, Check::Unit, RGBA_ALLOWED).map(|c| c.map(|x| x as f32))
    })?
    .unwrap_or(default))
}

fn pos(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<[f64; 3]> {
    t.req(ctx, "pos", POS_ALLOWED, |f, v| {
        numbers::<3>(ctx, f, v, POS, POS_ALLOWED)
    })
}

// ---------------------------------------------------------------- objects

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ShapeTag {
    Box,
    Cylinder,
    Sphere,
}

pub(crate) const SHAPES: &[(&str, ShapeTag)] = &[
    ("box", ShapeTag::Box),
    ("cylinder", ShapeTag::Cylinder),
    ("bottle", ShapeTag::Cylinder),
    ("sphere", ShapeTag::Sphere),
];

fn size_allowed(shape: &str, tag: ShapeTag) -> String {
    match tag {
        ShapeTag::Box => {
            format!(
                "for shape \"{shape}\": an array of 3 numbers in [{MIN_SIZE}, {MAX_SIZE}] [hx, hy, hz] (half extents, m)"
            )
        }
        ShapeTag::Cylinder => {
            format!(
                "for shape \"{shape}\": an array of 2 numbers in [{MIN_SIZE}, {MAX_SIZE}] [radius, half_height] (m)"
            )
        }
        ShapeTag::Sphere => {
            format!(
                "for shape \"{shape}\": an array of 1 number in [{MIN_SIZE}, {MAX_SIZE}] [radius] (m)"
            )
        }
    }
}

fn shape_size(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>, shape: &str, tag: ShapeTag) -> R<Shape> {
    let allowed = size_allowed(shape, tag);
    Ok(match tag {
        ShapeTag::Box => Shape::Box {
            half_size: numbers::<3>(ctx, field, v, SIZE, &allowed)?,
        },
        ShapeTag::Cylinder => {
            let [radius, half_height] = numbers::<2>(ctx, field, v, SIZE, &allowed)?;
            Shape::Cylinder {
                radius,
                half_height,
            }
        }
        ShapeTag::Sphere => {
            let [radius] = numbers::<1>(ctx, field, v, SIZE, &allowed)?;
            Shape::Sphere { radius }
        }
    })
}

fn friction(ctx: &Ctx<'_>, field: &str, v: &SValue<'_>) -> R<[f64; 3]> {
    use toml::de::DeValue;
    match v.get_ref() {
        DeValue::Integer(_) | DeValue::Float(_) => {
            let [_, torsional, rolling] = ObjectSpec::DEFAULT_FRICTION;
            let sliding =
                crate::value::number_with(ctx, field, v, FRICTION, Some(FRICTION_ALLOWED))?;
            Ok([sliding, torsional, rolling])
        }
        DeValue::Array(_) => numbers::<3>(ctx, field, v, FRICTION, FRICTION_ALLOWED),
        _ => Err(crate::value::wrong_type(
            ctx,
            field,
            v,
            FRICTION_ALLOWED.to_owned(),
        )),
    }
}

fn object(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<(ObjectSpec, Range<usize>)> {
    t.deny_unknown(ctx, OBJECT_KEYS, None)?;
    let (name, name_span) = t.req(ctx, "name", SCENE_NAME_ALLOWED, |f, v| {
        scene_name(ctx, f, v)
    })?;
    let shape_names: Vec<&str> = SHAPES.iter().map(|(n, _)| *n).collect();
    let (shape_name, tag) = t.req(ctx, "shape", &one_of(&shape_names), |f, v| {
        let tag = enum_value(ctx, f, v, SHAPES)?;
        let s = string(ctx, f, v, "")?;
        Ok((s.to_owned(), tag))
    })?;
    let shape = t.req(ctx, "size", &size_allowed(&shape_name, tag), |f, v| {
        shape_size(ctx, f, v, &shape_name, tag)
    })?;
    let mass = t.req(ctx, "mass", MASS_ALLOWED, |f, v| {
        crate::value::number_with(ctx, f, v, MASS, Some(MASS_ALLOWED))
    })?;
    let friction = t
        .opt("friction", |f, v| friction(ctx, f, v))?
        .unwrap_or(ObjectSpec::DEFAULT_FRICTION);
    let pos = pos(ctx, t)?;
    let yaw_deg = yaw(ctx, t, "yaw_deg")?;
    let rgba = rgba(ctx, t, ObjectSpec::DEFAULT_RGBA)?;
    Ok((
        ObjectSpec {
            name,
            shape,
            mass,
            friction,
            pos,
            yaw_deg,
            rgba,
        },
        name_span,
    ))
}

// ------------------------------------------------------------------ props

/// One prop kind: its TOML name, the keys it accepts and its reader.
pub(crate) struct PropKindDef {
    pub(crate) name: &'static str,
    pub(crate) keys: &'static [&'static str],
    parse: fn(&Ctx<'_>, &Table<'_, '_>) -> R<PropKind>,
}

pub(crate) const PROP_KINDS: &[PropKindDef] = &[
    PropKindDef {
        name: "table",
        keys: &["name", "kind", "size", "pos", "yaw_deg", "rgba"],
        parse: prop_table,
    },
    PropKindDef {
        name: "container",
        keys: &["name", "kind", "size", "wall", "pos", "yaw_deg", "rgba"],
        parse: prop_container,
    },
    PropKindDef {
        name: "block",
        keys: &["name", "kind", "size", "pos", "yaw_deg", "rgba"],
        parse: prop_block,
    },
];

fn prop_size(ctx: &Ctx<'_>, t: &Table<'_, '_>, kind: &str) -> R<[f64; 3]> {
    let allowed =
        format!("for kind \"{kind}\": an array of 3 numbers > 0 [hx, hy, hz] (half extents, m)");
    t.req(ctx, "size", &allowed, |f, v| {
        numbers::<3>(ctx, f, v, Check::Positive, &allowed)
    })
}

fn prop_table(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<PropKind> {
    Ok(PropKind::Table {
        half_size: prop_size(ctx, t, "table")?,
    })
}

fn prop_block(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<PropKind> {
    Ok(PropKind::Block {
        half_size: prop_size(ctx, t, "block")?,
    })
}

fn prop_container(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<PropKind> {
    let half_size = prop_size(ctx, t, "container")?;
    let [hx, hy, hz] = half_size;
    let limit = hx.min(hy).min(2.0 * hz);
    let allowed = format!("a number > 0 and < min(hx, hy, 2*hz) = {limit} (m)");
    let wall = match t.get("wall") {
        Some(v) => {
            let field = t.child("wall");
            let w = crate::value::number_with(ctx, &field, v, Check::Positive, Some(&allowed))?;
            if w >= limit {
                return Err(ctx.diag(
                    v.span(),
                    field,
                    format!("wall thickness {w} leaves no room inside the container"),
                    Some(allowed),
                ));
            }
            w
        }
        None => {
            let w = PropSpec::DEFAULT_CONTAINER_WALL;
            if w >= limit {
                let span = t.get("size").map_or_else(|| t.span.clone(), |v| v.span());
                return Err(ctx.diag(
                    span,
                    t.child("size"),
                    format!("container too small for the default wall thickness {w}"),
                    Some(format!(
                        "half extents with min(hx, hy, 2*hz) > {w}, or an explicit thinner wall"
                    )),
                ));
            }
            w
        }
    };
    Ok(PropKind::Container { half_size, wall })
}

fn prop(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<(PropSpec, Range<usize>)> {
    let mut all_keys: Vec<&str> = Vec::new();
    for k in PROP_KINDS.iter().flat_map(|d| d.keys.iter()) {
        if !all_keys.contains(k) {
            all_keys.push(k);
        }
    }
    t.deny_unknown(ctx, &all_keys, None)?;
    let (name, name_span) = t.req(ctx, "name", SCENE_NAME_ALLOWED, |f, v| {
        scene_name(ctx, f, v)
    })?;
    let kinds: Vec<(&str, &PropKindDef)> = PROP_KINDS.iter().map(|d| (d.name, d)).collect();
    let kind_names: Vec<&str> = kinds.iter().map(|(n, _)| *n).collect();
    let def = t.req(ctx, "kind", &one_of(&kind_names), |f, v| {
        enum_value(ctx, f, v, &kinds)
    })?;
    t.deny_unknown(ctx, def.keys, Some(&format!("for kind \"{}\"", def.name)))?;
    let kind = (def.parse)(ctx, t)?;
    let pos = pos(ctx, t)?;
    if let PropKind::Table {
        half_size: [_, _, hz],
    } = kind
    {
        let thickness = 2.0 * hz;
        let [_, _, top_z] = pos;
        if top_z < thickness {
            let span = t.get("pos").map_or_else(|| t.span.clone(), |v| v.span());
            return Err(ctx.diag(
                span,
                t.child("pos"),
                format!(
                    "table top surface at z = {} is below its slab thickness {thickness} (slab would be under the floor)",
                    top_z
                ),
                Some(format!("pos[2] >= 2*hz = {thickness} (pos is the centre of the top surface)")),
            ));
        }
    }
    let yaw_deg = yaw(ctx, t, "yaw_deg")?;
    let rgba = rgba(ctx, t, PropSpec::DEFAULT_RGBA)?;
    Ok((
        PropSpec {
            name,
            kind,
            pos,
            yaw_deg,
            rgba,
        },
        name_span,
    ))
}

// ------------------------------------------------------------------ names

struct NameUse {
    name: String,
    span: Range<usize>,
    field: String,
}

/// Names are unique across objects and props; the later one (in source
/// order) is reported.
fn check_unique_names(ctx: &Ctx<'_>, mut names: Vec<NameUse>) -> R<()> {
    names.sort_by_key(|n| n.span.start);
    for (i, later) in names.iter().enumerate() {
        if let Some(first) = names
            .iter()
            .take(i)
            .find(|earlier| earlier.name == later.name)
        {
            let (line, col) = ctx.line_col(first.span.start);
            return Err(ctx.diag(
                later.span.clone(),
                later.field.clone(),
                format!(
                    "duplicate name {} (already used by {} at line {line}, column {col})",
                    quote(&later.name),
                    first.field
                ),
                Some("a name not used by any other object or prop".to_owned()),
            ));
        }
    }
    Ok(())
}

// ------------------------------------------------------------------ steps

/// One step kind: its TOML name, the keys it accepts and its reader.
/// To add a kind: add a [`Step`] variant, a reader and an entry here.
pub(crate) struct StepKindDef {
    pub(crate) name: &'static str,
    pub(crate) keys: &'static [&'static str],
    parse: fn(&Ctx<'_>, &Table<'_, '_>, &[String]) -> R<Step>,
}

pub(crate) const STEP_KINDS: &[StepKindDef] = &[
    StepKindDef {
        name: "torso",
        keys: &["kind", "yaw", "roll", "pitch", "duration"],
        parse: step_torso,
    },
    StepKindDef {
        name: "arm",
        keys: &ARM_STEP_KEYS,
        parse: step_arm,
    },
    StepKindDef {
        name: "turn",
        keys: &["kind", "angle_deg", "yaw_rate", "policy", "timeout"],
        parse: step_turn,
    },
    StepKindDef {
        name: "release",
        keys: &["kind", "object"],
        parse: step_release,
    },
    StepKindDef {
        name: "handover",
        keys: &["kind", "object", "arm", "pos", "yaw_deg"],
        parse: step_handover,
    },
    StepKindDef {
        name: "wait",
        keys: &["kind", "duration", "until", "object", "with"],
        parse: step_wait,
    },
    StepKindDef {
        name: "hold",
        keys: &["kind", "duration", "height"],
        parse: step_hold,
    },
    StepKindDef {
        name: "stand",
        keys: &["kind", "duration"],
        parse: step_stand,
    },
    StepKindDef {
        name: "walk",
        keys: &[
            "kind",
            "vx",
            "vy",
            "yaw_rate",
            "duration",
            "distance",
            "policy",
            "timeout",
            "object",
            "object_at",
            "to",
            "tolerance",
            "track_velocity",
        ],
        parse: step_walk,
    },
    StepKindDef {
        name: "gripper_grasp",
        keys: &[
            "kind",
            "object",
            "arm",
            "strategy",
            "grip_force",
            "pre_pre_grasp",
        ],
        parse: step_gripper_grasp,
    },
    StepKindDef {
        name: "gripper_place",
        keys: &[
            "kind",
            "object",
            "arm",
            "strategy",
            "grip_force",
            "pre_pre_grasp",
            "target",
            "frame",
            "tolerance",
            "level",
            "home",
            "retract",
        ],
        parse: step_gripper_place,
    },
    StepKindDef {
        name: "wrist_torso_hold",
        keys: &[
            "kind",
            "object",
            "arm",
            "strategy",
            "force",
            "admittance",
            "incline",
            "press_above",
            "at",
            "elbow_out",
            "approach",
        ],
        parse: step_wrist_torso_hold,
    },
    StepKindDef {
        name: "under_arm_hold",
        keys: &[
            "kind",
            "object",
            "arm",
            "strategy",
            "force",
            "admittance",
            "squeeze",
            "insert",
            "grip_force",
        ],
        parse: step_under_arm_hold,
    },
    StepKindDef {
        name: "under_arm_retrieve",
        keys: &["kind", "object", "arm", "grip_force"],
        parse: step_under_arm_retrieve,
    },
];

/// An optional array of `N` finite numbers under `key` that `valid` accepts; otherwise the
/// diagnostic says `invalid <key> [..]` and `allowed`.
fn opt_numbers_where<const N: usize>(
    ctx: &Ctx<'_>,
    t: &Table<'_, '_>,
    key: &str,
    allowed: &str,
    valid: impl Fn(&[f64; N]) -> bool,
) -> R<Option<[f64; N]>> {
    t.opt(key, |f, v| {
        let a = numbers::<N>(ctx, f, v, Check::Finite, allowed)?;
        if valid(&a) {
            Ok(a)
        } else {
            Err(ctx.diag(
                v.span(),
                f,
                format!("invalid {key} {a:?}"),
                Some(allowed.to_owned()),
            ))
        }
    })
}

/// `admittance = [M, B, K]`, or `default`.
fn admittance(ctx: &Ctx<'_>, t: &Table<'_, '_>, default: [f64; 3]) -> R<[f64; 3]> {
    // Bounded where the 1 kHz admittance integration stays stable with the default mass.
    let adm_allowed = "an array of 3 numbers [M (kg) in (0, 100], B (N·s/m) in (0, 10000], \
                       K (N/m) in [0, 10000]]";
    Ok(opt_numbers_where(ctx, t, "admittance", adm_allowed, |a| {
        (a[0] > 0.0 && a[0] <= 100.0) && (a[1] > 0.0 && a[1] <= 1e4) && (0.0..=1e4).contains(&a[2])
    })?
    .unwrap_or(default))
}

/// An optional number in [lo, hi] under `key`; `allowed` says so in the error.
fn opt_in_range(
    ctx: &Ctx<'_>,
    t: &Table<'_, '_>,
    key: &str,
    lo: f64,
    hi: f64,
    allowed: &str,
) -> R<Option<f64>> {
    t.opt(key, |f, v| {
        crate::value::number_with(ctx, f, v, Check::InRange(lo, hi), Some(allowed))
    })
}

fn step_under_arm_hold(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let object = object_ref(ctx, t, objects)?;
    let arm = arm(ctx, t)?;
    let strategy = strategy(ctx, t)?;
    let in_range =
        |key: &str, lo: f64, hi: f64, allowed: &str| opt_in_range(ctx, t, key, lo, hi, allowed);
    let force = in_range("force", 1.0, 80.0, "a number in [1, 80] (newtons)")?
        .unwrap_or(UnderArmHold::DEFAULT_FORCE);
    let admittance = admittance(ctx, t, UnderArmHold::DEFAULT_ADMITTANCE)?;
    let squeeze = in_range("squeeze", 0.0, 0.08, "a number in [0, 0.08] (metres)")?
        .unwrap_or(UnderArmHold::DEFAULT_SQUEEZE);
    let insert = in_range("insert", 0.02, 0.6, "a number in [0.02, 0.6] (metres)")?
        .unwrap_or(UnderArmHold::DEFAULT_INSERT);
    let grip_force = in_range(
        "grip_force",
        5.0,
        80.0,
        "a number in [5, 80] (newtons per pad)",
    )?
    .unwrap_or(UnderArmHold::DEFAULT_GRIP_FORCE);
    Ok(Step::UnderArmHold(UnderArmHold {
        object,
        arm,
        strategy,
        force,
        admittance,
        squeeze,
        insert,
        grip_force,
    }))
}

fn step_under_arm_retrieve(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let object = object_ref(ctx, t, objects)?;
    let arm = arm(ctx, t)?;
    let grip_force = opt_in_range(
        ctx,
        t,
        "grip_force",
        5.0,
        80.0,
        "a number in [5, 80] (newtons per pad)",
    )?;
    Ok(Step::UnderArmRetrieve {
        object,
        arm,
        grip_force,
    })
}

fn step_wrist_torso_hold(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let object = object_ref(ctx, t, objects)?;
    let arm = arm(ctx, t)?;
    let strategy = strategy(ctx, t)?;
    let force =
        opt_positive(ctx, t, "force", "a number > 0 (newtons)")?.unwrap_or(BodyHold::DEFAULT_FORCE);
    let admittance = admittance(ctx, t, BodyHold::DEFAULT_ADMITTANCE)?;
    let in_range =
        |key: &str, lo: f64, hi: f64, allowed: &str| opt_in_range(ctx, t, key, lo, hi, allowed);
    let incline = in_range("incline", 0.0, 0.5, "a number in [0, 0.5] (rad)")?
        .unwrap_or(BodyHold::DEFAULT_INCLINE);
    let press_above = in_range(
        "press_above",
        -0.8,
        0.8,
        "a number in [-0.8, 0.8]: a fraction of the object's half height",
    )?
    .unwrap_or(0.0);
    let places = [("front", HoldAt::Front), ("side", HoldAt::Side)];
    let at = t
        .opt("at", |f, v| enum_value(ctx, f, v, &places))?
        .unwrap_or_default();
    let elbow_out = in_range(
        "elbow_out",
        0.0,
        1.5,
        "a number in [0, 1.5] (rad): the least outward shoulder roll while approaching",
    )?;
    let approaches = [("over", Approach::Over), ("direct", Approach::Direct)];
    let approach = t
        .opt("approach", |f, v| enum_value(ctx, f, v, &approaches))?
        .unwrap_or_default();
    Ok(Step::WristTorsoHold(BodyHold {
        approach,
        elbow_out,
        at,
        press_above,
        object,
        arm,
        strategy,
        force,
        admittance,
        incline,
    }))
}

/// `key = "name"` naming one of `names`: a `noun` (e.g. "object") of the file's `section`
/// (e.g. "an [[objects]] entry"), for the messages.
fn name_ref(
    ctx: &Ctx<'_>,
    t: &Table<'_, '_>,
    key: &str,
    names: &[&str],
    (noun, section): (&str, &str),
) -> R<String> {
    let allowed = if names.is_empty() {
        format!("the name of {section} (this task has none)")
    } else {
        one_of(names)
    };
    t.req(ctx, key, &allowed, |f, v| {
        let s = crate::value::string(ctx, f, v, &allowed)?;
        if names.contains(&s) {
            Ok(s.to_owned())
        } else {
            Err(ctx.diag(
                v.span(),
                f,
                format!("no {noun} named {}", crate::value::quote(s)),
                Some(allowed.clone()),
            ))
        }
    })
}

/// `object = "name"`: must name one of the task's `[[objects]]`.
fn object_ref(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<String> {
    let names: Vec<&str> = objects.iter().map(String::as_str).collect();
    name_ref(ctx, t, "object", &names, ("object", "an [[objects]] entry"))
}

/// The `arm` values.
const ARMS: [(&str, Side); 2] = [("left", Side::Left), ("right", Side::Right)];

fn arm(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<Side> {
    t.req(ctx, "arm", &one_of(&["left", "right"]), |f, v| {
        enum_value(ctx, f, v, &ARMS)
    })
}

fn strategy(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<Strategy> {
    let options = [("force", Strategy::Force), ("position", Strategy::Position)];
    Ok(t.opt("strategy", |f, v| enum_value(ctx, f, v, &options))?
        .unwrap_or_default())
}

fn boolean(ctx: &Ctx<'_>, t: &Table<'_, '_>, key: &str) -> R<Option<bool>> {
    t.opt(key, |f, v| match v.get_ref() {
        toml::de::DeValue::Boolean(b) => Ok(*b),
        _ => Err(crate::value::wrong_type(
            ctx,
            f,
            v,
            "true or false".to_owned(),
        )),
    })
}

fn grasp_fields(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<GripperGrasp> {
    let object = object_ref(ctx, t, objects)?;
    let arm = arm(ctx, t)?;
    let strategy = strategy(ctx, t)?;
    let grip_force = opt_positive(ctx, t, "grip_force", "a number > 0 (newtons per pad)")?;
    let pre_pre_grasp = boolean(ctx, t, "pre_pre_grasp")?.unwrap_or(false);
    Ok(GripperGrasp {
        object,
        arm,
        strategy,
        grip_force,
        pre_pre_grasp,
    })
}

fn step_gripper_grasp(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    Ok(Step::GripperGrasp(grasp_fields(ctx, t, objects)?))
}

fn step_gripper_place(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let grasp = grasp_fields(ctx, t, objects)?;
    let allowed = "an array of 3 numbers [x, y, z] (metres): where the object's centre goes";
    let target = t.req(ctx, "target", allowed, |f, v| {
        numbers::<3>(ctx, f, v, Check::Finite, allowed)
    })?;
    let frames = [
        ("world", TargetFrame::World),
        ("pelvis", TargetFrame::Pelvis),
        ("heading", TargetFrame::Heading),
    ];
    let frame = t
        .opt("frame", |f, v| enum_value(ctx, f, v, &frames))?
        .unwrap_or_default();
    let tolerance = opt_positive(ctx, t, "tolerance", "a number > 0 (metres)")?
        .unwrap_or(GripperPlace::DEFAULT_TOLERANCE);
    let level = boolean(ctx, t, "level")?.unwrap_or(false);
    let home = boolean(ctx, t, "home")?.unwrap_or(true);
    let max = GripperPlace::MAX_RETRACT;
    let allowed = format!("an array of 2 numbers [back, up], each in [0, {max}] (metres)");
    let retract = opt_numbers_where(ctx, t, "retract", &allowed, |r: &[f64; 2]| {
        r.iter().all(|x| (0.0..=max).contains(x))
    })?;
    Ok(Step::GripperPlace(GripperPlace {
        grasp,
        target,
        frame,
        tolerance,
        level,
        home,
        retract,
    }))
}

/// Waist ranges the `torso` step accepts (rad): within the G1's joint limits.
pub const TORSO_YAW: f64 = 1.5;
pub const TORSO_TILT: f64 = 0.5;

fn step_torso(ctx: &Ctx<'_>, t: &Table<'_, '_>, _objects: &[String]) -> R<Step> {
    let angle = |key: &str, lim: f64| -> R<f64> {
        let allowed = format!("a number in [-{lim}, {lim}] (rad)");
        Ok(t.opt(key, |f, v| {
            crate::value::number_with(ctx, f, v, Check::InRange(-lim, lim), Some(&allowed))
        })?
        .unwrap_or(0.0))
    };
    Ok(Step::Torso {
        yaw: angle("yaw", TORSO_YAW)?,
        roll: angle("roll", TORSO_TILT)?,
        pitch: angle("pitch", TORSO_TILT)?,
        duration: opt_seconds(ctx, t, "duration")?.unwrap_or(1.0),
    })
}

/// An `arm` step's keys: the joints of [`crate::ARM_JOINT_KEYS`] between `arm` and `duration`.
const ARM_STEP_KEYS: [&str; 10] = {
    let mut keys = ["kind", "arm", "", "", "", "", "", "", "", "duration"];
    let mut i = 0;
    while i < 7 {
        keys[2 + i] = crate::ARM_JOINT_KEYS[i];
        i += 1;
    }
    keys
};

fn step_arm(ctx: &Ctx<'_>, t: &Table<'_, '_>, _objects: &[String]) -> R<Step> {
    let arm = arm(ctx, t)?;
    let allowed = "a number in [-3.2, 3.2] (rad, the model's joint angle)";
    let mut joints = [None; 7];
    for (q, key) in joints.iter_mut().zip(crate::ARM_JOINT_KEYS) {
        *q = t.opt(key, |f, v| {
            crate::value::number_with(ctx, f, v, Check::InRange(-3.2, 3.2), Some(allowed))
        })?;
    }
    if joints.iter().all(Option::is_none) {
        return Err(t.missing(
            ctx,
            "shoulder_pitch",
            format!(
                "at least one joint angle: {}",
                one_of(&crate::ARM_JOINT_KEYS)
            ),
        ));
    }
    Ok(Step::Arm {
        arm,
        joints,
        duration: opt_seconds(ctx, t, "duration")?.unwrap_or(1.0),
    })
}

fn policy(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<PolicyName> {
    let policies = [("homie", PolicyName::Homie), ("amo", PolicyName::Amo)];
    Ok(t.opt("policy", |f, v| enum_value(ctx, f, v, &policies))?
        .unwrap_or_default())
}

fn step_turn(ctx: &Ctx<'_>, t: &Table<'_, '_>, _objects: &[String]) -> R<Step> {
    let allowed = "a nonzero number in [-360, 360] (degrees, counter-clockwise positive)";
    let angle_deg = t.req(ctx, "angle_deg", allowed, |f, v| {
        let a = crate::value::number_with(ctx, f, v, Check::InRange(-360.0, 360.0), Some(allowed))?;
        if a == 0.0 {
            return Err(ctx.diag(v.span(), f, "a turn of 0°", Some(allowed.to_owned())));
        }
        Ok(a)
    })?;
    let policy = policy(ctx, t)?;
    let (most, rate_allowed) = match policy.command_limits().yaw_rate {
        Some([_, hi]) => (
            hi,
            format!(
                "a number in (0, {hi}] (rad/s): {}'s trained yaw rate ({})",
                policy.display_name(),
                policy.commands_table()
            ),
        ),
        None => (
            MAX_TURN_RATE,
            format!(
                "a number in (0, {MAX_TURN_RATE}] (rad/s): how fast {}'s heading command turns",
                policy.display_name()
            ),
        ),
    };
    let yaw_rate = t
        .opt("yaw_rate", |f, v| {
            crate::value::number_with(ctx, f, v, Check::InRange(1e-6, most), Some(&rate_allowed))
        })?
        .unwrap_or(0.5_f64.min(most));
    Ok(Step::Turn {
        angle_deg,
        yaw_rate,
        policy,
        timeout: opt_seconds(ctx, t, "timeout")?,
    })
}

fn step_release(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    Ok(Step::Release {
        object: object_ref(ctx, t, objects)?,
    })
}

fn step_handover(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let object = object_ref(ctx, t, objects)?;
    let arm = t.opt("arm", |f, v| enum_value(ctx, f, v, &ARMS))?;
    let pos = if arm.is_some() {
        let allowed = "an array of 3 numbers in [-0.5, 0.5] [x, y, z] (metres): the object's \
                       centre from the pinch point, in the pinch frame";
        t.opt("pos", |f, v| {
            numbers::<3>(ctx, f, v, Check::InRange(-0.5, 0.5), allowed)
        })?
        .unwrap_or([0.0; 3])
    } else {
        let allowed = "an array of 3 numbers in [-2, 2] [x, y, z] (metres): where the object is \
                       held, x and y in the pelvis's heading frame, z the world height (or `arm` \
                       to hand it into a gripper)";
        t.req(ctx, "pos", allowed, |f, v| {
            numbers::<3>(ctx, f, v, Check::InRange(-2.0, 2.0), allowed)
        })?
    };
    let yaw_deg = t
        .opt("yaw_deg", |f, v| {
            crate::value::number_with(
                ctx,
                f,
                v,
                Check::InRange(-180.0, 180.0),
                Some("a number in [-180, 180] (degrees)"),
            )
        })?
        .unwrap_or(0.0);
    Ok(Step::Handover {
        object,
        arm,
        pos,
        yaw_deg,
    })
}

fn step_wait(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let duration = duration(ctx, t)?;
    let conditions = [("settled", false), ("contact", true)];
    let until = match t.opt("until", |f, v| enum_value(ctx, f, v, &conditions))? {
        Some(contact) => {
            let object = object_ref(ctx, t, objects)?;
            let with = t.opt("with", |f, v| {
                crate::value::string(
                    ctx,
                    f,
                    v,
                    "the name of a prop or another object (omit it: anything)",
                )
                .map(str::to_owned)
            })?;
            if let (false, Some(v)) = (contact, t.get("with")) {
                return Err(ctx.diag(
                    v.span(),
                    t.child("with"),
                    "\"with\" belongs to until = \"contact\"",
                    Some("until = \"contact\" with it, or remove it".to_owned()),
                ));
            }
            Some(if contact {
                WaitUntil::Contact { object, with }
            } else {
                WaitUntil::Settled { object }
            })
        }
        None => {
            if let Some(v) = t.get("object") {
                return Err(ctx.diag(
                    v.span(),
                    t.child("object"),
                    "an object without a condition",
                    Some(
                        "until = \"settled\" or \"contact\" with the object, or no object"
                            .to_owned(),
                    ),
                ));
            }
            None
        }
    };
    Ok(Step::Wait { duration, until })
}

fn step_stand(ctx: &Ctx<'_>, t: &Table<'_, '_>, _objects: &[String]) -> R<Step> {
    Ok(Step::Stand {
        duration: duration(ctx, t)?,
    })
}

/// The yaw rate a walk may give a policy that takes no yaw-rate command (AMO steers by its
/// heading, which the walk turns at this rate), rad/s.
const MAX_YAW_RATE: f64 = 2.0;
/// The turn rate for such a policy, rad/s.
const MAX_TURN_RATE: f64 = 1.0;

/// `allowed` text of a command bounded by `policy`'s trained range.
fn trained(policy: PolicyName, lo: f64, hi: f64, unit: &str) -> String {
    format!(
        "a number in [{lo}, {hi}] ({unit}): {}'s trained range ({})",
        policy.display_name(),
        policy.commands_table()
    )
}

fn step_walk(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    if t.get("object").is_some() || t.get("object_at").is_some() || t.get("to").is_some() {
        return step_walk_to(ctx, t, objects);
    }
    if let Some(v) = t.get("tolerance") {
        return Err(ctx.diag(
            v.span(),
            t.child("tolerance"),
            "a walk's tolerance belongs to a walk to an object",
            Some("give object and object_at with it, or remove it".to_owned()),
        ));
    }
    // The commands the walking policy was trained on (its manifest's [commands]).
    let policy = policy(ctx, t)?;
    let limits = policy.command_limits();
    let vel = |key: &str, [lo, hi]: [f64; 2], unit: &str| -> R<f64> {
        let allowed = trained(policy, lo, hi, unit);
        Ok(t.opt(key, |f, v| {
            crate::value::number_with(ctx, f, v, Check::InRange(lo, hi), Some(&allowed))
        })?
        .unwrap_or(0.0))
    };
    let vx = vel("vx", limits.vx, "m/s")?;
    let vy = vel("vy", limits.vy, "m/s")?;
    let yaw_rate = vel(
        "yaw_rate",
        limits.yaw_rate.unwrap_or([-MAX_YAW_RATE, MAX_YAW_RATE]),
        "rad/s",
    )?;
    let dist_allowed = "a number in (0, 10000] (metres)";
    let dur = opt_seconds(ctx, t, "duration")?;
    let dist = t.opt("distance", |f, v| {
        crate::value::number_with(
            ctx,
            f,
            v,
            Check::PositiveAtMost(10_000.0),
            Some(dist_allowed),
        )
    })?;
    let until = match (dur, dist) {
        (Some(d), None) => WalkUntil::Duration(d),
        (None, Some(d)) => {
            if vx == 0.0 && vy == 0.0 {
                return Err(t.missing(
                    ctx,
                    "vx",
                    "a nonzero vx or vy: a walk by distance needs a translation command".to_owned(),
                ));
            }
            WalkUntil::Distance(d)
        }
        (Some(_), Some(_)) => {
            let span = t
                .get("distance")
                .map(|v| v.span())
                .unwrap_or(t.span.clone());
            return Err(ctx.diag(
                span,
                t.child("distance"),
                "give either \"duration\" or \"distance\", not both",
                Some("exactly one of: duration (s), distance (m)".to_owned()),
            ));
        }
        (None, None) => {
            return Err(t.missing(
                ctx,
                "duration",
                "exactly one of: duration (s), distance (m)".to_owned(),
            ));
        }
    };
    let timeout = opt_seconds(ctx, t, "timeout")?;
    let track_velocity = boolean(ctx, t, "track_velocity")?.unwrap_or(false);
    Ok(Step::Walk(Walk {
        vx,
        vy,
        yaw_rate,
        until,
        policy,
        timeout,
        track_velocity,
    }))
}

/// A walk until an object is at a place relative to the robot.
fn step_walk_to(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    for key in ["vy", "yaw_rate", "duration", "distance", "track_velocity"] {
        if let Some(v) = t.get(key) {
            return Err(ctx.diag(
                v.span(),
                t.child(key),
                format!("a walk to a place steers itself: \"{key}\" does not apply"),
                Some(
                    "object and object_at (or to), and optionally vx (top speed), tolerance, \
                     policy, timeout"
                        .to_owned(),
                ),
            ));
        }
    }
    let (goal, at) = if let Some(v) = t.get("to") {
        for key in ["object", "object_at"] {
            if let Some(o) = t.get(key) {
                return Err(ctx.diag(
                    o.span(),
                    t.child(key),
                    format!("a walk to a point (\"to\") has no \"{key}\""),
                    Some("either to = [x, y], or object and object_at".to_owned()),
                ));
            }
        }
        let allowed = "an array of 2 numbers in [-1000, 1000] [x, y]: the world point the pelvis \
                       walks to (m)";
        let p = numbers::<2>(
            ctx,
            &t.child("to"),
            v,
            Check::InRange(-1000.0, 1000.0),
            allowed,
        )?;
        (crate::ReachGoal::Point(p), [0.0; 2])
    } else {
        let object = object_ref(ctx, t, objects)?;
        let at_allowed = "an array of 2 numbers [x, y]: where the object should end up in the \
                          robot's frame (m, x forward, y left)";
        let at = t.req(ctx, "object_at", at_allowed, |f, v| {
            numbers::<2>(ctx, f, v, Check::Finite, at_allowed)
        })?;
        (crate::ReachGoal::Object(object), at)
    };
    let tolerance =
        opt_positive(ctx, t, "tolerance", "a number > 0 (m)")?.unwrap_or(crate::REACH_TOLERANCE);
    let policy = policy(ctx, t)?;
    let top = policy.command_limits().vx[1];
    let top_allowed = format!(
        "a number in (0, {top}] (m/s): the top speed, at most {}'s trained vx ({})",
        policy.display_name(),
        policy.commands_table()
    );
    let vx = t
        .opt("vx", |f, v| {
            crate::value::number_with(ctx, f, v, Check::PositiveAtMost(top), Some(&top_allowed))
        })?
        .unwrap_or(crate::REACH_SPEED.min(top));
    Ok(Step::Walk(Walk {
        vx,
        vy: 0.0,
        yaw_rate: 0.0,
        until: WalkUntil::Reach(crate::WalkTarget {
            goal,
            at,
            tolerance,
        }),
        policy,
        timeout: opt_seconds(ctx, t, "timeout")?,
        track_velocity: false,
    }))
}

/// An optional number > 0 under `key`.
fn opt_positive(ctx: &Ctx<'_>, t: &Table<'_, '_>, key: &str, allowed: &str) -> R<Option<f64>> {
    t.opt(key, |f, v| {
        crate::value::number_with(ctx, f, v, Check::Positive, Some(allowed))
    })
}

fn step_kind_names() -> Vec<&'static str> {
    STEP_KINDS.iter().map(|d| d.name).collect()
}

fn duration(ctx: &Ctx<'_>, t: &Table<'_, '_>) -> R<f64> {
    t.req(ctx, "duration", SECONDS_ALLOWED, |f, v| {
        crate::value::number_with(ctx, f, v, SECONDS, Some(SECONDS_ALLOWED))
    })
}

/// An optional time in seconds (a duration, a timeout).
fn opt_seconds(ctx: &Ctx<'_>, t: &Table<'_, '_>, key: &str) -> R<Option<f64>> {
    t.opt(key, |f, v| {
        crate::value::number_with(ctx, f, v, SECONDS, Some(SECONDS_ALLOWED))
    })
}

fn step_hold(ctx: &Ctx<'_>, t: &Table<'_, '_>, _objects: &[String]) -> R<Step> {
    // HOMIE's: the policy a hold's height goes to unless AMO walks (see TaskFile::policies).
    let [lo, hi] = PolicyName::Homie
        .command_limits()
        .height
        .unwrap_or([0.0, 0.0]);
    let height_allowed = format!(
        "a number in [{lo}, {hi}] (m): the walking policy's base height (HOMIE's trained range, \
         {})",
        PolicyName::Homie.commands_table()
    );
    let height = t.opt("height", |f, v| {
        crate::value::number_with(ctx, f, v, Check::InRange(lo, hi), Some(&height_allowed))
    })?;
    Ok(Step::Hold {
        height,
        duration: duration(ctx, t)?,
    })
}

fn step(ctx: &Ctx<'_>, t: &Table<'_, '_>, objects: &[String]) -> R<Step> {
    let mut all_keys: Vec<&str> = Vec::new();
    for k in STEP_KINDS.iter().flat_map(|d| d.keys.iter()) {
        if !all_keys.contains(k) {
            all_keys.push(k);
        }
    }
    t.deny_unknown(ctx, &all_keys, None)?;
    let kinds: Vec<(&str, &StepKindDef)> = STEP_KINDS.iter().map(|d| (d.name, d)).collect();
    let def = t.req(ctx, "kind", &one_of(&step_kind_names()), |f, v| {
        enum_value(ctx, f, v, &kinds)
    })?;
    t.deny_unknown(ctx, def.keys, Some(&format!("for kind \"{}\"", def.name)))?;
    (def.parse)(ctx, t, objects)
}

/// `[[success]]` kinds and their keys.
pub(crate) const CRITERIA: &[(&str, &[&str])] = &[
    ("held", &["kind", "object"]),
    ("on", &["kind", "object", "prop"]),
    ("inside", &["kind", "object", "prop"]),
    ("upright", &["kind", "object", "max_tilt_deg"]),
    ("near", &["kind", "object", "pos", "tolerance"]),
];

/// A prop name: any prop for `on`, a container for `inside`.
fn prop_ref(
    ctx: &Ctx<'_>,
    t: &Table<'_, '_>,
    props: &[(String, bool)],
    container: bool,
) -> R<String> {
    let names: Vec<&str> = props
        .iter()
        .filter(|(_, c)| !container || *c)
        .map(|(n, _)| n.as_str())
        .collect();
    let what = if container {
        ("container prop", "a container [[props]] entry")
    } else {
        ("prop", "a [[props]] entry")
    };
    name_ref(ctx, t, "prop", &names, what)
}

fn criterion(
    ctx: &Ctx<'_>,
    t: &Table<'_, '_>,
    objects: &[String],
    props: &[(String, bool)],
) -> R<Criterion> {
    let mut all_keys: Vec<&str> = Vec::new();
    for k in CRITERIA.iter().flat_map(|(_, keys)| keys.iter()) {
        if !all_keys.contains(k) {
            all_keys.push(k);
        }
    }
    t.deny_unknown(ctx, &all_keys, None)?;
    let names: Vec<&str> = CRITERIA.iter().map(|(n, _)| *n).collect();
    let kinds: Vec<(&str, usize)> = names.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    let i = t.req(ctx, "kind", &one_of(&names), |f, v| {
        enum_value(ctx, f, v, &kinds)
    })?;
    let (name, keys) = CRITERIA[i];
    t.deny_unknown(ctx, keys, Some(&format!("for kind \"{name}\"")))?;
    let object = object_ref(ctx, t, objects)?;
    Ok(match name {
        "held" => Criterion::Held { object },
        "on" => Criterion::On {
            object,
            prop: prop_ref(ctx, t, props, false)?,
        },
        "inside" => Criterion::Inside {
            object,
            prop: prop_ref(ctx, t, props, true)?,
        },
        "upright" => {
            let allowed = "a number in (0, 90] (degrees)";
            let max_tilt_deg = t
                .opt("max_tilt_deg", |f, v| {
                    crate::value::number_with(ctx, f, v, Check::InRange(1e-9, 90.0), Some(allowed))
                })?
                .unwrap_or(Criterion::DEFAULT_MAX_TILT_DEG);
            Criterion::Upright {
                object,
                max_tilt_deg,
            }
        }
        _ => {
            let allowed = "an array of 3 numbers [x, y, z] (metres, world)";
            let pos = t.req(ctx, "pos", allowed, |f, v| {
                numbers::<3>(ctx, f, v, Check::Finite, allowed)
            })?;
            let tolerance =
                opt_positive(ctx, t, "tolerance", "a number > 0 (metres)")?.unwrap_or(0.05);
            Criterion::Near {
                object,
                pos,
                tolerance,
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn syntax_field_heuristic() {
        let src = "[task]\nname = \"x\"\n[[objects]]\nname = 1\n[[objects]]\nmass = = 2\n[sim\n";
        assert_eq!(syntax_field(src, 0), "task");
        assert_eq!(syntax_field(src, 8), "task.name");
        let mass = src.find("mass").unwrap_or(0);
        assert_eq!(syntax_field(src, mass + 7), "objects[1].mass");
        let sim = src.find("[sim").unwrap_or(0);
        assert_eq!(syntax_field(src, sim + 4), "sim");
        assert_eq!(syntax_field(src, 10_000), "sim");
        assert_eq!(syntax_field("= 3", 0), "");
    }
}
