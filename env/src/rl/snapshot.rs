//! Copies of an episode by deterministic replay: a [`Recorded`] episode keeps, beside the
//! [`Episode`], its [`Record`]: how the current episode started (its PSD seed and draws) and every
//! action applied since. The simulation is deterministic (same options, start and actions give
//! bit-identical states), so [`Recorded::replay`] on an [`Env`] built from the same options
//! rebuilds the state bit for bit from the record alone: this is how the Python bindings pickle
//! an environment, without serialising the stepper's internals.
//!
//! Cost: an episode is at most one passage, so a record holds at most
//! [`super::EnvSpec::max_episode_steps`] actions of `act_dim` f32 each (330 x 2 for the
//! Section 5.2 passage: 2.6 kB), and a replay costs at most one passage of stepping (about 5 ms
//! for the Section 5.2 passage). The record's buffer is reserved for the whole episode at each
//! reset, so that stepping a recorded episode allocates nothing.

use super::action::check_action;
use super::draws::EpisodeStart;
use super::env::{Env, Episode, Error, Step};
use crate::params::ConfigError;
use serde::{Deserialize, Serialize};

/// How the current episode of a [`Recorded`] came about: what replays it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The start (PSD seed and draws) of the current episode; `None`: the initial episode
    /// of [`Env::initial`], never reset.
    pub start: Option<EpisodeStart>,
    /// Every action applied to the current episode since its start, `act_dim` components
    /// each, concatenated (steps of a finished episode, which change nothing, are not kept).
    pub actions: Vec<f32>,
}

impl Record {
    /// Number of recorded steps for actions of `act_dim` components.
    pub fn steps(&self, act_dim: usize) -> usize {
        self.actions.len() / act_dim.max(1)
    }
}

/// An [`Episode`] with the [`Record`] that replays it.
#[derive(Debug, Clone)]
pub struct Recorded {
    episode: Episode,
    record: Record,
}

impl Recorded {
    /// The initial episode of `env` ([`Env::initial`]), with an empty record.
    pub fn new(env: &Env) -> Recorded {
        Recorded {
            episode: env.initial(),
            record: Record::default(),
        }
    }

    /// The episode.
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    /// Its record.
    pub fn record(&self) -> &Record {
        &self.record
    }

    /// [`Env::reset`], recorded: on success the record restarts at `start`.
    pub fn reset(&mut self, env: &Env, start: EpisodeStart) -> Result<(), ConfigError> {
        env.reset(&mut self.episode, start)?;
        self.record.start = Some(start);
        self.record.actions.clear();
        let steps = self.episode.simulation().model().steps;
        let capacity = steps.div_ceil(env.spec().substeps) * env.spec().act_dim;
        self.record.actions.reserve(capacity);
        Ok(())
    }

    /// [`Env::step`], recorded. A well-formed action applied to a running episode is
    /// recorded whatever the outcome (a refused gain change leaves its trace in the episode,
    /// and the replay refuses it the same way); a malformed action changes nothing and is not.
    pub fn step(&mut self, env: &Env, action: &[f32]) -> Result<Step, Error> {
        if !env.terminal(&self.episode) && check_action(action, env.spec().act_dim).is_ok() {
            self.record.actions.extend_from_slice(action);
        }
        env.step(&mut self.episode, action)
    }

