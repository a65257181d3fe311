//! Tests of the environment: episodes, starts, options, determinism.

use super::*;
use crate::metrics::Status;
use crate::params::{ControlLaw, Override, Overrides};

fn run_episode(env: &Env, start: EpisodeStart, action: &[f32]) -> (Episode, Vec<Step>) {
    let mut ep = env.initial();
    env.reset(&mut ep, start).unwrap();
    let mut steps = Vec::new();
    let mut obs = vec![0.0f32; env.spec().observation.len()];
    let spec = &env.spec().observation;
    loop {
        let step = env.step(&mut ep, action).unwrap();
        env.observation(&ep, &mut obs);
        for (j, x) in obs.iter().enumerate() {
            assert!(
                x.is_finite() && *x >= spec.low[j] && *x <= spec.high[j],
                "{j}: {x}"
            );
        }
        steps.push(step);
        if step.terminated {
            return (ep, steps);
        }
    }
}

/// The start at `speed_kmh`, PSD seed `seed`, `a_rst` and `av_scale`.
fn at(speed_kmh: f64, seed: u64, a_rst: f64, av_scale: f64) -> EpisodeStart {
    EpisodeStart {
        seed,
        draws: [speed_kmh, a_rst, av_scale],
    }
}

fn start(speed_kmh: f64) -> EpisodeStart {
    at(speed_kmh, 0, 0.1, 1.0)
}

#[test]
fn physics_scales_come_from_params() {
    let p = crate::Params::resonance();
    let u_ref = 1.28e5 * 30.0f64.powi(3) / (48.0 * 7.9e10);
    assert!((p.reference_deflection() - u_ref).abs() < 1e-15);
    assert_eq!(p.nominal_voltage(), 0.8 * 25.0);
    let kp = crate::params::kp_from_zeta(0.7, p.gamma0_inductance(), 3.0);
    assert!((p.zeta_from_gains(kp, 3.0) - 0.7).abs() < 1e-14);
    let env = Env::new(EnvOptions::default()).unwrap();
    assert_eq!(env.spec().u_ref, p.reference_deflection());
    let ep = env.initial();
    let mut stats = [0.0; STATS];
    env.stats(&ep, &mut stats);
    assert_eq!(stats[Stat::Ki.index()], 2.28);
    assert!((stats[Stat::Zeta.index()] - 0.4).abs() < 1e-12);
}

#[test]
fn paper_law_episode_fails_with_the_penalty() {
    let env = Env::new(EnvOptions {
        law: Some(ControlLaw::Paper),
        ..EnvOptions::default()
    })
    .unwrap();
    let (ep, steps) = run_episode(&env, start(360.0), &[0.0, 0.0]);
    assert!(steps.len() < 330);
    assert_ne!(ep.simulation().status(), Status::Ok);
    let last = steps.last().unwrap();
    assert!(last.terms.failed && last.reward <= -100.0);
    let remaining = 330 - steps.len();
    assert!((last.reward + 100.0 + 10.0 * remaining as f64).abs() <= 10.0 + 1e-9);
    let mut ep = ep;
    let again = env.step(&mut ep, &[0.0, 0.0]).unwrap();
    assert!(again.terminated && again.reward == 0.0);
}

