//! The stepping loop allocates nothing: a counting global allocator around 3000 steps.

use maglev_env::{Params, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The counter is global: the tests of this file run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn stepping_allocates_nothing() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut p = Params::resonance();
    p.irregularity.kind = maglev_env::IrregularityKind::Psd;
    p.irregularity.av = 1.5e-9;
    let mut sim = Simulation::from_params(&p).unwrap();
    sim.step();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..3000 {
        sim.step();
    }
    sim.set_gains(0.3, 3.0).unwrap();
    sim.advance(100);
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(
        after - before,
        0,
        "{} allocations in the stepping loop",
        after - before
    );
    assert_eq!(sim.status(), maglev_env::Status::Ok);
}

/// Starting a new passage at the same speed on a smooth guideway reuses every buffer.
#[test]
fn reset_allocates_nothing() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut sim = Simulation::from_params(&Params::resonance()).unwrap();
    sim.advance(500);
    sim.set_gains(0.3, 3.0).unwrap();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    sim.reset(360.0, 0).unwrap();
    sim.advance(100);
    sim.reset(360.0, 0).unwrap();
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "{} allocations in reset", after - before);
}
