//! The observation vectors built from a known, hand-set state match vectors computed here by
//! hand from the upstream layouts (policies/homie.toml, policies/amo.toml and docs/models.md),
//! element by element; the
//! history and previous-action slots behave per SPEC over several steps.
mod common;
use wbhold_policy::{Command, Policy, PolicyInput, PolicyLegs};
use wbhold_sim::Sim;

/// Every G1 joint of the composed model, each set to its own position and velocity.
const G1_JOINTS: [&str; 29] = [
    "left_hip_pitch_joint",
    "left_hip_roll_joint",
    "left_hip_yaw_joint",
    "left_knee_joint",
    "left_ankle_pitch_joint",
    "left_ankle_roll_joint",
    "right_hip_pitch_joint",
    "right_hip_roll_joint",
    "right_hip_yaw_joint",
    "right_knee_joint",
    "right_ankle_pitch_joint",
    "right_ankle_roll_joint",
    "waist_yaw_joint",
    "waist_roll_joint",
    "waist_pitch_joint",
    "left_shoulder_pitch_joint",
    "left_shoulder_roll_joint",
    "left_shoulder_yaw_joint",
    "left_elbow_joint",
    "left_wrist_roll_joint",
    "left_wrist_pitch_joint",
    "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint",
    "right_shoulder_roll_joint",
    "right_shoulder_yaw_joint",
    "right_elbow_joint",
    "right_wrist_roll_joint",
    "right_wrist_pitch_joint",
    "right_wrist_yaw_joint",
];

/// The hand-set position and velocity of G1 joint `k` (distinct, both signs, within limits).
fn q_of(k: usize) -> f64 {
    let s = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    // Knees must stay > −0.087: give them a positive value.
    if k == 3 || k == 9 {
        return 0.05 + 0.01 * k as f64;
    }
    s * 0.01 * (k + 1) as f64
}
fn qd_of(k: usize) -> f64 {
    0.1 * (k as f64 - 14.0)
}
fn q_named(name: &str) -> f64 {
    q_of(G1_JOINTS.iter().position(|n| *n == name).expect("G1 joint"))
}
fn qd_named(name: &str) -> f64 {
    qd_of(G1_JOINTS.iter().position(|n| *n == name).expect("G1 joint"))
}

const YAW: f64 = 0.7;
const PITCH: f64 = 0.2;
const OMEGA: [f64; 3] = [0.3, -0.2, 0.5];

/// Base yawed by YAW then pitched by PITCH (R = Rz·Ry), angular velocity OMEGA in the body
/// frame, every joint set by name.
fn hand_set(sim: &mut Sim) {
    let base = sim.joint("floating_base_joint").expect("free joint");
    let (cz, sz) = ((YAW / 2.0).cos(), (YAW / 2.0).sin());
    let (cy, sy) = ((PITCH / 2.0).cos(), (PITCH / 2.0).sin());
    // q = q_z(YAW) ⊗ q_y(PITCH)
    let quat = [cz * cy, -sz * sy, cz * sy, cy * sz];
    {
        let q = sim.qpos_mut();
        q[base.qpos..base.qpos + 3].copy_from_slice(&[0.1, -0.2, 0.9]);
        q[base.qpos + 3..base.qpos + 7].copy_from_slice(&quat);
    }
    {
        let v = sim.qvel_mut();
        v[base.dof..base.dof + 3].copy_from_slice(&[0.4, 0.1, -0.05]);
        v[base.dof + 3..base.dof + 6].copy_from_slice(&OMEGA);
    }
    for (k, name) in G1_JOINTS.iter().enumerate() {
        let j = sim.joint(name).expect("joint");
        sim.qpos_mut()[j.qpos] = q_of(k);
        sim.qvel_mut()[j.dof] = qd_of(k);
    }
    sim.forward();
}

fn assert_close(what: &str, got: &[f32], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (f64::from(*g) - w).abs() <= tol,
            "{what}[{i}]: built {g}, expected {w}"
        );
    }
}

