//! Every file format the trainer writes and reads, written once: the learning database, the
//! Fig. 13-14 check and a model's `evaluation.json`, as serde types with typed [`Status`]; the
//! names every study shares (the results and models folders, the report; each study's own file
//! names are in its `files`, the paper's in [`crate::studies::paper::files`]); and the CSV/JSON
//! readers and writers (atomic writes, errors naming file, line,
//! field and value). The row of the neuro-PI table (also the format of the external, e.g. RL,
//! tables merged by `--extra`) is [`maglev_env::benchmark::NeuroPiRow`], which Python reads
//! the header of.
//!
//! To add a column to a table, add a field to its row type; a column that older files lack
//! takes `#[serde(default)]` (NaN for a float, see [`maglev_env::benchmark::nan`]) so that they
//! still read.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use maglev_env::benchmark::lenient_f64;
pub use maglev_env::Status;

use crate::studies::paper::files::{
    DATABASE_FILE, DIR as PAPER_DIR, FIG12_PREDICTIONS_FILE, FIG13_CHECK_FILE, GAIN_LEVER_FILE,
    HISTORIES_DIR, NEURO_PI_FILE,
};

/// The results folder of the `trainer` subcommands.
pub const RESULTS_DIR: &str = "results";
/// The models folder (`bpn/`, `mlp/`, `surrogate/`).
pub const ARTIFACTS_DIR: &str = "artifacts";
/// Suffix of the metadata file beside a database (`database.csv.meta.json`).
pub const META_SUFFIX: &str = ".meta.json";
/// The report inside [`RESULTS_DIR`].
pub const REPORT_FILE: &str = "REPORT.md";

/// The default database path, `results/paper/database.csv`.
pub fn default_database() -> PathBuf {
    Path::new(RESULTS_DIR).join(PAPER_DIR).join(DATABASE_FILE)
}

/// Path of the metadata file beside a database.
pub fn meta_path(database: &Path) -> PathBuf {
    let mut name = database
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(META_SUFFIX);
    database.with_file_name(name)
}

/// The guideway of a gain-lever run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guideway {
    /// r(x) = 0.
    Smooth,
    /// The paper's irregularity (Eq. 26 as printed).
    Irregular,
}

/// One row of `results/paper/gain_lever.csv`: one constant PI pair at the resonant speed on the
/// smooth or the irregular guideway (`crate::studies::paper::evaluation::lever`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainLeverRow {
    /// Smooth or irregular.
    pub guideway: Guideway,
    /// Irregularity seed (0 on the smooth guideway).
    pub seed: u64,
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// Proportional gain Kp (V m/A).
    pub kp: f64,
    /// Integral gain Ki (V m/A/s).
    pub ki: f64,
    /// How the run ended.
    pub status: Status,
    /// a_v,max (m/s²).
    pub a_v_max: f64,
    /// Smallest gap over h0 (-).
    pub gap_min_ratio: f64,
    /// Largest gap over h0 (-).
    pub gap_max_ratio: f64,
    /// Largest |coil voltage| (V).
    pub v_max_used: f64,
    /// Share of vehicle-steps at the voltage limit (-).
    pub saturated_fraction: f64,
    /// Sperling Wz of the worst vehicle (-).
    pub sperling_wz: f64,
    /// ISO 2631-1 W_k-weighted RMS acceleration of the worst vehicle (m/s²).
    pub iso2631_awk_rms: f64,
}

/// One row of the learning database (`database.csv`, Section 5.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatabaseRow {
    /// Vehicle speed v (km/h).
    #[serde(deserialize_with = "lenient_f64")]
    pub speed_kmh: f64,
    /// Maximum car-body (vehicle) vertical acceleration a_v,max (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_max: f64,
    /// Maximum guideway mid-span acceleration a_g,max (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_g_max: f64,
    /// Proportional gain Kp of the PI controller (V m/A).
    #[serde(deserialize_with = "lenient_f64")]
    pub kp: f64,
    /// Integral gain Ki of the PI controller (V m/A/s).
    #[serde(deserialize_with = "lenient_f64")]
    pub ki: f64,
    /// How the run ended.
    pub status: Status,
}

impl DatabaseRow {
    /// Whether the row's simulation finished normally (status `ok`).
    pub fn is_ok(&self) -> bool {
        self.status == Status::Ok
    }
}

/// One row of `results/paper/fig13_check.csv`: the BPN fed with the response of the reference
/// constant PI, and the passage re-simulated with its gains (Figs. 13-14).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRow {
    /// Speed v (km/h).
    #[serde(deserialize_with = "lenient_f64")]
    pub speed_kmh: f64,
    /// The constant PI's Kp (V m/A).
    #[serde(deserialize_with = "lenient_f64")]
    pub kp_target: f64,
    /// The constant PI's Ki (V m/A/s).
    #[serde(deserialize_with = "lenient_f64")]
    pub ki_target: f64,
    /// Kp predicted from the constant PI's (v, a_v,max, a_g,max).
    #[serde(deserialize_with = "lenient_f64")]
    pub kp_pred: f64,
    /// Ki predicted likewise.
    #[serde(deserialize_with = "lenient_f64")]
    pub ki_pred: f64,
    /// a_v,max under the constant PI (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_target: f64,
    /// a_v,max re-simulated with the predicted gains (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_resim: f64,
    /// Status of the re-simulation.
    pub status: Status,
}

