#![allow(clippy::needless_range_loop)]
//! The `ems` default law, the coil amplifier and ride comfort (issue "Levitation control that
//! survives the paper's irregular guideway").
//!
//! Stability is checked on the linearised vehicle (an eigenvalue problem independent of the
//! stepper); the amplifier and the irregular guideway in time-domain runs.

use maglev_env::params::kp_from_zeta;
use maglev_env::{stability, ControlLaw, Controller, IrregularityKind, Params, Simulation, Status};

/// Every root in the left half plane (no zero root), every levitation mode damped at least 0.2,
/// the car-body mode at least as much as by its passive suspension alone.
fn assert_meets_stability_requirements(p: &Params) {
    let r = stability(p, &Controller::new(p));
    let tag = format!("Kp = {:.4}, Ki = {}", p.kp(), p.control.ki);
    assert!(!r.structural_zero_root, "{tag}");
    assert!(
        r.stable && r.max_real_part < 0.0,
        "{tag}: {}",
        r.max_real_part
    );
    assert!(
        r.roots.iter().all(|z| z.re.hypot(z.im) > 1e-3),
        "{tag}: zero root"
    );
    assert!(
        r.levitation_damping >= 0.2,
        "{tag}: {}",
        r.levitation_damping
    );
    assert!(
        r.body_damping >= r.passive_body_damping,
        "{tag}: {} < {}",
        r.body_damping,
        r.passive_body_damping
    );
}

#[test]
fn ems_is_stable_over_the_learning_grid_and_tr06() {
    let base = Params::resonance();
    assert_eq!(base.control.law, ControlLaw::Ems);
    assert!(
        (base.vehicle.cv / (2.0 * (base.vehicle.kv * base.vehicle.m2).sqrt()) - 0.137).abs() < 1e-3
    );
    for j in 1..=40 {
        let mut p = base.clone();
        p.control.ki = 0.25 * j as f64;
        p.control.kp = Some(kp_from_zeta(0.4, p.gamma0_inductance(), p.control.ki));
        assert_meets_stability_requirements(&p);
    }
    for (ki, kp) in [(6.0, 0.01), (6.0, 0.03), (7.0, 0.01)] {
        let mut p = Params::tr06();
        p.control.ki = ki;
        p.control.kp = Some(kp);
        assert_meets_stability_requirements(&p);
    }
}

/// Eq. 8: V = R0 h gamma - Gamma0 e'. A +dV correction must raise `voltage()` by exactly dV.
#[test]
fn voltage_follows_eq8_sign() {
    let mut sim = Simulation::from_params(&Params::resonance()).unwrap();
    let p = sim.model().params.clone();
    assert!(
        (sim.voltage(0) - p.vehicle.r0 * p.vehicle.i0).abs() < 1e-12,
        "R0 i0 at rest"
    );
    sim.advance(500);
    let n = sim.model().count;
    let before: Vec<f64> = (0..n).map(|k| sim.voltage(k)).collect();
    sim.set_voltage_correction(&vec![7.5; n]).unwrap();
    for k in 0..n {
        let d = sim.voltage(k) - before[k];
        assert!((d - 7.5).abs() < 1e-9, "vehicle {k}: {d}");
    }
}

/// The amplifier under the law of `p`: with V_max = 120 V on the printed-Av guideway (seed 3)
/// |V| never exceeds it, the limit is reached and left again (anti-windup and bumpless
/// release), `saturated_fraction` reports it and the run ends ok; a limit too low to hold the
/// gap (21 V) ends `levitation_lost` with finite outputs, never NaN.
fn check_amplifier_limit(mut p: Params) {
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = 3;
    p.control.v_max = 120.0;
    let mut sim = Simulation::from_params(&p).unwrap();
    let n = sim.model().count;
    let (mut peak, mut entered, mut left) = (0.0f64, false, false);
    let mut was = vec![false; n];
    while !sim.is_done() {
        sim.step();
        for k in 0..n {
            peak = peak.max(sim.voltage(k).abs());
            let now = sim.is_saturated(k);
            entered |= now && !was[k];
            left |= was[k] && !now;
            was[k] = now;
        }
    }
    let s = sim.summary();
    assert!(peak <= 120.0 + 1e-9, "{peak}");
    assert!(entered && left, "the limit must be reached and released");
    assert!(s.saturated_fraction > 0.0 && s.saturated_fraction < 0.5);
    assert!((s.v_max_used.unwrap() - peak).abs() < 1e-9);
    assert_eq!(s.status, Status::Ok, "{:?}", s.failure);

    p.control.v_max = 21.0;
    let s = maglev_env::simulate(&p).unwrap();
    assert_eq!(s.status, Status::LevitationLost);
    assert!(s.a_v_max.is_finite() && s.v_max_used.unwrap() <= 21.0 + 1e-9);
}

