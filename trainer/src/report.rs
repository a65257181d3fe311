//! The results report: reads the CSV/JSON outputs of the other `trainer` steps from
//! `results/` and `artifacts/`, draws the paper's Figs. 8-16 as PNGs and writes
//! `results/REPORT.md` with the neuro-PI benchmark tables, the infeasible speeds of the
//! database, the model metrics and the Fig. 13-14 check (Yau, Sec. 5).
//!
//! Every input except `results/neuro_pi.csv` is optional: a figure or section whose inputs are
//! missing is skipped and the report says so. A malformed input is a [`ReportError`] naming the
//! file. All outputs are written atomically.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};

use crate::plots::{self, Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};

/// The preset restricted accelerations `a_rst` (m/s²) the benchmark tables are built for.
pub const A_RST: [f64; 4] = [0.05, 0.10, 0.15, 0.20];

/// The models whose `artifacts/<model>/evaluation.json` is tabulated.
pub const MODELS: [&str; 3] = ["bpn", "mlp", "surrogate"];

/// The report's file name inside `results/`.
pub const REPORT_FILE: &str = "REPORT.md";

/// The speed-independent PI gains of the Fig. 13-14 check (Sec. 5.3).
const CHECK_GAINS: (f64, f64) = (0.24, 2.28);

/// Tolerance when matching `a_rst` values read from CSV.
const A_RST_TOL: f64 = 1e-6;

/// An error while writing the report; each variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The one required input, `results/neuro_pi.csv`, is missing.
    #[error("required input {path} is missing")]
    MissingInput {
        /// The missing file.
        path: PathBuf,
    },
    /// A CSV file could not be read or parsed (bad header, field or row).
    #[error("malformed CSV {path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The csv crate's error, with the record position.
        source: csv::Error,
    },
    /// A CSV file lacks a column the report needs.
    #[error("malformed CSV {path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A JSON file could not be parsed.
    #[error("malformed JSON {path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's error.
        source: serde_json::Error,
    },
    /// Reading or writing a file failed.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] plots::PlotError),
}

/// One benchmark-table row: a method at one condition and `a_rst`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchmarkRow {
    /// `training` or `unseen` (or any other condition found).
    pub condition: String,
    /// Restricted acceleration (m/s²).
    pub a_rst: f64,
    /// Method name.
    pub method: String,
    /// Runs (speeds) of this method, condition and `a_rst`.
    pub n_runs: usize,
    /// Runs with status `ok` and `a_v_max <= a_rst`.
    pub n_met: usize,
    /// `n_met / n_runs` (0 when there are no runs).
    pub share_met: f64,
    /// Largest `a_v_max / a_rst` over the `ok` runs (`None` without an `ok` run).
    pub worst_ratio: Option<f64>,
    /// Mean `a_v_max / a_rst` over the `ok` runs.
    pub mean_ratio: Option<f64>,
    /// Mean `Ki` over all runs with a finite `Ki` (the control effort).
    pub mean_ki: Option<f64>,
    /// Runs whose status is not `ok` (`levitation_lost`, `not_converged`, ...).
    pub non_ok: usize,
}

/// The database speeds at which no gain meets one `a_rst`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InfeasibleSpeeds {
    /// Restricted acceleration (m/s²).
    pub a_rst: f64,
    /// Speeds (km/h) where no `ok` database row has `a_v_max <= a_rst`, ascending.
    pub speeds_kmh: Vec<f64>,
    /// The smallest `ok` `a_v_max` (m/s²) reached at each of those speeds (`None`: no `ok` row).
    pub best_a_v_max: Vec<Option<f64>>,
}

/// The scalar metrics of one model under one protocol, read from its `evaluation.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricsRow {
    /// Model folder name (`bpn`, `mlp`, `surrogate`).
    pub model: String,
    /// Protocol (`paper`, `honest`), or `-` where the file names none.
    pub protocol: String,
    /// `(name, value)` of every numeric field whose key contains `rho`, `rmse`, `n_train`,
    /// `n_test` or `seconds` (a nested key is dotted: `test.rho_kp`), in column order.
    pub values: Vec<(String, f64)>,
}

/// Summary of the Fig. 13-14 check (BPN fed with the response of constant PI gains).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fig13Summary {
    /// Rows (speeds) in `fig13_check.csv`.
    pub n_rows: usize,
    /// Rows with status `ok`.
    pub n_ok: usize,
    /// max |Kp_pred - Kp_target| over all rows.
    pub max_abs_kp_error: Option<f64>,
    /// max |Ki_pred - Ki_target| over all rows.
    pub max_abs_ki_error: Option<f64>,
    /// max |a_v_resim - a_v_target| / a_v_target over the `ok` rows.
    pub max_rel_a_v_error: Option<f64>,
    /// mean of the same relative error.
    pub mean_rel_a_v_error: Option<f64>,
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportSummary {
    /// Path of `REPORT.md`.
    pub report: PathBuf,
    /// Paths of the PNG figures written, in report order.
    pub figures: Vec<PathBuf>,
    /// Figures and sections skipped, each with the reason (missing inputs).
    pub skipped: Vec<String>,
    /// The benchmark-table rows, by condition, then `a_rst`, then method.
    pub benchmark: Vec<BenchmarkRow>,
    /// Per `a_rst`, the database speeds where no gain meets it (empty without a database).
    pub infeasible: Vec<InfeasibleSpeeds>,
    /// The model-metrics rows.
    pub metrics: Vec<MetricsRow>,
    /// The Fig. 13-14 check (`None` without `fig13_check.csv`).
    pub fig13: Option<Fig13Summary>,
}

// ---------------------------------------------------------------------------------------------
// Inputs

/// A float field: empty means NaN; `NaN`/`inf` parse; anything else is an error.
fn lenient_f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let s = String::deserialize(d)?;
    let s = s.trim();
    if s.is_empty() {
        return Ok(f64::NAN);
    }
    s.parse::<f64>()
        .map_err(|_| serde::de::Error::custom(format!("not a number: {s:?}")))
}

#[derive(Debug, Clone, Deserialize)]
struct DatabaseRow {
    #[serde(deserialize_with = "lenient_f64")]
    speed_kmh: f64,
    #[serde(deserialize_with = "lenient_f64")]
    a_v_max: f64,
    #[serde(deserialize_with = "lenient_f64")]
    a_g_max: f64,
    #[serde(deserialize_with = "lenient_f64")]
    kp: f64,
    #[serde(deserialize_with = "lenient_f64")]
    ki: f64,
    status: String,
}

#[derive(Debug, Clone, Deserialize)]
struct NeuroPiRow {
    method: String,
    condition: String,
    #[serde(deserialize_with = "lenient_f64")]
    a_rst: f64,
    #[serde(deserialize_with = "lenient_f64")]
    speed_kmh: f64,
    #[serde(deserialize_with = "lenient_f64")]
    kp: f64,
    #[serde(deserialize_with = "lenient_f64")]
    ki: f64,
    #[serde(deserialize_with = "lenient_f64")]
    a_v_max: f64,
    status: String,
}

