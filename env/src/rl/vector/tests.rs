//! Tests of the vector environment: masks, autoreset, action errors, determinism against
//! single environments whatever the thread count, and the restore of a snapshot.

use super::*;
use crate::params::Overrides;
use crate::rl::{EnvOptions, EpisodeStart, SpeedOption, Stat};

/// Owned buffers of `n` environments of `env`.
struct Owned {
    obs: Vec<f32>,
    stats: Vec<f64>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
}

impl Owned {
    fn new(env: &Env, n: usize) -> Owned {
        Owned {
            obs: vec![0.0; n * env.spec().observation.len()],
            stats: vec![0.0; n * STATS],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
        }
    }

    fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            obs: &mut self.obs,
            stats: &mut self.stats,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
        }
    }

    /// Every value as bits.
    fn bits(&self) -> (Vec<u32>, Vec<u64>, Vec<u64>, Vec<bool>) {
        (
            self.obs.iter().map(|x| x.to_bits()).collect(),
            self.stats.iter().map(|x| x.to_bits()).collect(),
            self.rewards.iter().map(|x| x.to_bits()).collect(),
            self.terminated.clone(),
        )
    }
}

/// Starts of `n` environments: distinct speeds, seeds and a_rsts.
struct Draws {
    speeds: Vec<f64>,
    seeds: Vec<u64>,
    a_rsts: Vec<f64>,
    av_scales: Vec<f64>,
    /// The draws as [`Starts::draws`] holds them.
    rows: Vec<f64>,
}

impl Draws {
    fn new(n: usize, round: usize) -> Draws {
        let mut d = Draws {
            speeds: (0..n)
                .map(|i| 200.0 + 37.0 * i as f64 + round as f64)
                .collect(),
            seeds: (0..n).map(|i| (i + 10 * round) as u64).collect(),
            a_rsts: (0..n).map(|i| 0.05 + 0.01 * i as f64).collect(),
            av_scales: (0..n).map(|i| [1.0, 0.1, 0.3][i % 3]).collect(),
            rows: Vec::new(),
        };
        d.rows();
        d
    }

    /// Rebuild [`Draws::rows`] from the columns.
    fn rows(&mut self) {
        self.rows = (0..self.speeds.len())
            .flat_map(|i| [self.speeds[i], self.a_rsts[i], self.av_scales[i]])
            .collect();
    }

    fn starts(&self) -> Starts<'_> {
        Starts {
            seeds: &self.seeds,
            draws: &self.rows,
        }
    }
}

fn psd_env() -> Env {
    Env::new(EnvOptions {
        irregularity: Some(crate::IrregularityKind::Psd),
        speed_kmh: Some(SpeedOption::Range(150.0, 500.0)),
        a_rst: SpeedOption::Range(0.05, 0.2),
        config: Some(Overrides::from_values(&[(
            "train.count",
            toml::Value::Integer(2),
        )])),
        ..EnvOptions::default()
    })
    .unwrap()
}

/// The action of environment `i` at step `t`.
fn action(i: usize, t: usize, a: usize) -> Vec<f32> {
    (0..a)
        .map(|j| (((t * 7 + i * 5 + j * 3) % 17) as f32 / 8.0 - 1.0) * 0.9)
        .collect()
}

fn actions(n: usize, t: usize, a: usize) -> Vec<f32> {
    (0..n).flat_map(|i| action(i, t, a)).collect()
}

#[test]
fn num_envs_is_checked() {
    assert_eq!(check_num_envs(3), Ok(3));
    for bad in [0, -2, MAX_ENVS as i64 + 1] {
        let e = check_num_envs(bad).unwrap_err();
        assert_eq!((e.field.as_str(), e.value), ("num_envs", bad.to_string()));
    }
    let env = Env::new(EnvOptions::default()).unwrap();
    assert!(VectorEnv::new(env, 0).is_err());
}

