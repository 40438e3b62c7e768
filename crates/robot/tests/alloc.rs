//! The 1 kHz tick allocates nothing: standing, with an arm on a planned move, with a gripper
//! in force mode, and with an admittance press running (planning a move may allocate; the
//! ticks that follow it may not). Physics; run in release.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use wbhold_control::{AdmittanceParams, GripMode};
use wbhold_kin::frames::rot_z;
use wbhold_robot::{ArmFrame, Keypoint, Robot};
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
