//! Profiling aid: the native vector env (`Maglev-v0` defaults, default 64 environments at
//! 360 km/h) stepped with random actions from a pool, next-step autoreset, for `seconds`
//! (default 3); prints env-steps/s.
//! `RAYON_NUM_THREADS=1 perf record target/release/vector_loop 3 [num_envs]`
use maglev_benchmarks::{action_pool, VectorRun};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let num: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(64);
    let mut run = VectorRun::new(vec![360.0; num]);
    let pool = action_pool(16, num * run.act_dim());
    let t = Instant::now();
    let mut steps = 0usize;
    while t.elapsed().as_secs_f64() < seconds {
        run.step(Some(&pool[steps % 16]));
        steps += 1;
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{:.1}k env-steps/s ({num} envs)",
        (steps * num) as f64 / dt / 1e3
    );
}
