//! The learning database (CSV), its error type and feature normalisation.
//!
//! The database is a CSV file with the header
//! `speed_kmh,a_v_max,a_g_max,kp,ki,status`; `status` is one of [`STATUS_OK`],
//! [`STATUS_LEVITATION_LOST`] or [`STATUS_NOT_CONVERGED`] and only `ok` rows are used
//! for learning.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Status of a database row whose simulation finished normally.
pub const STATUS_OK: &str = "ok";
/// Status of a database row whose vehicle lost levitation (gap closed).
pub const STATUS_LEVITATION_LOST: &str = "levitation_lost";
/// Status of a database row whose incremental-iterative solver did not converge.
pub const STATUS_NOT_CONVERGED: &str = "not_converged";

/// The column names of the learning database, in file order.
pub const COLUMNS: [&str; 6] = ["speed_kmh", "a_v_max", "a_g_max", "kp", "ki", "status"];

/// Errors of the learning database, the normaliser and the neural gain models.
///
/// Every message names the file, field or value at fault.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A file that should exist does not.
    #[error("file not found: {path}")]
    MissingFile {
        /// The missing file.
        path: PathBuf,
    },
    /// An I/O operation on a file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file or folder involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The CSV could not be parsed (bad quoting, wrong number of fields, ...).
    #[error("malformed CSV in {path} at line {line}: {message}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number (0 if unknown).
        line: u64,
        /// What went wrong.
        message: String,
    },
    /// The CSV header lacks a required column.
    #[error("{path}: missing column `{column}` (header must contain speed_kmh,a_v_max,a_g_max,kp,ki,status)")]
    MissingColumn {
        /// The CSV file.
        path: PathBuf,
        /// The absent column.
        column: String,
    },
    /// A field holds a value that cannot be parsed or is not allowed.
    #[error("{path} line {line}: invalid value `{value}` for field `{field}`")]
    InvalidValue {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// The column name.
        field: String,
        /// The offending text.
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
        /// The kind recorded in `config.json` (or a description of what was found).
        found: String,
    },
    /// A JSON/config file could not be read or parsed.
    #[error("bad config/metrics file {path}: {message}")]
    Config {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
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

/// One row of the learning database.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatabaseRow {
    /// Vehicle speed (km/h).
    pub speed_kmh: f64,
    /// Maximum car-body (vehicle) vertical acceleration (m/s^2).
    pub a_v_max: f64,
    /// Maximum guideway mid-span acceleration (m/s^2).
    pub a_g_max: f64,
    /// Proportional gain of the PI controller.
    pub kp: f64,
    /// Integral gain of the PI controller.
    pub ki: f64,
    /// `ok`, `levitation_lost` or `not_converged`.
    pub status: String,
}

impl DatabaseRow {
    /// Whether the row's simulation finished normally (status `ok`).
    pub fn is_ok(&self) -> bool {
        self.status == STATUS_OK
    }
}

/// The rows with status `ok`, cloned.
pub fn ok_rows(rows: &[DatabaseRow]) -> Vec<DatabaseRow> {
    rows.iter().filter(|r| r.is_ok()).cloned().collect()
}

fn csv_error(path: &Path, err: &csv::Error) -> NnError {
    let line = err.position().map(|p| p.line()).unwrap_or(0);
    NnError::Csv {
        path: path.to_path_buf(),
        line,
        message: err.to_string(),
    }
}

/// The error for a file that cannot be opened: [`NnError::MissingFile`] when it does not exist.
pub(crate) fn open_error(path: &Path, e: std::io::Error) -> NnError {
    if e.kind() == std::io::ErrorKind::NotFound {
        NnError::MissingFile {
            path: path.to_path_buf(),
        }
    } else {
        NnError::Io {
            path: path.to_path_buf(),
            source: e,
        }
    }
}