    /// The episode that `record` describes, rebuilt on `env` (which must have been built
    /// from the same options as the recorded one): bit for bit the recorded state.
    pub fn replay(env: &Env, record: &Record) -> Result<Recorded, Error> {
        let a = env.spec().act_dim;
        // `usize::is_multiple_of` needs Rust 1.87; the project supports 1.80.
        #[allow(clippy::manual_is_multiple_of)]
        if record.actions.len() % a != 0 {
            return Err(ConfigError::new(
                "record.actions",
                format!("{} values", record.actions.len()),
                format!("a whole number of actions of {a} components"),
            )
            .into());
        }
        let mut out = Recorded::new(env);
        if let Some(start) = record.start {
            out.reset(env, start)?;
        }
        for action in record.actions.chunks_exact(a) {
            check_action(action, a)?;
            if env.terminal(&out.episode) {
                return Err(ConfigError::new(
                    "record.actions",
                    format!("{} steps", record.steps(a)),
                    format!(
                        "at most the {} steps of the recorded episode",
                        out.episode.steps()
                    ),
                )
                .into());
            }
            // The recorded run met the same outcome at this step (determinism): a refused
            // gain change is refused again and leaves the same state.
            let _ = out.step(env, action);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ControlLaw;
    use crate::params::{Override, Overrides};
    use crate::rl::{ActionMode, EnvOptions, SpeedOption, STATS};

    fn at(speed_kmh: f64, seed: u64, a_rst: f64, av_scale: f64) -> EpisodeStart {
        EpisodeStart {
            seed,
            draws: [speed_kmh, a_rst, av_scale],
        }
    }

    fn state(env: &Env, r: &Recorded) -> (Vec<f32>, Vec<u64>, Vec<u64>) {
        let mut obs = vec![0.0f32; env.spec().observation.len()];
        let mut stats = vec![0.0f64; STATS];
        env.observation(r.episode(), &mut obs);
        env.stats(r.episode(), &mut stats);
        let sim = r.episode().simulation();
        let mut raw: Vec<u64> = (0..env.spec().count)
            .flat_map(|k| {
                let (u, ud, udd) = sim.vehicle_state(k);
                [u, ud, udd].into_iter().flatten().map(f64::to_bits)
            })
            .collect();
        raw.extend(sim.modal_displacement().iter().map(|x| x.to_bits()));
        raw.extend(r.episode().voltages().iter().map(|x| x.to_bits()));
        raw.push(sim.time().to_bits());
        (obs, stats.iter().map(|x| x.to_bits()).collect(), raw)
    }

    /// A PSD episode with a speed range, random-looking gain actions, replayed mid-episode:
    /// the copy equals the original bit for bit, and both continue identically.
    fn check_replay(options: EnvOptions, action: impl Fn(usize, usize) -> f32) {
        let env = Env::new(options).unwrap();
        let a = env.spec().act_dim;
        let mut original = Recorded::new(&env);
        let start = at(287.5, 11, 0.137, 1.0);
        original.reset(&env, start).unwrap();
        let act = |t: usize| (0..a).map(|j| action(t, j)).collect::<Vec<f32>>();
        for t in 0..60 {
            original.step(&env, &act(t)).unwrap();
        }
        let copy_env = Env::new(env.options().clone()).unwrap();
        let mut copy = Recorded::replay(&copy_env, original.record()).unwrap();
        assert_eq!(copy.record(), original.record());
        assert_eq!(original.record().start, Some(start));
        assert_eq!(copy.episode().a_rst(), 0.137);
        assert_eq!(state(&env, &original), state(&copy_env, &copy));
        for t in 60..400 {
            let (s1, s2) = (
                original.step(&env, &act(t)).unwrap(),
                copy.step(&copy_env, &act(t)).unwrap(),
            );
            assert_eq!(s1, s2);
            assert_eq!(state(&env, &original), state(&copy_env, &copy));
        }
        assert!(env.terminal(original.episode()), "the passage should end");
        // Steps of a finished episode are not recorded: the record stays one passage long.
        let steps = original.record().steps(a);
        original.step(&env, &act(0)).unwrap();
        assert_eq!(original.record().steps(a), steps);
        assert_eq!(steps, original.episode().steps());
    }

    fn psd_options() -> EnvOptions {
        EnvOptions {
            irregularity: Some(crate::IrregularityKind::Psd),
            speed_kmh: Some(SpeedOption::Range(200.0, 400.0)),
            a_rst: SpeedOption::Range(0.05, 0.2),
            config: Some(Overrides(vec![(
                "train.count".into(),
                Override::Value(Some(toml::Value::Integer(3))),
            )])),
            ..EnvOptions::default()
        }
    }

    #[test]
    fn replay_of_gain_actions_is_bit_identical() {
        check_replay(psd_options(), |t, j| {
            (((t * 7 + j * 3) % 17) as f32 / 8.0 - 1.0) * 0.9
        });
    }

    #[test]
    fn replay_of_voltage_actions_and_a_lost_levitation_is_bit_identical() {
        check_replay(
            EnvOptions {
                action_mode: ActionMode::Voltage,
                ..psd_options()
            },
            |t, j| if (t / 5 + j) % 2 == 0 { 0.8 } else { -0.6 },
        );
        let env = Env::new(EnvOptions {
            law: Some(ControlLaw::Paper),
            ..EnvOptions::default()
        })
        .unwrap();
        let mut original = Recorded::new(&env);
        while !env.terminal(original.episode()) {
            original.step(&env, &[0.1, 0.2]).unwrap();
        }
        let copy = Recorded::replay(&env, original.record()).unwrap();
        assert_eq!(original.record().start, None);
        assert_eq!(state(&env, &original), state(&env, &copy));
        assert!(env.terminal(copy.episode()));
    }

    #[test]
    fn bad_records_are_errors() {
        let env = Env::new(EnvOptions::default()).unwrap();
        let odd = Record {
            start: None,
            actions: vec![0.0; 4],
        };
        assert!(matches!(
            Recorded::replay(&env, &odd),
            Err(Error::Config(e)) if e.field == "record.actions"
        ));
        let nan = Record {
            start: Some(at(300.0, 0, 0.1, 1.0)),
            actions: vec![0.0, f32::NAN, 0.0],
        };
        assert!(matches!(
            Recorded::replay(&env, &nan),
            Err(Error::Action(_))
        ));
        let bad_speed = Record {
            start: Some(at(-1.0, 0, 0.1, 1.0)),
            actions: Vec::new(),
        };
        assert!(matches!(
            Recorded::replay(&env, &bad_speed),
            Err(Error::Config(e)) if e.field == "speed_kmh"
        ));
        let bad_av_scale = Record {
            start: Some(at(300.0, 0, 0.1, -1.0)),
            actions: Vec::new(),
        };
        assert!(matches!(
            Recorded::replay(&env, &bad_av_scale),
            Err(Error::Config(e)) if e.field == "av_scale"
        ));
        let bad_a_rst = Record {
            start: Some(at(300.0, 0, 0.0, 1.0)),
            actions: Vec::new(),
        };
        assert!(matches!(
            Recorded::replay(&env, &bad_a_rst),
            Err(Error::Config(e)) if e.field == "a_rst"
        ));
        let too_long = Record {
            start: Some(at(360.0, 0, 0.1, 1.0)),
            actions: vec![0.0; 3 * 400],
        };
        assert!(matches!(
            Recorded::replay(&env, &too_long),
            Err(Error::Config(e)) if e.field == "record.actions"
        ));
    }
}