/// A constant `gains` action is the simulation of the configuration with those gain
/// values (the `settings` text of `control::gains`), bit for bit: `ems` (Ki, lambda_c,
/// beta, Kp by the paper's rule at the configured zeta) and `lqr` (the weights snapped to
/// the grid, lambda_c continuous).
#[test]
fn constant_gain_episode_is_the_simulation_of_those_gains() {
    use crate::control::gains::{apply_settings, gain_vector, settings};
    for (law, action) in [
        (ControlLaw::Ems, [0.6f32, -0.5, 0.2]),
        (ControlLaw::Lqr, [0.7f32, -0.1, 0.3]),
    ] {
        let options = EnvOptions {
            config: Some(Overrides(vec![(
                "train.count".into(),
                Override::Value(Some(toml::Value::Integer(3))),
            )])),
            law: Some(law),
            ..EnvOptions::default()
        };
        let env = Env::new(options).unwrap();
        assert_eq!(env.spec().act_dim, 3);
        let (ep, steps) = run_episode(&env, start(250.0), &action);
        let summary = ep.simulation().summary();
        assert_eq!(summary.status, Status::Ok);
        let mut stats = vec![0.0; STATS];
        env.stats(&ep, &mut stats);
        assert_eq!(stats[Stat::Steps.index()], steps.len() as f64);
        let mut values: Vec<f64> = gain_vector(law)
            .iter()
            .zip(action)
            .map(|(c, a)| c.from_unit(a as f64))
            .collect();
        if law == ControlLaw::Lqr {
            // The weights on the grid of 8 points per decade.
            for v in &mut values[..2] {
                let snapped = 10f64.powf((v.log10() * 8.0).round() / 8.0);
                assert!((*v / snapped - 1.0).abs() < 0.16, "{v} {snapped}");
                *v = snapped;
            }
            let tol = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
            assert!(tol(stats[Stat::LqrBodyWeight.index()], values[0]));
            assert!(tol(stats[Stat::LqrGapWeight.index()], values[1]));
            values[0] = stats[Stat::LqrBodyWeight.index()];
            values[1] = stats[Stat::LqrGapWeight.index()];
        } else {
            assert_eq!(stats[Stat::Ki.index()], values[0]);
            assert_eq!(stats[Stat::BodyFeedback.index()], values[2]);
        }
        assert_eq!(
            stats[Stat::TrackWavelength.index()],
            values[law_wavelength(law)]
        );
        let text = settings(law, &values).unwrap();
        let p = apply_settings(ep.params(), &text).unwrap();
        let reference = crate::simulate(&p).unwrap();
        assert_eq!(stats[Stat::AVMax.index()], reference.a_v_max, "{text}");
        assert_eq!(stats[Stat::AGMax.index()], reference.a_g_max);
        assert_eq!(summary, reference, "{text}");
        for s in &steps {
            let t = s.terms;
            assert!(!t.failed && t.acceleration >= 0.0 && t.exceedance >= 0.0);
            assert!(t.cost <= 10.0 && s.reward == -t.cost);
        }
    }
}

/// The start of an episode on rough track: the first step plays the run-in from rest under
/// the first action's design (every design has the same rest state: no take-over transient),
/// to `hand_over` seconds before the span, where the policy acts again. So a constant action
/// is the passage `simulate` runs of that design: bit for bit without a hand-over (the
/// run-in is the start's own), within the time shift's interpolation with one (the lead's
/// run-in to -H, then the whole train: 1e-5, as `a_hand_over_stepped_through_is_the_run_in`).
/// `lqr` (q_a 1e9, q_h 1e6, lambda_c 100 m) on the printed Av at 300 km/h, seed 1001, in an
/// env configured with q_a 1e5, lambda_c 20 m: a take-over of that design at t = 0 (the
/// earlier start) reached 0.13-1.94 h0 and 0.197 m/s^2 against `simulate`'s 0.67-1.39 h0 and
/// 0.021, and at -1 s it lost levitation in the run-in.
#[test]
fn the_first_action_runs_the_train_in() {
    use crate::control::gains::{apply_settings, gain_vector, settings};
    let law = ControlLaw::Lqr;
    let values = [1e9, 1e6, 100.0];
    let action: Vec<f32> = gain_vector(law)
        .iter()
        .zip(values)
        .map(|(c, v)| c.to_unit(v) as f32)
        .collect();
    let float = |key: &str, v: f64| (key.into(), Override::Value(Some(toml::Value::Float(v))));
    for hand_over in [0.0, DEFAULT_HAND_OVER] {
        let options = EnvOptions {
            law: Some(law),
            irregularity: Some(crate::IrregularityKind::Psd),
            control_period: 0.05,
            hand_over,
            config: Some(Overrides(vec![
                float("control.lqr_body_weight", 1e5),
                float("control.track_wavelength", 20.0),
            ])),
            ..EnvOptions::default()
        };
        let env = Env::new(options).unwrap();
        let mut ep = env.initial();
        env.reset(&mut ep, at(300.0, 1001, 0.1, 1.0)).unwrap();
        // The first observation: the train at rest where its run-in starts.
        assert!(ep.simulation().run_in_pending() && ep.simulation().time() < -2.0);
        let (ep, steps) = run_episode(&env, at(300.0, 1001, 0.1, 1.0), &action);
        let handed = env.spec().hand_over_steps;
        assert_eq!(handed, (hand_over / 0.05).round() as usize);
        // The run-in's step and the hand-over's count only the gap; the window starts at t = 0.
        for s in &steps[..=handed] {
            let t = s.terms;
            assert_eq!(
                (t.acceleration, t.peak, t.effort, t.failed),
                (0.0, 0.0, 0.0, false)
            );
        }
        assert!(steps[handed + 1].terms.effort > 0.0);
        let text = settings(law, &values).unwrap();
        let p = apply_settings(ep.params(), &text).unwrap();
        let reference = crate::simulate(&p).unwrap();
        let summary = ep.simulation().summary();
        eprintln!(
            "hand-over {hand_over} s: a_v,max {} against {}; gaps {:?}..{:?}",
            summary.a_v_max, reference.a_v_max, summary.gap_min, summary.gap_max,
        );
        if hand_over == 0.0 {
            assert_eq!(summary, reference);
        } else {
            assert_eq!(
                (summary.status, summary.steps),
                (reference.status, reference.steps)
            );
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
            assert!(rel(summary.a_v_max, reference.a_v_max) < 1e-5);
            assert!(rel(summary.gap_min.unwrap(), reference.gap_min.unwrap()) < 1e-5);
            assert!(rel(summary.gap_max.unwrap(), reference.gap_max.unwrap()) < 1e-5);
        }
    }
}

