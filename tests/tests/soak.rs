//! Soak: 10^6 random environment steps of `maglev_env::rl` across the three control laws and
//! both action modes, on smooth and PSD guideways at speeds drawn from 100-600 km/h, with
//! actions that often leave [-1, 1] (clipped) and voltage corrections large enough to lose
//! levitation. Every observation must be finite and inside the observation space, every reward
//! and statistic finite, every step of a running episode must either run or end it, and
//! levitation losses must really occur (the paper law always loses it).

use maglev_env::params::Overrides;
use maglev_env::rl::{
    ActionMode, Env, EnvOptions, EpisodeStart, SpeedOption, Stat, A_RST, SPEED_KMH, STATS,
};
use maglev_env::{ControlLaw, IrregularityKind};
use std::time::Instant;

/// Environment steps in all (`MAGLEV_SOAK_STEPS` overrides it, for a quick look).
const TOTAL_STEPS: usize = 1_000_000;

fn total_steps() -> usize {
    std::env::var("MAGLEV_SOAK_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(TOTAL_STEPS)
}

/// SplitMix64: a small, seeded, dependency-free generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// An action component: mostly in [-1, 1], sometimes far outside it (clipped by the env).
    fn action(&mut self) -> f32 {
        match self.next() % 16 {
            0 => 1e30,
            1 => -1e30,
            2 => f32::MAX,
            3 => 0.0,
            _ => (self.uniform() * 2.4 - 1.2) as f32,
        }
    }
}

#[derive(Default, Debug)]
struct Tally {
    steps: usize,
    episodes: usize,
    lost: usize,
    not_converged: usize,
    complete: usize,
}

/// One soak case: law, action mode, PSD guideway, and whether the coil amplifier's 440 V limit
/// is lifted (with voltage corrections of up to 30 kV: how the `ems` law, which rejects any
/// correction within the amplifier's range, is driven to lose levitation).
type Case = (ControlLaw, ActionMode, bool, bool);

fn options((law, mode, psd, lifted): Case) -> EnvOptions {
    // Short trains and fewer modes and PSD components than the presets keep 10^6 steps (and
    // the thousands of episode resets, each drawing a new PSD table) within a minute.
    let mut entries = vec![
        ("train.count", toml::Value::Integer(3)),
        ("guideway.modes", toml::Value::Integer(8)),
        ("irregularity.components", toml::Value::Integer(64)),
    ];
    if lifted {
        entries.push(("control.v_max", toml::Value::Float(1e6)));
    }
    EnvOptions {
        law: Some(law),
        action_mode: mode,
        speed_kmh: Some(SpeedOption::Range(100.0, 600.0)),
        a_rst: SpeedOption::Range(0.05, 0.2),
        irregularity: Some(if psd {
            IrregularityKind::Psd
        } else {
            IrregularityKind::None
        }),
        // A voltage correction of up to 400 V against the 20 V nominal voltage can throw a
        // magnet off its gap: the soak must pass through losses of levitation.
        voltage_limit: if lifted { 3e4 } else { 400.0 },
        config: Some(Overrides::from_values(&entries)),
        ..EnvOptions::default()
    }
}