#[derive(Debug, Clone, Deserialize)]
struct Fig13Row {
    #[serde(deserialize_with = "lenient_f64")]
    speed_kmh: f64,
    #[serde(deserialize_with = "lenient_f64")]
    kp_target: f64,
    #[serde(deserialize_with = "lenient_f64")]
    ki_target: f64,
    #[serde(deserialize_with = "lenient_f64")]
    kp_pred: f64,
    #[serde(deserialize_with = "lenient_f64")]
    ki_pred: f64,
    #[serde(deserialize_with = "lenient_f64")]
    a_v_target: f64,
    #[serde(deserialize_with = "lenient_f64")]
    a_v_resim: f64,
    status: String,
}

/// A time history at the resonant speed: `t`, mid-span acceleration and each vehicle's `a_v`.
#[derive(Debug, Clone)]
struct History {
    t: Vec<f64>,
    a_mid: Vec<f64>,
    /// `(vehicle number, a_v series)`, ascending by number.
    a_v: Vec<(usize, Vec<f64>)>,
}

fn is_ok(status: &str) -> bool {
    status.trim().eq_ignore_ascii_case("ok")
}

fn csv_reader(path: &Path) -> Result<csv::Reader<fs::File>, ReportError> {
    csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|source| ReportError::Csv {
            path: path.to_path_buf(),
            source,
        })
}

fn read_csv<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, ReportError> {
    csv_reader(path)?
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|source| ReportError::Csv {
            path: path.to_path_buf(),
            source,
        })
}

fn read_optional<T: DeserializeOwned>(path: &Path) -> Result<Option<Vec<T>>, ReportError> {
    if path.is_file() {
        read_csv(path).map(Some)
    } else {
        Ok(None)
    }
}

fn read_history(path: &Path) -> Result<History, ReportError> {
    let mut rdr = csv_reader(path)?;
    let csv_err = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let headers = rdr.headers().map_err(csv_err)?.clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let format_err = |message: String| ReportError::Format {
        path: path.to_path_buf(),
        message,
    };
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
        let record = record.map_err(csv_err)?;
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

fn read_json(path: &Path) -> Result<serde_json::Value, ReportError> {
    let text = fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })
}

// ---------------------------------------------------------------------------------------------
// Tables

fn same_a_rst(a: f64, b: f64) -> bool {
    (a - b).abs() <= A_RST_TOL
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn max(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    v.into_iter().fold(None, |m, x| match m {
        Some(m) if m >= x => Some(m),
        _ if x.is_nan() => m,
        _ => Some(x),
    })
}

/// Names in order of first appearance.
fn unique_in_order<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        if !out.iter().any(|o| o == n) {
            out.push(n.to_string());
        }
    }
    out
}

/// `training` and `unseen` first, then any other condition in file order.
fn conditions(rows: &[NeuroPiRow]) -> Vec<String> {
    let mut found = unique_in_order(rows.iter().map(|r| r.condition.as_str()));
    let mut out = Vec::new();
    for c in ["training", "unseen"] {
        out.push(c.to_string());
        found.retain(|f| f != c);
    }
    out.extend(found);
    out
}

/// The standard `a_rst` set plus any other value found, ascending.
fn a_rst_values(rows: &[NeuroPiRow]) -> Vec<f64> {
    let mut out: Vec<f64> = A_RST.to_vec();
    for r in rows {
        if r.a_rst.is_finite() && !out.iter().any(|&a| same_a_rst(a, r.a_rst)) {
            out.push(r.a_rst);
        }
    }
    out.sort_by(f64::total_cmp);
    out
}

fn benchmark_row(condition: &str, a_rst: f64, method: &str, runs: &[&NeuroPiRow]) -> BenchmarkRow {
    let ok: Vec<&&NeuroPiRow> = runs.iter().filter(|r| is_ok(&r.status)).collect();
    let n_met = ok.iter().filter(|r| r.a_v_max <= a_rst).count();
    let ratios: Vec<f64> = ok
        .iter()
        .map(|r| r.a_v_max / a_rst)
        .filter(|x| x.is_finite())
        .collect();
    let kis: Vec<f64> = runs
        .iter()
        .map(|r| r.ki)
        .filter(|x| x.is_finite())
        .collect();
    BenchmarkRow {
        condition: condition.to_string(),
        a_rst,
        method: method.to_string(),
        n_runs: runs.len(),
        n_met,
        share_met: if runs.is_empty() {
            0.0
        } else {
            n_met as f64 / runs.len() as f64
        },
        worst_ratio: max(ratios.iter().copied()),
        mean_ratio: mean(&ratios),
        mean_ki: mean(&kis),
        non_ok: runs.len() - ok.len(),
    }
}

fn benchmark(rows: &[NeuroPiRow]) -> Vec<BenchmarkRow> {
    let methods = unique_in_order(rows.iter().map(|r| r.method.as_str()));
    let mut out = Vec::new();
    for condition in conditions(rows) {
        for a_rst in a_rst_values(rows) {
            for method in &methods {
                let runs: Vec<&NeuroPiRow> = rows
                    .iter()
                    .filter(|r| {
                        r.condition == condition
                            && &r.method == method
                            && same_a_rst(r.a_rst, a_rst)
                    })
                    .collect();
                if !runs.is_empty() {
                    out.push(benchmark_row(&condition, a_rst, method, &runs));
                }
            }
        }
    }
    out
}

/// Database rows grouped by speed (ascending).
fn by_speed(db: &[DatabaseRow]) -> Vec<(f64, Vec<&DatabaseRow>)> {
    let mut groups: BTreeMap<i64, (f64, Vec<&DatabaseRow>)> = BTreeMap::new();
    for r in db.iter().filter(|r| r.speed_kmh.is_finite()) {
        groups
            .entry((r.speed_kmh * 1000.0).round() as i64)
            .or_insert_with(|| (r.speed_kmh, Vec::new()))
            .1
            .push(r);
    }
    groups.into_values().collect()
}

fn infeasible(db: &[DatabaseRow]) -> Vec<InfeasibleSpeeds> {
    let groups = by_speed(db);
    A_RST
        .iter()
        .map(|&a_rst| {
            let mut speeds_kmh = Vec::new();
            let mut best_a_v_max = Vec::new();
            for (speed, rows) in &groups {
                let ok = rows.iter().filter(|r| is_ok(&r.status));
                let best = max(ok.map(|r| -r.a_v_max)).map(|x| -x);
                if !best.is_some_and(|b| b <= a_rst) {
                    speeds_kmh.push(*speed);
                    best_a_v_max.push(best);
                }
            }
            InfeasibleSpeeds {
                a_rst,
                speeds_kmh,
                best_a_v_max,
            }
        })
        .collect()
}

const METRIC_KEYS: [&str; 5] = ["rho", "rmse", "n_train", "n_test", "seconds"];