/// HOMIE's 27 joints (SPEC "Joint order") and defaults.
const HOMIE_JOINTS: [(&str, f64); 27] = [
    ("left_hip_pitch_joint", -0.1),
    ("left_hip_roll_joint", 0.0),
    ("left_hip_yaw_joint", 0.0),
    ("left_knee_joint", 0.3),
    ("left_ankle_pitch_joint", -0.2),
    ("left_ankle_roll_joint", 0.0),
    ("right_hip_pitch_joint", -0.1),
    ("right_hip_roll_joint", 0.0),
    ("right_hip_yaw_joint", 0.0),
    ("right_knee_joint", 0.3),
    ("right_ankle_pitch_joint", -0.2),
    ("right_ankle_roll_joint", 0.0),
    ("waist_yaw_joint", 0.0),
    ("left_shoulder_pitch_joint", 0.0),
    ("left_shoulder_roll_joint", 0.0),
    ("left_shoulder_yaw_joint", 0.0),
    ("left_elbow_joint", 0.0),
    ("left_wrist_roll_joint", 0.0),
    ("left_wrist_pitch_joint", 0.0),
    ("left_wrist_yaw_joint", 0.0),
    ("right_shoulder_pitch_joint", 0.0),
    ("right_shoulder_roll_joint", 0.0),
    ("right_shoulder_yaw_joint", 0.0),
    ("right_elbow_joint", 0.0),
    ("right_wrist_roll_joint", 0.0),
    ("right_wrist_pitch_joint", 0.0),
    ("right_wrist_yaw_joint", 0.0),
];

/// SPEC's 76-value frame for the hand-set state, command and previous action.
fn homie_frame(cmd: [f64; 4], prev: &[f64]) -> Vec<f64> {
    let mut f = vec![cmd[0] * 2.0, cmd[1] * 2.0, cmd[2] * 0.5, cmd[3]];
    f.extend(OMEGA.iter().map(|w| w * 0.5));
    // R = Rz(yaw)·Ry(pitch): R^T·(0,0,−1) = (sin pitch, 0, −cos pitch).
    f.extend([PITCH.sin(), 0.0, -PITCH.cos()]);
    f.extend(HOMIE_JOINTS.iter().map(|(n, d)| q_named(n) - d));
    f.extend(HOMIE_JOINTS.iter().map(|(n, _)| qd_named(n) * 0.05));
    f.extend_from_slice(prev);
    f
}

#[test]
fn homie_observation_of_a_hand_set_state() {
    let mut sim = common::sim();
    hand_set(&mut sim);
    let mut legs = PolicyLegs::new(&sim, common::homie()).expect("legs");
    let cmd = [0.4, -0.1, 0.3, 0.7];
    legs.set_command(Command {
        vx: cmd[0],
        vy: cmd[1],
        yaw_rate: cmd[2],
        height: cmd[3],
        ..Command::ZERO
    })
    .expect("command");
    let mut tau = vec![0.0; sim.nu()];
    legs.compute(&sim, &mut tau).expect("first policy step");
    let obs = legs
        .policy()
        .network_input("input")
        .expect("obs_history")
        .to_vec();
    assert_eq!(obs.len(), 456);
    // Frames t−5 … t−1 are zeros at start; the current frame is the last 76 values.
    assert_close("obs_history[0..380]", &obs[..380], &[0.0; 380], 0.0);
    let want = homie_frame(cmd, &[0.0; 12]);
    assert_close("current frame", &obs[380..], &want, 1e-6);
    let action1: Vec<f64> = legs
        .policy()
        .action()
        .iter()
        .map(|&a| f64::from(a))
        .collect();

    // The next policy step is `decimation` ticks later: the frame moves one slot back, the new
    // frame carries the first step's action.
    assert_eq!(legs.decimation(), 20);
    for _ in 1..20 {
        legs.compute(&sim, &mut tau).expect("PD tick");
    }
    assert_eq!(
        legs.policy().steps(),
        1,
        "the policy runs every 20 ticks only"
    );
    legs.compute(&sim, &mut tau).expect("second policy step");
    assert_eq!(legs.policy().steps(), 2);
    let obs2 = legs.policy().network_input("input").expect("obs");
    assert_close("obs_history[0..304]", &obs2[..304], &[0.0; 304], 0.0);
    assert_close("frame t−1", &obs2[304..380], &want, 1e-6);
    let want2 = homie_frame(cmd, &action1);
    assert_close("frame t", &obs2[380..], &want2, 1e-6);

    // PD torques: kp (q_target − q) − kd q̇ on the 12 legs, the other actuators untouched.
    let action2 = legs.policy().action().to_vec();
    let gains = [
        (100.0, 2.0),
        (100.0, 2.0),
        (100.0, 2.0),
        (150.0, 4.0),
        (40.0, 2.0),
        (40.0, 2.0),
    ];
    let limits = [88.0, 139.0, 88.0, 139.0, 50.0, 50.0];
    for (i, (name, default)) in HOMIE_JOINTS.iter().take(12).enumerate() {
        let act = sim.actuator_for_joint(name).expect("actuator");
        let target = default + 0.25 * f64::from(action2[i]);
        let (kp, kd) = gains[i % 6];
        let want = (kp * (target - q_named(name)) - kd * qd_named(name))
            .clamp(-limits[i % 6], limits[i % 6]);
        assert!(
            (tau[act] - want).abs() < 1e-9,
            "{name}: τ {} vs {want}",
            tau[act]
        );
    }
    for name in &G1_JOINTS[12..] {
        let act = sim.actuator_for_joint(name).expect("actuator");
        assert_eq!(
            tau[act], 0.0,
            "{name} must be left to the upper-body controller"
        );
    }
}

