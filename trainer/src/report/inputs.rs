//! What the report reads: the result files of the other `trainer` steps, through the public
//! row types of [`crate::results`], and the Section 5.2 time histories.

use std::path::{Path, PathBuf};

use super::ReportError;
use crate::results::ModelKind;
use crate::results::{self, CheckRow, DatabaseRow, Evaluation, GainLeverRow, PredictionRow};
use crate::studies::paper::files::{
    CONSTANT_BOX_FILE, DATABASE_FILE, DIR, EVALUATION_FILE, EXTRA_DIR, FIG12_PREDICTIONS_FILE,
    FIG13_CHECK_FILE, GAIN_LEVER_FILE, HISTORIES_DIR, NEURO_PI_FILE,
};
use crate::studies::{Study, ALL};
use crate::study;
use maglev_env::benchmark::{NeuroPiRow, LOW_GAINS, REFERENCE_GAINS};

/// A time history at the resonant speed: `t`, mid-span acceleration and each vehicle's `a_v`.
#[derive(Debug, Clone)]
pub struct History {
    /// Time t (s).
    pub t: Vec<f64>,
    /// Mid-span guideway acceleration (m/s²).
    pub a_mid: Vec<f64>,
    /// `(vehicle number, a_v series in m/s²)`, ascending by number.
    pub a_v: Vec<(usize, Vec<f64>)>,
}

