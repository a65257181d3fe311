#![allow(clippy::needless_range_loop)]
//! The `lqr` reference law (`docs/model.md` 5.9) in time-domain runs: the `resonance` preset on
//! the smooth and the printed-Av PSD guideway, integral action (the coil amplifier under it:
//! `control.rs`, `lqr_respects_the_amplifier_limit`). The design
//! (Riccati, closed loop, the frontier in the body weight) is tested in `env/src/control/lqr.rs`.

use maglev_env::{ControlLaw, IrregularityKind, Params, Simulation, Status};

fn lqr() -> Params {
    let mut p = Params::resonance();
    p.control.law = ControlLaw::Lqr;
    p
}

/// Status ok and every gap within (0.3, 1.7) h0 (the requirement of `docs/model.md` 5.7), at
/// 100..600 km/h on the smooth guideway and on the printed-Av PSD guideway (seeds 1001-1003),
/// with the default weights and the 440 V amplifier.
#[test]
fn lqr_keeps_the_gap_band_smooth_and_psd() {
    let h0 = lqr().vehicle.h0;
    for kmh in [100.0, 200.0, 300.0, 400.0, 500.0, 600.0] {
        for seed in [None, Some(1001), Some(1002), Some(1003)] {
            let mut p = lqr();
            p.train.speed_kmh = kmh;
            if let Some(seed) = seed {
                p.irregularity.kind = IrregularityKind::Psd;
                p.irregularity.seed = seed;
            }
            let s = maglev_env::simulate(&p).unwrap();
            let (lo, hi) = (s.gap_min.unwrap() / h0, s.gap_max.unwrap() / h0);
            eprintln!(
                "{kmh} km/h, seed {seed:?}: a_v,max {:.4}, gap {lo:.3}..{hi:.3} h0, V {:.0}, \
                 saturated {:.4}",
                s.a_v_max,
                s.v_max_used.unwrap(),
                s.saturated_fraction
            );
            assert_eq!(
                s.status,
                Status::Ok,
                "{kmh} km/h, {seed:?}: {:?}",
                s.failure
            );
            assert!(lo > 0.3 && hi < 1.7, "{kmh} km/h, {seed:?}: {lo}..{hi}");
            assert!(s.a_v_max.is_finite() && s.a_v_max > 0.0);
        }
    }
}

/// Integral action: one vehicle, off the span after 0.3 s, gets a constant 10 V voltage
/// disturbance at t = 0.5 s (`set_voltage_correction`); 3.5 s later the gap is back at h0
/// within 1e-3 h0 (the slowest closed-loop roots are the car body's, -0.8 1/s, and the
/// integrator's, -10 1/s; measured 1.5e-5 h0), while at the peak of the transient the
/// disturbance moved the gap by more than 1e-3 h0 (measured 2.4e-3 h0), so the check can fail:
/// without integral action the gap would stay off by about that much.
#[test]
fn lqr_gap_returns_to_h0() {
    let mut p = lqr();
    p.train.count = 1;
    p.solver.t_end = Some(4.0);
    let h0 = p.vehicle.h0;
    let mut sim = Simulation::from_params(&p).unwrap();
    sim.advance(500);
    assert!(!sim.on_span(0));
    sim.set_voltage_correction(&[10.0]).unwrap();
    let mut peak = 0.0f64;
    while !sim.is_done() {
        sim.step();
        peak = peak.max((sim.gap(0) - h0).abs());
    }
    assert_eq!(sim.status(), Status::Ok);
    let end = (sim.gap(0) - h0).abs();
    eprintln!("peak {:.3e} h0, end {:.3e} h0", peak / h0, end / h0);
    assert!(peak > 1e-3 * h0, "{peak}");
    assert!(end < 1e-3 * h0, "{end}");
}

/// Gain changes under `lqr` (the RL agent's action) change nothing: the law does not use Kp,
/// Ki, so a run with `set_gains` every 10 ms ends within the solver tolerance of one without
/// (the accelerations are re-derived at each change: round-off only; 1e-9 relative on
/// a_v,max), and the coil voltage does not jump at a change.
#[test]
fn lqr_ignores_pi_gain_changes() {
    let p = lqr();
    let plain = maglev_env::simulate(&p).unwrap();
    let mut sim = Simulation::from_params(&p).unwrap();
    let mut x = 0.0f64;
    while !sim.is_done() {
        sim.advance(10);
        x += 1.0;
        let before = sim.voltage(0);
        sim.set_gains(0.1 + 0.05 * x.sin().abs(), 1.0 + x.cos().abs())
            .unwrap();
        assert!((sim.voltage(0) - before).abs() < 1e-9);
    }
    let s = sim.summary();
    assert_eq!(s.status, Status::Ok);
    assert!(
        (s.a_v_max / plain.a_v_max - 1.0).abs() < 1e-9,
        "{} vs {}",
        s.a_v_max,
        plain.a_v_max
    );
}