/// HOMIE's history over several steps of a simulator-free input: oldest first, previous
/// actions in slots 64..75.
#[test]
fn homie_history_is_oldest_first_with_previous_actions() {
    let mut p = common::homie();
    let mut input = PolicyInput::new(27);
    let mut frames: Vec<Vec<f32>> = Vec::new();
    let mut actions: Vec<Vec<f32>> = vec![vec![0.0; 12]];
    for step in 0..8usize {
        // A distinct command per step marks each frame.
        input.command.vx = 0.1 * step as f64;
        input.q[0] = -0.1 + 0.01 * step as f64;
        let a = p.step(&input).expect("step").to_vec();
        let obs = p.network_input("input").expect("obs").to_vec();
        let cur = obs[380..].to_vec();
        assert_eq!(cur[0], (0.2 * step as f64) as f32, "vx slot of step {step}");
        assert_eq!(
            &cur[64..76],
            actions.last().expect("previous").as_slice(),
            "previous action of step {step}"
        );
        frames.push(cur);
        for back in 0..6 {
            let slot = &obs[(5 - back) * 76..(6 - back) * 76];
            match step.checked_sub(back) {
                Some(s) => assert_eq!(slot, frames[s].as_slice(), "step {step}, frame t−{back}"),
                None => assert!(
                    slot.iter().all(|v| *v == 0.0),
                    "step {step}, frame t−{back}"
                ),
            }
        }
        assert!(a.iter().all(|v| v.abs() <= 100.0), "clipped to ±100");
        actions.push(a);
    }
    p.reset();
    let a = p.step(&PolicyInput::new(27)).expect("step").to_vec();
    let obs = p.network_input("input").expect("obs");
    assert!(
        obs[..380].iter().all(|v| *v == 0.0),
        "reset clears the history"
    );
    assert!(
        obs[444..].iter().all(|v| *v == 0.0),
        "reset clears the previous action"
    );
    assert_eq!(a.len(), 12);
}

/// AMO's 23 joints and defaults (SPEC "Joint order").
const AMO_JOINTS: [(&str, f64); 23] = [
    ("left_hip_pitch_joint", -0.1),
    ("left_hip_roll_joint", 0.0),
    ("left_hip_yaw_joint", 0.0),
    ("left_knee_joint", 0.3),
    ("left_ankle_pitch_joint", -0.2),
    ("left_ankle_roll_joint", 0.0),
    ("right_hip_pitch_joint", -0.1),
    ("right_hip_roll_joint", 0.0),
    ("right_hip_yaw_joint", 0.0),
    ("right_knee_joint", 0.3),
    ("right_ankle_pitch_joint", -0.2),
    ("right_ankle_roll_joint", 0.0),
    ("waist_yaw_joint", 0.0),
    ("waist_roll_joint", 0.0),
    ("waist_pitch_joint", 0.0),
    ("left_shoulder_pitch_joint", 0.5),
    ("left_shoulder_roll_joint", 0.0),
    ("left_shoulder_yaw_joint", 0.2),
    ("left_elbow_joint", 0.3),
    ("right_shoulder_pitch_joint", 0.5),
    ("right_shoulder_roll_joint", 0.0),
    ("right_shoulder_yaw_joint", -0.2),
    ("right_elbow_joint", 0.3),
];

struct AmoCmd {
    vx: f64,
    vy: f64,
    heading: f64,
    height: f64,
    torso: [f64; 3],
}

