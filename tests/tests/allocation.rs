//! The stepping loop allocates nothing: a counting global allocator around 3000 steps, and
//! around 300 environment steps of a recorded RL episode. Allocations are counted per thread
//! (the test harness allocates on its own threads while a test runs).

use maglev_env::{Params, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations made by this thread (const-initialised: reading it never allocates).
    static THREAD_ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Allocations made so far by the calling thread.
fn allocations() -> usize {
    THREAD_ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_allocates_nothing() {
    let mut p = Params::resonance();
    p.irregularity.kind = maglev_env::IrregularityKind::Psd;
    p.irregularity.av = 1.5e-9;
    let mut sim = Simulation::from_params(&p).unwrap();
    sim.step();
    let before = allocations();
    for _ in 0..3000 {
        sim.step();
    }
    sim.set_gains(0.3, 3.0).unwrap();
    sim.advance(100);
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "{} allocations in the stepping loop",
        after - before
    );
    assert_eq!(sim.status(), maglev_env::Status::Ok);

    // The RL step of a recorded episode (the bindings' path, replay record included): after
    // the reset, which reserves the record for the whole passage, stepping allocates nothing
    // either, with changing voltage corrections and with a constant gain action.
    use maglev_env::rl::{ActionMode, Env, EnvOptions, EpisodeStart, Recorded};
    for mode in [ActionMode::Voltage, ActionMode::Gains] {
        let env = Env::new(EnvOptions {
            action_mode: mode,
            ..EnvOptions::default()
        })
        .unwrap();
        let a = env.spec().act_dim;
        let mut ep = Recorded::new(&env);
        let start = EpisodeStart {
            seed: 0,
            draws: [360.0, 0.1, 1.0],
        };
        ep.reset(&env, start).unwrap();
        let mut obs = vec![0.0f32; env.spec().observation.len()];
        let actions: Vec<Vec<f32>> = (0..4)
            .map(|j| {
                let x = if mode == ActionMode::Voltage {
                    0.1 * j as f32
                } else {
                    0.3
                };
                vec![x; a]
            })
            .collect();
        ep.step(&env, &actions[0]).unwrap();
        let before = allocations();
        for t in 0..300 {
            ep.step(&env, &actions[t % 4]).unwrap();
            env.observation(ep.episode(), &mut obs);
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{mode:?}: {} allocations",
            after - before
        );
        assert_eq!(ep.record().steps(a), 301);
    }
}

/// Starting a new passage at the same speed on a smooth guideway reuses every buffer.
#[test]
fn reset_allocates_nothing() {
    let mut sim = Simulation::from_params(&Params::resonance()).unwrap();
    sim.advance(500);
    sim.set_gains(0.3, 3.0).unwrap();
    let before = allocations();
    sim.reset(360.0, 0, 1.0).unwrap();
    sim.advance(100);
    sim.reset(360.0, 0, 1.0).unwrap();
    let after = allocations();
    assert_eq!(after - before, 0, "{} allocations in reset", after - before);
}

/// A line of spans (settled piers, graded quality, a roughness window), on simple supports,
/// on bearings and continuous over its piers (`docs/model.md` 2.2): stepping it across spans
/// allocates nothing either (a reset on the PSD guideway runs the run-in again, which builds
/// the lead vehicle's simulation).
#[test]
fn a_line_allocates_nothing() {
    use maglev_env::Support;
    for (support, spans, k_b, settlement) in [
        (Support::Simple, 6, 0.0, 1e-3),
        (Support::Elastic, 6, 2e9, 1e-3),
        (Support::Continuous, 3, 0.0, 0.0),
    ] {
        let mut p = Params::resonance();
        p.irregularity.kind = maglev_env::IrregularityKind::Psd;
        p.guideway.spans = spans;
        p.guideway.support = support;
        p.guideway.bearing_stiffness = k_b;
        p.guideway.settlement_sd = settlement;
        p.irregularity.quality_change = 0.5;
        p.control.roughness_window = 30.0;
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.step();
        let before = allocations();
        for _ in 0..3000 {
            sim.step();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{} allocations on the {support:?} line",
            after - before
        );
        assert!(
            sim.lead_position() > 2.0 * p.guideway.length,
            "crossed spans"
        );
        assert_eq!(sim.status(), maglev_env::Status::Ok);
    }
}
