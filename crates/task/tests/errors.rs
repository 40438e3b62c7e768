//! Every rejection: exact field path, line, column and a useful `allowed`.

use std::path::Path;

use wbhold_task::{Diagnostic, TaskError, parse_task_str};

/// Minimal valid preamble (task + one step) so each test only adds the
/// section under test. 6 lines.
const HEAD: &str = "[task]\nname = \"t\"\n\n[[steps]]\nkind = \"hold\"\nduration = 1.0\n";

/// A valid object table, 6 lines; `{extra}` goes at the end.
fn object(name: &str, extra: &str) -> String {
    format!(
        "[[objects]]\nname = \"{name}\"\nshape = \"box\"\nsize = [0.1, 0.1, 0.1]\nmass = 0.5\npos = [0.5, 0.0, 0.85]\n{extra}"
    )
}

#[track_caller]
fn err(src: &str) -> Diagnostic {
    match parse_task_str(src, Path::new("tasks/bad.toml")) {
        Err(TaskError::Invalid(d)) => *d,
        Err(e) => panic!("expected a diagnostic, got {e}"),
        Ok(t) => panic!("expected an error, parsed {t:?}\n--- source ---\n{src}"),
    }
}

/// Assert field, line, column and that `allowed` contains every `needle`.
#[track_caller]
fn check(d: &Diagnostic, field: &str, line: usize, column: usize, needles: &[&str]) {
    assert_eq!(d.field, field, "field of: {d}");
    assert_eq!((d.line, d.column), (line, column), "position of: {d}");
    assert!(!d.message.is_empty(), "empty message: {d}");
    let allowed = d
        .allowed
        .as_deref()
        .unwrap_or_else(|| panic!("no allowed: {d}"));
    for n in needles {
        assert!(
            allowed.contains(n),
            "allowed {allowed:?} lacks {n:?} in: {d}"
        );
    }
    let shown = d.to_string();
    assert!(!shown.contains('\n'), "multi-line display: {shown:?}");
    assert!(
        shown.starts_with(&format!("tasks/bad.toml:{line}:{column}: {field}: ")),
        "display: {shown}"
    );
}

// ------------------------------------------------------------ 1. syntax

#[test]
fn syntax_error_in_key_value() {
    let src = format!("{HEAD}[sim]\ntimestep = = 0.001\n");
    let d = err(&src);
    // "timestep = = 0.001": the second '=' is column 12.
    check(&d, "sim.timestep", 8, 12, &["TOML"]);
    assert!(d.message.contains("TOML syntax error"), "{d}");
}

#[test]
fn syntax_error_unterminated_string_reports_expected_token() {
    let src = "[task]\nname = \"t\n";
    let d = err(src);
    check(&d, "task.name", 2, 10, &["\""]);
}

#[test]
fn syntax_error_in_array_of_tables() {
    let src = format!("{HEAD}{}{}", object("a", ""), "[[objects]]\nmass = 0..5\n");
    let d = err(&src);
    // Second [[objects]] is line 13, mass on line 14; "0..5" starts at
    // column 8 and the second '.' (column 10) is where the fraction breaks.
    check(&d, "objects[1].mass", 14, 10, &["digits"]);
}

#[test]
fn syntax_error_without_context_is_document() {
    let d = err("= 1\n");
    check(&d, "<document>", 1, 1, &[]);
}

#[test]
fn duplicate_toml_key_is_a_syntax_error() {
    let src = format!("{HEAD}[sim]\nseed = 1\nseed = 2\n");
    let d = err(&src);
    check(&d, "sim.seed", 9, 1, &["TOML"]);
}

// ------------------------------------------------------- 2. unknown key

#[test]
fn unknown_key_in_object() {
    let src = format!("{HEAD}{}", object("a", "colour = \"red\"\n"));
    let d = err(&src);
    check(
        &d,
        "objects[0].colour",
        13,
        1,
        &[
            "\"name\"",
            "\"shape\"",
            "\"size\"",
            "\"mass\"",
            "\"friction\"",
            "\"pos\"",
            "\"yaw_deg\"",
            "\"rgba\"",
        ],
    );
    assert!(d.message.contains("colour"), "{d}");
}

#[test]
fn unknown_top_level_key() {
    let src = format!("version = 2\n{HEAD}");
    let d = err(&src);
    check(
        &d,
        "version",
        1,
        1,
        &[
            "\"task\"",
            "\"robot\"",
            "\"sim\"",
            "\"objects\"",
            "\"props\"",
            "\"steps\"",
        ],
    );
}

#[test]
fn unknown_top_level_table() {
    let src = format!("{HEAD}[scene]\nx = 1\n");
    let d = err(&src);
    check(&d, "scene", 7, 2, &["\"task\""]);
}

#[test]
fn unknown_key_in_robot_and_sim_and_task() {
    let d = err(&format!("{HEAD}[robot]\nheight = 1.3\n"));
    check(
        &d,
        "robot.height",
        8,
        1,
        &[
            "\"body\"",
            "\"end_effector\"",
            "\"base_pos\"",
            "\"base_yaw_deg\"",
        ],
    );
    let d = err(&format!("{HEAD}[sim]\ndt = 0.002\n"));
    check(
        &d,
        "sim.dt",
        8,
        1,
        &["\"timestep\"", "\"seed\"", "\"log_rate_hz\""],
    );
    let d =
        err("[task]\nname = \"t\"\nauthor = \"me\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n");
    check(&d, "task.author", 3, 1, &["\"name\"", "\"description\""]);
}

#[test]
fn unknown_key_in_step_is_kind_specific() {
    let src = "[task]\nname = \"t\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n  speed = 2\n";
    let d = err(src);
    check(&d, "steps[0].speed", 6, 3, &["\"kind\"", "\"duration\""]);
}

#[test]
fn wall_is_unknown_for_a_table_prop() {
    let src = format!(
        "{HEAD}[[props]]\nname = \"t1\"\nkind = \"table\"\nsize = [0.3, 0.4, 0.02]\npos = [0.6, 0, 0.75]\nwall = 0.02\n"
    );
    let d = err(&src);
    check(&d, "props[0].wall", 12, 1, &["\"size\"", "\"pos\""]);
    assert!(d.message.contains("for kind \"table\""), "{d}");
    assert!(!d.allowed.as_deref().unwrap_or("").contains("wall"), "{d}");
}

