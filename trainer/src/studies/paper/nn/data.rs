//! The learning database's reader and writer, the error type of the gain models and feature
//! normalisation.
//!
//! The database format is [`crate::results::DatabaseRow`]
//! (`speed_kmh,a_v_max,a_g_max,kp,ki,status`); only `ok` rows are used for learning.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::results::{DatabaseRow, FileError};

/// Errors of the learning database, the normaliser and the neural gain models.
///
/// Every message names the file, field or value at fault.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A file is missing, malformed or cannot be accessed.
    #[error(transparent)]
    File(#[from] FileError),
    /// An `ok` row holds a non-finite number.
    #[error("{path} line {line}: invalid value `{value}` for field `{field}` (a finite number in an `ok` row)")]
    InvalidValue {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// The column name.
        field: String,
        /// The offending value.
        value: String,
    },
    /// The database holds no row with status `ok`.
    #[error("{path}: no row with status `ok` ({total} rows in total); nothing to learn from")]
    NoOkRows {
        /// The CSV file.
        path: PathBuf,
        /// Number of rows read.
        total: usize,
    },
    /// A model folder holds another kind of model than the one asked for.
    #[error("model folder {dir} holds a `{found}` model, expected `{expected}`")]
    ModelMismatch {
        /// The model folder.
        dir: PathBuf,
        /// The kind the caller asked for.
        expected: String,
        /// The kind recorded in `config.json`.
        found: String,
    },
    /// The burn weight record could not be written or read.
    #[error("bad weight record {path}: {message}")]
    Record {
        /// The weight file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Invalid input to a training or inference routine (empty data, bad shape, ...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

impl NnError {
    /// Whether the error is bad input (exit 2) rather than a failure while running.
    pub fn is_input(&self) -> bool {
        match self {
            NnError::File(e) => e.is_input(),
            NnError::Record { .. } => false,
            _ => true,
        }
    }
}

/// The rows with status `ok`, cloned.
pub fn ok_rows(rows: &[DatabaseRow]) -> Vec<DatabaseRow> {
    rows.iter().filter(|r| r.is_ok()).cloned().collect()
}

/// Read the learning database at `path`.
///
/// All rows are returned (also the failed ones); errors are returned for a missing file,
/// malformed CSV, a missing column, an unparsable number or status, a non-finite number in an
/// `ok` row, and a database without any `ok` row.
pub fn read_database(path: impl AsRef<Path>) -> Result<Vec<DatabaseRow>, NnError> {
    let path = path.as_ref();
    let rows: Vec<DatabaseRow> = crate::results::read_csv(path)?;
    for (i, row) in rows.iter().enumerate().filter(|(_, r)| r.is_ok()) {
        let fields = [
            ("speed_kmh", row.speed_kmh),
            ("a_v_max", row.a_v_max),
            ("a_g_max", row.a_g_max),
            ("kp", row.kp),
            ("ki", row.ki),
        ];
        if let Some((field, value)) = fields.into_iter().find(|(_, v)| !v.is_finite()) {
            return Err(NnError::InvalidValue {
                path: path.to_path_buf(),
                line: i as u64 + 2,
                field: field.into(),
                value: value.to_string(),
            });
        }
    }
    if !rows.iter().any(DatabaseRow::is_ok) {
        return Err(NnError::NoOkRows {
            path: path.to_path_buf(),
            total: rows.len(),
        });
    }
    Ok(rows)
}

/// Write `rows` to `path` atomically, so readers never see a half-written database.
pub fn write_database(path: impl AsRef<Path>, rows: &[DatabaseRow]) -> Result<(), NnError> {
    Ok(crate::results::write_csv(path.as_ref(), rows)?)
}

/// How a [`Normaliser`] maps each feature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Scaling {
    /// `(x - mean) / std` per feature.
    Standard,
    /// `lo + (hi - lo) * (x - min) / (max - min)` per feature.
    MinMax {
        /// Image of the feature minimum.
        lo: f64,
        /// Image of the feature maximum.
        hi: f64,
    },
}

/// Per-feature standardisation or min-max scaling, fitted on training data and stored with
/// the model so that inference applies exactly the same map.
///
/// A feature of zero spread is mapped with unit spread (no division by zero).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normaliser {
    /// The scaling kind.
    pub scaling: Scaling,
    /// Per-feature means.
    pub mean: Vec<f64>,
    /// Per-feature sample standard deviations (1 where zero).
    pub std: Vec<f64>,
    /// Per-feature minima.
    pub min: Vec<f64>,
    /// Per-feature maxima.
    pub max: Vec<f64>,
}

impl Normaliser {
    /// Fit per-feature statistics on `rows` (each row one sample of `dim` features).
    pub fn fit<R: AsRef<[f64]>>(rows: &[R], scaling: Scaling) -> Result<Self, NnError> {
        let first = rows
            .first()
            .ok_or_else(|| NnError::InvalidInput("cannot fit a normaliser on no rows".into()))?;
        let dim = first.as_ref().len();
        let n = rows.len() as f64;
        let mut mean = vec![0.0; dim];
        let mut min = vec![f64::INFINITY; dim];
        let mut max = vec![f64::NEG_INFINITY; dim];
        for row in rows {
            let row = row.as_ref();
            if row.len() != dim {
                return Err(NnError::InvalidInput(format!(
                    "normaliser rows have {} and {} features",
                    dim,
                    row.len()
                )));
            }
            for (j, &x) in row.iter().enumerate() {
                if !x.is_finite() {
                    return Err(NnError::InvalidInput(format!(
                        "non-finite value {x} in feature {j}"
                    )));
                }
                mean[j] += x / n;
                min[j] = min[j].min(x);
                max[j] = max[j].max(x);
            }
        }
        let mut std = vec![0.0; dim];
        for row in rows {
            for (j, &x) in row.as_ref().iter().enumerate() {
                std[j] += (x - mean[j]).powi(2);
            }
        }
        for s in &mut std {
            *s = (*s / (n - 1.0).max(1.0)).sqrt();
            if *s <= f64::EPSILON {
                *s = 1.0;
            }
        }
        Ok(Self {
            scaling,
            mean,
            std,
            min,
            max,
        })
    }

