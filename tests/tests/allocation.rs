//! The stepping loop allocates nothing: a counting global allocator around 3000 steps, and
//! around 300 environment steps of a recorded RL episode.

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

#[test]
fn stepping_allocates_nothing() {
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
            speed_kmh: 360.0,
            seed: 0,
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
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for t in 0..300 {
            ep.step(&env, &actions[t % 4]).unwrap();
            env.observation(ep.episode(), &mut obs);
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{mode:?}: {} allocations",
            after - before
        );
        assert_eq!(ep.record().steps(a), 301);
    }
}