/// SPEC's 93-value proprio frame.
fn amo_frame(dyaw: f64, prev: &[f64], gait: [f64; 2], adapter: &[f32]) -> Vec<f64> {
    let mut f: Vec<f64> = OMEGA.iter().map(|w| w * 0.25).collect();
    f.extend([0.0, PITCH]); // roll, pitch of Rz·Ry
    f.extend([dyaw.sin(), dyaw.cos()]);
    f.extend(AMO_JOINTS.iter().map(|(n, d)| q_named(n) - d));
    f.extend(AMO_JOINTS.iter().map(|(n, _)| qd_named(n) * 0.05));
    f.extend_from_slice(prev);
    f.extend(gait.iter().map(|p| (std::f64::consts::TAU * p).sin()));
    f.extend(adapter.iter().map(|&v| f64::from(v)));
    f
}

/// obs 93..112: q_arm, vx, vy, 0, torso yaw/pitch/roll, height ×3, 0 ×3.
fn amo_tail(c: &AmoCmd) -> Vec<f64> {
    let mut t: Vec<f64> = AMO_JOINTS[15..].iter().map(|(n, _)| q_named(n)).collect();
    t.extend([c.vx, c.vy, 0.0, c.torso[0], c.torso[1], c.torso[2]]);
    t.extend([c.height; 3]);
    t.extend([0.0; 3]);
    t
}

#[test]
fn amo_observation_of_a_hand_set_state() {
    let mut sim = common::sim();
    hand_set(&mut sim);
    let mut legs = PolicyLegs::new(&sim, common::amo_standin()).expect("legs");
    let c = AmoCmd {
        vx: 0.3,
        vy: 0.1,
        heading: 0.5,
        height: 0.7,
        torso: [0.1, 0.2, -0.1],
    };
    legs.set_command(Command {
        vx: c.vx,
        vy: c.vy,
        heading: c.heading,
        height: c.height,
        torso_yaw: c.torso[0],
        torso_pitch: c.torso[1],
        torso_roll: c.torso[2],
        ..Command::ZERO
    })
    .expect("command");
    let mut tau = vec![0.0; sim.nu()];
    legs.compute(&sim, &mut tau).expect("first policy step");

    // The adapter's input is [height, torso yaw, pitch, roll, q_arm]; its output is checked
    // against the adapter run on that hand-built input.
    let mut adapter_in: Vec<f32> = vec![c.height as f32];
    adapter_in.extend(c.torso.iter().map(|v| *v as f32));
    adapter_in.extend(AMO_JOINTS[15..].iter().map(|(n, _)| q_named(n) as f32));
    let mut y = vec![0.0f32; 15];
    let mut probe = common::amo_standin();
    probe.run_adapter(&adapter_in, &mut y).expect("adapter");
    let got_y = legs
        .policy()
        .adapter_output()
        .expect("adapter output")
        .to_vec();
    assert_close(
        "adapter output",
        &got_y,
        &y.iter().map(|v| f64::from(*v)).collect::<Vec<_>>(),
        1e-6,
    );

    // Step 1: the standing flag starts set, so Δyaw = 0; the gait clock is at [0.25, 0.25];
    // the previous action is zero.
    let frame1 = amo_frame(0.0, &[0.0; 23], [0.25, 0.25], &y);
    let obs = legs.policy().network_input("obs").expect("obs").to_vec();
    assert_eq!(obs.len(), 1043);
    assert_close("obs[0..93] (frame)", &obs[..93], &frame1, 1e-6);
    assert_close(
        "obs[93..113] (commands)",
        &obs[93..113],
        &amo_tail(&c),
        1e-6,
    );
    assert_close(
        "obs[113..] (history t−10…t−1)",
        &obs[113..],
        &[0.0; 930],
        0.0,
    );
    let extra = legs
        .policy()
        .network_input("extra_hist")
        .expect("extra")
        .to_vec();
    assert_eq!(extra.len(), 2325);
    assert_close("extra_hist[..2232]", &extra[..2232], &[0.0; 2232], 0.0);
    assert_close("extra_hist t", &extra[2232..], &frame1, 1e-6);
    let action1: Vec<f64> = legs
        .policy()
        .action()
        .iter()
        .map(|&a| f64::from(a))
        .collect();
    assert!(action1.iter().all(|a| a.abs() <= 40.0), "clipped to ±40");

    // Step 2, same state: vx 0.3 ≥ 0.1 cleared the flag, so Δyaw = wrap(0.7 − 0.5); the clock
    // advanced by 1.3/50 to 0.276 (both within 0.05 of 0.25) and snapped to [0.25, 0.75]; the
    // previous action is the 15 clipped outputs, then (q_arm − default)/0.25 of step 1.
    for _ in 0..legs.decimation() {
        legs.compute(&sim, &mut tau).expect("ticks");
    }
    assert_eq!(legs.policy().steps(), 2);
    let mut prev = action1.clone();
    prev.extend(
        AMO_JOINTS[15..]
            .iter()
            .map(|(n, d)| (q_named(n) - d) / 0.25),
    );
    let frame2 = amo_frame(YAW - c.heading, &prev, [0.25, 0.75], &y);
    let obs = legs.policy().network_input("obs").expect("obs").to_vec();
    assert_close("step 2 frame", &obs[..93], &frame2, 1e-6);
    assert_close("step 2 commands", &obs[93..113], &amo_tail(&c), 1e-6);
    assert_close(
        "step 2 history t−10…t−2",
        &obs[113..113 + 837],
        &[0.0; 837],
        0.0,
    );
    assert_close("step 2 history t−1", &obs[113 + 837..], &frame1, 1e-6);
    let extra = legs
        .policy()
        .network_input("extra_hist")
        .expect("extra")
        .to_vec();
    assert_close("step 2 extra t−1", &extra[2139..2232], &frame1, 1e-6);
    assert_close("step 2 extra t", &extra[2232..], &frame2, 1e-6);
    assert_close("step 2 extra older", &extra[..2139], &[0.0; 2139], 0.0);

    // AMO drives legs and waist, nothing else.
    for (name, _) in &AMO_JOINTS[..15] {
        assert!(legs.commands_joint(name), "{name}");
        assert_ne!(
            tau[sim.actuator_for_joint(name).expect("actuator")],
            0.0,
            "{name}"
        );
    }
    for name in &G1_JOINTS[15..] {
        assert!(!legs.commands_joint(name), "{name}");
        assert_eq!(
            tau[sim.actuator_for_joint(name).expect("actuator")],
            0.0,
            "{name}"
        );
    }
}

