//! Parameter studies: many constant-gain passages, each a preset with its own overrides, and
//! one flat row of results per passage (what `python -m maglev_gym.study` writes to its CSV).
//!
//! A passage is configured by [`configure`] (preset, then the overrides in order, validated)
//! and run by [`run`]; both are pure functions of their input, so a study gives the same rows,
//! bit for bit, however its passages are batched, ordered or distributed.
//!
//! ```
//! use maglev_env::rl::Overrides;
//! use maglev_env::study;
//! let speed = Overrides::from_values(&[("train.speed_kmh", toml::Value::Float(200.0))]);
//! let p = study::configure("resonance", &speed, 0).unwrap();
//! let row = study::run(&p).unwrap();
//! assert_eq!((row.status.as_str(), row.ki), ("ok", 2.28));
//! ```

use crate::irregularity::Profile;
use crate::metrics::{Status, Summary};
use crate::params::{ConfigError, IrregularityKind, Params};
use crate::rl::{self, Overrides};
use crate::simulation::{Model, Simulation};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::Arc;

/// The results of one passage: the gains in force, then the [`crate::Summary`] flattened
/// (scalars only; the failure, when there is one, as three columns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRow {
    /// Proportional gain Kp in force (V m/A): `control.kp`, else 2 zeta sqrt(Gamma0 Ki).
    pub kp: f64,
    /// Integral gain Ki (V m/A/s).
    pub ki: f64,
    /// `ok`, `levitation_lost` or `not_converged`.
    pub status: Status,
    /// a_v,max: max over vehicles and time of |car-body acceleration| (m/s^2).
    pub a_v_max: f64,
    /// a_g,max: max over time of |mid-span guideway acceleration| (m/s^2).
    pub a_g_max: f64,
    /// Max over time of |mid-span deflection| (m).
    pub u_mid_max: f64,
    /// Smallest gap of any vehicle (m); `None` without a gap.
    pub gap_min: Option<f64>,
    /// Largest gap of any vehicle (m); `None` without a gap.
    pub gap_max: Option<f64>,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Newmark steps taken.
    pub steps: usize,
    /// Mean equilibrium iterations per step.
    pub mean_iterations: f64,
    /// a_v,max of the first vehicle (m/s^2).
    pub a_v_max_first: f64,
    /// a_v,max of the last vehicle (m/s^2).
    pub a_v_max_last: f64,
    /// Largest |coil voltage| of any vehicle (V); `None` without a coil.
    pub v_max_used: Option<f64>,
    /// Share of vehicle-steps with the coil amplifier at its limit.
    pub saturated_fraction: f64,
    /// Time of the failure (s), when the status is not `ok`.
    pub failure_time: Option<f64>,
    /// Vehicle to blame (0-based), when the status is not `ok` and one vehicle is.
    pub failure_vehicle: Option<usize>,
    /// What happened, when the status is not `ok`.
    pub failure_reason: Option<String>,
}

/// The configuration of passage `index` of a batch: `preset`, then `overrides` in order,
/// validated. An error names the field and the value, and the passage in `allowed`.
pub fn configure(preset: &str, overrides: &Overrides, index: usize) -> Result<Params, ConfigError> {
    rl::configure(preset, Some(overrides))
        .and_then(|p| p.validate().map(|()| p))
        .map_err(|e| ConfigError {
            allowed: format!("{} (passage {index} of the batch)", e.allowed),
            ..e
        })
}

/// Run the configuration to the end with constant gains, as [`crate::simulate`]. A passage
/// that loses levitation or does not converge is a row with its status, never an error.
pub fn run(params: &Params) -> Result<StudyRow, ConfigError> {
    Ok(row(params, &crate::simulate(params)?))
}

/// The irregularity profile of each passage of a batch, drawn once per realisation: passages
/// with the same `[irregularity]` and the same start of track share one profile, drawn over
/// the longest stretch any of them visits. A profile is a grid from the start of track on,
/// each sample the same whatever the grid's length, and a passage reads only the samples of
/// its own stretch ([`Model::track_range`]), so [`run_on`] with these gives what
/// [`crate::simulate`] gives, bit for bit (checked by the tests), at a fraction of the cost
/// (drawing a PSD profile costs several passages' worth of time).
pub fn profiles(params: &[Params]) -> Vec<Arc<Profile>> {
    let smooth = Arc::new(Profile::smooth());
    let mut out = vec![Arc::clone(&smooth); params.len()];
    // (realisation, start of track) -> (end of track, passages)
    let mut groups: HashMap<String, (usize, f64, f64, Vec<usize>)> = HashMap::new();
    for (i, p) in params.iter().enumerate() {
        if p.irregularity.kind != IrregularityKind::Psd {
            continue;
        }
        let (from, to) = Model::track_range(p);
        let key = format!("{:?} {}", p.irregularity, from.to_bits());
        let g = groups.entry(key).or_insert((i, from, to, Vec::new()));
        g.2 = g.2.max(to);
        g.3.push(i);
    }
    for (first, from, to, members) in groups.into_values() {
        let profile = Arc::new(Profile::generate(&params[first].irregularity, from, to));
        for i in members {
            out[i] = Arc::clone(&profile);
        }
    }
    out
}

