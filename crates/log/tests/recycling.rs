//! The simulation thread allocates nothing per tick once the snapshot buffers circulate.
//!
//! A counting global allocator (this test binary only) counts allocations made by the
//! calling thread; the writer thread's own allocations are not counted.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashSet;

use wbhold_log::McapLogger;

struct CountingAlloc;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // try_with: the thread-local may already be gone during thread teardown.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator; only adds a thread-local counter.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Queue capacity (64) + the buffer the writer holds + the one being filled.
const MAX_BUFFERS: usize = 66;

#[test]
fn steady_state_logging_allocates_nothing_and_reuses_buffers() {
    let path = common::tmp_path("recycling.mcap");
    let mut logger = McapLogger::create(&path, common::setup()).expect("create");

    // Warm-up: lets std's channel set up its per-thread blocking state (allocated once,
    // the first time the bounded queue is full and `log` has to wait).
    let mut ptrs = HashSet::new();
    for k in 0..1000 {
        let mut snap = logger.snapshot_buffer();
        ptrs.insert(snap.body_pos.as_ptr() as usize);
        common::fill(&mut snap, k);
        logger.log(snap).expect("log");
    }

    let before = allocations();
    for k in 1000..3000 {
        let mut snap = logger.snapshot_buffer();
        ptrs.insert(snap.body_pos.as_ptr() as usize);
        common::fill(&mut snap, k);
        logger.log(snap).expect("log");
    }
    let allocated = allocations() - before;
    assert_eq!(
        allocated, 0,
        "snapshot_buffer() + log() allocated {allocated} times in 2000 steady-state ticks"
    );
    // Distinct live buffers are bounded by the pool; without recycling every tick would
    // need a fresh one (the allocator could reuse addresses, hence the count above too).
    assert!(
        ptrs.len() <= MAX_BUFFERS,
        "{} distinct buffers for 3000 snapshots",
        ptrs.len()
    );

    let stats = logger.finish().expect("finish");
    assert_eq!(stats.snapshots, 3000);
}

#[test]
fn foreign_snapshots_are_accepted_and_do_not_break_recycling() {
    // Snapshots built by the caller (not from snapshot_buffer) are fine too; the extra
    // buffers they add are simply dropped once the return queue is full.
    let path = common::tmp_path("recycling-foreign.mcap");
    let mut logger = McapLogger::create(&path, common::setup()).expect("create");
    let template = logger.snapshot_buffer();
    for k in 0..500 {
        let mut snap = template.clone();
        common::fill(&mut snap, k);
        logger.log(snap).expect("log");
    }
    for k in 500..700 {
        let mut snap = logger.snapshot_buffer();
        common::fill(&mut snap, k);
        logger.log(snap).expect("log");
    }
    assert_eq!(logger.finish().expect("finish").snapshots, 700);
}

#[test]
fn recycled_buffers_have_the_setup_sizes() {
    let path = common::tmp_path("recycling-sizes.mcap");
    let mut logger = McapLogger::create(&path, common::setup()).expect("create");
    for k in 0..200 {
        let mut snap = logger.snapshot_buffer();
        assert_eq!(snap.body_pos.len(), 3);
        assert_eq!(snap.body_quat.len(), 3);
        assert_eq!(snap.joint_pos.len(), 2);
        assert_eq!(snap.joint_vel.len(), 2);
        assert_eq!(snap.joint_torque.len(), 2);
        assert_eq!(snap.touch.len(), 2);
        common::fill(&mut snap, k);
        logger.log(snap).expect("log");
    }
    logger.finish().expect("finish");
}
