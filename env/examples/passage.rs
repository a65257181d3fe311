//! Print the summary of one preset run: `cargo run -p maglev-env --release --example passage -- resonance control.ki=5`.
use maglev_env::{Params, Simulation};

fn main() {
    let mut args = std::env::args().skip(1);
    let preset = args.next().unwrap_or_else(|| "resonance".into());
    let sets: Vec<String> = args.collect();
    match Params::load(&preset, None, &sets) {
        Ok(p) => {
            let t = std::time::Instant::now();
            let s = Simulation::from_params(&p).map(|mut sim| sim.run_to_end());
            println!("{:?} in {:?}", s, t.elapsed());
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    }
}