/// Read the learning database at `path`.
///
/// All rows are returned (also the failed ones); errors are returned for a missing file,
/// malformed CSV, a missing column, an unparsable number or status, and a database without
/// any `ok` row.
pub fn read_database(path: impl AsRef<Path>) -> Result<Vec<DatabaseRow>, NnError> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|e| open_error(path, e))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = reader.headers().map_err(|e| csv_error(path, &e))?.clone();
    let mut index = [0usize; 6];
    for (slot, column) in index.iter_mut().zip(COLUMNS) {
        *slot = headers
            .iter()
            .position(|h| h == column)
            .ok_or_else(|| NnError::MissingColumn {
                path: path.to_path_buf(),
                column: column.to_string(),
            })?;
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(path, &e))?;
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let field = |k: usize| record.get(index[k]).unwrap_or("");
        let number = |k: usize| -> Result<f64, NnError> {
            let text = field(k);
            text.parse::<f64>().map_err(|_| NnError::InvalidValue {
                path: path.to_path_buf(),
                line,
                field: COLUMNS[k].to_string(),
                value: text.to_string(),
            })
        };
        let status = field(5).to_string();
        if ![STATUS_OK, STATUS_LEVITATION_LOST, STATUS_NOT_CONVERGED].contains(&status.as_str()) {
            return Err(NnError::InvalidValue {
                path: path.to_path_buf(),
                line,
                field: "status".to_string(),
                value: status,
            });
        }
        let row = DatabaseRow {
            speed_kmh: number(0)?,
            a_v_max: number(1)?,
            a_g_max: number(2)?,
            kp: number(3)?,
            ki: number(4)?,
            status,
        };
        if row.is_ok() {
            for (k, v) in [row.speed_kmh, row.a_v_max, row.a_g_max, row.kp, row.ki]
                .into_iter()
                .enumerate()
            {
                if !v.is_finite() {
                    return Err(NnError::InvalidValue {
                        path: path.to_path_buf(),
                        line,
                        field: COLUMNS[k].to_string(),
                        value: field(k).to_string(),
                    });
                }
            }
        }
        rows.push(row);
    }
    if !rows.iter().any(DatabaseRow::is_ok) {
        return Err(NnError::NoOkRows {
            path: path.to_path_buf(),
            total: rows.len(),
        });
    }
    Ok(rows)
}

/// Write `rows` to `path` atomically: a temporary file is written in the same folder, synced
/// and then renamed over `path`, so readers never see a half-written database.
pub fn write_database(path: impl AsRef<Path>, rows: &[DatabaseRow]) -> Result<(), NnError> {
    let path = path.as_ref();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "database.csv".to_string());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source: std::io::Error| NnError::Io { path: p, source }
    };
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        let mut writer = csv::Writer::from_writer(file);
        for row in rows {
            writer.serialize(row).map_err(|e| csv_error(&tmp, &e))?;
        }
        let file = writer.into_inner().map_err(|e| NnError::Io {
            path: tmp.clone(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(io(&tmp))?;
        std::fs::rename(&tmp, path).map_err(io(path))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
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

    fn tmp_dir(tag: &str) -> PathBuf {
        crate::nn::test_dir(tag)
    }

    fn sample_rows() -> Vec<DatabaseRow> {
        vec![
            DatabaseRow {
                speed_kmh: 100.0,
                a_v_max: 0.1,
                a_g_max: 0.5,
                kp: 0.08,
                ki: 0.25,
                status: "ok".into(),
            },
            DatabaseRow {
                speed_kmh: 110.0,
                a_v_max: f64::NAN,
                a_g_max: 0.6,
                kp: 0.08,
                ki: 0.25,
                status: "levitation_lost".into(),
            },
        ]
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = tmp_dir("db_roundtrip");
        let path = dir.join("db.csv");
        write_database(&path, &sample_rows()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("speed_kmh,a_v_max,a_g_max,kp,ki,status"));
        let back = read_database(&path).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0], sample_rows()[0]);
        assert!(back[1].a_v_max.is_nan());
        assert_eq!(ok_rows(&back).len(), 1);
        // no temp file left behind
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn missing_file_error_names_the_path() {
        let err = read_database("/nonexistent/dir/db.csv").unwrap_err();
        assert!(matches!(err, NnError::MissingFile { .. }));
        assert!(err.to_string().contains("/nonexistent/dir/db.csv"), "{err}");
    }

    #[test]
    fn malformed_row_error_names_line_field_and_value() {
        let dir = tmp_dir("db_malformed");
        let path = dir.join("db.csv");
        std::fs::write(
            &path,
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,0.1,0.5,0.08,0.25,ok\n110,abc,0.5,0.08,0.25,ok\n",
        )
        .unwrap();
        let err = read_database(&path).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, NnError::InvalidValue { line: 3, .. }),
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
        assert!(matches!(err, NnError::Csv { .. }), "{err}");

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