fn law_wavelength(law: ControlLaw) -> usize {
    match law {
        ControlLaw::Lqr => 2,
        _ => 1,
    }
}

/// A change of the gain vector in the middle of a passage takes effect (the run leaves
/// the constant one) and the passage goes on; the continuity of the voltage at the change
/// is `simulation::tests::set_controller_keeps_the_voltage_and_acts`.
#[test]
fn gain_vector_changes_mid_passage_act() {
    for law in [ControlLaw::Ems, ControlLaw::Lqr] {
        let env = Env::new(EnvOptions {
            law: Some(law),
            ..EnvOptions::default()
        })
        .unwrap();
        let mut ep = env.initial();
        env.reset(&mut ep, start(360.0)).unwrap();
        let (a, b) = ([0.0f32; 3], [0.9f32, 0.8, -0.9]);
        for _ in 0..60 {
            env.step(&mut ep, &a).unwrap();
        }
        let mut constant = ep.clone();
        env.step(&mut ep, &b).unwrap();
        env.step(&mut constant, &a).unwrap();
        assert_ne!(
            ep.voltages(),
            constant.voltages(),
            "{law:?}: the change acted"
        );
        for _ in 0..200 {
            env.step(&mut ep, &a).unwrap();
        }
        assert_eq!(ep.simulation().status(), Status::Ok);
    }
}

/// The graded track: `av_scale` levels in the spec, the episode's factor on its PSD
/// guideway (the configuration a `trainer simulate --set irregularity.av_scale=...` runs),
/// the roughness channel as the running index, and a smoother track sensed as smoother.
#[test]
fn av_scale_grades_the_track_and_the_roughness_channel_senses_it() {
    use crate::rl::observation::{ROUGHNESS, ROUGHNESS_SCALE};
    let env = Env::new(EnvOptions {
        irregularity: Some(crate::IrregularityKind::Psd),
        av_scale: Some(options::AvScaleOption::Levels(vec![0.0, 0.1, 1.0])),
        ..EnvOptions::default()
    })
    .unwrap();
    assert_eq!(env.spec().draw(&AV_SCALE).levels, [0.0, 0.1, 1.0]);
    assert_eq!(env.spec().draw(&AV_SCALE).range, (0.0, 1.0));
    let run = |av_scale: f64| {
        let mut ep = env.initial();
        let s = at(300.0, 5, 0.1, av_scale);
        env.reset(&mut ep, s).unwrap();
        let mut obs = vec![0.0f32; env.spec().observation.len()];
        let mut stats = [0.0; STATS];
        // The run-in's step, the hand-over, then 80 periods of the window.
        for _ in 0..1 + env.spec().hand_over_steps + 80 {
            env.step(&mut ep, &[0.0; 3]).unwrap();
        }
        env.observation(&ep, &mut obs);
        env.stats(&ep, &mut stats);
        let ri = ep.simulation().maxima().roughness_index();
        assert_eq!(obs[5], ROUGHNESS.clip((ri / ROUGHNESS_SCALE).ln_1p()));
        assert_eq!(stats[Stat::RoughnessIndex.index()], ri);
        assert_eq!(stats[Stat::AvScale.index()], av_scale);
        assert_eq!(ep.params().irregularity.av_scale, av_scale);
        assert_eq!(ep.params().irregularity.seed, 5);
        ri
    };
    let (smooth, fair, poor) = (run(0.0), run(0.1), run(1.0));
    assert!(smooth < fair && fair < poor, "{smooth} {fair} {poor}");
    let mut ep = env.initial();
    let bad = at(300.0, 0, 0.1, -1.0);
    assert_eq!(env.reset(&mut ep, bad).unwrap_err().field, "av_scale");
    let bad = |o: EnvOptions| Env::new(o).unwrap_err().field;
    let levels = |v: Vec<f64>| EnvOptions {
        av_scale: Some(options::AvScaleOption::Levels(v)),
        ..EnvOptions::default()
    };
    assert_eq!(bad(levels(vec![])), "av_scale");
    assert_eq!(bad(levels(vec![0.1, f64::NAN])), "av_scale (level)");
    let range = EnvOptions {
        av_scale: Some(options::AvScaleOption::Range(2.0, 1.0)),
        ..EnvOptions::default()
    };
    assert_eq!(bad(range), "av_scale");
    let margin = EnvOptions {
        gap_limit: 0.5,
        gap_margin: 0.5,
        ..EnvOptions::default()
    };
    assert_eq!(bad(margin), "gap_margin");
}

