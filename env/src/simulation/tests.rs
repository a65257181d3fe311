//! Tests of the stepper: reset against a fresh simulation, and the outcomes of a step.

use super::*;
use crate::control;
use crate::params::{IrregularityKind, Params};

/// A reset simulation is indistinguishable from a fresh one: same state after the reset,
/// and the same run to the end, bit for bit (smooth and irregular guideway, after gain and
/// voltage changes and a recorded history).
#[test]
fn reset_equals_a_fresh_simulation() {
    let mut p = Params::resonance();
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.av = 1.5e-9;
    let mut sim = Simulation::from_params(&p).unwrap();
    sim.record_history();
    sim.advance(700);
    sim.set_gains(0.4, 6.0).unwrap();
    sim.set_voltage_correction(&[5.0; 12]).unwrap();
    sim.advance(300);
    for (speed, seed) in [(300.0, 5), (300.0, 5), (360.0, 0)] {
        sim.reset(speed, seed, 1.0).unwrap();
        let mut q = p.clone();
        (q.train.speed_kmh, q.irregularity.seed) = (speed, seed);
        let mut fresh = Simulation::from_params(&q).unwrap();
        fresh.record_history();
        assert_eq!(sim.state(), fresh.state());
        assert_eq!(sim.maxima(), fresh.maxima());
        let (a, b) = (sim.run_to_end(), fresh.run_to_end());
        assert_eq!(a, b, "{speed} km/h, seed {seed}");
        assert_eq!(sim.history().unwrap().data, fresh.history().unwrap().data);
    }
    let e = sim.reset(-3.0, 0, 1.0).unwrap_err();
    assert!(e.to_string().contains("speed_kmh"), "{e}");
}

/// step() says what happened: advanced until the last step, then complete, and nothing
/// more happens; a failure is reported as such and sticks.
#[test]
fn step_reports_its_outcome() {
    let mut p = Params::resonance();
    p.solver.t_end = Some(0.05);
    let mut sim = Simulation::from_params(&p).unwrap();
    let steps = sim.model().steps;
    for i in 1..steps {
        assert_eq!(sim.step(), StepOutcome::Advanced, "step {i}");
    }
    assert_eq!(sim.step(), StepOutcome::Complete);
    let state = sim.state().clone();
    assert_eq!(sim.step(), StepOutcome::Complete);
    assert_eq!(sim.state(), &state, "a complete run does not move");
    assert_eq!(sim.steps_taken(), steps);

    p.control.law = ControlLaw::Paper;
    p.solver.t_end = None;
    let mut sim = Simulation::from_params(&p).unwrap();
    let mut outcome = StepOutcome::Advanced;
    while outcome == StepOutcome::Advanced {
        outcome = sim.step();
    }
    assert_eq!(outcome, StepOutcome::LevitationLost);
    assert_eq!(outcome.status(), sim.status());
    let t = sim.time();
    assert_eq!(sim.step(), StepOutcome::LevitationLost);
    assert_eq!(sim.time(), t);
}

