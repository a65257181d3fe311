//! The vector environment: `num_envs` recorded episodes of one [`Env`], stepped together into
//! flat buffers (row `i` of each is environment `i`), in parallel over the rayon pool.
//!
//! What a Gymnasium vector environment needs from the core is here: reset masks
//! ([`VectorEnv::reset`]), next-step autoreset ([`VectorEnv::step`] resets the environments of
//! its mask instead of stepping them: reward 0, not terminated; same-step autoreset is a step
//! then a reset of the finished ones, disabled autoreset a step alone), per-environment action
//! validation before anything moves, a single-environment path ([`VectorEnv::step_env`]) on the
//! same code, and the restore of a snapshot by replay, verified bit for bit
//! ([`VectorEnv::restore`]). The episode draws (seed, speed, a_rst, av_scale per reset) are the
//! caller's: the bindings draw them from each sub-environment's own generator.
//!
//! Environments are independent and deterministic, so stepping a batch gives, row for row,
//! what stepping each environment alone gives, bit for bit, whatever the thread count. The
//! batch is cut into contiguous chunks of environments, eight per worker thread, not a task
//! per environment.
//!
//! ```
//! use maglev_env::rl::{Buffers, EnvOptions, Starts, VectorEnv, Env};
//! let env = Env::new(EnvOptions::default()).unwrap();
//! let mut vector = VectorEnv::new(env, 2).unwrap();
//! let (d, s) = (vector.env().spec().observation.len(), maglev_env::rl::STATS);
//! let (mut obs, mut stats) = (vec![0.0f32; 2 * d], vec![0.0; 2 * s]);
//! let (mut rewards, mut terminated) = (vec![0.0; 2], vec![false; 2]);
//! let mut buffers = Buffers { obs: &mut obs, stats: &mut stats, rewards: &mut rewards,
//!     terminated: &mut terminated };
//! // One row of draws (speed km/h, a_rst, av_scale: rl::DRAWS) per environment.
//! let starts = Starts { seeds: &[0, 0], draws: &[300.0, 0.1, 1.0, 360.0, 0.1, 1.0] };
//! vector.reset(&[true, true], &starts, &mut buffers).unwrap();
//! vector.step(&[0.0; 6], &[false, false], &starts, &mut buffers).unwrap();
//! assert!(rewards[0] <= 0.0 && !terminated[1]);
//! ```

use super::action::{check_action, ActionError};
use super::draws::{EpisodeStart, N_DRAWS};
use super::env::{Env, Episode, Error, Step};
use super::snapshot::{Record, Recorded};
use super::stats::STATS;
use crate::params::ConfigError;
use rayon::prelude::*;

/// The most environments of one [`VectorEnv`].
pub const MAX_ENVS: usize = 65536;

/// An error of a [`VectorEnv`]: of one environment, or of the shape of the arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VectorError {
    /// An environment's error (bad start, bad action).
    #[error(transparent)]
    Env(#[from] Error),
    /// An argument with one entry per environment (or per action component) of the wrong length.
    #[error("{name} has {got} elements, expected {want}")]
    Length {
        /// What it is (`reset mask`, `speeds`, `actions`, ...).
        name: &'static str,
        /// Its length.
        got: usize,
        /// The length expected.
        want: usize,
    },
    /// A malformed action of environment `index`: nothing was stepped.
    #[error("environment {index}: {error}")]
    Action {
        /// The environment.
        index: usize,
        /// What is wrong with its action.
        error: ActionError,
    },
    /// No environment `index`.
    #[error("environment index {index} out of range (num_envs = {num_envs})")]
    Index {
        /// The index asked for.
        index: usize,
        /// The number of environments.
        num_envs: usize,
    },
    /// The replay of environment `index`'s record does not give the snapshot's observation
    /// and statistics, bit for bit: nothing was restored.
    #[error("environment {index}: the replayed episode does not reproduce the snapshot's observation and statistics")]
    Replay {
        /// The environment.
        index: usize,
    },
}

/// The output buffers of a batch, row `i` of each for environment `i`: observations
/// (num_envs x obs_dim, row-major), statistics (num_envs x [`STATS`], [`super::Stat`]), rewards
/// and terminated flags (num_envs). The caller owns them (the bindings: numpy arrays).
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Observations o_t, float32.
    pub obs: &'a mut [f32],
    /// Statistics (what `info` carries).
    pub stats: &'a mut [f64],
    /// reward_t of the last step.
    pub rewards: &'a mut [f64],
    /// Whether the last step ended the episode.
    pub terminated: &'a mut [bool],
}

/// The starts of the environments a call may reset, one entry per environment (only the
/// entries of the reset ones are read).
#[derive(Debug, Clone, Copy)]
pub struct Starts<'a> {
    /// PSD seeds.
    pub seeds: &'a [u64],
    /// The draws, num_envs x [`N_DRAWS`] row-major: row `i` is environment `i`'s
    /// [`EpisodeStart::draws`] (speed km/h, a_rst m/s^2, av_scale, as [`super::DRAWS`]).
    pub draws: &'a [f64],
}