impl CheckRow {
    /// Whether the re-simulation finished normally (status `ok`).
    pub fn is_ok(&self) -> bool {
        self.status == Status::Ok
    }
}

/// One row of `results/paper/fig12_predictions.csv`: a gain model, trained under one evaluation
/// protocol, fed with one of that protocol's test patterns (Fig. 12, the scatter of predicted
/// against target gains).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionRow {
    /// The model.
    pub model: ModelKind,
    /// The protocol whose split gave the training and test patterns.
    pub protocol: ProtocolName,
    /// Input: speed v (km/h).
    #[serde(deserialize_with = "lenient_f64")]
    pub speed_kmh: f64,
    /// Input: maximum vehicle acceleration a_v,max of the pattern (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_v_max: f64,
    /// Input: maximum guideway mid-span acceleration a_g,max of the pattern (m/s²).
    #[serde(deserialize_with = "lenient_f64")]
    pub a_g_max: f64,
    /// Target Kp: the pattern's proportional gain (V m/A).
    #[serde(deserialize_with = "lenient_f64")]
    pub kp_target: f64,
    /// Target Ki: the pattern's integral gain (V m/A/s).
    #[serde(deserialize_with = "lenient_f64")]
    pub ki_target: f64,
    /// Kp predicted by the model from the inputs (V m/A).
    #[serde(deserialize_with = "lenient_f64")]
    pub kp_pred: f64,
    /// Ki predicted likewise (V m/A/s).
    #[serde(deserialize_with = "lenient_f64")]
    pub ki_pred: f64,
}

/// The gain models the `trainer` command trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The paper's back-propagation network 3:16:2 (Section 4, Eq. 23-25).
    Bpn,
    /// A modern MLP (GELU, Adam, mini-batches, standardised inputs).
    Mlp,
    /// Inverse-by-forward-model: a_v,max = f(v, a_g,max, Ki), smallest Ki meeting a_rst.
    Surrogate,
}

impl ModelKind {
    /// All kinds, in training and report order.
    pub const ALL: [ModelKind; 3] = [ModelKind::Bpn, ModelKind::Mlp, ModelKind::Surrogate];

    /// The kind's name: the `kind` in `config.json`, the folder under `artifacts/` and the
    /// method name in the neuro-PI table.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Bpn => "bpn",
            ModelKind::Mlp => "mlp",
            ModelKind::Surrogate => "surrogate",
        }
    }
}

/// The evaluation protocols of a gain model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ProtocolName {
    /// Train on all `ok` rows, test on a seeded random subset of them (fit only).
    Paper,
    /// Hold out whole speeds and gains.
    Honest,
}

impl ProtocolName {
    /// The word used in JSON and the report.
    pub fn as_str(self) -> &'static str {
        match self {
            ProtocolName::Paper => "paper",
            ProtocolName::Honest => "honest",
        }
    }
}

/// The outcome of one protocol run (an entry of `evaluation.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolReport {
    /// The protocol.
    pub protocol: ProtocolName,
    /// Model kind (or another gain model's name, e.g. `baseline`).
    pub model: String,
    /// Eq. 27 correlation of `Kp` on the test rows.
    pub rho_kp: f64,
    /// Eq. 27 correlation of `Ki` on the test rows.
    pub rho_ki: f64,
    /// RMSE of `Kp` on the test rows (V m/A).
    pub rmse_kp: f64,
    /// RMSE of `Ki` on the test rows (V m/A/s).
    pub rmse_ki: f64,
    /// Training rows.
    pub n_train: usize,
    /// Test rows.
    pub n_test: usize,
    /// Wall-clock time of training (s).
    pub train_seconds: f64,
}

impl ProtocolReport {
    /// The metric columns of the report, `(name, value)` in table order.
    pub fn metrics(&self) -> [(&'static str, f64); 7] {
        [
            ("rho_kp", self.rho_kp),
            ("rho_ki", self.rho_ki),
            ("rmse_kp", self.rmse_kp),
            ("rmse_ki", self.rmse_ki),
            ("n_train", self.n_train as f64),
            ("n_test", self.n_test as f64),
            ("train_seconds", self.train_seconds),
        ]
    }
}

/// `artifacts/<model>/evaluation.json`: the model's scores under both protocols.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Model kind.
    pub model: ModelKind,
    /// The database trained on.
    pub database: String,
    /// Paper protocol (train on all, test on a random 1020) and the honest one (held-out
    /// speeds and gains).
    pub protocols: Vec<ProtocolReport>,
}

