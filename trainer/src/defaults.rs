//! The trainer's own defaults; the study's (the paper's grid, a_rst, the reference gains, the
//! benchmark's conditions) are [`maglev_env::benchmark`]'s.

/// Seed of the initial weights, the noise and the shuffling of every model.
pub const TRAIN_SEED: u64 = 42;