impl Starts<'_> {
    fn of(&self, i: usize) -> EpisodeStart {
        let mut draws = [0.0; N_DRAWS];
        draws.copy_from_slice(&self.draws[i * N_DRAWS..(i + 1) * N_DRAWS]);
        EpisodeStart {
            seed: self.seeds[i],
            draws,
        }
    }
}

/// `num_envs` recorded episodes of one environment.
#[derive(Debug, Clone)]
pub struct VectorEnv {
    env: Env,
    episodes: Vec<Recorded>,
}

/// `requested` environments, checked: in [1, [`MAX_ENVS`]].
pub fn check_num_envs(requested: i64) -> Result<usize, ConfigError> {
    match usize::try_from(requested) {
        Ok(n) if (1..=MAX_ENVS).contains(&n) => Ok(n),
        _ => Err(ConfigError::new(
            "num_envs",
            requested,
            format!("an integer in [1, {MAX_ENVS}]"),
        )),
    }
}

fn check_len(name: &'static str, got: usize, want: usize) -> Result<(), VectorError> {
    if got != want {
        return Err(VectorError::Length { name, got, want });
    }
    Ok(())
}

/// One environment's rows of the buffers, with its index.
type Row<'a> = (
    usize,
    (
        (
            ((&'a mut Recorded, &'a mut [f32]), &'a mut [f64]),
            &'a mut f64,
        ),
        &'a mut bool,
    ),
);

/// Step `ep` with `action`, or reset it at `start` without one, then write its observation
/// `o` and statistics `s`; returns the step.
fn advance(
    env: &Env,
    ep: &mut Recorded,
    action: Option<&[f32]>,
    start: EpisodeStart,
    o: &mut [f32],
    s: &mut [f64],
) -> Result<Option<Step>, Error> {
    let step = match action {
        Some(action) => Some(ep.step(env, action)?),
        None => {
            ep.reset(env, start)?;
            None
        }
    };
    env.observation(ep.episode(), o);
    env.stats(ep.episode(), s);
    Ok(step)
}

/// Whether `a` and `b` hold the same values, bit for bit.
fn same_bits<T: Copy, U: Eq>(a: &[T], b: &[T], bits: impl Fn(T) -> U) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| bits(*x) == bits(*y))
}

impl VectorEnv {
    /// `num_envs` (in [1, [`MAX_ENVS`]]) initial episodes of `env` ([`Env::initial`]).
    pub fn new(env: Env, num_envs: usize) -> Result<VectorEnv, ConfigError> {
        check_num_envs(i64::try_from(num_envs).unwrap_or(i64::MAX))?;
        Ok(VectorEnv {
            episodes: vec![Recorded::new(&env); num_envs],
            env,
        })
    }

    /// The environment.
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// The number of environments.
    pub fn num_envs(&self) -> usize {
        self.episodes.len()
    }

    /// Environment `i`'s episode.
    pub fn episode(&self, i: usize) -> Result<&Episode, VectorError> {
        let num_envs = self.episodes.len();
        let ep = self.episodes.get(i).map(Recorded::episode);
        ep.ok_or(VectorError::Index { index: i, num_envs })
    }

    /// Each environment's replay record, in order (a snapshot with the buffers).
    pub fn records(&self) -> impl ExactSizeIterator<Item = &Record> {
        self.episodes.iter().map(Recorded::record)
    }

    /// Reset the environments where `mask` is true at their start, writing their rows of the
    /// observations and statistics; the others, their rewards and terminated flags are left.
    pub fn reset(
        &mut self,
        mask: &[bool],
        starts: &Starts<'_>,
        buffers: &mut Buffers<'_>,
    ) -> Result<(), VectorError> {
        self.run(None, mask, starts, buffers)
    }

    /// Step every environment with its row of `actions` (num_envs x act_dim); those with
    /// `reset_mask` true are reset at their start instead (next-step autoreset: reward 0, not
    /// terminated). Every action of a stepped environment is checked first: a malformed one
    /// is an error and nothing moves.
    pub fn step(
        &mut self,
        actions: &[f32],
        reset_mask: &[bool],
        starts: &Starts<'_>,
        buffers: &mut Buffers<'_>,
    ) -> Result<(), VectorError> {
        self.run(Some(actions), reset_mask, starts, buffers)
    }

    /// Step environment `i` alone with `action`, writing its observation `obs` and statistics
    /// `stats` (its rows); returns the step.
    pub fn step_env(
        &mut self,
        i: usize,
        action: &[f32],
        obs: &mut [f32],
        stats: &mut [f64],
    ) -> Result<Step, VectorError> {
        self.episode(i)?;
        check_len("obs", obs.len(), self.env.spec().observation.len())?;
        check_len("stats", stats.len(), STATS)?;
        let unused = EpisodeStart {
            seed: 0,
            draws: [0.0; N_DRAWS],
        };
        let (env, ep) = (&self.env, &mut self.episodes[i]);
        let step = advance(env, ep, Some(action), unused, obs, stats)?;
        Ok(step.expect("a step with an action"))
    }

