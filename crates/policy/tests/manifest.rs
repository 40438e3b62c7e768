//! Manifests: the shipped ones parse with the SPEC's sizes; missing or wrong weights, unknown
//! joint names and malformed manifests give errors naming the file, the field and the fix.
mod common;
use std::path::{Path, PathBuf};
use wbhold_policy::manifest::{Block, Manifest};
use wbhold_policy::{Command, OnnxPolicy, PolicyDir, PolicyError, PolicyLegs};

#[test]
fn the_task_parser_bounds_commands_by_the_manifests_ranges() {
    use wbhold_policy::manifest::CommandName;
    use wbhold_task::PolicyName;
    for (name, m) in [
        (PolicyName::Homie, Manifest::homie().expect("homie.toml")),
        (PolicyName::Amo, Manifest::amo().expect("amo.toml")),
    ] {
        let limits = name.command_limits();
        let range = |c: CommandName| m.commands.get(&c).map(|s| s.range);
        assert_eq!(Some(limits.vx), range(CommandName::Vx), "{name:?} vx");
        assert_eq!(Some(limits.vy), range(CommandName::Vy), "{name:?} vy");
        assert_eq!(
            limits.yaw_rate,
            range(CommandName::YawRate),
            "{name:?} yaw rate"
        );
        assert_eq!(limits.height, range(CommandName::Height), "{name:?} height");
    }
}

