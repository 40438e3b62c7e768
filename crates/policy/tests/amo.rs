//! AMO end to end on the composed model, with the adapter and a random-weight stand-in of the
//! main network (same signature): observation, both networks, PD on legs + waist, the upper-body
//! controller on the rest. With random weights it need not walk; it must stay finite and within
//! the torque limits.
mod common;
use common::Rig;
use wbhold_policy::{Command, Policy};

#[test]
fn amo_pipeline_runs_end_to_end_with_the_stand_in() {
    let mut rig = Rig::new(common::amo_standin());
    let base = rig.legs.policy().manifest().default_command();
    rig.legs
        .set_command(Command {
            vx: 0.3,
            heading: 0.2,
            torso_pitch: 0.1,
            ..base
        })
        .expect("command");
    // The waist belongs to AMO: the caller learns it by name.
    for j in ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"] {
        assert!(rig.legs.commands_joint(j), "{j}");
    }
    assert!(!rig.legs.commands_joint("left_wrist_pitch_joint"));
    let limits: Vec<(usize, f64)> = rig
        .legs
        .actuated()
        .iter()
        .map(|a| (a.actuator, a.tau_max))
        .collect();
    // AMO's waist roll/pitch limit (50 N·m) and ankle limits come from the manifest and the model.
    assert!(limits.iter().all(|(_, l)| *l > 0.0 && *l <= 139.0));
    let seconds = 3.0;
    let ticks = (seconds / rig.sim.timestep()).round() as u64;
    let mut saturated = 0u64;
    for t in 0..ticks {
        rig.tick();
        for &(a, lim) in &limits {
            let tau = rig.cmd[a];
            assert!(tau.is_finite(), "tick {t}: torque on actuator {a} is {tau}");
            assert!(tau.abs() <= lim + 1e-12, "tick {t}: |τ| {tau} > {lim}");
            if tau.abs() >= lim - 1e-9 {
                saturated += 1;
            }
        }
        assert!(
            rig.sim.qpos().iter().all(|v| v.is_finite()),
            "tick {t}: non-finite state"
        );
    }
    let p = rig.legs.policy();
    assert_eq!(p.steps(), 150, "50 Hz over 3 s");
    for name in ["obs", "extra_hist"] {
        let x = p.network_input(name).expect(name);
        assert!(x.iter().all(|v| v.is_finite()), "{name} finite");
        assert!(x.iter().any(|v| *v != 0.0), "{name} filled");
    }
    assert!(p.action().iter().all(|a| a.is_finite() && a.abs() <= 40.0));
    assert!(rig.legs.targets().iter().all(|t| t.is_finite()));
    // The history is full after 150 steps: the oldest extra_hist frame is non-zero.
    let extra = p.network_input("extra_hist").expect("extra");
    assert!(extra[..93].iter().any(|v| *v != 0.0));
    eprintln!(
        "AMO stand-in: {} policy steps, {saturated} saturated joint-ticks of {}",
        p.steps(),
        ticks * limits.len() as u64
    );
}
