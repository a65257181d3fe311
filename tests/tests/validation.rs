#![allow(clippy::needless_range_loop)]
//! Physics validation of maglev-env (issue "simulation core", items 1-7).
//!
//! Each test compares the simulator with something independent of it: a closed form, a second
//! integrator written here, the paper's reported behaviour, or itself under refinement.

use maglev_env::guideway::Guideway;
use maglev_env::params::kp_from_zeta;
use maglev_env::{
    stability, ControlLaw, Controller, IrregularityKind, Params, Simulation, Status, VehicleModel,
};
use maglev_validation::fryba_mid_span;
use std::f64::consts::PI;

fn run(p: &Params) -> maglev_env::Summary {
    Simulation::from_params(p)
        .expect("valid params")
        .run_to_end()
}

fn with_gains(mut p: Params, ki: f64) -> Params {
    p.control.ki = ki;
    p.control.kp = Some(kp_from_zeta(0.4, p.gamma0_inductance(), ki));
    p
}

/// 1. Table 1: f1 = 4.0 Hz, v_res = f1 d = 360 km/h, and a speed sweep of the resonance
///    preset peaks at 360 km/h in a_g,max.
#[test]
fn resonance_sweep_peaks_at_360_kmh() {
    let p = Params::resonance();
    let f1 = Guideway::new(&p.guideway).fundamental_hz();
    assert!((f1 - 4.0).abs() < 0.01, "f1 = {f1} Hz");
    assert!((f1 * p.train.spacing * 3.6 - 360.0).abs() < 1.0);
    let mut best = (0.0, 0.0);
    for speed in (300..=420).step_by(10) {
        let mut q = p.clone();
        q.train.speed_kmh = speed as f64;
        let s = run(&q);
        assert_eq!(s.status, Status::Ok, "{speed} km/h");
        if s.a_g_max > best.1 {
            best = (speed as f64, s.a_g_max);
        }
    }
    assert_eq!(best.0, 360.0, "a_g,max peaks at {} km/h", best.0);
}

/// 2. A constant force crossing the undamped beam: the mid-span deflection history within 1 %
///    of the maximum of Fryba's closed form for alpha = 0.1, 0.5 and 1. The 1 % budget covers
///    the truncation to 16 modes (< 1e-4 of the static term) and the Newmark period error
///    (w1 dt)^2 / 12 < 1e-5 at dt = 2e-4 s.
#[test]
fn moving_force_matches_fryba() {
    for alpha in [0.1, 0.5, 1.0] {
        let mut p = Params::resonance();
        p.vehicle.model = VehicleModel::MovingForce;
        p.guideway.damping = 0.0;
        p.train.count = 1;
        let g = Guideway::new(&p.guideway);
        let w1 = g.omega(1);
        let speed = alpha * w1 * p.guideway.length / PI;
        p.train.speed_kmh = speed * 3.6;
        p.solver.dt = 2e-4;
        p.solver.t_end = Some(p.guideway.length / speed);
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.record_history();
        assert_eq!(sim.run_to_end().status, Status::Ok);
        let h = sim.history().unwrap();
        let (t, u) = (h.column("t").unwrap(), h.column("u_mid").unwrap());
        let exact: Vec<f64> = t
            .iter()
            .map(|&t| fryba_mid_span(p.p0(), p.guideway.length, p.guideway.ei, w1, alpha, t, 400))
            .collect();
        let peak = exact.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = u
            .iter()
            .zip(&exact)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            err < 0.01 * peak,
            "alpha = {alpha}: max error {err:e} vs peak {peak:e}"
        );
    }
}

