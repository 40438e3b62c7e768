//! The 1 kHz tick allocates nothing: standing, with an arm on a planned move, with a gripper
//! in force mode, and with an admittance press running (planning a move may allocate; the
//! ticks that follow it may not). Physics; run in release.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use wbhold_control::{AdmittanceParams, GripMode};
use wbhold_kin::frames::rot_z;
use wbhold_robot::{ArmFrame, Follow, Keypoint, Robot};
use wbhold_sim::Side;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counter is a const-initialised thread-local.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocs() -> u64 {
    ALLOCS.with(|c| c.get())
}

fn ticks_allocating(world: &mut Robot, n: usize) -> u64 {
    let before = allocs();
    for _ in 0..n {
        world.tick().expect("tick");
    }
    allocs() - before
}

#[test]
fn the_tick_allocates_nothing_with_moves_grips_and_presses() {
    let task = common::load_task("stand.toml");
    let mut world = Robot::new(&common::assets(), &task).unwrap();
    for _ in 0..100 {
        world.tick().unwrap();
    }
    assert_eq!(ticks_allocating(&mut world, 300), 0, "standing");

    let kp = Keypoint {
        frame: ArmFrame::Pinch,
        pose: wbhold_kin::Pose {
            pos: [0.38, 0.2, 0.85],
            rot: rot_z(0.0),
        },
        orientation_cost: 0.3,
        duration: 0.5,
    };
    let pinch = |w: &Robot| w.sim().site_xpos(w.zone_site(Side::Left, ArmFrame::Pinch));
    let start = pinch(&world);
    // What moves, measured on the model: the left arm's joints, the waist's pitch joint and the
    // gap between the right gripper's pads.
    let sim = world.sim();
    let left_arm: Vec<usize> = sim
        .scalar_joint_names()
        .iter()
        .filter(|n| {
            n.starts_with("left_shoulder")
                || n.starts_with("left_elbow")
                || n.starts_with("left_wrist")
        })
        .map(|n| sim.joint(n).expect("arm joint").qpos)
        .collect();
    assert_eq!(left_arm.len(), 7, "the left arm's joints");
    let waist_pitch_q = sim.joint("waist_pitch_joint").expect("waist pitch").qpos;
    let pads = [
        sim.body_id("right_gripper_left_pad").expect("pad"),
        sim.body_id("right_gripper_right_pad").expect("pad"),
    ];
    let pad_gap =
        |w: &Robot| wbhold_kin::frames::distance(w.sim().xpos(pads[0]), w.sim().xpos(pads[1]));
    let arm_q = |w: &Robot| -> Vec<f64> { left_arm.iter().map(|&i| w.sim().qpos()[i]).collect() };
    let (arm_start, pitch_start, gap_start) = (
        arm_q(&world),
        world.sim().qpos()[waist_pitch_q],
        pad_gap(&world),
    );
    world.move_arm(Side::Left, &kp, 0.01).unwrap();
    world.grip(Side::Right, GripMode::Force { newtons: 10.0 }, None);
    world.move_waist([0.0, 0.0, 0.1], 0.5);
    let ticks = ticks_allocating(&mut world, 600);
    assert_eq!(ticks, 0, "moving");
    // The moves and the grip did something: the test ran what it names. (The waist's pitch
    // carries the arm's keypoint with the torso, so the pinch point ends near its reference,
    // not at the keypoint's world position.)
    let moved = wbhold_kin::frames::distance(pinch(&world), start);
    assert!(moved > 0.1, "the pinch point moved only {moved:.3} m");
    let lag = world.tracking_error(Side::Left, ArmFrame::Pinch).unwrap();
    assert!(lag < 0.01, "the arm is {lag:.3} m from its reference");
    assert!(
        world.grippers().closure(Side::Right) > 0.5,
        "the right gripper closed"
    );
    let waist_pitch = world.waist_reference()[2];
    assert!(
        (waist_pitch - 0.1).abs() < 1e-6,
        "waist pitch {waist_pitch}"
    );
    // And the joints followed: the arm's joints turned, the waist pitched by its 0.1 rad, the
    // right gripper's pads came together.
    let arm_moved = arm_q(&world)
        .iter()
        .zip(&arm_start)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let pitched = world.sim().qpos()[waist_pitch_q] - pitch_start;
    let closed_by = gap_start - pad_gap(&world);
    eprintln!(
        "moving: arm joints {arm_moved:.3} rad, waist pitch {pitched:.4} rad, pads {:.1} mm closer, pinch {moved:.3} m",
        closed_by * 1e3
    );
    assert!(
        arm_moved > 0.2,
        "the left arm's joints moved only {arm_moved:.3} rad"
    );
    assert!(
        (pitched - 0.1).abs() < 0.02,
        "the waist pitch joint moved {pitched:.4} rad for a 0.1 rad move"
    );
    assert!(
        closed_by > 0.02,
        "the right gripper's pads closed by only {:.1} mm",
        closed_by * 1e3
    );

    // A move that keeps its target still in the world while the waist pitches back: the
    // correction each tick is a few multiply-adds too.
    let back = Keypoint {
        pose: wbhold_kin::Pose {
            pos: start,
            rot: rot_z(0.0),
        },
        ..kp
    };
    world
        .move_arm_with(Side::Left, &back, 0.01, Some(Follow { across: None }))
        .unwrap();
    world.move_waist([0.0, 0.0, 0.0], 0.5);
    assert_eq!(ticks_allocating(&mut world, 600), 0, "moving, following");
    let off = wbhold_kin::frames::distance(pinch(&world), start);
    assert!(
        off < 0.02,
        "the following move ends {off:.3} m from its target"
    );

    world
        .press(
            Side::Left,
            ArmFrame::Wrist,
            [0.0, 1.0, 0.0],
            AdmittanceParams::default(),
        )
        .unwrap();
    assert_eq!(ticks_allocating(&mut world, 300), 0, "pressing");
    assert!(world.arm(Side::Left).pressing());
}