#[test]
fn a_reset_mask_resets_only_its_environments() {
    let env = psd_env();
    let mut vector = VectorEnv::new(env.clone(), 3).unwrap();
    let mut out = Owned::new(&env, 3);
    let draws = Draws::new(3, 0);
    vector
        .reset(&[true; 3], &draws.starts(), &mut out.buffers())
        .unwrap();
    let a = env.spec().act_dim;
    vector
        .step(
            &actions(3, 0, a),
            &[false; 3],
            &draws.starts(),
            &mut out.buffers(),
        )
        .unwrap();
    let before = out.bits();
    let again = Draws::new(3, 1);
    vector
        .reset(&[false, true, false], &again.starts(), &mut out.buffers())
        .unwrap();
    let after = out.bits();
    let d = env.spec().observation.len();
    assert_eq!(after.0[..d], before.0[..d]);
    assert_ne!(after.0[d..2 * d], before.0[d..2 * d]);
    assert_eq!(after.0[2 * d..], before.0[2 * d..]);
    // A plain reset leaves the rewards and the terminated flags.
    assert_eq!((&after.2, &after.3), (&before.2, &before.3));
    let start = EpisodeStart {
        seed: again.seeds[1],
        draws: [again.speeds[1], again.a_rsts[1], again.av_scales[1]],
    };
    assert_eq!(vector.records().nth(1).unwrap().start, Some(start));
    assert_eq!(vector.episode(1).unwrap().steps(), 0);
    assert_eq!(vector.episode(0).unwrap().steps(), 1);
    let stats = &out.stats[STATS..2 * STATS];
    assert_eq!(stats[Stat::ARst.index()], again.a_rsts[1]);
}

#[test]
fn next_step_autoreset_resets_instead_of_stepping() {
    let env = psd_env();
    let a = env.spec().act_dim;
    let mut vector = VectorEnv::new(env.clone(), 2).unwrap();
    let mut out = Owned::new(&env, 2);
    let draws = Draws::new(2, 0);
    vector
        .reset(&[true; 2], &draws.starts(), &mut out.buffers())
        .unwrap();
    for t in 0..3 {
        let acts = actions(2, t, a);
        vector
            .step(&acts, &[false; 2], &draws.starts(), &mut out.buffers())
            .unwrap();
    }
    // Environment 0 due to reset: its (malformed) action is not read.
    let mut acts = actions(2, 3, a);
    acts[0] = f32::NAN;
    let next = Draws::new(2, 4);
    vector
        .step(&acts, &[true, false], &next.starts(), &mut out.buffers())
        .unwrap();
    assert_eq!((out.rewards[0], out.terminated[0]), (0.0, false));
    // Environment 1 steps on (in the hand-over its reward is the gap term alone).
    assert!(out.rewards[1] <= 0.0 && !out.terminated[1]);
    assert_eq!(vector.episode(0).unwrap().steps(), 0);
    assert_eq!(vector.episode(1).unwrap().steps(), 4);
    // The reset row is a fresh reset at the new start.
    let mut fresh = VectorEnv::new(env.clone(), 2).unwrap();
    let mut alone = Owned::new(&env, 2);
    fresh
        .reset(&[true, false], &next.starts(), &mut alone.buffers())
        .unwrap();
    let d = env.spec().observation.len();
    assert_eq!(alone.bits().0[..d], out.bits().0[..d]);
    assert_eq!(alone.bits().1[..STATS], out.bits().1[..STATS]);
}