/// Leaving the gap band (1 -/+ gap_limit) h0 fails the episode as a lost levitation does:
/// terminated with the failure penalty, `left_gap_band` set, the simulation itself ok; the
/// gap term of the cost grows from the margin. On the paper's launch (`run_in = 0`) the band
/// is left mid-episode; with the run-in (the default) the same design leaves it in the run-in,
/// which the first step plays: that step fails the same way.
#[test]
fn leaving_the_gap_band_fails_the_episode() {
    let options = EnvOptions {
        irregularity: Some(crate::IrregularityKind::Psd),
        gap_limit: 0.35,
        gap_margin: 0.05,
        w_gap: 1.0,
        ..EnvOptions::default()
    };
    let env = Env::new(options.clone()).unwrap();
    let mut ep = env.initial();
    env.reset(&mut ep, start(450.0)).unwrap();
    let first = env.step(&mut ep, &[0.0; 3]).unwrap();
    assert!(first.terminated && first.terms.failed && first.reward <= -100.0);
    assert!(ep.left_gap_band() && first.terms.safety == 2.0);
    assert!(ep.simulation().time() < 0.0, "{}", ep.simulation().time());
    let env = Env::new(EnvOptions {
        run_in: Some(0.0),
        ..options
    })
    .unwrap();
    let mut ep = env.initial();
    env.reset(&mut ep, start(450.0)).unwrap();
    let mut steps = Vec::new();
    loop {
        let step = env.step(&mut ep, &[0.0; 3]).unwrap();
        steps.push(step);
        if step.terminated {
            break;
        }
    }
    let last = steps.last().unwrap();
    assert!(ep.left_gap_band() && last.terms.failed && last.reward <= -100.0);
    assert_eq!(ep.simulation().status(), Status::Ok);
    assert!(!ep.simulation().is_done());
    assert!(steps.iter().any(|s| s.terms.gap > 0.0));
    // The constraint cost: the margin used beyond gap_margin (the reward's gap term over w_gap
    // = 1 here, within [0, 1]) on the completed steps, 2 on the step that left the band.
    for s in &steps[..steps.len() - 1] {
        assert!(s.terms.safety == s.terms.gap.min(1.0) && s.terms.safety <= 1.0);
    }
    assert_eq!(last.terms.safety, 2.0);
    let mut stats = [0.0; STATS];
    env.stats(&ep, &mut stats);
    assert_eq!(stats[Stat::SafetyCost.index()], 2.0);
    assert_eq!(stats[Stat::GuardInterventions.index()], 0.0);
    assert_eq!(stats[Stat::LeftGapBand.index()], 1.0);
    assert!(stats[Stat::GapExcursion.index()] >= 0.2);
    assert!(env.step(&mut ep, &[0.0; 3]).unwrap().terminated);
}