    /// Reset (where `reset` is true) or step each environment, writing its rows.
    fn run(
        &mut self,
        actions: Option<&[f32]>,
        reset: &[bool],
        starts: &Starts<'_>,
        buffers: &mut Buffers<'_>,
    ) -> Result<(), VectorError> {
        let n = self.episodes.len();
        let (d, a) = (self.env.spec().observation.len(), self.env.spec().act_dim);
        check_len("reset mask", reset.len(), n)?;
        check_len("seeds", starts.seeds.len(), n)?;
        check_len("draws", starts.draws.len(), n * N_DRAWS)?;
        check_len("obs", buffers.obs.len(), n * d)?;
        check_len("stats", buffers.stats.len(), n * STATS)?;
        check_len("rewards", buffers.rewards.len(), n)?;
        check_len("terminated", buffers.terminated.len(), n)?;
        if let Some(actions) = actions {
            check_len("actions", actions.len(), n * a)?;
            for (i, row) in actions.chunks(a).enumerate().filter(|(i, _)| !reset[*i]) {
                check_action(row, a).map_err(|error| VectorError::Action { index: i, error })?;
            }
        }
        let env = &self.env;
        let run = |(i, ((((ep, o), s), r), t)): Row<'_>| -> Result<(), Error> {
            let action = match actions {
                Some(actions) if !reset[i] => Some(&actions[i * a..(i + 1) * a]),
                None if !reset[i] => return Ok(()),
                _ => None,
            };
            match advance(env, ep, action, starts.of(i), o, s)? {
                Some(step) => (*r, *t) = (step.reward, step.terminated),
                // A reset step (next-step autoreset) reports reward 0, not terminated; a
                // plain reset leaves the last step's reward and termination.
                None if actions.is_some() => (*r, *t) = (0.0, false),
                None => {}
            }
            Ok(())
        };
        let Buffers {
            obs,
            stats,
            rewards,
            terminated,
        } = buffers;
        let episodes = &mut self.episodes;
        if n == 1 {
            let rows = episodes
                .iter_mut()
                .zip(obs.chunks_mut(d))
                .zip(stats.chunks_mut(STATS));
            rows.zip(rewards.iter_mut())
                .zip(terminated.iter_mut())
                .enumerate()
                .try_for_each(run)?;
        } else {
            let rows = episodes.par_iter_mut().zip(obs.par_chunks_mut(d));
            let rows = rows
                .zip(stats.par_chunks_mut(STATS))
                .zip(rewards.par_iter_mut());
            // Contiguous chunks of environments, eight per worker thread (not a task per
            // env): episodes at different phases cost different amounts, and idle workers
            // steal the chunks left.
            let chunk = n.div_ceil(8 * rayon::current_num_threads().max(1));
            rows.zip(terminated.par_iter_mut())
                .enumerate()
                .with_min_len(chunk)
                .try_for_each(run)?;
        }
        Ok(())
    }

    /// Restore a snapshot: replay each environment's record (in parallel) and check that the
    /// replayed episodes give the snapshot's observations `obs` and statistics `stats` (as
    /// [`Buffers`]) bit for bit; only then are they the episodes. An environment never reset
    /// nor stepped (its rows never written) is not checked.
    pub fn restore(
        &mut self,
        records: &[Record],
        obs: &[f32],
        stats: &[f64],
    ) -> Result<(), VectorError> {
        let (n, d) = (self.episodes.len(), self.env.spec().observation.len());
        check_len("records", records.len(), n)?;
        check_len("obs", obs.len(), n * d)?;
        check_len("stats", stats.len(), n * STATS)?;
        let env = &self.env;
        let episodes = records
            .par_iter()
            .map(|r| Recorded::replay(env, r))
            .collect::<Result<Vec<_>, _>>()?;
        let (mut o, mut s) = (vec![0.0f32; d], vec![0.0f64; STATS]);
        let written = episodes.iter().zip(records).enumerate();
        for (i, (ep, _)) in written.filter(|(_, (_, r))| r.start.is_some() || !r.actions.is_empty())
        {
            env.observation(ep.episode(), &mut o);
            env.stats(ep.episode(), &mut s);
            let same_obs = same_bits(&o, &obs[i * d..(i + 1) * d], f32::to_bits);
            let same_stats = same_bits(&s, &stats[i * STATS..(i + 1) * STATS], f64::to_bits);
            if !(same_obs && same_stats) {
                return Err(VectorError::Replay { index: i });
            }
        }
        self.episodes = episodes;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
