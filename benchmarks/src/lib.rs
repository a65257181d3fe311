//! Benchmarks live in `benches/`; run `cargo bench -p maglev-benchmarks`. This library holds
//! what the benchmarks and the measuring programs of `src/bin/` share: a native vector env
//! driven as `gym_speed.py` drives it, with a fixed pool of random actions.

use maglev_env::rl::{Buffers, Env, EnvOptions, Starts, VectorEnv, STATS};

/// `count` action rows of `len` values in [-1, 1) from a fixed linear congruential sequence
/// (the same on every machine and run).
pub fn action_pool(count: usize, len: usize) -> Vec<Vec<f32>> {
    let mut state = 12345u64;
    (0..count)
        .map(|_| {
            (0..len)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
                })
                .collect()
        })
        .collect()
}

/// A native vector env of `Maglev-v0` defaults with its output buffers, its episode starts
/// (a speed per environment, seed i, a_rst 0.1, av_scale 1) and next-step autoreset.
pub struct VectorRun {
    /// The environments.
    pub vector: VectorEnv,
    /// Observations (num_envs x obs_dim).
    pub obs: Vec<f32>,
    /// Statistics (num_envs x STATS).
    pub stats: Vec<f64>,
    /// Rewards of the last step.
    pub rewards: Vec<f64>,
    /// Whether the last step ended each episode: those are reset at the next step.
    pub terminated: Vec<bool>,
    seeds: Vec<u64>,
    /// Each environment's draws (speed km/h, a_rst, av_scale: `maglev_env::rl::DRAWS`).
    draws: Vec<f64>,
    mask: Vec<bool>,
}

impl VectorRun {
    /// One environment per entry of `speeds_kmh` (km/h), all reset.
    pub fn new(speeds_kmh: Vec<f64>) -> VectorRun {
        let num = speeds_kmh.len();
        let env = Env::new(EnvOptions::default()).expect("the default options are valid");
        let d = env.spec().observation.len();
        let mut run = VectorRun {
            vector: VectorEnv::new(env, num).expect("a valid number of environments"),
            obs: vec![0.0; num * d],
            stats: vec![0.0; num * STATS],
            rewards: vec![0.0; num],
            terminated: vec![false; num],
            seeds: (0..num as u64).collect(),
            draws: speeds_kmh.iter().flat_map(|&v| [v, 0.1, 1.0]).collect(),
            mask: vec![true; num],
        };
        run.step(None);
        run
    }

    /// Action components per environment.
    pub fn act_dim(&self) -> usize {
        self.vector.env().spec().act_dim
    }

    /// One batch step with `actions` (num_envs x act_dim), the environments that ended at the
    /// last step reset instead; `None` resets those of the mask alone.
    pub fn step(&mut self, actions: Option<&[f32]>) {
        let starts = Starts {
            seeds: &self.seeds,
            draws: &self.draws,
        };
        let mut buffers = Buffers {
            obs: &mut self.obs,
            stats: &mut self.stats,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
        };
        match actions {
            Some(a) => self.vector.step(a, &self.mask, &starts, &mut buffers),
            None => self.vector.reset(&self.mask, &starts, &mut buffers),
        }
        .expect("valid actions and starts");
        self.mask.copy_from_slice(&self.terminated);
    }
}