/// The roughness index against the closed form. On a rail made rigid (EI x 1e6: the
/// deflection's share falls by the same factor) the sensed rail is rho = -r(v t), a sum of
/// harmonics a_j cos(Omega_j v t + theta_j) with a_j^2 = 2 S(Omega_j) dOmega (Eq. 26), so the
/// mean square of its second time difference over one period 2 pi / dOmega of the track is
/// sum_j a_j^2 / 2 (4 sin^2(Omega_j v dt / 2) / dt^2)^2 (the harmonics are orthogonal over
/// the period; the sampled sum deviates by O(1 / samples)). One vehicle rides one period;
/// tolerance 1 %.
#[test]
fn roughness_index_is_the_sampled_rail_acceleration_of_the_psd() {
    let mut p = Params::resonance();
    p.train.count = 1;
    p.guideway.ei *= 1e6;
    p.irregularity.kind = IrregularityKind::Psd;
    p.irregularity.seed = 4;
    let r = p.irregularity.clone();
    let d_omega = (r.omega_max - r.omega_min) / r.components as f64;
    let v = p.speed();
    let dt = p.solver.dt;
    p.solver.t_end = Some(2.0 * std::f64::consts::PI / d_omega / v);
    let s = Simulation::from_params(&p).unwrap().run_to_end();
    assert_eq!(s.status, Status::Ok);
    let expected: f64 = (0..r.components)
        .map(|j| {
            let omega = r.omega_min + (j as f64 + 0.5) * d_omega;
            let amp2 = 2.0 * crate::irregularity::psd(&r, omega) * d_omega;
            let h = 4.0 * (0.5 * omega * v * dt).sin().powi(2) / (dt * dt);
            0.5 * amp2 * h * h
        })
        .sum::<f64>()
        .sqrt();
    let rel = s.roughness_index / expected - 1.0;
    assert!(
        rel.abs() < 0.01,
        "{} vs {expected}: {rel:+.4}",
        s.roughness_index
    );
}

/// The roughness index grades the track and hardly sees the law: its square is the smooth
/// span's (the deflection under the magnets) plus av_scale times the rough part's (the two
/// are uncorrelated: within 3 % for av_scale 0.09), two laws (`ems`, `lqr`) sense the same rail within 1 %, the smooth span gives a
/// small positive value, and the history keeps the running value (its last row is the
/// summary's).
#[test]
fn roughness_index_grades_the_track_not_the_law() {
    let run = |av_scale: f64, law: ControlLaw| {
        let mut p = Params::resonance();
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.seed = 2;
        p.irregularity.av_scale = av_scale;
        p.control.law = law;
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.record_history();
        let s = sim.run_to_end();
        assert_eq!(s.status, Status::Ok, "{av_scale} {law:?}");
        let h = sim.history().unwrap();
        let running = h.column("roughness_index").unwrap();
        assert_eq!(running.last().copied(), Some(s.roughness_index));
        s.roughness_index
    };
    let full = run(1.0, ControlLaw::Ems);
    let graded = run(0.09, ControlLaw::Ems);
    let smooth = run(0.0, ControlLaw::Ems);
    let lqr = run(1.0, ControlLaw::Lqr);
    assert!(smooth > 0.0 && smooth < 0.1 * full, "{smooth} vs {full}");
    let share = (graded.powi(2) - smooth.powi(2)) / (full.powi(2) - smooth.powi(2));
    assert!(
        (share / 0.09 - 1.0).abs() < 0.03,
        "{graded} {full} {smooth}: {share}"
    );
    assert!((lqr / full - 1.0).abs() < 0.01, "{lqr} vs {full}");
}

/// [`Simulation::set_controller`] between steps keeps the coil voltage exactly (a state of
/// the velocity form: bumpless; the new gains change its rate V', not V), and acts: the run
/// leaves the unchanged one. A controller of another law is refused
/// and changes nothing.
#[test]
fn set_controller_keeps_the_voltage_and_acts() {
    for law in [ControlLaw::Ems, ControlLaw::Lqr] {
        let mut p = Params::resonance();
        p.control.law = law;
        p.train.count = 3;
        p.irregularity.kind = IrregularityKind::Psd;
        p.irregularity.av = 1.5e-8;
        let mut sim = Simulation::from_params(&p).unwrap();
        sim.advance(300);
        let volts = |s: &Simulation| (0..3).map(|k| s.voltage(k)).collect::<Vec<f64>>();
        let before = volts(&sim);
        let mut unchanged = sim.clone();
        let mut c = sim.controller();
        c.track_wavelength = 60.0;
        match law {
            ControlLaw::Lqr => {
                let mut q = p.clone();
                q.control.lqr_body_weight = 1e9;
                q.control.lqr_gap_weight = 1e5;
                c.outer = control::lqr::outer_gains(&q);
            }
            _ => {
                c.rule.as_mut().unwrap().body_feedback = 0.08;
                c.set_pi(&crate::vehicle::Vehicle::new(&p), 1.5 * c.kp, 3.0 * c.ki);
            }
        }
        assert_ne!(c, sim.controller());
        sim.set_controller(c).unwrap();
        assert_eq!(volts(&sim), before, "{law:?}: the voltage is a state");
        sim.advance(100);
        unchanged.advance(100);
        assert_ne!(volts(&sim), volts(&unchanged), "{law:?}: the change acted");
        assert_eq!(sim.status(), Status::Ok);
        let mut other = sim.controller();
        other.law = ControlLaw::Paper;
        let e = sim.set_controller(other).unwrap_err();
        assert_eq!(e.field, "control.law");
        assert_eq!(sim.controller().law, law);
    }
}