/// As [`run`] on a given irregularity profile (one of [`profiles`]).
pub fn run_on(params: &Params, profile: &Arc<Profile>) -> Result<StudyRow, ConfigError> {
    let model = Model::with_profile(params, Arc::clone(profile))?;
    Ok(row(params, &Simulation::new(Arc::new(model)).run_to_end()))
}

fn row(params: &Params, s: &Summary) -> StudyRow {
    let failure = s.failure.as_ref();
    StudyRow {
        kp: params.kp(),
        ki: params.control.ki,
        status: s.status,
        a_v_max: s.a_v_max,
        a_g_max: s.a_g_max,
        u_mid_max: s.u_mid_max,
        gap_min: s.gap_min,
        gap_max: s.gap_max,
        t_end: s.t_end,
        steps: s.steps,
        mean_iterations: s.mean_iterations,
        a_v_max_first: s.a_v_max_first,
        a_v_max_last: s.a_v_max_last,
        v_max_used: s.v_max_used,
        saturated_fraction: s.saturated_fraction,
        failure_time: failure.map(|f| f.time),
        failure_vehicle: failure.and_then(|f| f.vehicle),
        failure_reason: failure.map(|f| f.reason.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(pairs: &[(&str, toml::Value)]) -> Overrides {
        Overrides::from_values(pairs)
    }

    #[test]
    fn a_row_is_the_summary_of_simulate() {
        let o = set(&[("train.speed_kmh", toml::Value::Float(300.0))]);
        let p = configure("resonance", &o, 0).unwrap();
        let row = run(&p).unwrap();
        let s = crate::simulate(&p).unwrap();
        assert_eq!(
            (row.a_v_max, row.a_g_max, row.steps),
            (s.a_v_max, s.a_g_max, s.steps)
        );
        assert_eq!(row.kp, p.kp());
        assert!(row.failure_reason.is_none() && row.status == Status::Ok);
    }

    #[test]
    fn shared_profiles_give_the_rows_of_simulate() {
        let mut batch = Vec::new();
        for (seed, speed) in [(1, 150.0), (1, 600.0), (2, 360.0), (1, 360.0)] {
            let o = set(&[
                ("train.count", toml::Value::Integer(3)),
                ("irregularity.kind", toml::Value::String("psd".into())),
                ("irregularity.seed", toml::Value::Integer(seed)),
                ("train.speed_kmh", toml::Value::Float(speed)),
            ]);
            batch.push(configure("resonance", &o, 0).unwrap());
        }
        batch.push(configure("resonance", &Overrides::default(), 0).unwrap());
        let profiles = profiles(&batch);
        assert!(Arc::ptr_eq(&profiles[0], &profiles[1]) && Arc::ptr_eq(&profiles[0], &profiles[3]));
        assert!(!Arc::ptr_eq(&profiles[0], &profiles[2]) && profiles[4].is_smooth());
        for (p, profile) in batch.iter().zip(&profiles) {
            assert_eq!(run_on(p, profile).unwrap(), run(p).unwrap());
        }
    }

    #[test]
    fn a_lost_passage_is_a_row_with_its_failure() {
        let o = set(&[("control.law", toml::Value::String("paper".into()))]);
        let row = run(&configure("resonance", &o, 0).unwrap()).unwrap();
        assert_eq!(row.status, Status::LevitationLost);
        assert!(row.failure_time.is_some() && row.failure_reason.is_some());
    }

    #[test]
    fn a_bad_value_names_field_value_and_passage() {
        let o = set(&[("train.speed_kmh", toml::Value::Float(-5.0))]);
        let e = configure("resonance", &o, 7).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("train.speed_kmh", "-5")
        );
        assert!(e.allowed.ends_with("(passage 7 of the batch)"), "{e}");
        assert!(configure("nope", &Overrides::default(), 0).is_err());
    }
}
