//! Profiling aid: a native vector env of 64 (Maglev-v0 defaults) stepped with random actions
//! from a pool, next-step autoreset, for `seconds` (default 3); prints env-steps/s.
use maglev_env::rl::{Buffers, Env, EnvOptions, Starts, VectorEnv, STATS};
use std::time::Instant;

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let num: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(64);
    let env = Env::new(EnvOptions::default()).unwrap();
    let (d, a) = (env.spec().observation.len(), env.spec().act_dim);
    let mut vector = VectorEnv::new(env, num).unwrap();
    let (mut obs, mut stats) = (vec![0.0f32; num * d], vec![0.0; num * STATS]);
    let (mut rewards, mut terminated) = (vec![0.0; num], vec![false; num]);
    let speeds = vec![360.0; num];
    let (seeds, a_rsts, av) = (vec![0u64; num], vec![0.1; num], vec![1.0; num]);
    let starts = Starts {
        speeds_kmh: &speeds,
        seeds: &seeds,
        a_rsts: &a_rsts,
        av_scales: &av,
    };
    let mut buffers = Buffers {
        obs: &mut obs,
        stats: &mut stats,
        rewards: &mut rewards,
        terminated: &mut terminated,
    };
    vector
        .reset(&vec![true; num], &starts, &mut buffers)
        .unwrap();
    let mut state = 12345u64;
    let pool: Vec<Vec<f32>> = (0..16)
        .map(|_| {
            (0..num * a)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
                })
                .collect()
        })
        .collect();
    let t = Instant::now();
    let mut steps = 0usize;
    let mut mask = vec![false; num];
    while t.elapsed().as_secs_f64() < seconds {
        vector
            .step(&pool[steps % 16], &mask, &starts, &mut buffers)
            .unwrap();
        mask.copy_from_slice(buffers.terminated);
        steps += 1;
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{:.1}k env-steps/s ({num} envs)",
        (steps * num) as f64 / dt / 1e3
    );
}
