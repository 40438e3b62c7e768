//! HOMIE walks our composed G1 with grippers (upper body under wbhold's upper-body controller,
//! grippers open), started the way `World::new` starts the robot.
mod common;
use common::{Rig, walk};
use wbhold_policy::{Command, Policy};

fn homie_rig(vx: f64, yaw_rate: f64) -> Rig {
    let mut rig = Rig::new(common::homie());
    let base = rig.legs.policy().manifest().default_command();
    rig.legs
        .set_command(Command {
            vx,
            yaw_rate,
            ..base
        })
        .expect("command");
    rig
}

#[test]
fn homie_walks_10_s_at_half_a_metre_per_second() {
    let mut rig = homie_rig(0.5, 0.0);
    let t = walk(&mut rig, 10.0, 5.0, [0.5, 0.0]);
    eprintln!("HOMIE vx 0.5: {t:?}");
    assert!(!t.fell, "fell");
    assert!(
        (t.mean_vx - 0.5).abs() < 0.1,
        "mean vx {:.3} over the last 5 s",
        t.mean_vx
    );
    // The reference check on this model reached |Δvx| ≈ 0.03, |Δvy| ≈ 0.07–0.09.
    assert!(t.mean_abs_dvx < 0.1, "mean |Δvx| {:.3}", t.mean_abs_dvx);
    assert!(t.mean_abs_dvy < 0.15, "mean |Δvy| {:.3}", t.mean_abs_dvy);
}

#[test]
fn homie_walks_10_s_at_one_metre_per_second() {
    // The paper's Table II condition (no load).
    let mut rig = homie_rig(1.0, 0.0);
    let t = walk(&mut rig, 10.0, 5.0, [1.0, 0.0]);
    eprintln!("HOMIE vx 1.0: {t:?}");
    assert!(!t.fell, "fell");
    assert!((t.mean_vx - 1.0).abs() < 0.1, "mean vx {:.3}", t.mean_vx);
    assert!(t.mean_abs_dvx < 0.1, "mean |Δvx| {:.3}", t.mean_abs_dvx);
}

#[test]
fn homie_turns_at_the_commanded_yaw_rate() {
    for vx in [0.0, 0.5] {
        let mut rig = homie_rig(vx, 0.5);
        let t = walk(&mut rig, 10.0, 5.0, [vx, 0.0]);
        eprintln!("HOMIE yaw rate 0.5, vx {vx}: {t:?}");
        assert!(!t.fell, "fell (vx {vx})");
        assert!(
            (t.yaw_rate - 0.5).abs() < 0.1,
            "mean yaw rate {:.3} rad/s at vx {vx}",
            t.yaw_rate
        );
    }
}

#[test]
fn homie_walks_while_the_arms_trace_circles() {
    // Both hands trace circles (shoulder pitch and roll in quadrature, 0.3 rad, 0.5 Hz), with
    // consistent q, q̇, q̈ for the upper-body controller's feedforward.
    let mut rig = homie_rig(0.5, 0.0);
    let group = rig.upper.group.clone();
    let idx = |n: &str| group.index_of(n).expect("upper joint");
    let (lp, lr, rp, rr) = (
        idx("left_shoulder_pitch_joint"),
        idx("left_shoulder_roll_joint"),
        idx("right_shoulder_pitch_joint"),
        idx("right_shoulder_roll_joint"),
    );
    let home = rig.upper.target().to_vec();
    let (amp, w) = (0.3, std::f64::consts::TAU * 0.5);
    let dt = rig.sim.timestep();
    let mut seen_dvx = 0.0;
    let mut n = 0.0;
    for tick in 0..10_000u64 {
        let t = tick as f64 * dt;
        // Ramp the amplitude in over the first second.
        let a = amp * (t.min(1.0));
        let (s, c) = (w * t).sin_cos();
        for (i, sign) in [(lp, 1.0), (rp, 1.0)] {
            rig.upper.set_reference(
                i,
                home[i] - a * (1.0 - c) * sign,
                -a * w * s * sign,
                -a * w * w * c * sign,
            );
        }
        for (i, sign) in [(lr, 1.0), (rr, -1.0)] {
            rig.upper.set_reference(
                i,
                home[i] + sign * a * s,
                sign * a * w * c,
                -sign * a * w * w * s,
            );
        }
        rig.tick();
        assert!(!common::fallen(&rig.sim), "fell at t = {t:.2} s");
        if tick >= 5000 && tick % 20 == 0 {
            seen_dvx += (common::base_state(&rig.sim).0[0] - 0.5).abs();
            n += 1.0;
        }
    }
    eprintln!(
        "HOMIE vx 0.5 with circling arms: mean |Δvx| {:.3}",
        seen_dvx / n
    );
}