#[test]
fn unknown_key_in_inline_table() {
    let src = "task = { name = \"t\", tag = 1 }\n[[steps]]\nkind = \"hold\"\nduration = 1\n";
    let d = err(src);
    check(&d, "task.tag", 1, 22, &["\"name\""]);
}

// -------------------------------------------------------- 3. wrong type

#[test]
fn string_where_number_expected() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("mass = 0.5", "mass = \"heavy\"")
    );
    let d = err(&src);
    check(&d, "objects[0].mass", 11, 8, &["number"]);
    assert!(d.message.contains("string \"heavy\""), "{d}");
}

#[test]
fn number_where_string_expected() {
    let d = err("[task]\nname = 5\n[[steps]]\nkind = \"hold\"\nduration = 1\n");
    check(&d, "task.name", 2, 8, &["string"]);
}

#[test]
fn number_where_array_expected() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("pos = [0.5, 0.0, 0.85]", "pos = 0.5")
    );
    let d = err(&src);
    check(&d, "objects[0].pos", 12, 7, &["array of 3"]);
}

#[test]
fn string_inside_number_array() {
    let src = format!("{HEAD}[robot]\nbase_pos = [0, \"y\", 0.8]\n");
    let d = err(&src);
    check(&d, "robot.base_pos[1]", 8, 16, &["number"]);
}

#[test]
fn table_where_array_of_tables_expected() {
    let src = "[task]\nname = \"t\"\n[steps]\nkind = \"hold\"\n";
    let d = err(src);
    check(&d, "steps", 3, 1, &["[[steps]]"]);
}

#[test]
fn seed_must_be_integer() {
    let d = err(&format!("{HEAD}[sim]\nseed = 1.5\n"));
    check(&d, "sim.seed", 8, 8, &["integer"]);
    let d = err(&format!("{HEAD}[sim]\nseed = -1\n"));
    check(&d, "sim.seed", 8, 8, &["integer", "0"]);
}

#[test]
fn friction_wrong_type() {
    let src = format!("{HEAD}{}", object("a", "friction = true\n"));
    let d = err(&src);
    check(&d, "objects[0].friction", 13, 12, &["number", "array of 3"]);
}

#[test]
fn section_of_wrong_type() {
    let src = format!("robot = \"g1\"\n{HEAD}");
    let d = err(&src);
    check(&d, "robot", 1, 9, &["table"]);
}

// ---------------------------------------------------- 4. unknown enum value

#[test]
fn unknown_shape() {
    let src = format!(
        "{HEAD}{}{}",
        object("a", ""),
        object("b", "").replace("shape = \"box\"", "shape = \"cube\"")
    );
    let d = err(&src);
    check(
        &d,
        "objects[1].shape",
        15,
        9,
        &["\"box\"", "\"cylinder\"", "\"bottle\"", "\"sphere\""],
    );
    assert_eq!(
        d.to_string(),
        "tasks/bad.toml:15:9: objects[1].shape: unknown value \"cube\"; allowed: one of \"box\", \"cylinder\", \"bottle\", \"sphere\""
    );
}

#[test]
fn unknown_prop_kind() {
    let src = format!(
        "{HEAD}[[props]]\nname = \"p\"\nkind = \"shelf\"\nsize = [0.1, 0.1, 0.1]\npos = [1, 0, 0.1]\n"
    );
    let d = err(&src);
    check(
        &d,
        "props[0].kind",
        9,
        8,
        &["\"table\"", "\"container\"", "\"block\""],
    );
}

#[test]
fn unknown_step_kind() {
    let src = "[task]\nname = \"t\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n[[steps]]\nkind = \"jog\"\n";
    let d = err(src);
    check(
        &d,
        "steps[1].kind",
        7,
        8,
        &["\"hold\"", "\"stand\"", "\"walk\""],
    );
}

#[test]
fn walk_needs_exactly_one_of_duration_and_distance() {
    let head = "[task]\nname = \"t\"\n[[steps]]\nkind = \"walk\"\nvx = 0.5\n";
    let d = err(head);
    check(&d, "steps[0].duration", 3, 1, &["duration", "distance"]);
    let d = err(&format!("{head}duration = 2\ndistance = 1\n"));
    check(&d, "steps[0].distance", 7, 12, &["exactly one"]);
    let d = err("[task]\nname = \"t\"\n[[steps]]\nkind = \"walk\"\ndistance = 1\n");
    check(&d, "steps[0].vx", 3, 1, &["nonzero vx or vy"]);
    let d = err(&format!("{head}duration = 2\npolicy = \"hoMIE\"\n"));
    check(&d, "steps[0].policy", 7, 10, &["\"homie\"", "\"amo\""]);
    let d = err(&format!("{head}duration = 2\nspeed = 1\n"));
    check(&d, "steps[0].speed", 7, 1, &["\"vx\"", "\"yaw_rate\""]);
}

#[test]
fn unknown_robot_body_and_end_effector() {
    let d = err(&format!("{HEAD}[robot]\nbody = \"h1\"\n"));
    check(&d, "robot.body", 8, 8, &["\"g1_29dof\""]);
    let d = err(&format!("{HEAD}[robot]\nend_effector = \"dex3\"\n"));
    check(
        &d,
        "robot.end_effector",
        8,
        16,
        &["\"robotiq_2f85\"", "\"allegro\"", "\"none\""],
    );
    let d = err(&format!("{HEAD}[robot]\nright_end_effector = \"dex3\"\n"));
    check(&d, "robot.right_end_effector", 8, 22, &["\"allegro\""]);
}

