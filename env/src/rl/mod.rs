//! The reinforcement-learning environment `Maglev-v0`, pure Rust: the Python package
//! `maglev_gym` only marshals to it.
//!
//! Shaped like Gymnasium's functional environment: [`EnvOptions`] (the single list of options,
//! serde, with defaults) build an immutable [`Env`]; an [`Episode`] is the state, started by
//! [`Env::initial`] and [`Env::reset`], advanced by [`Env::transition`], read by
//! [`Env::observation`], [`Env::reward`] (its [`RewardTerms`] apart) and [`Env::terminal`];
//! [`Env::step`] composes them. [`Env::stats`] writes what `info` carries ([`Stat`]).
//! [`Recorded`] keeps beside an episode the [`Record`] that replays it bit for bit (copies and
//! pickles in the bindings); [`MemoryEstimate`] sizes a batch before it is allocated.
//!
//! ```
//! use maglev_env::rl::{Env, EnvOptions, EpisodeStart};
//! let env = Env::new(EnvOptions::default()).unwrap();
//! let mut episode = env.initial();
//! env.reset(&mut episode, EpisodeStart { speed_kmh: 360.0, seed: 0 }).unwrap();
//! let mut obs = vec![0.0f32; env.spec().observation.len()];
//! let step = env.step(&mut episode, &[0.0, 0.0]).unwrap();
//! env.observation(&episode, &mut obs);
//! assert!(step.reward <= 0.0 && !step.terminated);
//! ```

pub mod action;
pub mod env;
pub mod memory;
pub mod observation;
pub mod options;
pub mod reward;
pub mod snapshot;
pub mod stats;

pub use action::{gains_from_action, ActionError, KI_RANGE, ZETA_RANGE};
pub use env::{Env, EnvSpec, Episode, EpisodeStart, Error, SideView, Step, Transition};
pub use memory::MemoryEstimate;
pub use observation::ObservationSpec;
pub use options::{configure, ActionMode, EnvOptions, Override, Overrides, SpeedOption};
pub use reward::{RewardTerms, RewardWeights};
pub use snapshot::{Record, Recorded};
pub use stats::{stat_names, status_names, Stat, STATS, STATUSES};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::Status;
    use crate::params::ControlLaw;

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

    fn start(speed_kmh: f64) -> EpisodeStart {
        EpisodeStart { speed_kmh, seed: 0 }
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

    #[test]
    fn constant_gain_episode_is_the_simulation_of_those_gains() {
        let options = EnvOptions {
            config: Some(Overrides(vec![(
                "train.count".into(),
                Override::Value(Some(toml::Value::Integer(3))),
            )])),
            ..EnvOptions::default()
        };
        let env = Env::new(options).unwrap();
        let (ep, steps) = run_episode(&env, start(250.0), &[0.6, -0.5]);
        let summary = ep.simulation().summary();
        assert_eq!(summary.status, Status::Ok);
        let mut stats = vec![0.0; STATS];
        env.stats(&ep, &mut stats);
        let (ki, zeta) = gains_from_action(0.6f32 as f64, -0.5);
        assert_eq!(stats[Stat::Ki.index()], ki);
        assert_eq!(stats[Stat::Zeta.index()], zeta);
        assert_eq!(stats[Stat::Steps.index()], steps.len() as f64);
        let mut p = ep.params().clone();
        p.control.ki = ki;
        p.control.zeta = zeta;
        p.control.kp = None;
        let reference = crate::simulate(&p).unwrap();
        assert_eq!(stats[Stat::AVMax.index()], reference.a_v_max);
        assert_eq!(stats[Stat::AGMax.index()], reference.a_g_max);
        assert_eq!(summary, reference);
        for s in &steps {
            let t = s.terms;
            assert!(!t.failed && t.acceleration >= 0.0 && t.exceedance >= 0.0 && t.effort >= 0.0);
            assert!(t.cost <= 10.0 && s.reward == -t.cost);
        }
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
            env.reset(
                &mut ep,
                EpisodeStart {
                    speed_kmh: 300.0,
                    seed,
                },
            )
            .unwrap();
            let mut obs = vec![0.0f32; env.spec().observation.len()];
            let mut out = Vec::new();
            for _ in 0..40 {
                env.step(&mut ep, &[0.3, -0.2]).unwrap();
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
            a_rst: -1.0,
            ..EnvOptions::default()
        })
        .unwrap_err();
        assert_eq!(e.field, "a_rst");
        let env = Env::new(EnvOptions::default()).unwrap();
        let mut ep = env.initial();
        let e = env.reset(&mut ep, start(f64::NAN)).unwrap_err();
        assert_eq!(e.field, "speed_kmh");
        assert!(matches!(
            env.step(&mut ep, &[0.0]),
            Err(Error::Action(ActionError::Length { .. }))
        ));
        assert!(matches!(
            env.step(&mut ep, &[f32::INFINITY, 0.0]),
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
}
