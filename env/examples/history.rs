//! Print a decimated history: `cargo run -p maglev-env --release --example history -- resonance 100 control.ki=5`.
use maglev_env::{Params, Simulation};

fn main() {
    let mut args = std::env::args().skip(1);
    let preset = args.next().unwrap_or_else(|| "resonance".into());
    let every: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100);
    let sets: Vec<String> = args.collect();
    let p = Params::load(&preset, None, &sets).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let mut sim = Simulation::from_params(&p).expect("valid");
    let n = sim.model().count;
    println!("t u_mid gap_1 e_1 a_1 gap_N e_N a_N");
    while !sim.is_done() {
        sim.advance(every);
        println!(
            "{:.3} {:.5} {:.5} {:.3} {:.4} {:.5} {:.3} {:.4}",
            sim.time(),
            sim.mid_span_deflection(),
            sim.gap(0),
            sim.flux_error(0),
            sim.car_body_acceleration(0),
            sim.gap(n - 1),
            sim.flux_error(n - 1),
            sim.car_body_acceleration(n - 1)
        );
    }
    println!("{:?}", sim.summary().failure);
}