/// What a variant lacks is an error at the step that asks for it, naming the reason.
#[test]
fn steps_a_variant_cannot_run() {
    let grasp = "[[steps]]\nkind = \"gripper_grasp\"\nobject = \"a\"\narm = \"right\"\n";
    let src = format!(
        "{HEAD}[robot]\nleft_end_effector = \"allegro\"\nright_end_effector = \"none\"\n{}{grasp}",
        object("a", "")
    );
    let d = err(&src);
    check(&d, "steps[1].kind", 17, 8, &["g1_29dof"]);
    assert!(
        d.message
            .contains("right_end_effector = \"none\") cannot: there is no hand"),
        "{d}"
    );
    // The same grasp with the left (Allegro) hand is fine.
    let ok = src.replace("arm = \"right\"", "arm = \"left\"");
    parse_task_str(&ok, Path::new("tasks/ok.toml")).expect("the Allegro hand can grasp");

    let torso = "[[steps]]\nkind = \"torso\"\nroll = 0.2\nduration = 1\n";
    let d = err(&format!("{HEAD}[robot]\nbody = \"g1_23dof\"\n{torso}"));
    check(&d, "steps[1].kind", 10, 8, &["g1_23dof"]);
    assert!(d.message.contains("no waist_roll joint"), "{d}");
    let yaw_only = torso.replace("roll = 0.2", "yaw = 0.2");
    parse_task_str(
        &format!("{HEAD}[robot]\nbody = \"g1_23dof\"\n{yaw_only}"),
        Path::new("tasks/ok.toml"),
    )
    .expect("the 23-DoF waist yaws");

    let arm = "[[steps]]\nkind = \"arm\"\narm = \"left\"\nwrist_pitch = 0.3\nduration = 1\n";
    let d = err(&format!("{HEAD}[robot]\nbody = \"g1_23dof\"\n{arm}"));
    assert!(d.message.contains("no wrist_pitch joint"), "{d}");

    // Declared limits: the wrist–torso hold only with the 2F-85 on the 29-DoF body.
    let hold = "[[steps]]\nkind = \"wrist_torso_hold\"\nobject = \"a\"\narm = \"left\"\n";
    for (robot, needle) in [
        (
            "body = \"g1_23dof\"",
            "g1_23dof cannot: without wrist pitch",
        ),
        (
            "left_end_effector = \"allegro\"",
            "(robot.left_end_effector = \"allegro\") cannot",
        ),
    ] {
        let d = err(&format!(
            "{HEAD}[robot]\n{robot}\n{}{hold}",
            object("a", "")
        ));
        assert!(d.message.contains(needle), "{d}");
    }
    let fine = format!(
        "{HEAD}[robot]\nright_end_effector = \"allegro\"\n{}{hold}",
        object("a", "")
    );
    parse_task_str(&fine, Path::new("tasks/ok.toml")).expect("the left arm keeps its 2F-85");
}

// ------------------------------------------------ 5. missing required field

#[test]
fn object_without_mass_points_at_header() {
    let src = format!("{HEAD}{}", object("a", "").replace("mass = 0.5\n", ""));
    let d = err(&src);
    check(&d, "objects[0].mass", 7, 1, &["[0.001, 100]"]);
    assert!(d.message.contains("missing"), "{d}");
}

#[test]
fn second_object_without_shape_points_at_its_header() {
    let src = format!(
        "{HEAD}{}\n{}",
        object("a", ""),
        object("b", "").replace("shape = \"box\"\n", "")
    );
    let d = err(&src);
    check(&d, "objects[1].shape", 14, 1, &["\"box\"", "\"sphere\""]);
}

#[test]
fn task_without_name_points_at_header() {
    let src = "\n[task]\ndescription = \"x\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n";
    let d = err(src);
    check(&d, "task.name", 2, 1, &["string"]);
}

#[test]
fn missing_task_table() {
    let d = err("[[steps]]\nkind = \"hold\"\nduration = 1\n");
    check(&d, "task", 1, 1, &["[task]", "name"]);
}

#[test]
fn no_steps_at_all() {
    let d = err("[task]\nname = \"t\"\n");
    check(&d, "steps", 1, 1, &["[[steps]]", "\"hold\""]);
}

#[test]
fn empty_steps_array() {
    let d = err("steps = []\n[task]\nname = \"t\"\n");
    check(&d, "steps", 1, 9, &["[[steps]]"]);
}

#[test]
fn step_without_kind_or_duration() {
    let d = err("[task]\nname = \"t\"\n[[steps]]\nduration = 1\n");
    check(&d, "steps[0].kind", 3, 1, &["\"hold\""]);
    let d = err("[task]\nname = \"t\"\n[[steps]]\nkind = \"hold\"\n");
    check(&d, "steps[0].duration", 3, 1, &["(0, 86400]"]);
}

#[test]
fn missing_key_in_inline_table_points_at_it() {
    let d = err("steps = [ { kind = \"hold\" } ]\n[task]\nname = \"t\"\n");
    check(&d, "steps[0].duration", 1, 11, &["(0, 86400]"]);
}

// --------------------------------------------------------- 6. out of range

#[test]
fn mass_zero_and_negative() {
    for (val, col) in [("0", 8), ("-1.5", 8), ("0.0", 8)] {
        let src = format!(
            "{HEAD}{}",
            object("a", "").replace("mass = 0.5", &format!("mass = {val}"))
        );
        let d = err(&src);
        check(&d, "objects[0].mass", 11, col, &["[0.001, 100]"]);
        assert!(d.message.contains("out of range"), "{d}");
    }
}

#[test]
fn negative_size_component() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("[0.1, 0.1, 0.1]", "[0.1, -0.1, 0.1]")
    );
    let d = err(&src);
    check(&d, "objects[0].size[1]", 10, 14, &["[0.001, 10]"]);
}

#[test]
fn timestep_too_large_and_zero() {
    let d = err(&format!("{HEAD}[sim]\ntimestep = 0.02\n"));
    check(&d, "sim.timestep", 8, 12, &["[0.0001, 0.01]"]);
    let d = err(&format!("{HEAD}[sim]\ntimestep = 0\n"));
    check(&d, "sim.timestep", 8, 12, &["[0.0001, 0.01]"]);
}

#[test]
fn log_rate_out_of_range() {
    let d = err(&format!("{HEAD}[sim]\nlog_rate_hz = 2000\n"));
    check(&d, "sim.log_rate_hz", 8, 15, &["(0, 1000]"]);
}

#[test]
fn duration_zero_negative_nan_inf() {
    for val in ["0", "-1", "nan", "inf", "-inf", "+nan"] {
        let src = format!("[task]\nname = \"t\"\n[[steps]]\nkind = \"hold\"\nduration = {val}\n");
        let d = err(&src);
        check(&d, "steps[0].duration", 5, 12, &["(0, 86400]"]);
    }
    let d = err("[task]\nname = \"t\"\n[[steps]]\nkind = \"hold\"\nduration = nan\n");
    assert!(d.message.contains("not a finite number"), "{d}");
}

