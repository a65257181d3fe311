//! In-process time of one passage, the yardstick of `trainer simulate`'s process time:
//! `cargo run -p maglev-env --release --example passage_time -- 21 resonance train.speed_kmh=100 control.law=gap-feedback`
//! (repetitions, preset, overrides). Prints the median, minimum and maximum wall time (ms) of
//! (a) `maglev_env::simulate` (configuration to summary, no history, as `maglev_gym.simulate`)
//! and (b) the same with the history recorded and the ride comfort computed from it (what
//! `trainer simulate` does between parsing its arguments and printing), the two interleaved,
//! and (c) of (b), the ride comfort alone ([`maglev_env::History::comfort`]).
use maglev_env::{Params, Simulation};
use std::hint::black_box;
use std::time::Instant;

/// Median, minimum and maximum of `ms` (ms).
fn stats(ms: &mut [f64]) -> (f64, f64, f64) {
    ms.sort_by(f64::total_cmp);
    (ms[ms.len() / 2], ms[0], ms[ms.len() - 1])
}

fn main() {
    let mut args = std::env::args().skip(1);
    let reps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(21);
    let preset = args.next().unwrap_or_else(|| "resonance".into());
    let sets: Vec<String> = args.collect();
    let p = Params::load(&preset, None, &sets).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let (mut plain, mut recorded, mut comfort) = (Vec::new(), Vec::new(), Vec::new());
    // One warm-up of each, then `reps` counted pairs.
    for i in 0..=reps {
        let t = Instant::now();
        black_box(maglev_env::simulate(&p).expect("valid"));
        let a = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let mut sim = Simulation::from_params(&p).expect("valid");
        sim.record_history();
        black_box(sim.run_to_end());
        let b = t.elapsed().as_secs_f64() * 1e3;
        let history = sim.history().expect("recorded");
        let t = Instant::now();
        black_box(history.comfort(sim.model().newmark.dt));
        let c = t.elapsed().as_secs_f64() * 1e3;
        if i > 0 {
            plain.push(a);
            recorded.push(b);
            comfort.push(c);
        }
    }
    let steps = maglev_env::simulate(&p).expect("valid").steps;
    let (m, lo, hi) = stats(&mut plain);
    println!("passage ({steps} steps): median {m:.2} ms (min {lo:.2}, max {hi:.2}), {reps} runs");
    let (m, lo, hi) = stats(&mut recorded);
    println!("passage + history + comfort: median {m:.2} ms (min {lo:.2}, max {hi:.2})");
    let (m, lo, hi) = stats(&mut comfort);
    println!("of which the comfort: median {m:.2} ms (min {lo:.2}, max {hi:.2})");
}
