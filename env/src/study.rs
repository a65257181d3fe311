//! Parameter studies: many constant-gain passages, each a preset with its own overrides, and
//! one flat row of results per passage (what `python -m maglev_gym.study` writes to its CSV).
//!
//! A study's passages are configured by [`configure`] (preset, then each passage's overrides
//! in order, validated) and run by [`run`] on the batch runner ([`crate::batch`]); both are
//! pure functions of their input, so a study gives the same rows, bit for bit, however its
//! passages are batched, ordered or distributed. A row is the passage's gains and its
//! [`Summary`]; its columns ([`columns`]) are the scalars of the summary, read by one table.
//!
//! ```
//! use maglev_env::params::Overrides;
//! use maglev_env::study;
//! let speed = Overrides::from_values(&[("train.speed_kmh", toml::Value::Float(200.0))]);
//! let params = study::configure("resonance", &[speed]).unwrap();
//! let rows = study::run(&params, true).unwrap();
//! assert_eq!((rows[0].summary.status.as_str(), rows[0].ki), ("ok", 2.28));
//! ```

use crate::batch;
use crate::metrics::{Status, Summary};
use crate::params::{configure as configure_one, ConfigError, Overrides, Params};
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// The results of one passage: the gains in force and the summary of the run. It serialises
/// to one flat row, the [`columns`] in order (scalars only; the failure, when there is one, as
/// three columns).
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRow {
    /// Proportional gain Kp in force (V m/A): `control.kp`, else 2 zeta sqrt(Gamma0 Ki).
    pub kp: f64,
    /// Integral gain Ki (V m/A/s).
    pub ki: f64,
    /// What the passage gave ([`crate::simulate`]).
    pub summary: Summary,
}

/// One cell of a row.
enum Cell<'a> {
    Number(f64),
    Count(usize),
    Status(Status),
    Text(&'a str),
    Missing,
}

impl Serialize for Cell<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Cell::Number(x) => s.serialize_f64(*x),
            Cell::Count(n) => n.serialize(s),
            Cell::Status(status) => status.serialize(s),
            Cell::Text(text) => s.serialize_str(text),
            Cell::Missing => s.serialize_none(),
        }
    }
}

fn number(x: Option<f64>) -> Cell<'static> {
    x.map_or(Cell::Missing, Cell::Number)
}

/// A column: its name and how a row gives its cell.
type Column = (&'static str, for<'a> fn(&'a StudyRow) -> Cell<'a>);

/// The columns of a row, in order: the single list (the CSV header of a study, the keys of
/// the bindings' `simulate_batch` rows).
const COLUMNS: &[Column] = &[
    // Kp, Ki in force (V m/A, V m/A/s).
    ("kp", |r| Cell::Number(r.kp)),
    ("ki", |r| Cell::Number(r.ki)),
    // `ok`, `levitation_lost` or `not_converged`.
    ("status", |r| Cell::Status(r.summary.status)),
    // a_v,max, a_g,max (m/s^2), max |mid-span deflection| (m).
    ("a_v_max", |r| Cell::Number(r.summary.a_v_max)),
    ("a_g_max", |r| Cell::Number(r.summary.a_g_max)),
    ("u_mid_max", |r| Cell::Number(r.summary.u_mid_max)),
    // Smallest and largest gap of any vehicle (m), missing without a gap.
    ("gap_min", |r| number(r.summary.gap_min)),
    ("gap_max", |r| number(r.summary.gap_max)),
    // Simulated time reached (s), Newmark steps, mean equilibrium iterations per step.
    ("t_end", |r| Cell::Number(r.summary.t_end)),
    ("steps", |r| Cell::Count(r.summary.steps)),
    ("mean_iterations", |r| {
        Cell::Number(r.summary.mean_iterations)
    }),
    // a_v,max of the first and of the last vehicle (m/s^2).
    ("a_v_max_first", |r| Cell::Number(r.summary.a_v_max_first)),
    ("a_v_max_last", |r| Cell::Number(r.summary.a_v_max_last)),
    // Largest |coil voltage| (V), missing without a coil; share of saturated vehicle-steps.
    ("v_max_used", |r| number(r.summary.v_max_used)),
    ("saturated_fraction", |r| {
        Cell::Number(r.summary.saturated_fraction)
    }),
    // Roughness index: RMS sensed rail acceleration (m/s^2), `docs/model.md` 5.10.
    ("roughness_index", |r| {
        Cell::Number(r.summary.roughness_index)
    }),
    // The failure, when the status is not `ok`: time (s), vehicle (0-based), what happened.
    ("failure_time", |r| {
        number(r.summary.failure.as_ref().map(|f| f.time))
    }),
    ("failure_vehicle", |r| {
        let vehicle = r.summary.failure.as_ref().and_then(|f| f.vehicle);
        vehicle.map_or(Cell::Missing, Cell::Count)
    }),
    ("failure_reason", |r| match &r.summary.failure {
        Some(f) => Cell::Text(&f.reason),
        None => Cell::Missing,
    }),
];

/// The names of the columns of a row, in order.
pub fn columns() -> impl Iterator<Item = &'static str> {
    COLUMNS.iter().map(|(name, _)| *name)
}