#[test]
fn infinite_position() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("[0.5, 0.0, 0.85]", "[0.5, inf, 0.85]")
    );
    let d = err(&src);
    check(&d, "objects[0].pos[1]", 12, 13, &["[-1000, 1000]"]);
    assert!(d.message.contains("not a finite number"), "{d}");
}

#[test]
fn rgba_component_above_one() {
    let src = format!("{HEAD}{}", object("a", "rgba = [1, 0.5, 1.5, 1]\n"));
    let d = err(&src);
    check(&d, "objects[0].rgba[2]", 13, 17, &["[0, 1]"]);
}

#[test]
fn negative_friction_scalar() {
    let src = format!("{HEAD}{}", object("a", "friction = -0.3\n"));
    let d = err(&src);
    check(&d, "objects[0].friction", 13, 12, &["[0, 10]"]);
}

#[test]
fn container_wall_too_thick() {
    let src = format!(
        "{HEAD}[[props]]\nname = \"bin\"\nkind = \"container\"\nsize = [0.1, 0.2, 0.1]\nwall = 0.1\npos = [1, 0, 0]\n"
    );
    let d = err(&src);
    check(&d, "props[0].wall", 11, 8, &["< min(hx, hy, 2*hz)"]);
}

#[test]
fn table_top_below_floor() {
    let src = format!(
        "{HEAD}[[props]]\nname = \"t1\"\nkind = \"table\"\nsize = [0.3, 0.4, 0.02]\npos = [0.6, 0, 0.01]\n"
    );
    let d = err(&src);
    check(&d, "props[0].pos", 11, 7, &["2*hz"]);
}

#[test]
fn huge_integer_is_out_of_range_not_a_panic() {
    let d = err(&format!("{HEAD}[sim]\nseed = 99999999999999999999\n"));
    check(&d, "sim.seed", 8, 8, &["integer"]);
}

// -------------------------------------------------- 7. wrong array length

#[test]
fn box_size_with_two_entries() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("[0.1, 0.1, 0.1]", "[0.1, 0.1]")
    );
    let d = err(&src);
    check(
        &d,
        "objects[0].size",
        10,
        8,
        &["for shape \"box\"", "3 numbers"],
    );
    assert!(d.message.contains("expected 3 elements, found 2"), "{d}");
}

#[test]
fn pos_with_two_entries() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("[0.5, 0.0, 0.85]", "[0.5, 0.0]")
    );
    let d = err(&src);
    check(&d, "objects[0].pos", 12, 7, &["3 numbers in [-1000, 1000]"]);
}

#[test]
fn cylinder_and_sphere_sizes() {
    let src = format!(
        "{HEAD}{}",
        object("a", "").replace("shape = \"box\"", "shape = \"bottle\"")
    );
    let d = err(&src);
    check(
        &d,
        "objects[0].size",
        10,
        8,
        &["for shape \"bottle\"", "[radius, half_height]"],
    );
    let src = format!(
        "{HEAD}{}",
        object("a", "")
            .replace("shape = \"box\"", "shape = \"sphere\"")
            .replace("[0.1, 0.1, 0.1]", "[]")
    );
    let d = err(&src);
    check(&d, "objects[0].size", 10, 8, &["[radius]"]);
}

#[test]
fn rgba_with_three_entries() {
    let src = format!("{HEAD}{}", object("a", "rgba = [1, 0, 0]\n"));
    let d = err(&src);
    check(&d, "objects[0].rgba", 13, 8, &["4 numbers"]);
}

// ---------------------------------------------------- 8. duplicate names

#[test]
fn duplicate_object_names_point_at_second() {
    let src = format!("{HEAD}{}{}", object("crate", ""), object("crate", ""));
    let d = err(&src);
    check(&d, "objects[1].name", 14, 8, &["not used"]);
    assert!(d.message.contains("objects[0].name"), "{d}");
    assert!(d.message.contains("line 8"), "{d}");
}

#[test]
fn duplicate_name_across_props_and_objects() {
    // The prop comes first in the file, so the object is the duplicate.
    let src = format!(
        "{HEAD}[[props]]\nname = \"crate\"\nkind = \"block\"\nsize = [0.1, 0.1, 0.1]\npos = [1, 0, 0.1]\n{}",
        object("crate", "")
    );
    let d = err(&src);
    check(&d, "objects[0].name", 13, 8, &["not used"]);
    assert!(d.message.contains("props[0].name"), "{d}");
}

#[test]
fn empty_and_invalid_names() {
    let d = err(&format!("{HEAD}{}", object("", "")));
    check(&d, "objects[0].name", 8, 8, &["non-empty", "letters"]);
    assert!(d.message.contains("empty"), "{d}");
    let d = err(&format!("{HEAD}{}", object("my crate", "")));
    check(&d, "objects[0].name", 8, 8, &["letters", "digits"]);
    assert!(d.message.contains("' '"), "{d}");
    let d = err("[task]\nname = \"a/b\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n");
    check(&d, "task.name", 2, 8, &["letters"]);
}