/// The sprung-mass benchmark by an independent integrator: classical RK4 on the first-order
/// form of the same modal equations (q_n, q_n', y2, y2'), with a step 20x smaller.
fn sprung_mass_rk4(p: &Params, dt: f64) -> (f64, f64) {
    let g = Guideway::new(&p.guideway);
    let modes = g.modes();
    let (l, m, v) = (p.guideway.length, p.guideway.mass, p.speed());
    let (m2, kv, p0) = (p.vehicle.m2, p.vehicle.kv, p.p0());
    let n_state = 2 * modes + 2;
    let deriv = |t: f64, s: &[f64], ds: &mut [f64]| {
        let x = v * t;
        let w: f64 = (0..modes)
            .map(|n| s[n] * ((n + 1) as f64 * PI * x / l).sin())
            .sum();
        let spring = kv * (s[2 * modes] - w);
        let force = p0 + spring;
        for n in 0..modes {
            let phi = ((n + 1) as f64 * PI * x / l).sin();
            ds[n] = s[modes + n];
            ds[modes + n] = (2.0 / l * force * phi - g.stiffness[n] * s[n]) / m;
        }
        ds[2 * modes] = s[2 * modes + 1];
        ds[2 * modes + 1] = -spring / m2;
    };
    let mut s = vec![0.0; n_state];
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; n_state],
        vec![0.0; n_state],
        vec![0.0; n_state],
        vec![0.0; n_state],
        vec![0.0; n_state],
    );
    let steps = (l / v / dt).round() as usize;
    let (mut u_max, mut a_max) = (0.0f64, 0.0f64);
    for i in 0..steps {
        let t = i as f64 * dt;
        deriv(t, &s, &mut k1);
        for j in 0..n_state {
            tmp[j] = s[j] + 0.5 * dt * k1[j];
        }
        deriv(t + 0.5 * dt, &tmp, &mut k2);
        for j in 0..n_state {
            tmp[j] = s[j] + 0.5 * dt * k2[j];
        }
        deriv(t + 0.5 * dt, &tmp, &mut k3);
        for j in 0..n_state {
            tmp[j] = s[j] + dt * k3[j];
        }
        deriv(t + dt, &tmp, &mut k4);
        for j in 0..n_state {
            s[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        deriv(t + dt, &s, &mut k1);
        u_max = u_max.max(g.mid_span(0, &s[..modes]).abs());
        a_max = a_max.max(k1[2 * modes + 1].abs());
    }
    (u_max, a_max)
}

/// 3. The Biggs sprung-mass benchmark: max mid-span deflection and sprung-mass acceleration
///    during the crossing agree with the RK4 solution within 1 % (Newmark at dt = 1e-4 s has a
///    period error below 1e-4 for the modes that carry the response).
#[test]
fn sprung_mass_matches_independent_rk4() {
    let mut p = Params::biggs();
    p.guideway.modes = 4;
    p.solver.dt = 1e-4;
    p.solver.t_end = Some(p.guideway.length / p.speed());
    let s = run(&p);
    assert_eq!(s.status, Status::Ok);
    let (u_ref, a_ref) = sprung_mass_rk4(&p, 5e-6);
    assert!(
        (s.u_mid_max / u_ref - 1.0).abs() < 0.01,
        "u_mid,max {} vs {}",
        s.u_mid_max,
        u_ref
    );
    assert!(
        (s.a_v_max / a_ref - 1.0).abs() < 0.01,
        "a_v,max {} vs {}",
        s.a_v_max,
        a_ref
    );
    // The textbook magnitude: a few millimetres of deflection under 56 kN.
    assert!(u_ref > 1e-3 && u_ref < 1e-2, "u_ref = {u_ref}");
}

/// 4a. The `paper` law: positive real eigenvalue (about 5 1/s) and levitation lost in the
///     Section 5.2 run within about 0.7 s.
#[test]
fn paper_law_diverges() {
    let mut p = Params::resonance();
    p.control.law = ControlLaw::Paper;
    p.control.kp = Some(0.24);
    let r = stability(&p, &Controller::new(&p));
    assert!(!r.stable);
    assert!(r.roots[0].im.abs() < 1e-9 && (r.roots[0].re - 5.0).abs() < 0.1);
    let s = run(&p);
    assert_eq!(s.status, Status::LevitationLost);
    let f = s.failure.expect("failure recorded");
    assert!(f.time > 0.3 && f.time < 1.0, "lost at {} s", f.time);
    assert!(s.a_v_max.is_finite() && s.a_g_max.is_finite() && s.gap_min.unwrap().is_finite());
}

/// 4b. `gap-feedback`: stable over the whole gain grid, and the grid's corner runs finish ok.
#[test]
fn gap_feedback_grid_corners_finish_ok() {
    for ki in [0.25, 10.0] {
        let p = with_gains(Params::resonance(), ki);
        assert!(stability(&p, &Controller::new(&p)).stable);
        for speed in [100.0, 600.0] {
            let mut q = p.clone();
            q.train.speed_kmh = speed;
            let s = run(&q);
            assert_eq!(
                s.status,
                Status::Ok,
                "Ki = {ki}, {speed} km/h: {:?}",
                s.failure
            );
        }
    }
}

/// 5. Convergence at resonance: halving dt changes a_v,max by less than 2 % and doubling the
///    modes (16 -> 32) by less than 1 %. Newmark's error is O(dt^2) in the car-body response
///    (about 1.4 Hz here, ω dt ~ 0.01): the budget is dominated by the higher guideway modes.
#[test]
fn refinement_changes_little() {
    let base = run(&Params::resonance());
    let mut fine = Params::resonance();
    fine.solver.dt = 5e-4;
    let fine = run(&fine);
    let mut modes = Params::resonance();
    modes.guideway.modes = 32;
    let modes = run(&modes);
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    assert!(
        rel(fine.a_v_max, base.a_v_max) < 0.02,
        "dt: {} vs {}",
        fine.a_v_max,
        base.a_v_max
    );
    assert!(
        rel(modes.a_v_max, base.a_v_max) < 0.01,
        "modes: {} vs {}",
        modes.a_v_max,
        base.a_v_max
    );
    let mut tight = Params::resonance();
    tight.solver.tolerance = 1e-8;
    let tight = run(&tight);
    assert!(
        rel(tight.a_v_max, base.a_v_max) < 1e-3,
        "tolerance: {} vs {}",
        tight.a_v_max,
        base.a_v_max
    );
}

/// 6. Same seed, same result to the bit; different seeds, different irregularity.
///
/// Av is lowered 100x: at the printed Av the gap-feedback defaults lose levitation on the
/// PSD guideway (`docs/model.md`, section 6).
#[test]
fn seeds_are_deterministic() {
    let mut p = Params::resonance();
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.av = 1.5e-9;
    p.irregularity.seed = 11;
    let a = run(&p);
    let b = run(&p);
    assert_eq!(a.a_v_max.to_bits(), b.a_v_max.to_bits());
    assert_eq!(a.a_g_max.to_bits(), b.a_g_max.to_bits());
    assert_eq!(a.gap_min.unwrap().to_bits(), b.gap_min.unwrap().to_bits());
    p.irregularity.seed = 12;
    let c = run(&p);
    assert_ne!(a.a_v_max, c.a_v_max);
    assert_eq!(c.status, Status::Ok);
}

/// 7. The paper's findings under gap-feedback at resonance: the last vehicle's acceleration
///    exceeds the first's, and larger PI gains give smaller a_v,max (Section 5.2's two pairs and
///    the ends of the grid).
#[test]
fn paper_qualitative_findings() {
    let mut base = Params::resonance();
    base.control.law = ControlLaw::GapFeedback;
    base.control.v_max = 1e6;
    let mut low = base.clone();
    low.control.ki = 0.56;
    low.control.kp = Some(0.12);
    let mut high = base.clone();
    high.control.ki = 2.28;
    high.control.kp = Some(0.24);
    let (low, high) = (run(&low), run(&high));
    assert!(
        high.a_v_max_last > high.a_v_max_first,
        "{} vs {}",
        high.a_v_max_last,
        high.a_v_max_first
    );
    assert!(low.a_v_max_last > low.a_v_max_first);
    assert!(
        high.a_v_max < low.a_v_max,
        "{} vs {}",
        high.a_v_max,
        low.a_v_max
    );
    let a_lo = run(&with_gains(base.clone(), 0.25)).a_v_max;
    let a_hi = run(&with_gains(base, 10.0)).a_v_max;
    assert!(a_hi < a_lo, "{a_hi} vs {a_lo}");
}

/// Gains changing mid-run do not kick the voltage (bumpless transfer of the velocity form): the
/// voltage change over the step after the change is of the size of the steps of the new loop
/// that follow (`ems` re-derives its outer gains from (Kp, Ki), so a stiffer loop moves V faster
/// from then on; that is not a kick) and, for `gap-feedback`, of the steps before it. Against a
/// twin that keeps the old gains, the change must show over that step and 100 steps later (else
/// the check above would pass for a gain change that does nothing).
#[test]
fn gain_change_is_bumpless() {
    let mut gap_feedback = Params::resonance();
    gap_feedback.control.law = ControlLaw::GapFeedback;
    for (p, kp, ki) in [
        (gap_feedback, 0.51, 10.0),
        (Params::resonance(), 0.27, 2.8),
        (Params::resonance(), 0.51, 10.0),
    ] {
        bumpless(&p, kp, ki);
    }
}

/// The largest |V change| of vehicle 0 over `n` steps.
fn largest_voltage_step(sim: &mut Simulation, n: usize) -> f64 {
    let mut largest = 0.0f64;
    let mut v_prev = sim.voltage(0);
    for _ in 0..n {
        sim.step();
        let v = sim.voltage(0);
        largest = largest.max((v - v_prev).abs());
        v_prev = v;
    }
    largest
}

fn bumpless(p: &Params, kp: f64, ki: f64) {
    let mut sim = Simulation::from_params(p).unwrap();
    sim.advance(1000);
    let before = largest_voltage_step(&mut sim, 20);
    let v0 = sim.voltage(0);
    let mut twin = sim.clone();
    sim.set_gains(kp, ki).unwrap();
    sim.step();
    twin.step();
    let jump = (sim.voltage(0) - v0).abs();
    let first = (sim.voltage(0) - twin.voltage(0)).abs();
    let after = largest_voltage_step(&mut sim, 20);
    sim.advance(80);
    twin.advance(100);
    let later = (sim.voltage(0) - twin.voltage(0)).abs();
    let typical = if p.control.law == ControlLaw::Ems {
        after
    } else {
        before
    };
    assert!(
        jump < 5.0 * typical.max(1e-6),
        "{:?}: jump {jump} vs typical step change {typical} (before {before}, after {after})",
        p.control.law
    );
    assert!(
        first > 0.0 && later > 1e-6,
        "{:?}: the new gains change V by {first} over the first step, {later} 100 steps later",
        p.control.law
    );
}

/// A voltage correction dV changes the coil current through the inductance, continuously and
/// in its own direction: the coil equation V = R0 i + Gamma0 d(i/h)/dt makes the flux rate jump
/// by dV / Gamma0, so one step later the current differs from that of a twin without the
/// correction by h dV dt / Gamma0 (1.22 mA for 50 V at h = 10 mm, dt = 0.1 ms, Gamma0 =
/// 0.041 H m). What else moves it is first order in dt relative to that: the resistance (time
/// constant Gamma0 / (R0 h) = 5 s), the loop's own reaction within the step (the `ems` outer
/// loop's gap-rate and accelerometer terms take 15 % off at dt = 1 ms, hence the 0.1 ms step
/// here) and the gap's change (second order). Measured: 1.7 % under `ems`, 0.04 % under
/// `gap-feedback` and `paper`; the tolerance is 3 %, where the earlier check allowed 0.5 A (40x
/// the effect at dt = 1 ms) of either sign.
#[test]
fn voltage_correction_keeps_current_continuous() {
    for law in [ControlLaw::Ems, ControlLaw::GapFeedback, ControlLaw::Paper] {
        let mut p = Params::resonance();
        p.control.law = law;
        p.solver.dt = 1e-4;
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.advance(2000);
        let mut twin = sim.clone();
        let n = sim.model().count;
        let (dv, dt, gamma0) = (50.0, p.solver.dt, p.gamma0_inductance());
        let h = sim.gap(0);
        sim.set_voltage_correction(&vec![dv; n]).unwrap();
        sim.step();
        twin.step();
        let di = sim.current(0) - twin.current(0);
        let expected = h * dv * dt / gamma0;
        assert!(
            (di - expected).abs() <= 0.03 * expected,
            "{law:?}: current moved by {di} A, the coil equation gives {expected} A"
        );
        assert!(sim.set_voltage_correction(&[1.0]).is_err());
        assert!(sim.set_voltage_correction(&vec![f64::NAN; n]).is_err());
    }
}