/// Collect `(protocol, name, value)` of the numeric metric fields anywhere in `v`.
fn walk_metrics(
    v: &serde_json::Value,
    protocol: Option<&str>,
    prefix: &str,
    out: &mut Vec<(String, String, f64)>,
) {
    match v {
        serde_json::Value::Object(map) => {
            let own = map.get("protocol").and_then(|p| p.as_str());
            let (protocol, prefix) = match own {
                Some(p) => (Some(p), String::new()),
                None => (protocol, prefix.to_string()),
            };
            for (k, child) in map {
                let lower = k.to_ascii_lowercase();
                if child.is_object() || child.is_array() {
                    if lower.contains("paper") || lower.contains("honest") {
                        walk_metrics(child, Some(k), "", out);
                    } else {
                        walk_metrics(child, protocol, &format!("{prefix}{k}."), out);
                    }
                } else if let Some(x) = child.as_f64() {
                    if METRIC_KEYS.iter().any(|m| lower.contains(m)) {
                        out.push((
                            protocol.unwrap_or("-").to_string(),
                            format!("{prefix}{k}"),
                            x,
                        ));
                    }
                }
            }
        }
        serde_json::Value::Array(items) => {
            for item in items {
                walk_metrics(item, protocol, prefix, out);
            }
        }
        _ => {}
    }
}

fn metrics_rows(model: &str, v: &serde_json::Value) -> Vec<MetricsRow> {
    let mut found = Vec::new();
    walk_metrics(v, None, "", &mut found);
    let mut rows: Vec<MetricsRow> = Vec::new();
    for (protocol, name, value) in found {
        let i = match rows.iter().position(|r| r.protocol == protocol) {
            Some(i) => i,
            None => {
                rows.push(MetricsRow {
                    model: model.to_string(),
                    protocol,
                    values: Vec::new(),
                });
                rows.len() - 1
            }
        };
        rows[i].values.push((name, value));
    }
    for r in &mut rows {
        r.values.sort_by_key(|a| metric_rank(&a.0));
    }
    rows.sort_by_key(|r| protocol_rank(&r.protocol));
    rows
}

/// Column order of the metrics table: the known fields first, then the rest by name.
fn metric_rank(name: &str) -> (usize, String) {
    const ORDER: [&str; 7] = [
        "rho_kp",
        "rho_ki",
        "rmse_kp",
        "rmse_ki",
        "n_train",
        "n_test",
        "train_seconds",
    ];
    let leaf = name.rsplit('.').next().unwrap_or(name);
    let rank = ORDER.iter().position(|o| *o == leaf).unwrap_or(ORDER.len());
    (rank, name.to_string())
}

fn protocol_rank(protocol: &str) -> usize {
    let p = protocol.to_ascii_lowercase();
    if p.contains("paper") {
        0
    } else if p.contains("honest") {
        1
    } else {
        2
    }
}

fn fig13_summary(rows: &[Fig13Row]) -> Fig13Summary {
    let rel: Vec<f64> = rows
        .iter()
        .filter(|r| is_ok(&r.status))
        .map(|r| (r.a_v_resim - r.a_v_target).abs() / r.a_v_target.abs())
        .filter(|x| x.is_finite())
        .collect();
    Fig13Summary {
        n_rows: rows.len(),
        n_ok: rows.iter().filter(|r| is_ok(&r.status)).count(),
        max_abs_kp_error: max(rows.iter().map(|r| (r.kp_pred - r.kp_target).abs())),
        max_abs_ki_error: max(rows.iter().map(|r| (r.ki_pred - r.ki_target).abs())),
        max_rel_a_v_error: max(rel.iter().copied()),
        mean_rel_a_v_error: mean(&rel),
    }
}

// ---------------------------------------------------------------------------------------------
// Figures

const SPEED: &str = "speed v (km/h)";