#[test]
fn names_of_the_scene_and_the_robot_are_reserved() {
    // Objects: each of these is a body, site or geom of the world, the floor or the robot.
    for name in [
        "world",
        "floor",
        "pelvis",
        "torso_link",
        "left_gripper_base",
        "right_hand_palm",
        "waist_roll",
    ] {
        let d = err(&format!("{HEAD}{}", object(name, "")));
        check(
            &d,
            "objects[0].name",
            8,
            8,
            &["not world, floor, pelvis", "*_link"],
        );
        assert!(d.message.contains("is reserved"), "{d}");
        assert!(d.message.contains(&format!("\"{name}\"")), "{d}");
    }
    // Props too (a criterion's `inside` or a wait's `with` names them).
    for name in ["world", "pelvis", "floor"] {
        let d = err(&format!(
            "{HEAD}[[props]]\nname = \"{name}\"\nkind = \"block\"\nsize = [0.1, 0.1, 0.1]\npos = [1, 0, 0.1]\n"
        ));
        check(&d, "props[0].name", 8, 8, &["not world"]);
    }
    // Names that only resemble them are fine, and the task's own name is not restricted.
    for name in ["worlds", "floor_box", "bottle_l", "linkage", "leftover"] {
        parse_task_str(&format!("{HEAD}{}", object(name, "")), Path::new("t.toml"))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    parse_task_str(
        "[task]\nname = \"pelvis\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n",
        Path::new("t.toml"),
    )
    .expect("a task may be called pelvis");
}

// ----------------------------------------------------------------- misc

#[test]
fn io_error_names_the_path() {
    let path = Path::new("/nonexistent/wbhold/tasks/missing.toml");
    match wbhold_task::parse_task_file(path) {
        Err(e @ TaskError::Io { .. }) => {
            assert!(e.to_string().contains("missing.toml"), "{e}");
            assert!(e.diagnostic().is_none());
        }
        other => panic!("expected Io error, got {other:?}"),
    }
}

#[test]
fn columns_count_characters_not_bytes() {
    let src = "[task]\nname = \"t\"\ndescription = \"é\"; x\n";
    let d = err(src);
    // `"é"` spans columns 15..17; the stray `;` is column 18.
    check(&d, "task.description", 3, 18, &[]);
}

#[test]
fn unknown_upper_controller_lists_the_variants() {
    let d = err(
        "[task]\nname = \"t\"\n[robot]\nupper_controller = \"pid\"\n[[steps]]\nkind = \"hold\"\nduration = 1\n",
    );
    check(
        &d,
        "robot.upper_controller",
        4,
        20,
        &["\"full\"", "\"no_vel_pid\"", "\"pd\""],
    );
}

#[test]
fn success_criteria_errors_name_the_field_and_the_allowed_values() {
    let prop = "[[props]]\nname = \"shelf\"\nkind = \"block\"\nsize = [0.1, 0.1, 0.1]\npos = [0.5, 0.0, 0.5]\n";
    // 6 + 6 + 5 lines of preamble, then the criterion.
    let pre = format!("{HEAD}{}{prop}", object("cup", ""));
    let d = err(&format!(
        "{pre}[[success]]\nkind = \"inside\"\nobject = \"cup\"\nprop = \"shelf\"\n"
    ));
    check(&d, "success[0].prop", 21, 8, &["container", "none"]);
    let d = err(&format!(
        "{pre}[[success]]\nkind = \"beside\"\nobject = \"cup\"\n"
    ));
    check(
        &d,
        "success[0].kind",
        19,
        8,
        &["held", "on", "inside", "upright", "near"],
    );
    let d = err(&format!(
        "{pre}[[success]]\nkind = \"on\"\nobject = \"mug\"\nprop = \"shelf\"\n"
    ));
    check(&d, "success[0].object", 20, 10, &["\"cup\""]);
    let d = err(&format!(
        "{pre}[[success]]\nkind = \"upright\"\nobject = \"cup\"\nmax_tilt_deg = 120\n"
    ));
    check(&d, "success[0].max_tilt_deg", 21, 16, &["90"]);
    let d = err(&format!(
        "{pre}[[success]]\nkind = \"held\"\nobject = \"cup\"\nprop = \"shelf\"\n"
    ));
    assert_eq!(d.field, "success[0].prop", "{d}");
    assert!(d.to_string().contains("held"), "{d}");
}

#[test]
fn new_step_kinds_reject_bad_values_with_the_allowed_ones() {
    // The step under test replaces HEAD's hold step (lines 4.. of the file).
    let pre = "[task]\nname = \"t\"\n\n[[steps]]\n";
    let d = err(&format!("{pre}kind = \"turn\"\nangle_deg = 0\n"));
    check(&d, "steps[0].angle_deg", 6, 13, &["nonzero", "360"]);
    let d = err(&format!("{pre}kind = \"torso\"\nroll = 0.9\n"));
    check(&d, "steps[0].roll", 6, 8, &["0.5"]);
    let d = err(&format!(
        "{pre}kind = \"wait\"\nduration = 2.0\nobject = \"x\"\n"
    ));
    check(&d, "steps[0].object", 7, 10, &["settled"]);
    let d = err(&format!(
        "{pre}kind = \"wait\"\nduration = 2.0\nuntil = \"still\"\n"
    ));
    check(&d, "steps[0].until", 7, 9, &["settled"]);
    let d = err(&format!("{pre}kind = \"release\"\n"));
    assert_eq!(d.field, "steps[0].object", "{d}");
}

#[test]
fn arm_steps_and_side_holds_reject_bad_values_with_the_allowed_ones() {
    let pre = "[task]\nname = \"t\"\n\n[[steps]]\n";
    // An arm step moves at least one joint, each within ±3.2 rad.
    let d = err(&format!("{pre}kind = \"arm\"\narm = \"left\"\n"));
    assert_eq!(d.field, "steps[0].shoulder_pitch", "{d}");
    let allowed = d.allowed.as_deref().unwrap_or_default();
    assert!(
        allowed.contains("shoulder_roll") && allowed.contains("wrist_yaw"),
        "{d}"
    );
    let d = err(&format!(
        "{pre}kind = \"arm\"\narm = \"left\"\nelbow = 4.0\n"
    ));
    check(&d, "steps[0].elbow", 7, 9, &["3.2"]);
    let d = err(&format!(
        "{pre}kind = \"arm\"\narm = \"left\"\nknee = 0.3\n"
    ));
    check(&d, "steps[0].knee", 7, 1, &["shoulder_roll"]);
    // A hold is at the front or the side; elbow_out is a roll in [0, 1.5].
    let obj = object("box", "");
    let hold = "[[steps]]\nkind = \"wrist_torso_hold\"\nobject = \"box\"\narm = \"left\"\n";
    let d = err(&format!("{HEAD}{obj}{hold}at = \"back\"\n"));
    check(&d, "steps[1].at", 17, 6, &["front", "side"]);
    let d = err(&format!("{HEAD}{obj}{hold}elbow_out = 2.0\n"));
    check(&d, "steps[1].elbow_out", 17, 13, &["1.5"]);
}

#[test]
fn a_walk_to_an_object_names_what_does_not_apply_and_what_it_needs() {
    let obj = object("box", "");
    let walk = "[[steps]]\nkind = \"walk\"\nobject = \"box\"\n";
    // object_at is required (the missing-key diagnostic points at the step's header) ...
    let d = err(&format!("{HEAD}{obj}{walk}"));
    assert_eq!(d.field, "steps[1].object_at", "{d}");
    assert!(
        d.allowed.as_deref().unwrap_or_default().contains("[x, y]"),
        "{d}"
    );
    // ... is 2 numbers, and a distance, duration, vy or yaw rate does not apply.
    let d = err(&format!("{HEAD}{obj}{walk}object_at = [0.1]\n"));
    check(&d, "steps[1].object_at", 16, 13, &["2 numbers"]);
    let d = err(&format!(
        "{HEAD}{obj}{walk}object_at = [0.4, 0.0]\ndistance = 1.0\n"
    ));
    check(&d, "steps[1].distance", 17, 12, &["object_at", "tolerance"]);
    // An unknown object names the known ones; a tolerance without an object is rejected.
    let d = err(&format!(
        "{HEAD}{obj}[[steps]]\nkind = \"walk\"\nobject = \"cup\"\nobject_at = [0.4, 0.0]\n"
    ));
    assert_eq!(d.field, "steps[1].object", "{d}");
    assert!(d.to_string().contains("box"), "{d}");
    let d = err(&format!(
        "{HEAD}[[steps]]\nkind = \"walk\"\nvx = 0.3\ndistance = 1.0\ntolerance = 0.02\n"
    ));
    check(&d, "steps[1].tolerance", 11, 13, &["object"]);
}

#[test]
fn a_handover_beside_the_robot_needs_a_pose_and_names_the_key() {
    // HEAD is 6 lines, the object 6 and a blank: the step's header is line 14.
    let src = format!(
        "{HEAD}{}\n[[steps]]\nkind = \"handover\"\nobject = \"a\"\n",
        object("a", "")
    );
    let d = err(&src);
    check(&d, "steps[1].pos", 14, 1, &["heading frame", "`arm`"]);
    assert!(d.message.contains("missing"), "{d}");
    // An unknown arm names the allowed values.
    let src = format!(
        "{HEAD}{}\n[[steps]]\nkind = \"handover\"\nobject = \"a\"\narm = \"middle\"\n",
        object("a", "")
    );
    let d = err(&src);
    check(&d, "steps[1].arm", 17, 7, &["\"left\"", "\"right\""]);
}

#[test]
fn a_wrist_torso_hold_approach_is_over_or_direct() {
    let src = format!(
        "{HEAD}{}\n[[steps]]\nkind = \"wrist_torso_hold\"\nobject = \"a\"\narm = \"left\"\napproach = \"under\"\n",
        object("a", "")
    );
    let d = err(&src);
    check(&d, "steps[1].approach", 18, 12, &["\"over\"", "\"direct\""]);
}

#[test]
fn a_walk_to_a_point_takes_no_object() {
    let src = format!(
        "{HEAD}{}\n[[steps]]\nkind = \"walk\"\nto = [1.0, 0.0]\nobject = \"a\"\n",
        object("a", "")
    );
    let d = err(&src);
    check(&d, "steps[1].object", 17, 10, &["to = [x, y]", "object_at"]);
}

#[test]
fn a_wait_until_contact_names_a_prop_or_an_object() {
    let wait = |with: &str| {
        format!(
            "{HEAD}{}\n[[steps]]\nkind = \"wait\"\nuntil = \"contact\"\nobject = \"a\"\n{with}duration = 1.0\n",
            object("a", "")
        )
    };
    let d = err(&wait("with = \"bin\"\n"));
    check(&d, "steps[1].with", 18, 8, &["\"a\""]);
    assert!(d.message.contains("no prop or object named"), "{d}");
    // `with` only with a contact.
    let src = wait("with = \"a\"\n").replace("until = \"contact\"", "until = \"settled\"");
    let d = err(&src);
    check(&d, "steps[1].with", 18, 8, &["until = \"contact\""]);
}

/// A long box that fits under the arm, 6 lines.
fn long_box(name: &str, size: &str) -> String {
    format!(
        "[[objects]]\nname = \"{name}\"\nshape = \"box\"\nsize = {size}\nmass = 0.5\npos = [0.2, 0.0, 0.93]\n"
    )
}

#[test]
fn an_under_arm_hold_needs_a_long_thin_box_and_names_its_sizes() {
    // HEAD 6 lines, the object 6 and a blank: the step's header is line 14, `object` line 16.
    let hold = "[[steps]]\nkind = \"under_arm_hold\"\nobject = \"b\"\narm = \"right\"\n";
    // A compact box does not reach ahead of the chest from under the arm.
    let d = err(&format!(
        "{HEAD}{}\n{hold}",
        long_box("b", "[0.05, 0.015, 0.025]")
    ));
    check(
        &d,
        "steps[1].object",
        16,
        10,
        &["box", "x in [0.12, 0.25]", "y ≤ 0.025"],
    );
    assert!(d.message.contains("does not fit under the arm"), "{d}");
    // Too tall for the gap between the forearm and the shoulder.
    let d = err(&format!(
        "{HEAD}{}\n{hold}",
        long_box("b", "[0.12, 0.015, 0.05]")
    ));
    check(&d, "steps[1].object", 16, 10, &["z ≤ 0.035"]);
    // A bottle is not a box.
    let d = err(&format!(
        "{HEAD}[[objects]]\nname = \"b\"\nshape = \"bottle\"\nsize = [0.03, 0.08]\nmass = 0.3\npos = [0.2, 0.0, 0.9]\n\n{hold}"
    ));
    assert_eq!(d.field, "steps[1].object", "{d}");
    assert!(d.message.contains("not a box"), "{d}");
    // A long thin box parses, with the defaults.
    let ok = format!("{HEAD}{}\n{hold}", long_box("b", "[0.12, 0.015, 0.025]"));
    let t = parse_task_str(&ok, Path::new("tasks/ok.toml")).expect("a long box fits");
    match &t.steps[1] {
        wbhold_task::Step::UnderArmHold(h) => {
            assert_eq!(h.arm, wbhold_task::Side::Right);
            assert_eq!(h.force, wbhold_task::UnderArmHold::DEFAULT_FORCE);
            assert_eq!(h.insert, wbhold_task::UnderArmHold::DEFAULT_INSERT);
        }
        s => panic!("parsed {s:?}"),
    }
}

#[test]
fn under_arm_values_out_of_range_name_the_field_and_the_range() {
    let pre = format!(
        "{HEAD}{}\n[[steps]]\nkind = \"under_arm_hold\"\nobject = \"b\"\narm = \"left\"\n",
        long_box("b", "[0.12, 0.015, 0.025]")
    );
    let d = err(&format!("{pre}force = 200.0\n"));
    check(&d, "steps[1].force", 18, 9, &["[1, 80]"]);
    let d = err(&format!("{pre}insert = 1.0\n"));
    check(&d, "steps[1].insert", 18, 10, &["[0.02, 0.6]"]);
    let d = err(&format!("{pre}incline = 0.1\n"));
    check(&d, "steps[1].incline", 18, 1, &["insert", "squeeze"]);
    // The retrieval names its object and arm; an unknown arm lists the allowed ones.
    let d = err(&format!(
        "{HEAD}{}\n[[steps]]\nkind = \"under_arm_retrieve\"\nobject = \"b\"\narm = \"up\"\n",
        long_box("b", "[0.12, 0.015, 0.025]")
    ));
    check(&d, "steps[1].arm", 17, 7, &["\"left\"", "\"right\""]);
    let d = err(&format!(
        "{HEAD}{}\n[[steps]]\nkind = \"under_arm_retrieve\"\nobject = \"b\"\n",
        long_box("b", "[0.12, 0.015, 0.025]")
    ));
    assert_eq!(d.field, "steps[1].arm", "{d}");
}

#[test]
fn an_under_arm_hold_needs_a_gripper_on_the_inserting_arm() {
    let src = format!(
        "[task]\nname = \"t\"\n[robot]\nleft_end_effector = \"none\"\n\n[[steps]]\nkind = \"hold\"\nduration = 1.0\n{}\n[[steps]]\nkind = \"under_arm_hold\"\nobject = \"b\"\narm = \"right\"\n",
        long_box("b", "[0.12, 0.015, 0.025]")
    );
    let d = err(&src);
    assert_eq!(d.field, "steps[1].kind", "{d}");
    assert!(d.message.contains("left arm's end-effector"), "{d}");
}

/// A boolean key of `gripper_place`: a non-boolean is refused at its line and column, and
/// `read` gives the parsed value, which is `default` when the key is left out.
fn gripper_place_flag(
    key: &str,
    bad: &str,
    default: bool,
    read: fn(&wbhold_task::GripperPlace) -> bool,
) {
    let step = |value: &str| {
        format!(
            "{HEAD}{}\n[[steps]]\nkind = \"gripper_place\"\nobject = \"b\"\narm = \"left\"\ntarget = [0.4, 0.1, 0.8]\n{key} = {value}\n",
            object("b", "")
        )
    };
    // HEAD 6 lines, the object 6 + a blank, the step from line 14: the key on line 19, its
    // value after `key = `.
    let d = err(&step(bad));
    check(
        &d,
        &format!("steps[1].{key}"),
        19,
        key.len() + 4,
        &["true or false"],
    );
    let parsed = |src: String| match parse_task_str(&src, Path::new("tasks/ok.toml"))
        .expect("parses")
        .steps
        .remove(1)
    {
        wbhold_task::Step::GripperPlace(p) => read(&p),
        s => panic!("parsed {s:?}"),
    };
    assert_eq!(
        parsed(step(&(!default).to_string())),
        !default,
        "{key} given"
    );
    let without = step("x").replace(&format!("{key} = x\n"), "");
    assert_eq!(parsed(without), default, "{key} left out");
}

#[test]
fn gripper_place_level_is_a_boolean_off_by_default() {
    gripper_place_flag("level", "\"yes\"", false, |p| p.level);
}

#[test]
fn gripper_place_home_is_a_boolean_on_by_default() {
    gripper_place_flag("home", "1", true, |p| p.home);
}

#[test]
fn values_a_run_cannot_honour_are_refused_by_the_parser() {
    let walk = |kv: &str| format!("{HEAD}[[steps]]\nkind = \"walk\"\n{kv}\n");
    // HEAD 6 lines, the step from line 7: the key on line 9.
    for (kv, field, needle) in [
        (
            "vx = 1e308\nduration = 1.0",
            "steps[1].vx",
            "value 1e308 is out of range",
        ),
        // The policy's trained ranges (policies/<name>.toml [commands]).
        (
            "vx = -2.0\nduration = 1.0",
            "steps[1].vx",
            "[-0.8, 1.2] (m/s): HOMIE's trained range",
        ),
        ("vx = 1.25\nduration = 1.0", "steps[1].vx", "[-0.8, 1.2]"),
        ("vy = 0.6\nduration = 1.0", "steps[1].vy", "[-0.5, 0.5]"),
        (
            "vx = 0.6\nduration = 1.0\npolicy = \"amo\"",
            "steps[1].vx",
            "[-0.5, 0.5] (m/s): AMO's trained range (policies/amo.toml [commands])",
        ),
        (
            "yaw_rate = 1e308\nduration = 1.0",
            "steps[1].yaw_rate",
            "[-0.8, 0.8] (rad/s): HOMIE's",
        ),
        (
            "to = [1.0, 0.0]\nvx = 1.3",
            "steps[1].vx",
            "(0, 1.2] (m/s): the top speed, at most HOMIE's trained vx",
        ),
        (
            "vx = 0.5\nduration = 1e308",
            "steps[1].duration",
            "(0, 86400]",
        ),
        (
            "vx = 0.5\ndistance = 1e308",
            "steps[1].distance",
            "(0, 10000]",
        ),
        ("to = [1e308, 0.0]", "steps[1].to[0]", "[-1000, 1000]"),
    ] {
        let d = err(&walk(kv));
        assert_eq!(d.field, field, "{kv}: {d}");
        assert!(d.to_string().contains(needle), "{kv}: {d}");
        assert!(!d.to_string().contains('\n'), "one line: {d}");
    }
    // A turn's rate and a hold's base height likewise.
    let d = err(&format!(
        "{HEAD}[[steps]]\nkind = \"turn\"\nangle_deg = 90\nyaw_rate = 0.9\n"
    ));
    check(
        &d,
        "steps[1].yaw_rate",
        10,
        12,
        &["(0, 0.8] (rad/s): HOMIE's trained yaw rate"],
    );
    let d = err(&format!(
        "{HEAD}[[steps]]\nkind = \"hold\"\nduration = 1\nheight = 0.8\n"
    ));
    check(&d, "steps[1].height", 10, 10, &["[0.24, 0.74]"]);
    // The edges of the ranges are accepted, for each policy.
    for kv in [
        "vx = 1.2\nvy = -0.5\nyaw_rate = 0.8\nduration = 1.0",
        "vx = -0.8\nduration = 1.0",
        "vx = 0.5\nvy = 0.4\nyaw_rate = 2.0\nduration = 1.0\npolicy = \"amo\"",
    ] {
        wbhold_task::parse_task_str(&walk(kv), Path::new("ok.toml"))
            .unwrap_or_else(|e| panic!("{kv}: {e}"));
    }
    let d = err(&format!("{HEAD}[sim]\ntimestep = 1e-9\n"));
    check(&d, "sim.timestep", 8, 12, &["[0.0001, 0.01]"]);
    // Friction and positions where MuJoCo's first steps stay finite.
    for (from, to, field, needle) in [
        (
            "mass = 0.5",
            "mass = 0.5\nfriction = 1e200",
            "objects[0].friction",
            "[0, 10]",
        ),
        (
            "mass = 0.5",
            "mass = 0.5\nfriction = [1, 0.005, 11]",
            "objects[0].friction[2]",
            "[0, 10]",
        ),
        (
            "[0.5, 0.0, 0.85]",
            "[0.5, 0.0, 1e11]",
            "objects[0].pos[2]",
            "[-1000, 1000]",
        ),
    ] {
        let d = err(&format!("{HEAD}{}", object("a", "").replace(from, to)));
        assert_eq!(d.field, field, "{to}: {d}");
        assert!(d.to_string().contains(needle), "{to}: {d}");
    }
    let d = err(&format!("{HEAD}[robot]\nbase_pos = [0, 1001, 0.8]\n"));
    check(&d, "robot.base_pos[1]", 8, 16, &["[-1000, 1000]"]);
    for (from, to, field) in [
        ("mass = 0.5", "mass = 1e-320", "objects[0].mass"),
        ("mass = 0.5", "mass = 1e308", "objects[0].mass"),
        ("[0.1, 0.1, 0.1]", "[0.1, 1e-9, 0.1]", "objects[0].size[1]"),
    ] {
        let d = err(&format!("{HEAD}{}", object("a", "").replace(from, to)));
        assert_eq!(d.field, field, "{to}: {d}");
    }
}

#[test]
fn a_seed_beyond_tomls_integers_is_one_line_naming_the_field() {
    let d = err(&format!("{HEAD}[sim]\nseed = 9223372036854775808\n"));
    check(&d, "sim.seed", 8, 8, &["9223372036854775807"]);
    let d = err(&format!("{HEAD}[sim]\nseed = -1\n"));
    check(&d, "sim.seed", 8, 8, &["[0, 9223372036854775807]"]);
    let t = wbhold_task::parse_task_str(
        &format!("{HEAD}[sim]\nseed = 9223372036854775807\n"),
        Path::new("tasks/ok.toml"),
    )
    .expect("the largest TOML integer is a seed");
    assert_eq!(t.sim.seed, i64::MAX as u64);
    // And the schema check of such a file is one line too.
    let src = format!("{HEAD}[sim]\nseed = 9223372036854775807\n");
    wbhold_task::check_schema(&src, Path::new("tasks/ok.toml")).expect("validates");
}

#[test]
fn gripper_place_retract_is_two_bounded_lengths_or_the_hands_own() {
    let step = |value: &str| {
        format!(
            "{HEAD}{}\n[[steps]]\nkind = \"gripper_place\"\nobject = \"b\"\narm = \"left\"\ntarget = [0.4, 0.1, 0.8]\nretract = {value}\n",
            object("b", "")
        )
    };
    // The key on line 19 (as in `gripper_place_flag`), its value from column 11.
    for bad in ["[0.1]", "[0.1, 0.3]", "[-0.01, 0.05]", "0.1"] {
        let d = err(&step(bad));
        check(&d, "steps[1].retract", 19, 11, &["[back, up]", "[0, 0.2]"]);
    }
    // A wrong element is named with its index, at its own column.
    let d = err(&step("[0.1, \"up\"]"));
    assert_eq!(
        (d.field.as_str(), d.line, d.column),
        ("steps[1].retract[1]", 19, 17),
        "{d}"
    );
    let parsed = |src: String| match parse_task_str(&src, Path::new("tasks/ok.toml"))
        .expect("parses")
        .steps
        .remove(1)
    {
        wbhold_task::Step::GripperPlace(p) => p.retract,
        s => panic!("parsed {s:?}"),
    };
    assert_eq!(parsed(step("[0.1, 0.06]")), Some([0.1, 0.06]));
    assert_eq!(parsed(step("[0, 0.2]")), Some([0.0, 0.2]));
    let without = step("x").replace("retract = x\n", "");
    assert_eq!(parsed(without), None, "left out: the hand's own");
}

#[test]
fn walk_track_velocity_is_a_boolean_off_by_default_and_only_for_straight_walks() {
    let walk = |kv: &str| {
        format!(
            "{HEAD}[[steps]]\nkind = \"walk\"\nvx = 0.5\nduration = 2.0\ntrack_velocity = {kv}\n"
        )
    };
    // HEAD 6 lines (a hold step), the walk from line 7: the key on line 11.
    let d = err(&walk("1"));
    check(&d, "steps[1].track_velocity", 11, 18, &["true or false"]);
    let parsed = |src: &str| match parse_task_str(src, Path::new("tasks/ok.toml"))
        .expect("parses")
        .steps
        .remove(1)
    {
        wbhold_task::Step::Walk(w) => w.track_velocity,
        s => panic!("parsed {s:?}"),
    };
    assert!(parsed(&walk("true")));
    assert!(!parsed(
        &walk("true").replace("track_velocity = true\n", "")
    ));
    // A walk to a place steers itself.
    let to = format!("{HEAD}[[steps]]\nkind = \"walk\"\nto = [1.0, 0.0]\ntrack_velocity = true\n");
    let d = err(&to);
    assert_eq!(d.field, "steps[1].track_velocity", "{d}");
    assert!(d.message.contains("does not apply"), "{d}");
}