/// The gap guard under a policy: the comfort `lqr` design held as a constant action on twice
/// the printed Av at 100 km/h leaves the band (0.30-1.76 h0: `simulation/guard.rs`) and ends
/// the episode; with `control.guard = band` in the configuration it keeps it to the end, its
/// constraint cost stays below the failure's 2, and `info` reports the guard's share of the
/// vehicle-steps, the Summary's.
#[test]
fn the_guard_keeps_a_policy_in_the_band() {
    let episode = |guard: &str| {
        let env = Env::new(EnvOptions {
            irregularity: Some(crate::IrregularityKind::Psd),
            law: Some(ControlLaw::Lqr),
            gap_limit: 0.7,
            gap_margin: 0.3,
            w_gap: 10.0,
            config: Some(Overrides::from_values(&[
                ("control.guard", toml::Value::from(guard)),
                ("control.lqr_body_weight", toml::Value::from(1e10)),
                ("control.lqr_gap_weight", toml::Value::from(1e7)),
                ("control.track_wavelength", toml::Value::from(100.0)),
            ])),
            ..EnvOptions::default()
        })
        .unwrap();
        // The configured design as the constant action.
        let action: Vec<f32> = crate::control::gains::gain_vector(ControlLaw::Lqr)
            .iter()
            .zip([1e10, 1e7, 100.0])
            .map(|(c, x)| c.to_unit(x) as f32)
            .collect();
        let mut ep = env.initial();
        env.reset(&mut ep, at(100.0, 2, 0.1, 2.0)).unwrap();
        let mut worst = 0.0f64;
        loop {
            let step = env.step(&mut ep, &action).unwrap();
            worst = worst.max(step.terms.safety);
            if step.terminated {
                break;
            }
        }
        let mut stats = [0.0; STATS];
        env.stats(&ep, &mut stats);
        (ep.left_gap_band(), worst, stats, ep.simulation().summary())
    };
    let (left, worst, _, _) = episode("none");
    assert!(left && worst == 2.0);
    let (left, worst, stats, summary) = episode("band");
    assert!(!left && worst < 2.0, "{worst}");
    let share = stats[Stat::GuardInterventions.index()];
    assert!(share > 0.0 && Some(share) == summary.guard_interventions);
}

/// A passage that fails in the run-in (the paper's open-loop unstable law) is an episode
/// whose first step is the failure: terminated with the failure penalty, one step taken.
#[test]
fn a_failure_in_the_run_in_is_the_first_step() {
    let env = Env::new(EnvOptions {
        irregularity: Some(crate::IrregularityKind::Psd),
        law: Some(ControlLaw::Paper),
        ..EnvOptions::default()
    })
    .unwrap();
    let mut ep = env.initial();
    env.reset(&mut ep, start(360.0)).unwrap();
    // Reset leaves the run-in to the first action.
    assert!(ep.simulation().run_in_pending() && ep.simulation().run_in().is_none());
    let act = vec![0.0; env.spec().act_dim];
    let step = env.step(&mut ep, &act).unwrap();
    let run_in = ep.simulation().run_in().cloned().unwrap();
    assert!(
        run_in.failure.as_ref().is_some_and(|f| f.time < 0.0),
        "{run_in:?}"
    );
    assert!(step.terminated && step.terms.failed && step.reward <= -100.0);
    assert_eq!(ep.steps(), 1);
    let again = env.step(&mut ep, &act).unwrap();
    assert!(again.terminated && again.reward == 0.0);
}

#[test]
fn reset_reproduces_and_psd_seeds_differ() {
    let env = Env::new(EnvOptions {
        irregularity: Some(crate::IrregularityKind::Psd),
        speed_kmh: Some(SpeedOption::Range(200.0, 400.0)),
        config: Some(Overrides(vec![(
            "train".into(),
            Override::Section([("count".to_string(), Some(toml::Value::Integer(2)))].into()),
        )])),
        ..EnvOptions::default()
    })
    .unwrap();
    assert!(env.spec().psd && env.spec().count == 2);
    let rollout = |seed: u64| {
        let mut ep = env.initial();
        env.reset(&mut ep, at(300.0, seed, 0.1, 1.0)).unwrap();
        let mut obs = vec![0.0f32; env.spec().observation.len()];
        let mut out = Vec::new();
        for _ in 0..40 {
            env.step(&mut ep, &[0.3, -0.2, 0.1]).unwrap();
            env.observation(&ep, &mut obs);
            out.extend_from_slice(&obs);
        }
        (out, ep.params().irregularity.seed)
    };
    let (a, sa) = rollout(7);
    let (b, _) = rollout(7);
    let (c, sc) = rollout(8);
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!((sa, sc), (7, 8));
}

