//! Fingerprints of a set of runs (summary without comfort, every history row, bit for bit),
//! one line per case: the check that a change of the stepper leaves every result unchanged.
//! `cargo run --release -p maglev-benchmarks --bin fingerprint > before.txt`, change, run again,
//! `diff`. Also the RL vector env's observations and rewards over 300 steps.
use maglev_benchmarks::{action_pool, VectorRun};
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
            let speeds = (0..8).map(|i| 150.0 + 30.0 * i as f64).collect();
            let mut run = VectorRun::new(speeds);
            let mut bits = Vec::new();
            for actions in action_pool(300, 8 * run.act_dim()) {
                run.step(Some(&actions));
                bits.extend(run.obs.iter().map(|x| x.to_bits() as u64));
                bits.extend(run.rewards.iter().map(|x| x.to_bits()));
                bits.extend(run.stats.iter().map(|x| x.to_bits()));
            }
            format!(
                "vector env ({threads} threads): {:016x}",
                fnv(bits.into_iter())
            )
        });
        println!("{line}");
    }
}