/// The amplifier under `ems` (the default, at 360 km/h).
#[test]
fn amplifier_limit_is_respected() {
    check_amplifier_limit(Params::resonance());
}

/// The amplifier under `lqr` (`docs/model.md` 5.9), at 500 km/h.
#[test]
fn lqr_respects_the_amplifier_limit() {
    let mut p = Params::resonance();
    p.control.law = ControlLaw::Lqr;
    p.train.speed_kmh = 500.0;
    check_amplifier_limit(p);
}

/// The limit lifted, `gap-feedback` is the earlier default law: at resonance it asks for about
/// 204 V, under the 440 V limit, so the limit never acts and the run is bit-identical with and
/// without it; a_v,max is the value pinned before the amplifier existed (0.20540035676962556
/// m/s^2, with the zero-increment predictor), within 1e-7 relative: the extrapolating predictor
/// (docs/model.md 7) moves results only within the solver tolerance.
#[test]
fn gap_feedback_without_limit_is_unchanged() {
    let mut p = Params::resonance();
    p.control.law = ControlLaw::GapFeedback;
    let limited = maglev_env::simulate(&p).unwrap();
    p.control.v_max = 1e6;
    let s = maglev_env::simulate(&p).unwrap();
    assert!(s.v_max_used.unwrap() < 440.0, "{:?}", s.v_max_used);
    assert_eq!(s.a_v_max.to_bits(), limited.a_v_max.to_bits());
    assert_eq!(s.saturated_fraction, 0.0);
    let pinned = 0.205_400_356_769_625_56f64;
    assert!(
        (s.a_v_max / pinned - 1.0).abs() < 1e-7,
        "{} vs {pinned}",
        s.a_v_max
    );
}

/// The magnets' electrical energy sum_k int V_k i_k dt equals, by the coil equation
/// V = R0 i + Gamma0 gamma' (Eq. 7-8, gamma = i / h), the resistive loss int R0 i^2 dt plus the
/// flux work Gamma0 int i dgamma. The second is computed here independently of the stepper's
/// voltage, from the recorded gaps and flux errors alone (i = h (gamma0 - e)), by the
/// trapezoidal rule; both sides carry an O(dt^2) quadrature error, within 1e-3 of the energy
/// (measured 1.2e-6 smooth, 5.8e-5 on the PSD guideway with the amplifier reached). Checked on the smooth guideway, on the PSD guideway with the amplifier
/// reached, and with voltage corrections stepping the coil every 10 ms. At rest a magnet takes
/// R0 i0^2, and the voltage deviates from R0 i0 by nothing.
#[test]
fn magnet_energy_balances_the_coil_equation() {
    let base = Params::resonance();
    let fresh = Simulation::from_params(&base).unwrap().summary();
    assert_eq!(fresh.energy_j, Some(0.0));
    assert!(fresh.v_rms_dev.unwrap() < 1e-9, "{:?}", fresh.v_rms_dev);
    let (r0, i0, n) = (base.vehicle.r0, base.vehicle.i0, base.train.count as f64);
    let mut one = Simulation::from_params(&base).unwrap();
    one.step();
    let e1 = one.summary().energy_j.unwrap();
    let rest = n * r0 * i0 * i0 * base.solver.dt;
    assert!(
        (e1 / rest - 1.0).abs() < 1e-3,
        "first step {e1} J vs {rest} J at rest"
    );

    let mut psd = base.clone();
    psd.irregularity.kind = IrregularityKind::Psd;
    psd.control.v_max = 120.0;
    for (what, p, volts) in [
        ("smooth", base.clone(), false),
        ("psd, amplifier at 120 V", psd, false),
        ("voltage corrections", base.clone(), true),
    ] {
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.record_history();
        let mut x = 0.0f64;
        while !sim.is_done() {
            sim.advance(10);
            if volts {
                x += 0.7;
                let v: Vec<f64> = (0..12).map(|k| 25.0 * (x + k as f64).sin()).collect();
                sim.set_voltage_correction(&v).unwrap();
            }
        }
        let s = sim.summary();
        assert_eq!(s.status, Status::Ok, "{what}: {:?}", s.failure);
        let h = sim.history().unwrap();
        let v = &sim.model().vehicle;
        let t = h.column("t").unwrap();
        let mut balance = 0.0;
        for k in 1..=sim.model().count {
            let gap = h.column(&format!("gap_{k}")).unwrap();
            let e = h.column(&format!("flux_error_{k}")).unwrap();
            let gamma: Vec<f64> = e.iter().map(|e| v.gamma0 - e).collect();
            let i: Vec<f64> = gap.iter().zip(&gamma).map(|(h, g)| h * g).collect();
            // The window only: the energy is counted from t = 0 (the run-in's rows come first).
            for j in h.window_start + 1..t.len() {
                let dt = t[j] - t[j - 1];
                balance += 0.5 * dt * v.r0 * (i[j] * i[j] + i[j - 1] * i[j - 1])
                    + v.inductance * 0.5 * (i[j] + i[j - 1]) * (gamma[j] - gamma[j - 1]);
            }
        }
        let energy = s.energy_j.unwrap();
        assert!(
            (energy / balance - 1.0).abs() < 1e-3,
            "{what}: energy {energy} J vs coil balance {balance} J"
        );
        let passage = n * r0 * i0 * i0 * s.t_end;
        assert!(
            energy > 0.5 * passage && energy < 2.0 * passage,
            "{what}: {energy} J"
        );
        assert!(s.v_rms_dev.unwrap() > 0.0);
        eprintln!(
            "{what}: energy {energy:.3} J, coil balance {balance:.3} J ({:.2e}), at rest {passage:.3} J, v_rms_dev {:.3} V",
            energy / balance - 1.0,
            s.v_rms_dev.unwrap()
        );
    }
    let mut mf = base.clone();
    mf.vehicle.model = maglev_env::VehicleModel::MovingForce;
    let s = maglev_env::simulate(&mf).unwrap();
    assert_eq!((s.energy_j, s.v_rms_dev), (None, None));
}

