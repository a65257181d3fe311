//! Tests of the stepper: reset against a fresh simulation, and the outcomes of a step.

use super::*;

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
        sim.reset(speed, seed).unwrap();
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
    let e = sim.reset(-3.0, 0).unwrap_err();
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
        assert_eq!(sim.step(), Outcome::Advanced, "step {i}");
    }
    assert_eq!(sim.step(), Outcome::Complete);
    let state = sim.state().clone();
    assert_eq!(sim.step(), Outcome::Complete);
    assert_eq!(sim.state(), &state, "a complete run does not move");
    assert_eq!(sim.steps_taken(), steps);

    p.control.law = ControlLaw::Paper;
    p.solver.t_end = None;
    let mut sim = Simulation::from_params(&p).unwrap();
    let mut outcome = Outcome::Advanced;
    while outcome == Outcome::Advanced {
        outcome = sim.step();
    }
    assert_eq!(outcome, Outcome::LevitationLost);
    assert_eq!(outcome.status(), sim.status());
    let t = sim.time();
    assert_eq!(sim.step(), Outcome::LevitationLost);
    assert_eq!(sim.time(), t);
}