fn sorted(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

fn fig08(histories: &[(&str, &History)]) -> Figure {
    let mut panel = Panel::new(
        "Mid-span acceleration of the guideway at 360 km/h",
        "time t (s)",
        "mid-span acceleration a_mid (m/s²)",
    );
    for (i, (label, h)) in histories.iter().enumerate() {
        let pts = h.t.iter().copied().zip(h.a_mid.iter().copied()).collect();
        panel
            .series
            .push(Series::new(*label, pts, SeriesKind::Line, i));
    }
    Figure::single("Fig. 8: resonant response of the guideway", panel)
}

fn fig09(histories: &[(&str, &History)]) -> Figure {
    let panels = histories
        .iter()
        .map(|(label, h)| {
            let mut panel = Panel::new(
                format!("vehicles at 360 km/h, {label}"),
                "time t (s)",
                "vehicle acceleration a_v (m/s²)",
            );
            let mut picks: Vec<&(usize, Vec<f64>)> = h.a_v.iter().take(1).collect();
            if h.a_v.len() > 1 {
                picks.extend(h.a_v.last());
            }
            for (k, (n, a)) in picks.into_iter().enumerate() {
                let which = if k == 0 { "first" } else { "last" };
                let pts = h.t.iter().copied().zip(a.iter().copied()).collect();
                panel.series.push(Series::new(
                    format!("{which} vehicle (#{n})"),
                    pts,
                    SeriesKind::Line,
                    k,
                ));
            }
            panel
        })
        .collect::<Vec<_>>();
    Figure {
        title: "Fig. 9: vertical acceleration of the first and last vehicle".into(),
        grid: (panels.len(), 1),
        panels,
        size: DEFAULT_SIZE,
    }
}

/// The database's `Ki` values nearest to 0.25, 1, 2.5, 5 and 10.
fn pick_kis(db: &[DatabaseRow]) -> Vec<f64> {
    let mut all: Vec<f64> = db.iter().map(|r| r.ki).filter(|k| k.is_finite()).collect();
    all.sort_by(f64::total_cmp);
    all.dedup();
    let mut out: Vec<f64> = Vec::new();
    for want in [0.25, 1.0, 2.5, 5.0, 10.0] {
        if let Some(&k) = all
            .iter()
            .min_by(|a, b| (*a - want).abs().total_cmp(&(*b - want).abs()))
        {
            if !out.contains(&k) {
                out.push(k);
            }
        }
    }
    out
}

fn fig_database(db: &[DatabaseRow], a_g: bool) -> Figure {
    let (title, y, name) = if a_g {
        (
            "Fig. 10: database a_g,max vs speed (gaps: runs not ok)",
            "max mid-span acceleration a_g,max (m/s²)",
            "a_g,max",
        )
    } else {
        (
            "Fig. 11: database a_v,max vs speed (gaps: runs not ok)",
            "max vehicle acceleration a_v,max (m/s², log scale)",
            "a_v,max",
        )
    };
    let mut panel = Panel::new(
        format!("{name} of the learning database (status ok), by integral gain"),
        SPEED,
        y,
    );
    panel.log_y = !a_g;
    for (i, ki) in pick_kis(db).into_iter().enumerate() {
        let rows = db.iter().filter(|r| r.ki == ki);
        let kp = db.iter().find(|r| r.ki == ki).map_or(f64::NAN, |r| r.kp);
        let pts = sorted(
            rows.map(|r| {
                let y = if a_g { r.a_g_max } else { r.a_v_max };
                (r.speed_kmh, if is_ok(&r.status) { y } else { f64::NAN })
            })
            .collect(),
        );
        let label = if kp.is_finite() {
            format!("Ki = {ki} (Kp = {kp:.3})")
        } else {
            format!("Ki = {ki}")
        };
        panel
            .series
            .push(Series::new(label, pts, SeriesKind::LinePoints, i));
    }
    Figure::single(title, panel)
}

fn fig13_figure(rows: &[Fig13Row]) -> Figure {
    let x0 = rows
        .iter()
        .map(|r| r.speed_kmh)
        .fold(f64::INFINITY, f64::min);
    let x1 = rows
        .iter()
        .map(|r| r.speed_kmh)
        .fold(f64::NEG_INFINITY, f64::max);
    let panel = |gain: &str, pred: fn(&Fig13Row) -> f64, target: fn(&Fig13Row) -> f64| {
        let mut p = Panel::new(
            format!("{gain} predicted by the BPN from the constant-PI response"),
            SPEED,
            format!("{gain} (-)"),
        );
        p.series.push(Series::new(
            format!("{gain} predicted"),
            sorted(rows.iter().map(|r| (r.speed_kmh, pred(r))).collect()),
            SeriesKind::LinePoints,
            0,
        ));
        let t = rows.first().map_or(f64::NAN, target);
        p.series
            .push(Series::hline(format!("{gain} target = {t}"), t, x0, x1));
        p
    };
    Figure {
        title: format!(
            "Fig. 13: predicted PI gains vs speed (target Kp = {}, Ki = {})",
            CHECK_GAINS.0, CHECK_GAINS.1
        ),
        panels: vec![
            panel("Kp", |r| r.kp_pred, |r| r.kp_target),
            panel("Ki", |r| r.ki_pred, |r| r.ki_target),
        ],
        grid: (2, 1),
        size: DEFAULT_SIZE,
    }
}

fn fig14_figure(rows: &[Fig13Row]) -> Figure {
    let mut p = Panel::new(
        "a_v,max: constant PI (target) vs re-simulated neuro-PI gains",
        SPEED,
        "max vehicle acceleration a_v,max (m/s²)",
    );
    p.series.push(Series::new(
        "target (constant PI)",
        sorted(rows.iter().map(|r| (r.speed_kmh, r.a_v_target)).collect()),
        SeriesKind::LinePoints,
        0,
    ));
    p.series.push(Series::new(
        "re-simulated with predicted gains (status ok)",
        sorted(
            rows.iter()
                .map(|r| {
                    (
                        r.speed_kmh,
                        if is_ok(&r.status) {
                            r.a_v_resim
                        } else {
                            f64::NAN
                        },
                    )
                })
                .collect(),
        ),
        SeriesKind::LinePoints,
        1,
    ));
    Figure::single("Fig. 14: a_v,max-v check of the trained neuro-PI", p)
}

fn method_rows<'a>(
    rows: &'a [NeuroPiRow],
    method: &'a str,
    a_rst: f64,
) -> impl Iterator<Item = &'a NeuroPiRow> + 'a {
    rows.iter().filter(move |r| {
        r.condition == "training" && r.method == method && same_a_rst(r.a_rst, a_rst)
    })
}

fn fig15_figure(rows: &[NeuroPiRow], methods: &[String]) -> Figure {
    let mut panels = Vec::new();
    for (gain, get) in [
        ("Ki", (|r: &NeuroPiRow| r.ki) as fn(&NeuroPiRow) -> f64),
        ("Kp", |r| r.kp),
    ] {
        for a_rst in [0.05, 0.10] {
            let mut p = Panel::new(
                format!("{gain} per method, a_rst = {a_rst:.2} m/s² (training)"),
                SPEED,
                format!("{gain} (-)"),
            );
            for (i, m) in methods.iter().enumerate() {
                let pts = sorted(
                    method_rows(rows, m, a_rst)
                        .map(|r| (r.speed_kmh, get(r)))
                        .collect(),
                );
                p.series
                    .push(Series::new(m.clone(), pts, SeriesKind::LinePoints, i));
            }
            panels.push(p);
        }
    }
    Figure {
        title: "Fig. 15: PI gains vs speed for the preset accelerations".into(),
        panels,
        grid: (2, 2),
        size: (1200, 800),
    }
}

fn fig16_figure(rows: &[NeuroPiRow], methods: &[String]) -> Figure {
    let mut panels = Vec::new();
    for a_rst in [0.05, 0.10] {
        let mut p = Panel::new(
            format!("a_rst = {a_rst:.2} m/s² (training; gaps: runs not ok)"),
            SPEED,
            "max vehicle acceleration a_v,max (m/s², log scale)",
        );
        p.log_y = true;
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, m) in methods.iter().enumerate() {
            let pts = sorted(
                method_rows(rows, m, a_rst)
                    .map(|r| {
                        (
                            r.speed_kmh,
                            if is_ok(&r.status) {
                                r.a_v_max
                            } else {
                                f64::NAN
                            },
                        )
                    })
                    .collect(),
            );
            for &(x, _) in pts.iter().filter(|p| p.1.is_finite()) {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
            p.series
                .push(Series::new(m.clone(), pts, SeriesKind::LinePoints, i));
        }
        if x0 <= x1 {
            p.series.push(Series::hline(
                format!("a_rst = {a_rst:.2} m/s²"),
                a_rst,
                x0,
                x1,
            ));
        }
        panels.push(p);
    }
    Figure {
        title: "Fig. 16: a_v,max vs speed with preset restricted accelerations".into(),
        panels,
        grid: (1, 2),
        size: (1200, 600),
    }
}

// ---------------------------------------------------------------------------------------------
// Markdown

/// Append a line to a `String` (writing to a `String` cannot fail).
macro_rules! md {
    ($dst:expr) => { $dst.push('\n') };
    ($dst:expr, $($arg:tt)*) => {{ let _ = writeln!($dst, $($arg)*); }};
}

fn num(x: Option<f64>, decimals: usize) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "—".into(),
    }
}