/// The paper's start (`train.run_in = 0`): vehicles start in equilibrium on the profile,
/// every gap is h0 and no gap rate at t = 0.
#[test]
fn vehicles_start_in_equilibrium_on_the_profile() {
    let mut p = Params::resonance();
    p.irregularity.kind = IrregularityKind::Psd;
    p.train.run_in = 0.0;
    let sim = Simulation::from_params(&p).unwrap();
    for k in 0..sim.model().count {
        assert!(
            (sim.gap(k) - p.vehicle.h0).abs() < 1e-15,
            "vehicle {k}: {}",
            sim.gap(k)
        );
        let (u, ud, udd) = sim.vehicle_state(k);
        assert!(
            u[0] != 0.0 && ud[0] != 0.0,
            "the profile is rough under vehicle {k}"
        );
        assert!(
            udd[1].abs() < 1e-12,
            "no start-up acceleration of the car body"
        );
    }
}

/// One run of the irregular-guideway grid: (status ok, smallest and largest gap over h0).
fn irregular_run(preset: &str, kmh: f64, ki: f64, seed: u64, omega_r: f64) -> (Status, f64, f64) {
    let mut p = Params::preset(preset).unwrap();
    p.train.speed_kmh = kmh;
    p.control.ki = ki;
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = seed;
    p.irregularity.omega_r = omega_r;
    let s = maglev_env::simulate(&p).unwrap();
    let h0 = p.vehicle.h0;
    (
        s.status,
        s.gap_min.unwrap_or(0.0) / h0,
        s.gap_max.unwrap_or(f64::INFINITY) / h0,
    )
}

fn assert_within(preset: &str, kmh: f64, ki: f64, seed: u64, omega_r: f64) {
    let (status, lo, hi) = irregular_run(preset, kmh, ki, seed, omega_r);
    assert!(
        status == Status::Ok && lo > 0.3 && hi < 1.7,
        "{preset} {kmh} km/h Ki {ki} seed {seed} Omega_r {omega_r}: {status:?}, gap {lo:.3}..{hi:.3} h0"
    );
}

/// The paper's guideway (printed Av, Omega_c; Omega_r printed and 0.0206): a sample of the
/// grid where the requirement holds (`docs/findings.md` 3 gives the whole grid).
#[test]
fn irregular_guideway_sample_keeps_the_gap() {
    for omega_r in [2.06e-6, 0.0206] {
        for (kmh, ki) in [
            (100.0, 0.25),
            (250.0, 0.25),
            (250.0, 10.0),
            (360.0, 2.28),
            (450.0, 10.0),
        ] {
            assert_within("resonance", kmh, ki, 1, omega_r);
        }
        // `tr06` (n = 0.25): every Ki to 450 km/h, the softest loop included.
        assert_within("tr06", 400.0, 6.0, 2, omega_r);
        assert_within("tr06", 450.0, 0.25, 4, omega_r);
        assert_within("tr06", 450.0, 10.0, 3, omega_r);
    }
    // docs/findings.md 3: `trainer simulate --set irregularity.kind=psd` is ok at 360 km/h.
    for seed in 0..8 {
        assert_within("resonance", 360.0, 2.28, seed, 2.06e-6);
    }
}