/// An error reading or writing a result file; every message names the file, and where it
/// applies the line, field and value.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file does not exist; the message names the command that writes it.
    #[error("file not found: {path}{}", next_step(path))]
    Missing {
        /// The missing file.
        path: PathBuf,
    },
    /// Reading or writing failed.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A CSV file is malformed (header, field count, or a value that does not parse).
    #[error("malformed CSV {path}{}: {message}", line.map(|l| format!(" line {l}")).unwrap_or_default())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line, where known.
        line: Option<u64>,
        /// What is wrong (names the column and value when a value does not parse).
        message: String,
    },
    /// A JSON file is malformed.
    #[error("malformed JSON {path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's message.
        message: String,
    },
}

/// The command that writes the result file `path`, as `"trainer <step>"` (`None` for a file
/// no step writes).
pub fn made_by(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    let parent = path
        .parent()
        .and_then(|p| p.file_name())
        .and_then(|p| p.to_str())
        .unwrap_or("");
    let model = ModelKind::ALL
        .iter()
        .find(|k| k.name() == parent)
        .map(|k| format!("trainer {}", k.name()));
    match name {
        DATABASE_FILE => Some("trainer database".into()),
        NEURO_PI_FILE | FIG13_CHECK_FILE => Some("trainer neuro-pi".into()),
        FIG12_PREDICTIONS_FILE => Some("trainer bpn".into()),
        GAIN_LEVER_FILE => Some("trainer report".into()),
        _ if parent == HISTORIES_DIR => Some("trainer report".into()),
        _ => model,
    }
}

/// `"; make it with `trainer <step>` (or run every step: `trainer reproduce`)"` for a file a
/// step writes, else nothing.
pub fn next_step(path: &Path) -> String {
    made_by(path).map_or_else(String::new, |cmd| {
        format!(" (make it with `{cmd}`, or run every step with `trainer reproduce`)")
    })
}

impl FileError {
    /// The error for an I/O failure on `path` ([`FileError::Missing`] when it does not exist).
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        if source.kind() == std::io::ErrorKind::NotFound {
            FileError::Missing {
                path: path.to_path_buf(),
            }
        } else {
            FileError::Io {
                path: path.to_path_buf(),
                source,
            }
        }
    }

    /// Whether the error is bad input (a missing or malformed file) rather than an I/O failure.
    pub fn is_input(&self) -> bool {
        !matches!(self, FileError::Io { .. })
    }

    fn csv(path: &Path, e: csv::Error) -> Self {
        FileError::Csv {
            path: path.to_path_buf(),
            line: e.position().map(|p| p.line()),
            message: e.to_string(),
        }
    }

    /// A row that does not deserialize: the message names the column when csv knows it, else
    /// the column holding the value the message quotes.
    fn row(
        path: &Path,
        headers: &csv::StringRecord,
        record: &csv::StringRecord,
        e: csv::Error,
    ) -> Self {
        let line = record.position().map(|p| p.line());
        let csv::ErrorKind::Deserialize { err, .. } = e.kind() else {
            return Self::csv(path, e);
        };
        let message = err.kind().to_string();
        let column = err.field().map(|i| i as usize).or_else(|| {
            record.iter().position(|v| {
                !v.is_empty()
                    && (message.contains(&format!("`{v}`")) || message.contains(&format!("{v:?}")))
            })
        });
        let message = match column.and_then(|i| headers.get(i)) {
            Some(h) => format!("column `{h}`: {message}"),
            None => message,
        };
        FileError::Csv {
            path: path.to_path_buf(),
            line,
            message,
        }
    }
}

/// Read every row of the CSV file `path` (header line, fields trimmed; extra columns ignored).
pub fn read_csv<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, FileError> {
    let file = std::fs::File::open(path).map_err(|e| FileError::io(path, e))?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = reader
        .headers()
        .map_err(|e| FileError::csv(path, e))?
        .clone();
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| FileError::csv(path, e))?;
        let row = record
            .deserialize(Some(&headers))
            .map_err(|e| FileError::row(path, &headers, &record, e))?;
        rows.push(row);
    }
    Ok(rows)
}

/// [`read_csv`] of a file that may be absent (`None` then).
pub fn read_csv_optional<T: DeserializeOwned>(path: &Path) -> Result<Option<Vec<T>>, FileError> {
    if path.is_file() {
        read_csv(path).map(Some)
    } else {
        Ok(None)
    }
}

/// Write `rows` (with a header line) to `path` atomically.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), FileError> {
    crate::io::write_atomically(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        for r in rows {
            csv.serialize(r).map_err(std::io::Error::other)?;
        }
        csv.flush()
    })
    .map_err(|source| FileError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Read the JSON file `path` as a `T`.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| FileError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Write `value` as pretty JSON to `path` atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), FileError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| FileError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    crate::io::write_atomically(path, |w| w.write_all(text.as_bytes())).map_err(|source| {
        FileError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

#[cfg(test)]
mod tests;