/// The AMO gait clock and standing flag over many steps: standing snaps to [0.25, 0.25],
/// walking to [0.25, 0.75], the phase advances by 1.3/50 per step.
#[test]
fn amo_gait_clock_follows_the_standing_flag() {
    let mut p = common::amo_standin();
    let mut input = PolicyInput::new(23);
    input.command.height = 0.75;
    input.command.vx = 0.3;
    let mut phase = [0.25f64, 0.25];
    for step in 0..120 {
        if step == 70 {
            input.command.vx = 0.05; // stands
        }
        let (seen, _) = p.gait_state();
        assert!(
            (seen[0] - phase[0]).abs() < 1e-9 && (seen[1] - phase[1]).abs() < 1e-9,
            "step {step}: {seen:?} vs {phase:?}"
        );
        p.step(&input).expect("step");
        let f = p.frame();
        assert!(
            (f64::from(f[76]) - (std::f64::consts::TAU * phase[0]).sin()).abs() < 1e-6,
            "step {step}: gait clock slot"
        );
        // The reference update, written out.
        let standing = input.command.vx.abs() < 0.1;
        for x in &mut phase {
            *x = (*x + 1.3 / 50.0).rem_euclid(1.0);
        }
        let near = |x: f64| (x - 0.25).abs() < 0.05;
        if standing && (near(phase[0]) || near(phase[1])) {
            phase = [0.25, 0.25];
        } else if !standing && near(phase[0]) && near(phase[1]) {
            phase = [0.25, 0.75];
        }
    }
    // Standing long enough ends with both legs in phase.
    assert_eq!(p.gait_state().0, [0.25, 0.25]);
}

/// The real adapter reproduces the values SPEC.md quotes at the nominal input.
#[test]
fn amo_adapter_matches_the_spec_at_the_nominal_input() {
    let mut p = common::amo_standin();
    let mut x = vec![0.75f32, 0.0, 0.0, 0.0];
    x.extend([0.5f32, 0.0, 0.2, 0.3, 0.5, 0.0, -0.2, 0.3]);
    let mut y = vec![0.0f32; 15];
    p.run_adapter(&x, &mut y).expect("adapter");
    let spec = [-0.398, 0.012, 0.011, 0.785, -0.422];
    for (i, (got, want)) in y.iter().zip(spec).enumerate() {
        assert!(
            (f64::from(*got) - want).abs() < 1.5e-3,
            "y[{i}] = {got}, SPEC {want}"
        );
    }
}