#[test]
fn a_malformed_action_or_length_is_an_error_and_nothing_moves() {
    let env = psd_env();
    let a = env.spec().act_dim;
    let mut vector = VectorEnv::new(env.clone(), 3).unwrap();
    let mut out = Owned::new(&env, 3);
    let draws = Draws::new(3, 0);
    vector
        .reset(&[true; 3], &draws.starts(), &mut out.buffers())
        .unwrap();
    let (before, records): (_, Vec<Record>) = (out.bits(), vector.records().cloned().collect());
    let mut acts = actions(3, 0, a);
    acts[a + 1] = f32::INFINITY;
    let e = vector
        .step(&acts, &[false; 3], &draws.starts(), &mut out.buffers())
        .unwrap_err();
    assert!(matches!(
        e,
        VectorError::Action {
            index: 1,
            error: ActionError::NotFinite { index: 1, .. }
        }
    ));
    assert!(e.to_string().starts_with("environment 1: "), "{e}");
    let e = vector
        .step(&acts[..a], &[false; 3], &draws.starts(), &mut out.buffers())
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("actions has {a} elements, expected {}", 3 * a)
    );
    let e = vector
        .reset(&[true; 2], &draws.starts(), &mut out.buffers())
        .unwrap_err();
    assert_eq!(e.to_string(), "reset mask has 2 elements, expected 3");
    assert_eq!(out.bits(), before);
    assert!(vector.records().cloned().eq(records));
    // A bad start is the environment's configuration error.
    let mut bad = Draws::new(3, 0);
    bad.a_rsts[2] = 0.0;
    bad.rows();
    let e = vector
        .reset(&[false, false, true], &bad.starts(), &mut out.buffers())
        .unwrap_err();
    assert!(matches!(e, VectorError::Env(Error::Config(c)) if c.field == "a_rst"));
    let e = vector.episode(3).unwrap_err();
    assert_eq!(
        e.to_string(),
        "environment index 3 out of range (num_envs = 3)"
    );
}

/// `n` environments stepped together for `steps` steps (resets of the finished ones at the
/// next step) on a pool of `threads` threads: the buffers after every step.
fn batch_rollout(env: &Env, n: usize, steps: usize, threads: usize) -> Vec<Owned> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut vector = VectorEnv::new(env.clone(), n).unwrap();
        let mut out = Owned::new(env, n);
        let draws = Draws::new(n, 0);
        vector
            .reset(&vec![true; n], &draws.starts(), &mut out.buffers())
            .unwrap();
        let mut history = Vec::new();
        for t in 0..steps {
            let done = out.terminated.clone();
            let acts = actions(n, t, env.spec().act_dim);
            vector
                .step(&acts, &done, &draws.starts(), &mut out.buffers())
                .unwrap();
            let mut copy = Owned::new(env, n);
            copy.obs.copy_from_slice(&out.obs);
            copy.stats.copy_from_slice(&out.stats);
            copy.rewards.copy_from_slice(&out.rewards);
            copy.terminated.copy_from_slice(&out.terminated);
            history.push(copy);
        }
        history
    })
}

#[test]
fn a_batch_is_each_environment_alone_whatever_the_thread_count() {
    let env = Env::new(EnvOptions {
        config: Some(Overrides::from_values(&[
            ("train.count", toml::Value::Integer(2)),
            ("irregularity.kind", toml::Value::String("psd".into())),
        ])),
        speed_kmh: Some(SpeedOption::Range(150.0, 600.0)),
        ..EnvOptions::default()
    })
    .unwrap();
    let (n, steps) = (5, 40);
    let one = batch_rollout(&env, n, steps, 1);
    let three = batch_rollout(&env, n, steps, 3);
    for (x, y) in one.iter().zip(&three) {
        assert_eq!(x.bits(), y.bits());
    }
    // Environment i alone: a plain Env episode with the same start and actions.
    let (d, a) = (env.spec().observation.len(), env.spec().act_dim);
    let draws = Draws::new(n, 0);
    for i in 0..n {
        let mut ep = env.initial();
        env.reset(&mut ep, draws.starts().of(i)).unwrap();
        let (mut o, mut s) = (vec![0.0f32; d], vec![0.0; STATS]);
        for (t, row) in one.iter().enumerate() {
            let step = env.step(&mut ep, &action(i, t, a)).unwrap();
            env.observation(&ep, &mut o);
            env.stats(&ep, &mut s);
            assert!(same_bits(&o, &row.obs[i * d..(i + 1) * d], f32::to_bits));
            assert!(same_bits(
                &s,
                &row.stats[i * STATS..(i + 1) * STATS],
                f64::to_bits
            ));
            assert_eq!(step.reward.to_bits(), row.rewards[i].to_bits());
            assert!(!step.terminated);
        }
    }
}

