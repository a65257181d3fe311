//! The memory estimate of `maglev_env::rl::MemoryEstimate` against what the Rust side really
//! allocates (a counting global allocator of live bytes): never below it, at most 25 % (plus
//! 4 KiB of fixed overhead) above, over configurations that stress each term (vehicles, modes,
//! a PSD table per episode, a speed range, the voltage action's long replay record).

use maglev_env::params::Overrides;
use maglev_env::rl::{
    ActionMode, Env, EnvOptions, EpisodeStart, MemoryEstimate, Recorded, SpeedOption, SPEED_KMH,
};
use maglev_env::IrregularityKind;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, Ordering};

struct Counting;
static LIVE: AtomicI64 = AtomicI64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as i64, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as i64, Ordering::SeqCst);
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn options(entries: &[(&str, toml::Value)]) -> EnvOptions {
    EnvOptions {
        config: Some(Overrides::from_values(entries)),
        ..EnvOptions::default()
    }
}

/// Bytes allocated per recorded episode, reset at the high end of the speed range (the
/// longest track) and stepped once, measured over `n` of them.
fn measured_per_episode(options: &EnvOptions, n: usize) -> u64 {
    let env = Env::new(options.clone()).unwrap();
    let (_, hi) = env.spec().draw(&SPEED_KMH).range;
    let action = vec![0.25f32; env.spec().act_dim];
    let before = LIVE.load(Ordering::SeqCst);
    let mut episodes: Vec<Recorded> = Vec::with_capacity(n);
    for i in 0..n {
        let mut r = Recorded::new(&env);
        let start = EpisodeStart {
            seed: i as u64,
            draws: [hi, 0.1, 1.0],
        };
        r.reset(&env, start).unwrap();
        r.step(&env, &action).unwrap();
        episodes.push(r);
    }
    let after = LIVE.load(Ordering::SeqCst);
    drop(episodes);
    ((after - before) as u64).div_ceil(n as u64)
}

#[test]
fn estimate_bounds_the_allocation_within_25_percent() {
    use toml::Value::{Float, Integer};
    let psd = EnvOptions {
        irregularity: Some(IrregularityKind::Psd),
        speed_kmh: Some(SpeedOption::Range(150.0, 500.0)),
        ..options(&[("train.count", Integer(3))])
    };
    let cases = [
        ("default", EnvOptions::default()),
        ("psd and a speed range", psd),
        (
            "voltage action, 40 vehicles, 40 modes",
            EnvOptions {
                action_mode: ActionMode::Voltage,
                ..options(&[
                    ("train.count", Integer(40)),
                    ("guideway.modes", Integer(40)),
                ])
            },
        ),
        (
            "1000 vehicles",
            options(&[
                ("train.count", Integer(1000)),
                ("solver.t_end", Float(0.05)),
            ]),
        ),
    ];
    for (name, o) in cases {
        let estimate = MemoryEstimate::new(&o, 4).unwrap();
        let measured = measured_per_episode(&o, 4);
        let e = estimate.episode;
        eprintln!("{name}: estimate {e} B, measured {measured} B per episode");
        assert!(e >= measured, "{name}: estimate {e} below {measured}");
        assert!(
            e as f64 <= 1.25 * measured as f64 + 4096.0,
            "{name}: estimate {e} more than 25 % above {measured}"
        );
    }
}