#[test]
fn bad_options_actions_and_starts_are_errors() {
    let e = Env::new(EnvOptions {
        a_rst: RangeOption::Fixed(-1.0),
        ..EnvOptions::default()
    })
    .unwrap_err();
    assert_eq!(e.field, "a_rst");
    let e = Env::new(EnvOptions {
        a_rst: RangeOption::Range(0.05, 3.0),
        ..EnvOptions::default()
    })
    .unwrap_err();
    assert_eq!((e.field.as_str(), e.value.as_str()), ("a_rst (high)", "3"));
    let env = Env::new(EnvOptions::default()).unwrap();
    let mut ep = env.initial();
    let e = env.reset(&mut ep, start(f64::NAN)).unwrap_err();
    assert_eq!(e.field, "speed_kmh");
    for bad in [0.0, -0.1, f64::NAN, 2.5] {
        let e = env.reset(&mut ep, at(360.0, 0, bad, 1.0)).unwrap_err();
        assert_eq!(e.field, "a_rst");
        assert!(
            e.allowed.contains("configured range [0.1, 0.1]"),
            "{}",
            e.allowed
        );
    }
    assert!(matches!(
        env.step(&mut ep, &[0.0]),
        Err(Error::Action(ActionError::Length { .. }))
    ));
    assert!(matches!(
        env.step(&mut ep, &[f32::INFINITY, 0.0, 0.0]),
        Err(Error::Action(ActionError::NotFinite { index: 0, .. }))
    ));
}

#[test]
fn voltage_action_changes_the_response_and_the_effort() {
    let env = Env::new(EnvOptions {
        action_mode: ActionMode::Voltage,
        ..EnvOptions::default()
    })
    .unwrap();
    assert_eq!(env.spec().act_dim, 12);
    let zero = vec![0.0f32; 12];
    let push = vec![0.5f32; 12];
    let mut a = env.initial();
    let mut b = env.initial();
    env.reset(&mut a, start(360.0)).unwrap();
    env.reset(&mut b, start(360.0)).unwrap();
    let (mut sa, mut sb) = (
        env.step(&mut a, &zero).unwrap(),
        env.step(&mut b, &push).unwrap(),
    );
    for _ in 0..20 {
        sa = env.step(&mut a, &zero).unwrap();
        sb = env.step(&mut b, &push).unwrap();
    }
    assert_ne!(sa.terms.effort, sb.terms.effort);
    assert_ne!(a.voltages(), b.voltages());
}

#[test]
fn velocity_and_stroke_channels_are_the_simulations_dofs_scaled() {
    use crate::rl::observation::{
        BODY_VELOCITY, MAGNET_VELOCITY, STROKE, STROKE_SCALE, TRAIN_LEN, VEHICLE_LEN,
        VELOCITY_SCALE,
    };
    let env = Env::new(EnvOptions::default()).unwrap();
    let names = &env.spec().observation.names;
    assert_eq!(names[TRAIN_LEN + 4], "car_body_velocity_1");
    assert_eq!(names[TRAIN_LEN + 5], "suspension_stroke_1");
    assert_eq!(names[TRAIN_LEN + 6], "magnet_velocity_1");
    let mut ep = env.initial();
    env.reset(&mut ep, start(360.0)).unwrap();
    let mut obs = vec![0.0f32; env.spec().observation.len()];
    let mut peak = [0.0f64; 3];
    // The whole passage (a constant action).
    for step in 0.. {
        let done = env.step(&mut ep, &[0.0; 3]).unwrap().terminated;
        env.observation(&ep, &mut obs);
        let sim = ep.simulation();
        for k in 0..sim.model().count {
            let d = &sim.state().vehicles[k];
            let (y1, y2) = (d.u[0], d.u[1]);
            let o = &obs[TRAIN_LEN + k * VEHICLE_LEN..];
            assert_eq!(
                o[4],
                BODY_VELOCITY.clip(d.ud[1] / VELOCITY_SCALE),
                "{step} {k}"
            );
            assert_eq!(o[5], STROKE.clip((y2 - y1) / STROKE_SCALE), "{step} {k}");
            assert_eq!(
                o[6],
                MAGNET_VELOCITY.clip(d.ud[0] / VELOCITY_SCALE),
                "{step} {k}"
            );
            for (p, x) in peak.iter_mut().zip(&o[4..7]) {
                *p = p.max(x.abs() as f64);
            }
        }
        if done {
            assert!(step > 100);
            break;
        }
    }
    // The vehicles move (the channels are not stuck at 0) and stay well inside the bounds
    // (measured with the fixed PI: about 0.6, 2.3 and 4.6).
    eprintln!("peak |y2'|, |y2 - y1|, |y1'| (scaled) at 360 km/h: {peak:?}");
    for p in peak {
        assert!(p > 0.01 && p < 0.5 * BODY_VELOCITY.high as f64, "{peak:?}");
    }
}