/// The whole grid of the issue: 100..600 km/h, Ki in {0.25, 2.28, 10} (TR06 also its Ki = 6),
/// five seeds, both Omega_r. Prints the worst gap per cell; asserts the region where the
/// requirement is met today (`docs/model.md` 5.7) and that the rest is reported, not NaN.
#[test]
#[ignore = "slow: 770 passages on the irregular guideway (about 3 s in release)"]
fn irregular_guideway_full_grid() {
    let mut failures = 0;
    for (preset, kis) in [
        ("resonance", vec![0.25, 2.28, 10.0]),
        ("tr06", vec![0.25, 2.28, 6.0, 10.0]),
    ] {
        for omega_r in [2.06e-6, 0.0206] {
            for kmh in (100..=600).step_by(50) {
                let mut line = format!("{preset} Omega_r {omega_r:e} {kmh:>3} km/h:");
                for &ki in &kis {
                    let (mut lo, mut hi, mut all_ok) = (f64::INFINITY, 0.0f64, true);
                    for seed in 1..=5 {
                        let (status, l, h) = irregular_run(preset, kmh as f64, ki, seed, omega_r);
                        all_ok &= status == Status::Ok && l > 0.3 && h < 1.7;
                        assert!(l.is_finite() && h.is_finite() || status != Status::Ok);
                        lo = lo.min(l);
                        hi = hi.max(h);
                    }
                    // Met everywhere on `resonance`; on `tr06` (8 mm gap, 440 V) to 450 km/h
                    // at every Ki (500 km/h at Ki = 2.28), not above (`docs/model.md` 5.7).
                    let required = preset == "resonance" || kmh <= 450;
                    if required {
                        assert!(
                            all_ok,
                            "{preset} {kmh} km/h Ki {ki} Omega_r {omega_r}: {lo:.3}..{hi:.3}"
                        );
                    }
                    failures += usize::from(!all_ok);
                    line += &format!(
                        "  Ki {ki}: {lo:.2}..{hi:.2}{}",
                        if all_ok { "" } else { " (out)" }
                    );
                }
                println!("{line}");
            }
        }
    }
    println!("cells out of (0.3, 1.7) h0 or lost: {failures}");
    // docs/model.md 5.7 reports 20 `tr06` cells out (of 88) with the run-in (22 launched).
    assert_eq!(failures, 20, "update docs/model.md 5.7 with the new count");
}

/// Why `tr06` stops at about 500 km/h (`docs/model.md` 5.7): at 600 km/h on the paper's
/// guideway (printed Av and Omega_r, seeds 1-5) no `lqr` design across three decades of gap
/// weight keeps every seed in (0.3, 1.7) h0 within the 440 V amplifier, and with the limit
/// lifted the stiffest (q_h = 1e5) keeps at least 4 of 5 seeds in the band but asks for more
/// than 1 kV: the amplifier binds. On the smooth guideway the span's deflection alone already
/// exceeds 0.75 h0. This pins the ceiling the docs report: a law that beats it fails this test
/// and the docs must say so.
#[test]
fn tr06_ceiling_at_600_kmh_is_the_amplifier() {
    let run = |q_h: f64, v_max: f64, seed: Option<u64>| {
        let mut p = Params::tr06();
        p.train.speed_kmh = 600.0;
        p.control.law = ControlLaw::Lqr;
        p.control.lqr_body_weight = 0.0;
        p.control.lqr_gap_weight = q_h;
        p.control.lqr_integral_weight = 10.0 * q_h;
        p.control.v_max = v_max;
        if let Some(seed) = seed {
            p.irregularity.kind = IrregularityKind::Psd;
            p.irregularity.seed = seed;
            // The finding was measured with the paper's start (every vehicle launched riding
            // the profile); docs/model.md 5.7.
            p.train.run_in = 0.0;
        }
        let s = maglev_env::simulate(&p).unwrap();
        let h0 = p.vehicle.h0;
        let in_band = s.status == Status::Ok
            && s.gap_min.unwrap_or(0.0) > 0.3 * h0
            && s.gap_max.unwrap_or(f64::INFINITY) < 1.7 * h0;
        (in_band, s.v_max_used.unwrap_or(0.0), s.u_mid_max / h0)
    };
    for q_h in [1e3, 1e4, 1e5] {
        let met = (1..=5)
            .filter(|&seed| run(q_h, 440.0, Some(seed)).0)
            .count();
        assert!(met < 5, "q_h = {q_h}: {met}/5 seeds in the band at 440 V");
    }
    let lifted: Vec<(bool, f64, f64)> = (1..=5).map(|seed| run(1e5, 1e6, Some(seed))).collect();
    let volts = lifted.iter().map(|r| r.1).fold(0.0, f64::max);
    let kept = lifted.iter().filter(|r| r.0).count();
    assert!(
        kept >= 4 && volts > 1000.0,
        "unlimited amplifier: {kept}/5 in the band, {volts} V"
    );
    let (_, _, deflection) = run(1e5, 1e6, None);
    assert!(
        deflection > 0.75,
        "smooth guideway: u_mid,max = {deflection} h0"
    );
}
