//! Heap allocations in the 1 kHz loop: none on PD-only ticks; the policy ticks allocate only
//! inside tract (its input tensors and intermediate values, `Net::run`), a fixed number per
//! network that must not grow: each policy step is bounded by the count measured when this
//! bound was set (HOMIE 74, the AMO stand-in 67, every step alike). wbhold's own code on that
//! path allocates nothing; lower the bounds if tract's count drops.
mod common;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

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

fn count(policy: wbhold_policy::OnnxPolicy, name: &str, max_per_policy_step: u64) {
    let mut rig = common::Rig::new(policy);
    // Warm up (first runs of tract fill its caches).
    for _ in 0..200 {
        rig.tick();
    }
    let (mut pd, mut policy_ticks, mut n_policy) = (0u64, 0u64, 0u64);
    let (mut most, mut least) = (0u64, u64::MAX);
    for _ in 0..1000 {
        rig.sim.step1();
        rig.upper.compute(&rig.sim, &mut rig.cmd);
        let runs = rig.legs.ticks().is_multiple_of(rig.legs.decimation());
        let before = allocs();
        rig.legs.compute(&rig.sim, &mut rig.cmd).expect("compute");
        let used = allocs() - before;
        if runs {
            policy_ticks += used;
            n_policy += 1;
            most = most.max(used);
            least = least.min(used);
        } else {
            pd += used;
        }
        rig.grippers.compute(&rig.sim, &mut rig.cmd);
        rig.sim.ctrl_mut().copy_from_slice(&rig.cmd);
        rig.sim.step2().expect("stable");
    }
    eprintln!(
        "{name}: {pd} allocations on {} PD-only ticks; {:.1} per policy step (tract) over \
         {n_policy}, {least} to {most}",
        1000 - n_policy,
        policy_ticks as f64 / n_policy as f64
    );
    assert_eq!(pd, 0, "{name}: PD-only ticks must not allocate");
    assert!(n_policy == 50, "{name}: 50 policy steps in 1 s");
    assert!(
        most <= max_per_policy_step,
        "{name}: a policy step allocated {most} times (bound {max_per_policy_step})"
    );
}

#[test]
fn the_tick_loop_allocates_only_inside_tract() {
    count(common::homie(), "HOMIE", 74);
    count(common::amo_standin(), "AMO (stand-in)", 67);
}