fn soak(options: EnvOptions, steps: usize, seed: u64) -> Tally {
    let env = Env::new(options).unwrap();
    let spec = env.spec();
    let (low, high) = (&spec.observation.low, &spec.observation.high);
    let (lo, hi) = spec.draw(&SPEED_KMH).range;
    let mut rng = Rng(seed);
    let mut ep = env.initial();
    let mut obs = vec![0.0f32; spec.observation.len()];
    let mut stats = [0.0f64; STATS];
    let mut action = vec![0.0f32; spec.act_dim];
    let mut tally = Tally::default();
    let mut running = false;
    while tally.steps < steps {
        if !running {
            let (a_lo, a_hi) = spec.draw(&A_RST).range;
            // Drawn in this order: speed, seed, a_rst, av_scale.
            let speed_kmh = lo + (hi - lo) * rng.uniform();
            let seed = rng.next();
            let a_rst = a_lo + (a_hi - a_lo) * rng.uniform();
            // The graded track's levels (used where the guideway is PSD).
            let av_scale = [0.0, 0.03, 0.3, 1.0][(rng.next() % 4) as usize];
            let start = EpisodeStart {
                seed,
                draws: [speed_kmh, a_rst, av_scale],
            };
            env.reset(&mut ep, start).unwrap();
            tally.episodes += 1;
            running = true;
        }
        // Held for a while (a new action with probability 1/8 per step), so that a voltage
        // correction acts long enough to move the magnets off their gap. (`is_multiple_of`
        // needs Rust 1.87; the project supports 1.80.)
        #[allow(clippy::manual_is_multiple_of)]
        let new_action = rng.next() % 8 == 0;
        if new_action || ep.steps() == 0 {
            action.iter_mut().for_each(|a| *a = rng.action());
        }
        let before = ep.steps();
        let step = env.step(&mut ep, &action).unwrap();
        tally.steps += 1;
        assert_eq!(ep.steps(), before + 1, "a running episode did not advance");
        env.observation(&ep, &mut obs);
        env.stats(&ep, &mut stats);
        for (j, x) in obs.iter().enumerate() {
            assert!(
                x.is_finite() && *x >= low[j] && *x <= high[j],
                "observation {j} = {x} outside [{}, {}] ({:?})",
                low[j],
                high[j],
                env.options()
            );
        }
        assert!(step.reward.is_finite() && step.reward <= 0.0, "{step:?}");
        for (s, stat) in stats.iter().zip(Stat::ALL) {
            assert!(s.is_finite(), "{stat:?} = {s}");
        }
        if step.terminated {
            running = false;
            match stats[Stat::Status.index()] as usize {
                0 => tally.complete += 1,
                1 => tally.lost += 1,
                _ => tally.not_converged += 1,
            }
        }
    }
    tally
}

#[test]
#[ignore = "slow: 10^6 environment steps (about 20 s of CPU in release, two threads)"]
fn a_million_random_steps_stay_finite_and_in_the_space() {
    let t = Instant::now();
    let laws = [
        ControlLaw::Paper,
        ControlLaw::GapFeedback,
        ControlLaw::Ems,
        ControlLaw::Lqr,
    ];
    let modes = [ActionMode::Gains, ActionMode::Voltage];
    let mut cases: Vec<Case> = Vec::new();
    for law in laws {
        for mode in modes {
            for psd in [false, true] {
                cases.push((law, mode, psd, false));
            }
        }
    }
    cases.push((ControlLaw::Ems, ActionMode::Voltage, false, true));
    cases.push((ControlLaw::Ems, ActionMode::Voltage, true, true));
    let total_wanted = total_steps();
    let per_case = total_wanted / cases.len() + 1;
    let results: Vec<_> = std::thread::scope(|s| {
        let workers: Vec<_> = cases
            .chunks(cases.len().div_ceil(2))
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .enumerate()
                        .map(|(i, &case)| {
                            let t = Instant::now();
                            let tally = soak(options(case), per_case, i as u64 + 1);
                            (case, tally, t.elapsed().as_secs_f64())
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let mut total = Tally::default();
    for ((law, mode, psd, lifted), tally, seconds) in &results {
        eprintln!("{law:?} {mode:?} psd={psd} lifted={lifted}: {tally:?} in {seconds:.1} s");
        total.steps += tally.steps;
        total.episodes += tally.episodes;
        total.lost += tally.lost;
        total.not_converged += tally.not_converged;
        total.complete += tally.complete;
        // The open-loop unstable paper law loses levitation whatever the action, gap-feedback
        // under held corrections of up to 400 V, and ems once the amplifier limit is lifted.
        let must_lose = *law == ControlLaw::Paper
            || (*law == ControlLaw::GapFeedback && *mode == ActionMode::Voltage)
            || *lifted;
        if must_lose {
            assert!(tally.lost > 0, "{law:?} {mode:?}: no loss of levitation");
        }
    }
    eprintln!("total: {total:?} in {:.1} s", t.elapsed().as_secs_f64());
    assert!(total.steps >= total_wanted);
    assert!(total.complete > 0 && total.lost > 100, "{total:?}");
}