#[test]
fn shipped_manifests_have_the_spec_layouts() {
    let h = Manifest::homie().expect("homie.toml");
    assert_eq!(h.joints.len(), 27);
    assert_eq!(h.action.joints.len(), 12);
    assert_eq!(h.frame_len(), 76);
    assert_eq!(h.input_len(&h.network.inputs[0]), 456);
    assert_eq!(h.history_capacity(), 6);
    assert!(
        h.joints
            .iter()
            .all(|j| !j.name.starts_with("waist_r") && !j.name.starts_with("waist_p"))
    );
    let a = Manifest::amo().expect("amo.toml");
    assert_eq!(a.joints.len(), 23);
    assert_eq!(a.action.joints.len(), 15);
    assert_eq!(a.frame_len(), 93);
    let lens: Vec<usize> = a.network.inputs.iter().map(|i| a.input_len(i)).collect();
    assert_eq!(lens, [1043, 2325]);
    assert_eq!(a.history_capacity(), 25);
    assert!(a.network.sha256.is_none(), "user-converted file");
    assert_eq!(a.default_command().height, 0.75);
    assert_eq!(h.default_command().height, 0.74);
    // The paper's vx = 1.0 is outside AMO's in-distribution range, inside HOMIE's.
    let fast = Command {
        vx: 1.0,
        ..a.default_command()
    };
    assert_eq!(a.out_of_range(&fast).len(), 1);
    assert!(
        h.out_of_range(&Command {
            vx: 1.0,
            ..h.default_command()
        })
        .is_empty()
    );
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

#[test]
fn a_missing_weights_file_names_the_path_and_the_fix() {
    let dir = scratch("policy-missing");
    let err = OnnxPolicy::load(&Manifest::homie().expect("homie"), &PolicyDir::at(&dir))
        .expect_err("no weights there");
    assert!(matches!(err, PolicyError::WeightsMissing(_)), "{err:?}");
    let msg = err.to_string();
    let want = dir.join("homie/deploy.onnx");
    assert!(msg.contains(&want.display().to_string()), "{msg}");
    assert!(msg.contains("WBHOLD_POLICIES"), "{msg}");
    assert!(msg.contains("OpenHomie"), "upstream source: {msg}");
    assert!(msg.contains("policies/homie.toml"), "{msg}");
    assert!(msg.contains("scripts/setup.py"), "the fix: {msg}");
    assert!(
        !msg.contains("../shared"),
        "nothing outside the repository: {msg}"
    );

    // AMO's main network: the message says how to convert it.
    let err = OnnxPolicy::load(&Manifest::amo().expect("amo"), &common::policies())
        .expect_err("amo_policy.onnx is not mirrored");
    let msg = err.to_string();
    assert!(msg.contains("amo/amo_policy.onnx"), "{msg}");
    assert!(msg.contains("convert_amo_jit.py"), "{msg}");
}

#[test]
fn a_wrong_sha256_is_refused() {
    let mut m = Manifest::homie().expect("homie");
    m.network.sha256 = Some("0".repeat(64));
    let err = OnnxPolicy::load(&m, &common::policies()).expect_err("wrong sha256");
    let msg = err.to_string();
    assert!(matches!(err, PolicyError::WeightsCorrupt { .. }), "{msg}");
    assert!(msg.contains("homie/deploy.onnx"), "{msg}");
    assert!(msg.contains(&"0".repeat(64)), "{msg}");
    assert!(
        msg.contains("afe6363c83c8b9ab"),
        "actual sha256 shown: {msg}"
    );
    assert!(msg.contains("network.sha256"), "{msg}");

    // A file of the right name with other content: the adapter's sha256 catches it.
    let dir = scratch("policy-corrupt");
    std::fs::create_dir_all(dir.join("amo")).expect("dir");
    std::fs::write(dir.join("amo/adapter.onnx"), b"not a network").expect("write");
    let mut m = common::amo_standin_manifest();
    m.adapter.as_mut().expect("adapter").file = dir.join("amo/adapter.onnx");
    let msg = OnnxPolicy::load(&m, &common::policies())
        .expect_err("corrupt adapter")
        .to_string();
    assert!(
        msg.contains("adapter.sha256") && msg.contains("53d71c72"),
        "{msg}"
    );
}

#[test]
fn an_unknown_joint_name_is_reported_with_its_field() {
    // Not in the model: found when the policy is mapped onto the simulation.
    let mut m = Manifest::homie().expect("homie");
    m.joints[12].name = "waist_yaw".into();
    let policy = OnnxPolicy::load(&m, &common::policies()).expect("the manifest is consistent");
    let sim = common::sim();
    let err = PolicyLegs::new(&sim, policy).expect_err("no joint waist_yaw in the model");
    let msg = err.to_string();
    assert!(matches!(err, PolicyError::UnknownName { .. }), "{msg}");
    assert!(
        msg.contains("joints[12].name") && msg.contains("`waist_yaw`"),
        "{msg}"
    );

    // A hinge named as the floating base.
    let mut m = Manifest::homie().expect("homie");
    m.base.free_joint = "waist_yaw_joint".into();
    let policy = OnnxPolicy::load(&m, &common::policies()).expect("loads");
    let msg = PolicyLegs::new(&sim, policy)
        .expect_err("not a free joint")
        .to_string();
    assert!(
        msg.contains("base.free_joint") && msg.contains("waist_yaw_joint"),
        "{msg}"
    );

    // Not among the policy's joints: found by the manifest check.
    let mut m = Manifest::homie().expect("homie");
    m.action.joints[3] = "left_knee".into();
    let msg = m.validate().expect_err("unknown action joint").to_string();
    assert!(
        msg.contains("action.joints[3]") && msg.contains("`left_knee`"),
        "{msg}"
    );

    let mut m = Manifest::amo().expect("amo");
    m.joint_groups
        .get_mut("arms")
        .expect("arms")
        .push("left_wrist_roll_joint".into());
    let msg = m.validate().expect_err("not an AMO joint").to_string();
    assert!(msg.contains("joint_groups.arms[8]"), "{msg}");
}

fn parse_err(src: &str) -> String {
    Manifest::parse(src, Path::new("policies/test.toml"))
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn malformed_manifests_are_refused_with_file_and_field() {
    let homie = wbhold_policy::manifest::HOMIE_TOML;
    // An unknown key, with its line.
    let msg = parse_err(&homie.replace("clip = 100.0", "clip = 100.0\nclipp = 1"));
    assert!(
        msg.contains("policies/test.toml") && msg.contains("unknown field `clipp`"),
        "{msg}"
    );
    assert!(msg.contains("line "), "{msg}");
    // An unknown observation term.
    let msg = parse_err(&homie.replace("term = \"projected_gravity\"", "term = \"gravity\""));
    assert!(msg.contains("unknown variant `gravity`"), "{msg}");
    // A command the manifest does not declare.
    let msg = parse_err(&homie.replace(
        "{ term = \"command\", command = \"height\" }",
        "{ term = \"command\", command = \"heading\" }",
    ));
    assert!(
        msg.contains("observation.frame[3].command") && msg.contains("heading"),
        "{msg}"
    );
    // A joint selection that is neither all, action nor a group.
    let msg = parse_err(&homie.replace("joints = \"all\", scale", "joints = \"legs\", scale"));
    assert!(
        msg.contains("observation.frame[7].joints") && msg.contains("`legs`"),
        "{msg}"
    );
    // Gains missing on an action joint.
    let msg = parse_err(&homie.replace(
        "default = 0.3,  kp = 150.0, kd = 4.0, torque_limit = 139.0 },\n  { name = \"left_ankle",
        "default = 0.3,  kp = 150.0, kd = 4.0 },\n  { name = \"left_ankle",
    ));
    assert!(
        msg.contains("joints[3]") && msg.contains("torque_limit"),
        "{msg}"
    );
    // A malformed sha256.
    let msg = parse_err(&homie.replace("sha256 = \"afe6", "sha256 = \"XYZ"));
    assert!(msg.contains("network.sha256"), "{msg}");
    // heading_error without a gait section.
    let amo = wbhold_policy::manifest::AMO_TOML;
    let cut = amo.find("[gait]").expect("gait");
    let end = amo[cut..].find("\n\n").expect("end of gait") + cut;
    let msg = parse_err(&format!("{}{}", &amo[..cut], &amo[end..]));
    assert!(
        msg.contains("observation.frame[2]") && msg.contains("[gait]"),
        "{msg}"
    );
    // A negative rate.
    let msg = parse_err(&homie.replace("policy_hz = 50.0", "policy_hz = -50.0"));
    assert!(msg.contains("timing.policy_hz"), "{msg}");
}

#[test]
fn layout_and_rate_mismatches_are_refused() {
    // The manifest's history gives 5 frames = 380 values; the file takes 456.
    let mut m = Manifest::homie().expect("homie");
    m.network.inputs[0].blocks[0] = Block::History {
        frames: 5,
        current: true,
    };
    let msg = OnnxPolicy::load(&m, &common::policies())
        .expect_err("wrong width")
        .to_string();
    assert!(
        msg.contains("`input`") && msg.contains("456") && msg.contains("380"),
        "{msg}"
    );
    // A wrong input name where the file has several (one input is taken whatever its name).
    let mut m = common::amo_standin_manifest();
    m.network.inputs[0].name = "observation".into();
    let msg = OnnxPolicy::load(&m, &common::policies())
        .expect_err("wrong name")
        .to_string();
    assert!(
        msg.contains("`obs`") && msg.contains("observation"),
        "{msg}"
    );
    // 30 Hz does not divide 1 kHz.
    let mut m = Manifest::homie().expect("homie");
    m.timing.policy_hz = 30.0;
    let policy = OnnxPolicy::load(&m, &common::policies()).expect("loads");
    let err = PolicyLegs::new(&common::sim(), policy).expect_err("33.3 ticks");
    assert!(matches!(err, PolicyError::Timing { .. }), "{err}");
    // Non-finite commands are refused.
    let mut legs = PolicyLegs::new(&common::sim(), common::homie()).expect("legs");
    let err = legs
        .set_command(Command {
            vx: f64::NAN,
            ..Command::ZERO
        })
        .expect_err("NaN");
    assert!(err.to_string().contains("vx"), "{err}");
}