    /// Number of features.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    fn range(&self, j: usize) -> f64 {
        let r = self.max[j] - self.min[j];
        if r <= f64::EPSILON {
            1.0
        } else {
            r
        }
    }

    /// Map one raw sample to the normalised space.
    pub fn transform(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .enumerate()
            .map(|(j, &v)| match self.scaling {
                Scaling::Standard => (v - self.mean[j]) / self.std[j],
                Scaling::MinMax { lo, hi } => lo + (hi - lo) * (v - self.min[j]) / self.range(j),
            })
            .collect()
    }

    /// Map one normalised sample back to raw units.
    pub fn inverse(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .enumerate()
            .map(|(j, &v)| match self.scaling {
                Scaling::Standard => self.mean[j] + v * self.std[j],
                Scaling::MinMax { lo, hi } => self.min[j] + (v - lo) / (hi - lo) * self.range(j),
            })
            .collect()
    }

    /// Transform many samples into one row-major `f32` buffer (for a tensor).
    pub fn transform_flat<R: AsRef<[f64]>>(&self, rows: &[R]) -> Vec<f32> {
        rows.iter()
            .flat_map(|r| self.transform(r.as_ref()))
            .map(|v| v as f32)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::results::Status;

    fn sample_rows() -> Vec<DatabaseRow> {
        vec![
            DatabaseRow {
                speed_kmh: 100.0,
                a_v_max: 0.1,
                a_g_max: 0.5,
                kp: 0.08,
                ki: 0.25,
                status: Status::Ok,
            },
            DatabaseRow {
                speed_kmh: 110.0,
                a_v_max: f64::NAN,
                a_g_max: 0.6,
                kp: 0.08,
                ki: 0.25,
                status: Status::LevitationLost,
            },
        ]
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("db.csv");
        write_database(&path, &sample_rows()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("speed_kmh,a_v_max,a_g_max,kp,ki,status"));
        let back = read_database(&path).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], sample_rows()[0]);
        assert!(back[1].a_v_max.is_nan());
        assert_eq!(ok_rows(&back).len(), 1);
        // no temp file left behind
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn missing_file_error_names_the_path() {
        let err = read_database("/nonexistent/dir/db.csv").unwrap_err();
        assert!(matches!(err, NnError::File(FileError::Missing { .. })));
        assert!(err.to_string().contains("/nonexistent/dir/db.csv"), "{err}");
    }

    #[test]
    fn malformed_row_error_names_line_field_and_value() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("db.csv");
        std::fs::write(
            &path,
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,ok\n110,abc,0.5,0.08,0.25,ok\n",
        )
        .unwrap();
        let err = read_database(&path).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, NnError::File(FileError::Csv { line: Some(3), .. })),
            "{msg}"
        );
        assert!(
            msg.contains("a_v_max") && msg.contains("abc") && msg.contains("db.csv"),
            "{msg}"
        );

        std::fs::write(
            &path,
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,ok\n110,0.1\n",
        )
        .unwrap();
        let err = read_database(&path).unwrap_err();
        assert!(matches!(err, NnError::File(FileError::Csv { .. })), "{err}");

        std::fs::write(
            &path,
            "speed_kmh,a_v_max,kp,ki,status\n100,0.1,0.08,0.25,ok\n",
        )
        .unwrap();
        let err = read_database(&path).unwrap_err();
        assert!(err.to_string().contains("a_g_max"), "{err}");

        std::fs::write(
            &path,
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,not_converged\n",
        )
        .unwrap();
        assert!(matches!(
            read_database(&path).unwrap_err(),
            NnError::NoOkRows { total: 1, .. }
        ));

        std::fs::write(
            &path,
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,fine\n",
        )
        .unwrap();
        let msg = read_database(&path).unwrap_err().to_string();
        assert!(msg.contains("status") && msg.contains("fine"), "{msg}");

        // An empty number is NaN: allowed in a failed row, not in an ok one.
        std::fs::write(
            &path,
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,ok\n110,,0.5,0.08,0.25,levitation_lost\n120,,0.5,0.08,0.25,ok\n",
        )
        .unwrap();
        let err = read_database(&path).unwrap_err();
        assert!(
            matches!(&err, NnError::InvalidValue { line: 4, field, .. } if field == "a_v_max"),
            "{err}"
        );
    }

    #[test]
    fn normaliser_round_trips_both_scalings() {
        let rows = vec![
            vec![1.0, 10.0, 5.0],
            vec![3.0, 20.0, 5.0],
            vec![2.0, 30.0, 5.0],
        ];
        for scaling in [Scaling::Standard, Scaling::MinMax { lo: 0.1, hi: 0.9 }] {
            let n = Normaliser::fit(&rows, scaling.clone()).unwrap();
            for r in &rows {
                let back = n.inverse(&n.transform(r));
                for (a, b) in back.iter().zip(r) {
                    assert!((a - b).abs() < 1e-12);
                }
            }
            if let Scaling::MinMax { .. } = scaling {
                assert!((n.transform(&rows[0])[0] - 0.1).abs() < 1e-12);
                assert!((n.transform(&rows[1])[0] - 0.9).abs() < 1e-12);
            }
            let json = serde_json::to_string(&n).unwrap();
            let back: Normaliser = serde_json::from_str(&json).unwrap();
            assert_eq!(back, n);
        }
    }
}