impl Serialize for StudyRow {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(COLUMNS.len()))?;
        for (name, cell) in COLUMNS {
            map.serialize_entry(name, &cell(self))?;
        }
        map.end()
    }
}

/// The configurations of a study's passages: `preset`, then the overrides of each passage
/// in order, validated. An error names the field and the value, and the passage in `allowed`.
pub fn configure(preset: &str, passages: &[Overrides]) -> Result<Vec<Params>, ConfigError> {
    let passage = |(index, overrides): (usize, &Overrides)| {
        configure_one(preset, Some(overrides))
            .and_then(|p| p.validate().map(|()| p))
            .map_err(|e| ConfigError {
                allowed: format!("{} (passage {index} of the batch)", e.allowed),
                ..e
            })
    };
    passages.iter().enumerate().map(passage).collect()
}

/// Run every passage to the end with constant gains ([`batch::run`], over the rayon pool when
/// `parallel`; the rows are the same either way), one row per passage.
pub fn run(params: &[Params], parallel: bool) -> Result<Vec<StudyRow>, ConfigError> {
    let options = batch::Options {
        parallel,
        ..batch::Options::default()
    };
    let summaries = batch::run(params, options, &|_| {});
    let rows = params.iter().zip(summaries).map(|(p, summary)| {
        Ok(StudyRow {
            kp: p.kp(),
            ki: p.control.ki,
            summary: summary?,
        })
    });
    rows.collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(pairs: &[(&str, toml::Value)]) -> Overrides {
        Overrides::from_values(pairs)
    }

    /// A row as toml: the columns, in order, with their values.
    fn toml_row(row: &StudyRow) -> String {
        toml::to_string(row).unwrap()
    }

    #[test]
    fn a_row_is_the_summary_of_simulate() {
        let o = set(&[("train.speed_kmh", toml::Value::Float(300.0))]);
        let p = configure("resonance", &[o]).unwrap();
        let row = run(&p, false).unwrap().remove(0);
        assert_eq!(row.summary, crate::simulate(&p[0]).unwrap());
        assert_eq!((row.kp, row.ki), (p[0].kp(), 2.28));
        let text = toml_row(&row);
        let keys: Vec<&str> = text.lines().filter_map(|l| l.split(" = ").next()).collect();
        // toml leaves the missing cells out: the failure's three columns.
        let present: Vec<&str> = columns().filter(|c| !c.starts_with("failure")).collect();
        assert_eq!(keys, present);
        assert!(text.contains("status = \"ok\"\n"), "{text}");
        assert!(
            text.contains(&format!("steps = {}\n", row.summary.steps)),
            "{text}"
        );
    }

    #[test]
    fn a_lost_passage_is_a_row_with_its_failure() {
        let o = set(&[("control.law", toml::Value::String("paper".into()))]);
        let row = run(&configure("resonance", &[o]).unwrap(), true)
            .unwrap()
            .remove(0);
        assert_eq!(row.summary.status, Status::LevitationLost);
        let text = toml_row(&row);
        assert!(text.contains("status = \"levitation_lost\"\n"), "{text}");
        assert!(text.contains("failure_time = ") && text.contains("failure_reason = "));
        assert_eq!(columns().count(), 19);
    }

    #[test]
    fn a_bad_value_names_field_value_and_passage() {
        let good = Overrides::default();
        let o = set(&[("train.speed_kmh", toml::Value::Float(-5.0))]);
        let batch: Vec<Overrides> = (0..7).map(|_| good.clone()).chain([o]).collect();
        let e = configure("resonance", &batch).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("train.speed_kmh", "-5")
        );
        assert!(e.allowed.ends_with("(passage 7 of the batch)"), "{e}");
        assert!(configure("nope", &[good]).is_err());
    }
}
