//! The reinforcement-learning environment `Maglev-v0`, pure Rust: the Python package
//! `maglev_gym` only marshals to it.
//!
//! Shaped like Gymnasium's functional environment: [`EnvOptions`] (the single list of options,
//! serde, with defaults) build an immutable [`Env`]; an [`Episode`] is the state, started by
//! [`Env::initial`] and [`Env::reset`], advanced by [`Env::transition`], read by
//! [`Env::observation`], [`Env::reward`] (its [`RewardTerms`] apart) and [`Env::terminal`];
//! [`Env::step`] composes them. [`Env::stats`] writes what `info` carries ([`Stat`]).
//! [`Recorded`] keeps beside an episode the [`Record`] that replays it bit for bit (copies and
//! pickles in the bindings); [`VectorEnv`] steps a batch of them into flat buffers (what a
//! vector environment needs: reset masks, autoreset, restore of a snapshot);
//! [`MemoryEstimate`] sizes a batch before it is allocated.
//!
//! ```
//! use maglev_env::rl::{Env, EnvOptions, EpisodeStart};
//! let env = Env::new(EnvOptions::default()).unwrap();
//! let mut episode = env.initial();
//! // The draws in table order (rl::DRAWS): speed_kmh, a_rst, av_scale.
//! let start = EpisodeStart { seed: 0, draws: [360.0, 0.1, 1.0] };
//! env.reset(&mut episode, start).unwrap();
//! let mut obs = vec![0.0f32; env.spec().observation.len()];
//! let step = env.step(&mut episode, &[0.0; 3]).unwrap();
//! env.observation(&episode, &mut obs);
//! assert!(step.reward <= 0.0 && !step.terminated);
//! ```

pub mod action;
pub mod draws;
pub mod env;
pub mod memory;
pub mod observation;
pub mod options;
pub mod reward;
pub mod snapshot;
pub mod stats;
pub mod vector;

pub use action::{gains_from_action, ActionError};
pub use draws::{
    DrawOption, DrawSpec, EpisodeDraw, EpisodeStart, AV_SCALE, A_RST, DRAWS, N_DRAWS, SPEED_KMH,
    SPEED_KMH_BOUNDS,
};
pub use env::{Env, EnvSpec, Episode, Error, SideView, Step, Transition};
pub use memory::MemoryEstimate;
pub use observation::ObservationSpec;
pub use options::{
    ARstOption, ActionMode, AvScaleOption, EnvOptions, RangeOption, SpeedOption, AV_SCALE_BOUNDS,
    A_RST_BOUNDS, DEFAULT_HAND_OVER,
};
pub use reward::{RewardTerms, RewardWeights};
pub use snapshot::{Record, Recorded};
pub use stats::{stat_names, status_names, Stat, STATS, STATUSES};
pub use vector::{check_num_envs, Buffers, Starts, VectorEnv, VectorError, MAX_ENVS};

#[cfg(test)]
mod tests;
