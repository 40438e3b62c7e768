//! The 1 kHz tick allocates nothing: standing, with an arm on a planned move, with a gripper
//! in force mode, and with an admittance press running (planning a move may allocate; the
//! ticks that follow it may not). Physics; run in release.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use wbhold::World;
use wbhold::manip::{ArmFrame, Keypoint, rot_z};
use wbhold_control::{AdmittanceParams, GripMode};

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

fn ticks_allocating(world: &mut World, cmd: &mut [f64], n: usize) -> u64 {
    let before = allocs();
    for _ in 0..n {
        world.tick(cmd).expect("tick");
    }
    allocs() - before
}

#[test]
fn the_tick_allocates_nothing_with_moves_grips_and_presses() {
    let task = common::load_task("stand.toml");
    let mut world = World::new(&common::assets(), &task).unwrap();
    let mut cmd = vec![0.0; world.sim.nu()];
    for _ in 0..100 {
        world.tick(&mut cmd).unwrap();
    }
    assert_eq!(ticks_allocating(&mut world, &mut cmd, 300), 0, "standing");

    let t = world.sim.time();
    let kp = Keypoint {
        frame: ArmFrame::Pinch,
        pose: wbhold_kin::Pose {
            pos: [0.38, 0.2, 0.85],
            rot: rot_z(0.0),
        },
        orientation_cost: 0.3,
        duration: 0.5,
    };
    {
        let World {
            sim, control, arms, ..
        } = &mut world;
        arms[0].move_to(sim, &control.upper, &kp, 0.01, t).unwrap();
    }
    world.control.grippers.mode[1] = GripMode::Force { newtons: 10.0 };
    world
        .waist
        .move_to(&world.control.upper, [0.0, 0.0, 0.1], 0.5, t);
    assert_eq!(ticks_allocating(&mut world, &mut cmd, 600), 0, "moving");

    {
        let World {
            sim, control, arms, ..
        } = &mut world;
        arms[0]
            .press(
                sim,
                &control.upper,
                ArmFrame::Wrist,
                [0.0, 1.0, 0.0],
                AdmittanceParams::default(),
            )
            .unwrap();
    }
    assert_eq!(ticks_allocating(&mut world, &mut cmd, 300), 0, "pressing");
    assert!(world.arms[0].pressing());
}
