//! Fingerprints of a set of runs (summary without comfort, every history row, bit for bit),
//! one line per case: the check that a change of the stepper leaves every result unchanged.
//! `cargo run --release -p maglev-env --example fingerprint > before.txt`, change, run again,
//! `diff`. Also the RL vector env's observations and rewards over 300 steps.
use maglev_env::rl::{Buffers, Env, EnvOptions, Starts, VectorEnv, STATS};
use maglev_env::{Params, Simulation};

fn fnv(bits: impl Iterator<Item = u64>) -> u64 {
    let mut h = 0xcbf29ce484222325u64;
    for b in bits {
        for byte in b.to_le_bytes() {
            h ^= byte as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

fn main() {
    let cases: &[(&str, &[&str])] = &[
        ("resonance", &[]),
        ("resonance", &["train.speed_kmh=100"]),
        (
            "resonance",
            &["train.speed_kmh=100", "control.law=gap-feedback"],
        ),
        ("resonance", &["control.law=gap-feedback"]),
        ("resonance", &["control.law=lqr"]),
        ("resonance", &["control.law=paper"]),
        ("resonance", &["control.track_wavelength=40"]),
        ("resonance", &["vehicle.model=sprung-mass"]),
        ("resonance", &["vehicle.model=moving-force"]),
        (
            "resonance",
            &["irregularity.kind=psd", "irregularity.seed=3"],
        ),
        (
            "resonance",
            &[
                "irregularity.kind=psd",
                "control.law=lqr",
                "train.speed_kmh=200",
            ],
        ),
        (
            "resonance",
            &[
                "irregularity.kind=psd",
                "control.preview=map",
                "control.law=lqr",
            ],
        ),
        ("resonance", &["irregularity.kind=psd", "control.v_max=420"]),
        ("tr06", &[]),
        ("biggs", &[]),
    ];
    for (preset, sets) in cases {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let p = match Params::load(preset, None, &sets) {
            Ok(p) => p,
            Err(e) => {
                println!("{preset} {sets:?}: {e}");
                continue;
            }
        };
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.record_history();
        let mut s = sim.run_to_end();
        s.comfort = None;
        let h = fnv(sim.history().unwrap().data.iter().map(|x| x.to_bits()));
        let summary = fnv(format!("{s:?}").bytes().map(u64::from));
        println!(
            "{preset} {sets:?}: summary {summary:016x} history {h:016x} a_v_max {:e}",
            s.a_v_max
        );
    }
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let line = pool.install(|| {
            let env = Env::new(EnvOptions::default()).unwrap();
            let (d, a) = (env.spec().observation.len(), env.spec().act_dim);
            let num = 8;
            let mut vector = VectorEnv::new(env, num).unwrap();
            let (mut obs, mut stats) = (vec![0.0f32; num * d], vec![0.0; num * STATS]);
            let (mut rewards, mut terminated) = (vec![0.0; num], vec![false; num]);
            let speeds: Vec<f64> = (0..num).map(|i| 150.0 + 30.0 * i as f64).collect();
            let seeds: Vec<u64> = (0..num as u64).collect();
            let (a_rsts, av) = (vec![0.1; num], vec![1.0; num]);
            let starts = Starts {
                speeds_kmh: &speeds,
                seeds: &seeds,
                a_rsts: &a_rsts,
                av_scales: &av,
            };
            let mut b = Buffers {
                obs: &mut obs,
                stats: &mut stats,
                rewards: &mut rewards,
                terminated: &mut terminated,
            };
            vector.reset(&vec![true; num], &starts, &mut b).unwrap();
            let mut state = 12345u64;
            let mut mask = vec![false; num];
            let mut bits = Vec::new();
            for _ in 0..300 {
                let act: Vec<f32> = (0..num * a)
                    .map(|_| {
                        state = state
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
                    })
                    .collect();
                vector.step(&act, &mask, &starts, &mut b).unwrap();
                mask.copy_from_slice(b.terminated);
                bits.extend(b.obs.iter().map(|x| x.to_bits() as u64));
                bits.extend(b.rewards.iter().map(|x| x.to_bits()));
                bits.extend(b.stats.iter().map(|x| x.to_bits()));
            }
            format!(
                "vector env ({threads} threads): {:016x}",
                fnv(bits.into_iter())
            )
        });
        println!("{line}");
    }
}