/// The vehicles at rest before the span are left out of the step (`Simulation::resting_from`),
/// and leaving them out changes nothing: at every step every vehicle's (y1, y2, e) and rates,
/// coil voltage and force on the guideway, and every history row and the summary are the same
/// bits as those of a run that steps every vehicle (which the observations of the RL env are
/// made of), and the final state is equal (the unused rail filter of a stepped vehicle at rest
/// may hold -0.0 where the skipped one holds 0.0: the predictor's -a3 * 0), under every law and
/// vehicle model, with the rail filter, at three speeds, and with a voltage step and a gain
/// change that reach vehicles still waiting before the span (which then are stepped).
#[test]
fn vehicles_at_rest_are_left_out_bit_for_bit() {
    let base = Params::resonance();
    let cases: [&[&str]; 9] = [
        &[],
        &["train.speed_kmh=100"],
        &["control.law=gap-feedback"],
        &["control.law=lqr"],
        &["control.law=paper"],
        &["control.track_wavelength=40"],
        &["vehicle.model=sprung-mass"],
        &["vehicle.model=moving-force"],
        &["control.law=gap-feedback", "train.speed_kmh=200"],
    ];
    let observed = |sim: &Simulation| -> Vec<u64> {
        let mut bits = Vec::new();
        for k in 0..sim.model().count {
            let (u, ud, udd) = sim.vehicle_state(k);
            let more = [sim.voltage(k), sim.guideway_force(k)];
            bits.extend(
                u.iter()
                    .chain(&ud)
                    .chain(&udd)
                    .chain(&more)
                    .map(|x| x.to_bits()),
            );
        }
        bits
    };
    for (i, sets) in cases.iter().enumerate() {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let p = base.with_overrides(&sets).unwrap();
        let run = |skip: bool| {
            let mut sim = Simulation::from_params(&p).unwrap();
            if !skip {
                sim.step_resting_vehicles();
            }
            sim.record_history();
            let n = sim.model().count;
            if skip && i == 0 {
                // At the first step only the lead vehicle is on its way onto the span.
                let model = Arc::clone(sim.model());
                assert_eq!(sim.resting_from(&model, model.newmark.dt), 1);
            }
            let mut bits = observed(&sim);
            while sim.step().is_running() {
                bits.extend(observed(&sim));
                if i == 0 && sim.steps_taken() == 400 {
                    // A voltage step on vehicle 5, still waiting.
                    let mut volts = vec![0.0; n];
                    volts[5] = 3.0;
                    sim.set_voltage_correction(&volts).unwrap();
                }
                if i == 0 && sim.steps_taken() == 600 {
                    sim.set_gains(0.4, 6.0).unwrap();
                }
            }
            let summary = sim.summary();
            bits.extend(sim.history().unwrap().data.iter().map(|x| x.to_bits()));
            (format!("{summary:?}"), sim.state().clone(), bits)
        };
        let (skipped, stepped) = (run(true), run(false));
        assert_eq!(skipped.0, stepped.0, "case {i} {sets:?}: summary");
        assert_eq!(skipped.1, stepped.1, "case {i} {sets:?}: final state");
        assert!(skipped.2 == stepped.2, "case {i} {sets:?}: observed bits");
    }
}