#[test]
fn a_rst_of_the_start_drives_the_channel_the_reward_and_the_stats() {
    let env = Env::new(EnvOptions {
        a_rst: RangeOption::Range(0.05, 0.2),
        ..EnvOptions::default()
    })
    .unwrap();
    assert_eq!(env.spec().draw(&A_RST).range, (0.05, 0.2));
    assert_eq!(env.spec().observation.names[4], "a_rst");
    assert_eq!(env.spec().observation.len(), 6 + 7 * 12);
    let run = |a_rst: f64| {
        let mut ep = env.initial();
        let s = at(360.0, 0, a_rst, 1.0);
        env.reset(&mut ep, s).unwrap();
        let mut obs = vec![0.0f32; env.spec().observation.len()];
        let mut steps = Vec::new();
        for _ in 0..50 {
            steps.push(env.step(&mut ep, &[0.2, 0.1, 0.0]).unwrap());
        }
        env.observation(&ep, &mut obs);
        let mut stats = [0.0; STATS];
        env.stats(&ep, &mut stats);
        (obs, steps, stats, ep)
    };
    let (oa, sa, ta, ea) = run(0.05);
    let (ob, sb, tb, eb) = run(0.2);
    assert_eq!(oa[4], (0.05f64 / 0.2) as f32);
    assert_eq!(ob[4], 1.0);
    assert_eq!(
        (ta[Stat::ARst.index()], tb[Stat::ARst.index()]),
        (0.05, 0.2)
    );
    assert_eq!((ea.a_rst(), eb.a_rst()), (0.05, 0.2));
    // Same dynamics (a_rst only scales), so the body channel and the cost scale with it.
    assert_eq!(ta[Stat::AVMax.index()], tb[Stat::AVMax.index()]);
    let body = 6 + 1; // car_body_acceleration_1
    let a_v = ea.simulation().car_body_acceleration(0);
    assert_eq!(oa[body], ((a_v / 0.05) as f32).clamp(-20.0, 20.0));
    assert_eq!(ob[body], ((a_v / 0.2) as f32).clamp(-20.0, 20.0));
    let (x, y) = (sa[40].terms, sb[40].terms);
    assert!(x.acceleration > 0.0 && x.acceleration < 10.0);
    assert!((x.acceleration / y.acceleration - 16.0).abs() < 1e-9);
}

#[test]
fn configured_psd_guideway_is_the_simulation_of_that_guideway() {
    // irregularity.kind = psd and irregularity.seed from the configuration (the option
    // `irregularity` left at "none"): every episode on that guideway, whatever the start's
    // seed; the zero voltage correction is the configuration's passage, bit for bit.
    let config = Overrides(vec![
        (
            "irregularity.kind".into(),
            Override::Value(Some("psd".into())),
        ),
        (
            "irregularity.seed".into(),
            Override::Value(Some(toml::Value::Integer(1001))),
        ),
    ]);
    let env = Env::new(EnvOptions {
        config: Some(config),
        action_mode: ActionMode::Voltage,
        // Without a hand-over the run-in is the configured design's, as in `simulate`.
        hand_over: 0.0,
        ..EnvOptions::default()
    })
    .unwrap();
    assert!(!env.spec().psd);
    let (ep, _) = run_episode(&env, at(450.0, 7, 0.1, 1.0), &[0.0; 12]);
    assert_eq!(ep.params().irregularity.seed, 1001);
    let mut p = crate::Params::resonance();
    p.irregularity.kind = crate::IrregularityKind::Psd;
    p.irregularity.seed = 1001;
    p.train.speed_kmh = 450.0;
    let reference = crate::simulate(&p).unwrap();
    assert_eq!(ep.simulation().summary(), reference);
    let smooth = {
        p.irregularity.kind = crate::IrregularityKind::None;
        crate::simulate(&p).unwrap()
    };
    assert_ne!(reference.a_v_max, smooth.a_v_max);
}