/// A metric value: integers as such, others with four significant digits.
fn value(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() {
        "—".into()
    } else if x.fract() == 0.0 && a < 1e15 {
        format!("{x:.0}")
    } else if !(1e-3..1e6).contains(&a) {
        format!("{x:.3e}")
    } else {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 8) as usize;
        let s = format!("{x:.decimals$}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn speeds_list(v: &[f64]) -> String {
    v.iter()
        .map(|s| format!("{s}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn rel(results: &Path, p: &Path) -> String {
    p.strip_prefix(results)
        .unwrap_or(p)
        .to_string_lossy()
        .into_owned()
}

// ---------------------------------------------------------------------------------------------
// Entry point

/// Read the results in `results/` and the model metrics in `artifacts/<model>/evaluation.json`,
/// write the PNG figures and `results/REPORT.md`, and return what was written.
///
/// Only `results/neuro_pi.csv` is required ([`ReportError::MissingInput`] otherwise); every
/// other input may be missing, in which case its figure or section is skipped and listed
/// in [`ReportSummary::skipped`] and in the report.
pub fn write_report(results: &Path, artifacts: &Path) -> Result<ReportSummary, ReportError> {
    let neuro_path = results.join("neuro_pi.csv");
    if !neuro_path.is_file() {
        return Err(ReportError::MissingInput { path: neuro_path });
    }
    let neuro: Vec<NeuroPiRow> = read_csv(&neuro_path)?;
    let db_path = results.join("database.csv");
    let db: Option<Vec<DatabaseRow>> = read_optional(&db_path)?;
    let check_path = results.join("fig13_check.csv");
    let check: Option<Vec<Fig13Row>> = read_optional(&check_path)?;
    let hist_specs = [
        ("resonance_low.csv", "Kp = 0.12, Ki = 0.56"),
        ("resonance_high.csv", "Kp = 0.24, Ki = 2.28"),
    ];
    let mut histories: Vec<(&str, History)> = Vec::new();
    let mut missing_hist = Vec::new();
    for (file, label) in hist_specs {
        let p = results.join("histories").join(file);
        if p.is_file() {
            histories.push((label, read_history(&p)?));
        } else {
            missing_hist.push(format!("histories/{file}"));
        }
    }
    let mut metrics = Vec::new();
    let mut missing_metrics = Vec::new();
    for model in MODELS {
        let p = artifacts.join(model).join("evaluation.json");
        if p.is_file() {
            let rows = metrics_rows(model, &read_json(&p)?);
            if rows.is_empty() {
                missing_metrics.push(format!("{model}/evaluation.json (no metric fields)"));
            }
            metrics.extend(rows);
        } else {
            missing_metrics.push(format!("{model}/evaluation.json"));
        }
    }

    let methods = unique_in_order(neuro.iter().map(|r| r.method.as_str()));
    let mut figures: Vec<PathBuf> = Vec::new();
    let mut skipped: Vec<String> = Vec::new();
    let mut draw = |name: &str, fig: Figure| -> Result<(), ReportError> {
        let path = results.join(name);
        plots::render_png(&path, &fig)?;
        figures.push(path);
        Ok(())
    };

    // Figs. 8-9.
    let hrefs: Vec<(&str, &History)> = histories.iter().map(|(l, h)| (*l, h)).collect();
    if hrefs.is_empty() {
        for f in [
            "fig08_mid_span_acceleration.png",
            "fig09_vehicle_acceleration.png",
        ] {
            skipped.push(format!("{f}: missing {}", missing_hist.join(" and ")));
        }
    } else {
        draw("fig08_mid_span_acceleration.png", fig08(&hrefs))?;
        draw("fig09_vehicle_acceleration.png", fig09(&hrefs))?;
        if !missing_hist.is_empty() {
            skipped.push(format!(
                "figs. 8-9 show one gain pair only: missing {}",
                missing_hist.join(" and ")
            ));
        }
    }
    // Figs. 10-11.
    match &db {
        Some(db) => {
            draw("fig10_database_a_g.png", fig_database(db, true))?;
            draw("fig11_database_a_v.png", fig_database(db, false))?;
        }
        None => {
            for f in ["fig10_database_a_g.png", "fig11_database_a_v.png"] {
                skipped.push(format!("{f}: missing database.csv"));
            }
        }
    }
    skipped.push(
        "fig12 (scatter of predicted vs target gains on the test patterns): not reproduced, \
         the per-pattern predictions are not in the result CSVs (see the metrics table)"
            .into(),
    );
    // Figs. 13-14.
    match &check {
        Some(rows) => {
            draw("fig13_gains_vs_speed.png", fig13_figure(rows))?;
            draw("fig14_a_v_check.png", fig14_figure(rows))?;
        }
        None => {
            for f in ["fig13_gains_vs_speed.png", "fig14_a_v_check.png"] {
                skipped.push(format!("{f}: missing fig13_check.csv"));
            }
        }
    }
    // Figs. 15-16.
    let has_training = neuro.iter().any(|r| {
        r.condition == "training" && (same_a_rst(r.a_rst, 0.05) || same_a_rst(r.a_rst, 0.10))
    });
    if has_training {
        draw("fig15_gains_vs_speed.png", fig15_figure(&neuro, &methods))?;
        draw("fig16_a_v_vs_speed.png", fig16_figure(&neuro, &methods))?;
    } else {
        for f in ["fig15_gains_vs_speed.png", "fig16_a_v_vs_speed.png"] {
            skipped.push(format!(
                "{f}: neuro_pi.csv has no training rows at a_rst = 0.05 or 0.10"
            ));
        }
    }

    let bench = benchmark(&neuro);
    let infeasible_speeds = db.as_deref().map(infeasible).unwrap_or_default();
    let fig13 = check.as_deref().map(fig13_summary);
    if db.is_none() {
        skipped.push("infeasibility section: missing database.csv".into());
    }
    if check.is_none() {
        skipped.push("Fig. 13-14 check summary: missing fig13_check.csv".into());
    }
    if !missing_metrics.is_empty() {
        skipped.push(format!(
            "model metrics: missing {}",
            missing_metrics
                .iter()
                .map(|m| format!("artifacts/{m}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }

    // ---- REPORT.md
    let mut s = String::new();
    md!(
        s,
        "# maglev-gym: neuro-PI control of maglev vehicles on a flexible guideway"
    );
    md!(s);
    let speeds = |cond: &str| {
        let mut v: Vec<f64> = neuro
            .iter()
            .filter(|r| r.condition == cond)
            .map(|r| r.speed_kmh)
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (tr, un) = (speeds("training"), speeds("unseen"));
    let db_text = match &db {
        Some(db) => {
            let g = by_speed(db);
            let mut kis: Vec<f64> = db.iter().map(|r| r.ki).collect();
            kis.sort_by(f64::total_cmp);
            kis.dedup();
            format!(
                "The learning database (Figs. 10-11) holds {} runs: {} speeds x {} integral gains \
                 (Ki {}..{}), {} of them not ok. ",
                db.len(),
                g.len(),
                kis.len(),
                kis.first().copied().unwrap_or(f64::NAN),
                kis.last().copied().unwrap_or(f64::NAN),
                db.iter().filter(|r| !is_ok(&r.status)).count()
            )
        }
        None => String::new(),
    };
    md!(
        s,
        "This report reproduces Section 5 of J.D. Yau's neuro-PI study: controlled maglev \
         oscillators crossing a flexible guideway, a learning database of maximum accelerations \
         vs speed and PI gains, neural models mapping (v, a_v,max, a_g,max) to (Kp, Ki), and the \
         neuro-PI benchmark in which each method picks gains per speed to hold the vehicle \
         acceleration under a preset a_rst. {db_text}The benchmark compares {} methods ({}) on \
         the training condition ({} speeds, smooth guideway) and the unseen condition ({} \
         off-grid speeds and guideway seeds the database never used), for a_rst = 0.05, 0.10, \
         0.15 and 0.20 m/s^2: {} simulation runs in all.",
        methods.len(),
        methods.join(", "),
        tr.len(),
        un.len(),
        neuro.len()
    );
    md!(s);
    md!(s, "## Figures");
    md!(s);
    for f in &figures {
        let r = rel(results, f);
        md!(s, "![{r}]({r})");
        md!(s);
    }
    if !skipped.is_empty() {
        md!(s, "### Skipped");
        md!(s);
        for k in &skipped {
            md!(s, "- {k}");
        }
        md!(s);
    }

    md!(s, "## Benchmark");
    md!(s);
    md!(
        s,
        "Per method: runs (speeds), the share meeting a_rst (status ok and a_v,max <= a_rst), \
         the worst and mean a_v,max/a_rst over the ok runs, the mean Ki (control effort) and \
         the number of runs that were not ok (levitation lost, not converged); a run that was \
         not ok never meets a_rst."
    );
    md!(s);
    for condition in conditions(&neuro) {
        for a_rst in a_rst_values(&neuro) {
            let rows: Vec<&BenchmarkRow> = bench
                .iter()
                .filter(|b| b.condition == condition && same_a_rst(b.a_rst, a_rst))
                .collect();
            if rows.is_empty() && !A_RST.iter().any(|&a| same_a_rst(a, a_rst)) {
                continue;
            }
            md!(s, "### {condition}, a_rst = {a_rst:.2} m/s²");
            md!(s);
            if rows.is_empty() {
                md!(s, "No runs in neuro_pi.csv for this condition and a_rst.");
                md!(s);
                continue;
            }
            md!(s, "| method | runs | meets a_rst | worst a_v,max/a_rst | mean a_v,max/a_rst | mean Ki | not ok |");
            md!(s, "| --- | ---: | ---: | ---: | ---: | ---: | ---: |");
            for b in rows {
                md!(
                    s,
                    "| {} | {} | {}/{} ({:.0}%) | {} | {} | {} | {} |",
                    b.method,
                    b.n_runs,
                    b.n_met,
                    b.n_runs,
                    100.0 * b.share_met,
                    num(b.worst_ratio, 2),
                    num(b.mean_ratio, 2),
                    num(b.mean_ki, 2),
                    b.non_ok
                );
            }
            md!(s);
        }
    }

    md!(s, "## Infeasibility");
    md!(s);
    match &db {
        None => md!(s, "Skipped: database.csv is missing."),
        Some(dbr) => {
            let max_ki = dbr.iter().map(|r| r.ki).fold(f64::NEG_INFINITY, f64::max);
            md!(
                s,
                "From the database (training condition): the speeds at which no run with status \
                 ok, up to the largest gain Ki = {max_ki}, keeps a_v,max within a_rst. No \
                 method restricted to the trained gain range can meet a_rst there."
            );
            md!(s);
            for inf in &infeasible_speeds {
                if inf.speeds_kmh.is_empty() {
                    md!(
                        s,
                        "- a_rst = {:.2} m/s²: some gain in the trained range meets a_rst at every \
                         database speed.",
                        inf.a_rst
                    );
                } else {
                    let best = inf
                        .speeds_kmh
                        .iter()
                        .zip(&inf.best_a_v_max)
                        .map(|(v, b)| format!("{v} km/h: {}", num(*b, 4)))
                        .collect::<Vec<_>>()
                        .join("; ");
                    md!(
                        s,
                        "- a_rst = {:.2} m/s²: no gain in the trained range can meet a_rst at these \
                         speeds: {} km/h ({} of {} speeds; smallest ok a_v,max in m/s²: {best}).",
                        inf.a_rst,
                        speeds_list(&inf.speeds_kmh),
                        inf.speeds_kmh.len(),
                        by_speed(dbr).len()
                    );
                }
            }
        }
    }
    md!(s);

    md!(s, "## Model metrics");
    md!(s);
    if metrics.is_empty() {
        md!(
            s,
            "Skipped: no evaluation.json with metric fields under {}.",
            artifacts.display()
        );
    } else {
        let mut cols: Vec<String> = Vec::new();
        for r in &metrics {
            for (k, _) in &r.values {
                if !cols.contains(k) {
                    cols.push(k.clone());
                }
            }
        }
        md!(s, "| model | protocol | {} |", cols.join(" | "));
        md!(s, "| --- | --- |{}", " ---: |".repeat(cols.len()));
        for r in &metrics {
            let cells: Vec<String> = cols
                .iter()
                .map(|c| {
                    r.values
                        .iter()
                        .find(|(k, _)| k == c)
                        .map_or("—".into(), |(_, v)| value(*v))
                })
                .collect();
            md!(
                s,
                "| {} | {} | {} |",
                r.model,
                r.protocol,
                cells.join(" | ")
            );
        }
        md!(s);
        md!(
            s,
            "The paper protocol tests on rows drawn from the training set (fit only); the honest \
             protocol holds out speeds and gains."
        );
        if !missing_metrics.is_empty() {
            md!(s);
            md!(s, "Missing: {}.", missing_metrics.join(", "));
        }
    }
    md!(s);

    md!(s, "## Fig. 13-14 check");
    md!(s);
    match &fig13 {
        None => md!(s, "Skipped: fig13_check.csv is missing."),
        Some(f) => {
            md!(
                s,
                "The BPN fed with the response (v, a_v,max, a_g,max) of the constant PI \
                 Kp = {}, Ki = {} at {} speeds ({} re-simulated ok):",
                CHECK_GAINS.0,
                CHECK_GAINS.1,
                f.n_rows,
                f.n_ok
            );
            md!(s);
            md!(
                s,
                "- max |Ki_pred - Ki_target| = {}",
                num(f.max_abs_ki_error, 3)
            );
            md!(
                s,
                "- max |Kp_pred - Kp_target| = {}",
                num(f.max_abs_kp_error, 4)
            );
            md!(
                s,
                "- max relative a_v,max error of the re-simulation = {} (mean {})",
                f.max_rel_a_v_error
                    .map_or("—".into(), |x| format!("{:.1}%", 100.0 * x)),
                f.mean_rel_a_v_error
                    .map_or("—".into(), |x| format!("{:.1}%", 100.0 * x))
            );
        }
    }

    let report = results.join(REPORT_FILE);
    crate::io::write_atomically(&report, |w| w.write_all(s.as_bytes())).map_err(|source| {
        ReportError::Io {
            path: report.clone(),
            source,
        }
    })?;
    Ok(ReportSummary {
        report,
        figures,
        skipped,
        benchmark: bench,
        infeasible: infeasible_speeds,
        metrics,
        fig13,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU64, Ordering};

    static COUNTER: AtomicU64 = AtomicU64::new(0);

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "maglev-report-{name}-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn write(path: &Path, text: &str) {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(path, text).unwrap();
    }

    /// 3 speeds x 3 Ki; at 360 km/h no gain gets below 0.10, so 0.05 and 0.10 are infeasible
    /// there; at 200 km/h Ki = 10 is not ok and the best ok is 0.06 (infeasible for 0.05).
    fn database() -> String {
        let mut s = String::from("speed_kmh,a_v_max,a_g_max,kp,ki,status,extra\n");
        for (v, avs, st10) in [
            (100.0, [0.08, 0.04, 0.02], "ok"),
            (200.0, [0.09, 0.06, 0.01], "levitation_lost"),
            (360.0, [0.50, 0.30, 0.12], "ok"),
        ] {
            for (k, ki) in [0.25_f64, 1.0, 10.0].into_iter().enumerate() {
                let st = if k == 2 { st10 } else { "ok" };
                let kp = 0.8 * (0.5 * ki).sqrt();
                let _ = writeln!(s, "{v},{},{},{kp},{ki},{st},x", avs[k], 0.1 * avs[k]);
            }
        }
        s
    }

    /// Two methods x two conditions x four a_rst x 4 speeds.
    /// `good`: a_v = 0.5 a_rst except one run at 1.5 a_rst (training only) and one not-ok run.
    /// `bad`: a_v = 2 a_rst everywhere.
    fn neuro_pi() -> String {
        let mut s = String::from("method,condition,a_rst,speed_kmh,kp,ki,a_v_max,a_g_max,status\n");
        for cond in ["training", "unseen"] {
            let speeds: [f64; 4] = if cond == "training" {
                [100.0, 200.0, 300.0, 360.0]
            } else {
                [105.0, 215.0, 335.0, 365.0]
            };
            for a in A_RST {
                for (i, v) in speeds.into_iter().enumerate() {
                    let (ratio, status) = match (cond, i) {
                        ("training", 3) => (1.5, "ok"),
                        (_, 2) => (0.1, "levitation_lost"),
                        _ => (0.5, "ok"),
                    };
                    let _ = writeln!(
                        s,
                        "good,{cond},{a},{v},0.2,{},{},0.01,{status}",
                        1.0 + i as f64,
                        ratio * a
                    );
                    let _ = writeln!(s, "bad,{cond},{a},{v},0.1,0.5,{},0.01,ok", 2.0 * a);
                }
            }
        }
        s
    }

    fn history() -> String {
        let mut s =
            String::from("t,u_mid,a_mid,gap_1,a_v_1,flux_error_1,gap_2,a_v_2,flux_error_2\n");
        for i in 0..20 {
            let t = i as f64 * 0.01;
            let _ = writeln!(
                s,
                "{t},{},{},0.01,{},0,0.01,{},0",
                1e-3 * t.sin(),
                (10.0 * t).sin(),
                0.1 * (20.0 * t).sin(),
                0.2 * (20.0 * t).cos()
            );
        }
        s
    }

    fn fig13() -> String {
        let mut s = String::from(
            "speed_kmh,kp_target,ki_target,kp_pred,ki_pred,a_v_target,a_v_resim,status\n",
        );
        s += "100,0.24,2.28,0.25,2.00,0.10,0.11,ok\n";
        s += "200,0.24,2.28,0.23,2.50,0.20,0.19,ok\n";
        s += "300,0.24,2.28,0.24,2.28,0.30,9.99,levitation_lost\n";
        s
    }

    const METRICS: &str = r#"{"model":"bpn","epochs":1000,"final_loss":0.01,
        "paper":{"rho_kp":0.99,"rho_ki":0.98,"rmse_kp":0.01,"n_train":2040,"n_test":1020,"train_seconds":1.5},
        "honest":{"rho_kp":0.9,"rmse_ki":0.3,"n_train":1500}}"#;

    const METRICS_LIST: &str = r#"[{"protocol":"paper","model":"mlp","rho_ki":0.97,"n_test":10},
        {"protocol":"honest","model":"mlp","rho_ki":0.8,"train_seconds":2.0}]"#;

    fn full_inputs(root: &Path) -> (PathBuf, PathBuf) {
        let results = root.join("results");
        let artifacts = root.join("artifacts");
        write(&results.join("database.csv"), &database());
        write(&results.join("neuro_pi.csv"), &neuro_pi());
        write(&results.join("fig13_check.csv"), &fig13());
        write(&results.join("histories/resonance_low.csv"), &history());
        write(&results.join("histories/resonance_high.csv"), &history());
        write(&artifacts.join("bpn/evaluation.json"), METRICS);
        write(&artifacts.join("mlp/evaluation.json"), METRICS_LIST);
        (results, artifacts)
    }

    fn row<'a>(s: &'a ReportSummary, cond: &str, a: f64, m: &str) -> &'a BenchmarkRow {
        s.benchmark
            .iter()
            .find(|b| b.condition == cond && same_a_rst(b.a_rst, a) && b.method == m)
            .unwrap()
    }

    #[test]
    fn full_report_writes_markdown_figures_and_right_numbers() {
        let root = temp_dir("full");
        let (results, artifacts) = full_inputs(&root);
        let s = write_report(&results, &artifacts).unwrap();

        let md = fs::read_to_string(results.join(REPORT_FILE)).unwrap();
        assert!(md.starts_with("# "));
        let names = [
            "fig08_mid_span_acceleration.png",
            "fig09_vehicle_acceleration.png",
            "fig10_database_a_g.png",
            "fig11_database_a_v.png",
            "fig13_gains_vs_speed.png",
            "fig14_a_v_check.png",
            "fig15_gains_vs_speed.png",
            "fig16_a_v_vs_speed.png",
        ];
        assert_eq!(s.figures.len(), names.len());
        for n in names {
            let p = results.join(n);
            assert!(s.figures.contains(&p), "{n} not in summary");
            let bytes = fs::read(&p).unwrap();
            assert!(bytes.starts_with(b"\x89PNG"), "{n} is not a PNG");
            assert!(md.contains(&format!("![{n}]({n})")), "{n} not embedded");
        }
        // No temp files left behind.
        for e in fs::read_dir(&results).unwrap() {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!n.starts_with('.'), "leftover {n}");
        }

        // 2 methods x 2 conditions x 4 a_rst.
        assert_eq!(s.benchmark.len(), 16);
        // training, good: ratios 0.5, 0.5, (not ok), 1.5 -> met 2/4, worst 1.5, mean 2.5/3.
        let g = row(&s, "training", 0.10, "good");
        assert_eq!((g.n_runs, g.n_met, g.non_ok), (4, 2, 1));
        assert!((g.share_met - 0.5).abs() < 1e-12);
        assert!((g.worst_ratio.unwrap() - 1.5).abs() < 1e-9);
        assert!((g.mean_ratio.unwrap() - 2.5 / 3.0).abs() < 1e-9);
        assert!((g.mean_ki.unwrap() - 2.5).abs() < 1e-12);
        // unseen, good: 0.5, 0.5, (not ok), 0.5 -> 3/4.
        let u = row(&s, "unseen", 0.05, "good");
        assert_eq!((u.n_met, u.non_ok), (3, 1));
        assert!((u.share_met - 0.75).abs() < 1e-12);
        assert!((u.worst_ratio.unwrap() - 0.5).abs() < 1e-9);
        // bad: never meets, worst 2.
        let b = row(&s, "training", 0.20, "bad");
        assert_eq!((b.n_met, b.non_ok), (0, 0));
        assert!((b.worst_ratio.unwrap() - 2.0).abs() < 1e-9);
        assert!(
            md.contains("| good | 4 | 2/4 (50%) | 1.50 | 0.83 | 2.50 | 1 |"),
            "{md}"
        );

        // Infeasible: 0.05 -> 200 (best ok 0.06) and 360 (0.12); 0.10 -> 360; 0.15 -> none.
        let inf = |a: f64| {
            s.infeasible
                .iter()
                .find(|i| same_a_rst(i.a_rst, a))
                .unwrap()
        };
        assert_eq!(inf(0.05).speeds_kmh, vec![200.0, 360.0]);
        assert_eq!(inf(0.05).best_a_v_max, vec![Some(0.06), Some(0.12)]);
        assert_eq!(inf(0.10).speeds_kmh, vec![360.0]);
        assert!(inf(0.15).speeds_kmh.is_empty());
        assert!(md.contains(
            "no gain in the trained range can meet a_rst at these speeds: 200, 360 km/h"
        ));

        // Metrics: bpn paper + honest (nested keys), mlp paper + honest (protocol field).
        assert_eq!(s.metrics.len(), 4);
        let bp = s
            .metrics
            .iter()
            .find(|m| m.model == "bpn" && m.protocol == "paper")
            .unwrap();
        assert!(bp.values.contains(&("n_test".to_string(), 1020.0)));
        assert!(bp.values.contains(&("train_seconds".to_string(), 1.5)));
        assert!(!bp
            .values
            .iter()
            .any(|(k, _)| k == "epochs" || k == "final_loss"));
        let mh = s
            .metrics
            .iter()
            .find(|m| m.model == "mlp" && m.protocol == "honest")
            .unwrap();
        assert_eq!(
            mh.values,
            vec![
                ("rho_ki".to_string(), 0.8),
                ("train_seconds".to_string(), 2.0)
            ]
        );
        assert!(md.contains("surrogate/evaluation.json"));

        // Fig. 13 check: max |dKi| = 0.28; relative a_v error over ok rows: 0.1, 0.05.
        let f = s.fig13.as_ref().unwrap();
        assert_eq!((f.n_rows, f.n_ok), (3, 2));
        assert!((f.max_abs_ki_error.unwrap() - 0.28).abs() < 1e-9);
        assert!((f.max_rel_a_v_error.unwrap() - 0.1).abs() < 1e-9);
        assert!((f.mean_rel_a_v_error.unwrap() - 0.075).abs() < 1e-9);

        // The summary serialises.
        serde_json::to_string(&s).unwrap();
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn missing_optional_inputs_are_reported_not_errors() {
        let root = temp_dir("missing");
        let results = root.join("results");
        write(&results.join("neuro_pi.csv"), &neuro_pi());
        write(&results.join("histories/resonance_high.csv"), &history());
        let s = write_report(&results, &root.join("no-artifacts")).unwrap();
        let md = fs::read_to_string(&s.report).unwrap();
        assert!(s.infeasible.is_empty() && s.metrics.is_empty() && s.fig13.is_none());
        let written: Vec<String> = s
            .figures
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            written,
            [
                "fig08_mid_span_acceleration.png",
                "fig09_vehicle_acceleration.png",
                "fig15_gains_vs_speed.png",
                "fig16_a_v_vs_speed.png"
            ]
        );
        for needle in [
            "fig10_database_a_g.png: missing database.csv",
            "fig13_gains_vs_speed.png: missing fig13_check.csv",
            "histories/resonance_low.csv",
            "Skipped: database.csv is missing.",
            "Skipped: fig13_check.csv is missing.",
            "artifacts/bpn/evaluation.json",
        ] {
            assert!(md.contains(needle), "report lacks {needle:?}");
            assert!(
                s.skipped.iter().any(|k| k.contains(needle)) || needle.starts_with("Skipped"),
                "summary lacks {needle:?}"
            );
        }
        assert!(!results.join("fig10_database_a_g.png").exists());
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn metric_values_are_formatted_compactly() {
        assert_eq!(value(1020.0), "1020");
        assert_eq!(value(0.98), "0.98");
        assert_eq!(value(12.3456), "12.35");
        assert_eq!(value(0.000_12), "1.200e-4");
        assert_eq!(value(f64::NAN), "—");
    }

    #[test]
    fn missing_neuro_pi_is_an_error() {
        let root = temp_dir("required");
        let err = write_report(&root, &root).unwrap_err();
        assert!(matches!(err, ReportError::MissingInput { .. }));
        assert!(err.to_string().contains("neuro_pi.csv"));
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn malformed_csv_error_names_the_file() {
        let root = temp_dir("malformed");
        let (results, artifacts) = full_inputs(&root);
        write(
            &results.join("database.csv"),
            "speed_kmh,a_v_max,a_g_max,kp,ki,status\n100,abc,0.1,0.2,1,ok\n",
        );
        let err = write_report(&results, &artifacts).unwrap_err();
        assert!(matches!(err, ReportError::Csv { .. }), "{err:?}");
        assert!(err.to_string().contains("database.csv"), "{err}");

        write(&results.join("database.csv"), &database());
        write(
            &results.join("histories/resonance_low.csv"),
            "t,u_mid,a_mid,a_v_1\n0,0,x,0\n",
        );
        let err = write_report(&results, &artifacts).unwrap_err();
        assert!(err.to_string().contains("resonance_low.csv"), "{err}");

        write(&results.join("histories/resonance_low.csv"), &history());
        write(&artifacts.join("bpn/evaluation.json"), "{not json");
        let err = write_report(&results, &artifacts).unwrap_err();
        assert!(matches!(err, ReportError::Json { .. }));
        assert!(err.to_string().contains("evaluation.json"), "{err}");

        write(&artifacts.join("bpn/evaluation.json"), METRICS);
        write(
            &results.join("neuro_pi.csv"),
            "method,condition\nx,training\n",
        );
        let err = write_report(&results, &artifacts).unwrap_err();
        assert!(err.to_string().contains("neuro_pi.csv"), "{err}");
        fs::remove_dir_all(&root).unwrap();
    }
}