#[test]
fn step_env_is_the_step_of_a_batch_of_one() {
    let env = psd_env();
    let a = env.spec().act_dim;
    let draws = Draws::new(1, 0);
    let (mut batch, mut single) = (
        VectorEnv::new(env.clone(), 1).unwrap(),
        VectorEnv::new(env.clone(), 1).unwrap(),
    );
    let (mut x, mut y) = (Owned::new(&env, 1), Owned::new(&env, 1));
    batch
        .reset(&[true], &draws.starts(), &mut x.buffers())
        .unwrap();
    single
        .reset(&[true], &draws.starts(), &mut y.buffers())
        .unwrap();
    for t in 0..30 {
        batch
            .step(
                &action(0, t, a),
                &[false],
                &draws.starts(),
                &mut x.buffers(),
            )
            .unwrap();
        let step = single
            .step_env(0, &action(0, t, a), &mut y.obs, &mut y.stats)
            .unwrap();
        (y.rewards[0], y.terminated[0]) = (step.reward, step.terminated);
        assert_eq!(x.bits(), y.bits());
    }
    let e = single
        .step_env(0, &[0.0], &mut y.obs, &mut y.stats)
        .unwrap_err();
    assert!(matches!(e, VectorError::Env(Error::Action(_))), "{e}");
    assert!(single
        .step_env(1, &[0.0; 2], &mut y.obs, &mut y.stats)
        .is_err());
}

#[test]
fn a_snapshot_is_restored_by_replay_and_checked_bit_for_bit() {
    let env = psd_env();
    let a = env.spec().act_dim;
    let n = 3;
    let mut vector = VectorEnv::new(env.clone(), n).unwrap();
    let mut out = Owned::new(&env, n);
    let draws = Draws::new(n, 0);
    // Environment 2 is never reset nor stepped: its rows are never written.
    vector
        .reset(&[true, true, false], &draws.starts(), &mut out.buffers())
        .unwrap();
    let mut acts = actions(n, 0, a);
    for t in 0..25 {
        acts = actions(n, t, a);
        vector
            .step(
                &acts,
                &[false, false, true],
                &draws.starts(),
                &mut out.buffers(),
            )
            .unwrap();
    }
    let records: Vec<Record> = vector.records().cloned().collect();
    let mut copy = VectorEnv::new(env.clone(), n).unwrap();
    copy.restore(&records, &out.obs, &out.stats).unwrap();
    assert!(copy.records().cloned().eq(records.iter().cloned()));
    // Both continue identically.
    let (mut x, mut y) = (Owned::new(&env, n), Owned::new(&env, n));
    vector
        .step(&acts, &[false; 3], &draws.starts(), &mut x.buffers())
        .unwrap();
    copy.step(&acts, &[false; 3], &draws.starts(), &mut y.buffers())
        .unwrap();
    assert_eq!(x.bits(), y.bits());
    // A snapshot whose buffers the replay does not give is refused, and nothing changes.
    let mut fresh = VectorEnv::new(env.clone(), n).unwrap();
    let mut obs = out.obs.clone();
    let d = env.spec().observation.len();
    obs[d + 3] = f32::from_bits(obs[d + 3].to_bits() ^ 1);
    let e = fresh.restore(&records, &obs, &out.stats).unwrap_err();
    assert_eq!(e, VectorError::Replay { index: 1 });
    let mut stats = out.stats.clone();
    stats[Stat::AVMax.index()] *= 1.0 + f64::EPSILON;
    let e = fresh.restore(&records, &out.obs, &stats).unwrap_err();
    assert_eq!(e, VectorError::Replay { index: 0 });
    assert!(fresh
        .records()
        .all(|r| r.start.is_none() && r.actions.is_empty()));
    let e = fresh
        .restore(&records[..2], &out.obs, &out.stats)
        .unwrap_err();
    assert_eq!(e.to_string(), "records has 2 elements, expected 3");
    let mut odd = records.clone();
    odd[0].actions.push(0.0);
    let e = fresh.restore(&odd, &out.obs, &out.stats).unwrap_err();
    assert!(matches!(e, VectorError::Env(Error::Config(c)) if c.field == "record.actions"));
}
