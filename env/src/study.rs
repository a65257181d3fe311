//! Parameter studies: many constant-gain passages, each a preset with its own overrides, and
//! one flat row of results per passage (what `python -m maglev_gym.study` writes to its CSV).
//!
//! A passage is configured by [`configure`] (preset, then the overrides in order, validated)
//! and run by [`run`]; both are pure functions of their input, so a study gives the same rows,
//! bit for bit, however its passages are batched, ordered or distributed.
//!
//! ```
//! use maglev_env::rl::{Override, Overrides};
//! use maglev_env::study;
//! let speed = Overrides(vec![(
//!     "train.speed_kmh".to_string(),
//!     Override::Value(Some(toml::Value::Float(200.0))),
//! )]);
//! let p = study::configure("resonance", &speed, 0).unwrap();
//! let row = study::run(&p).unwrap();
//! assert_eq!((row.status.as_str(), row.ki), ("ok", 2.28));
//! ```

use crate::metrics::Status;
use crate::params::{ConfigError, Params};
use crate::rl::{self, Overrides};
use serde::{Deserialize, Serialize};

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

/// Run the configuration to the end with constant gains. A passage that loses levitation or
/// does not converge is a row with its status, never an error.
pub fn run(params: &Params) -> Result<StudyRow, ConfigError> {
    let s = crate::simulate(params)?;
    let failure = s.failure.as_ref();
    Ok(StudyRow {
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
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::Override;

    fn set(pairs: &[(&str, toml::Value)]) -> Overrides {
        Overrides(
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), Override::Value(Some(v.clone()))))
                .collect(),
        )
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