/// The Section 5.2 histories the report draws: file name under `histories/` and gains.
pub fn history_specs() -> [(&'static str, (f64, f64)); 2] {
    [
        ("resonance_low.csv", LOW_GAINS),
        ("resonance_high.csv", REFERENCE_GAINS),
    ]
}

/// The legend label of a constant PI pair.
pub fn gains_label((kp, ki): (f64, f64)) -> String {
    format!("Kp = {kp}, Ki = {ki}")
}

/// Everything the report reads; every input but the neuro-PI table may be missing.
#[derive(Debug)]
pub struct Inputs {
    /// The results folder.
    pub results: PathBuf,
    /// The models folder.
    pub artifacts: PathBuf,
    /// `results/paper/neuro_pi.csv`.
    pub neuro: Vec<NeuroPiRow>,
    /// `results/paper/database.csv`.
    pub database: Option<Vec<DatabaseRow>>,
    /// `results/paper/fig12_predictions.csv`: the models' predictions on the test patterns.
    pub predictions: Option<Vec<PredictionRow>>,
    /// `results/paper/fig13_check.csv`.
    pub check: Option<Vec<CheckRow>>,
    /// `results/paper/gain_lever.csv`.
    pub gain_lever: Option<Vec<GainLeverRow>>,
    /// `results/paper/constant_box.csv`: every pair of the constant-PI box on every case.
    pub constant_box: Option<Vec<NeuroPiRow>>,
    /// `results/rl/README.md`: how the RL rows were trained (budgets, seeds, wall times).
    pub rl_readme: Option<String>,
    /// Every study of [`crate::studies::ALL`] with its section (`results/<study>/<section>`,
    /// `None` when missing).
    pub studies: Vec<(Study, Option<String>)>,
    /// `(label, history)` of the histories found.
    pub histories: Vec<(String, History)>,
    /// The history files not found (`histories/<file>`).
    pub missing_histories: Vec<String>,
    /// `artifacts/<model>/evaluation.json` of the models found.
    pub evaluations: Vec<Evaluation>,
    /// The evaluation files not found or without scores (`<model>/evaluation.json`, ...).
    pub missing_evaluations: Vec<String>,
}

impl Inputs {
    /// Read the inputs from `results` and `artifacts`.
    pub fn read(results: &Path, artifacts: &Path) -> Result<Self, ReportError> {
        let paper = study::folder(results, DIR);
        let neuro_path = paper.join(NEURO_PI_FILE);
        if !neuro_path.is_file() {
            return Err(ReportError::MissingInput { path: neuro_path });
        }
        let neuro = results::read_csv(&neuro_path)?;
        let database = results::read_csv_optional(&paper.join(DATABASE_FILE))?;
        let predictions = results::read_csv_optional(&paper.join(FIG12_PREDICTIONS_FILE))?;
        let check = results::read_csv_optional(&paper.join(FIG13_CHECK_FILE))?;
        let gain_lever = results::read_csv_optional(&paper.join(GAIN_LEVER_FILE))?;
        let constant_box = results::read_csv_optional(&paper.join(CONSTANT_BOX_FILE))?;
        let rl_readme = std::fs::read_to_string(results.join(EXTRA_DIR).join("README.md")).ok();
        let studies = ALL
            .iter()
            .map(|st| {
                let path = study::folder(results, st.dir).join(st.section);
                (*st, std::fs::read_to_string(path).ok())
            })
            .collect();
        let mut histories = Vec::new();
        let mut missing_histories = Vec::new();
        for (file, gains) in history_specs() {
            let p = paper.join(HISTORIES_DIR).join(file);
            if p.is_file() {
                histories.push((gains_label(gains), read_history(&p)?));
            } else {
                missing_histories.push(format!("{HISTORIES_DIR}/{file}"));
            }
        }
        let mut evaluations = Vec::new();
        let mut missing_evaluations = Vec::new();
        for kind in ModelKind::ALL {
            let p = artifacts.join(kind.name()).join(EVALUATION_FILE);
            if !p.is_file() {
                missing_evaluations.push(format!("{}/{EVALUATION_FILE}", kind.name()));
                continue;
            }
            let e: Evaluation = results::read_json(&p)?;
            if e.protocols.is_empty() {
                missing_evaluations.push(format!(
                    "{}/{EVALUATION_FILE} (no metric fields)",
                    kind.name()
                ));
            }
            evaluations.push(e);
        }
        Ok(Self {
            results: results.to_path_buf(),
            artifacts: artifacts.to_path_buf(),
            neuro,
            database,
            predictions,
            check,
            gain_lever,
            constant_box,
            rl_readme,
            studies,
            histories,
            missing_histories,
            evaluations,
            missing_evaluations,
        })
    }
}

/// Read a history CSV (`t`, `a_mid`, `a_v_<n>` columns; others ignored).
pub fn read_history(path: &Path) -> Result<History, ReportError> {
    let format_err = |message: String| ReportError::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| format_err(e.to_string()))?;
    let headers = rdr
        .headers()
        .map_err(|e| format_err(e.to_string()))?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let t_col = col("t").ok_or_else(|| format_err("no column `t`".into()))?;
    let mid_col = col("a_mid").ok_or_else(|| format_err("no column `a_mid`".into()))?;
    let mut vehicles: Vec<(usize, usize)> = headers
        .iter()
        .enumerate()
        .filter_map(|(i, h)| Some((h.strip_prefix("a_v_")?.parse::<usize>().ok()?, i)))
        .collect();
    vehicles.sort_unstable();
    let mut h = History {
        t: Vec::new(),
        a_mid: Vec::new(),
        a_v: vehicles.iter().map(|&(n, _)| (n, Vec::new())).collect(),
    };
    for (row, record) in rdr.records().enumerate() {
        let record = record.map_err(|e| format_err(e.to_string()))?;
        let field = |i: usize| -> Result<f64, ReportError> {
            let s = record.get(i).unwrap_or("").trim();
            if s.is_empty() {
                return Ok(f64::NAN);
            }
            s.parse::<f64>().map_err(|_| {
                format_err(format!(
                    "data row {}, column `{}`: not a number: {s:?}",
                    row + 1,
                    &headers[i]
                ))
            })
        };
        h.t.push(field(t_col)?);
        h.a_mid.push(field(mid_col)?);
        for (k, &(_, i)) in vehicles.iter().enumerate() {
            h.a_v[k].1.push(field(i)?);
        }
    }
    Ok(h)
}
