//! The report's tables, computed from the inputs: the infeasible database speeds, the model
//! metrics and the Fig. 13-14 check summary (the benchmark is [`crate::studies::paper::evaluation::benchmark`]).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::results::ModelKind;
use crate::results::{CheckRow, DatabaseRow, Evaluation, ProtocolReport};
use crate::studies::paper::evaluation::benchmark::{max, mean};
use maglev_env::benchmark::A_RST;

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

/// The scores of one model under one protocol, from its `evaluation.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricsRow {
    /// The model.
    pub model: ModelKind,
    /// The protocol's scores.
    pub scores: ProtocolReport,
}

/// Summary of the Fig. 13-14 check (BPN fed with the response of constant PI gains).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fig13Summary {
    /// Rows (speeds) in `fig13_check.csv`.
    pub n_rows: usize,
    /// Rows with status `ok`.
    pub n_ok: usize,
    /// max |Kp_pred - Kp_target| over all rows (V m/A).
    pub max_abs_kp_error: Option<f64>,
    /// max |Ki_pred - Ki_target| over all rows (V m/A/s).
    pub max_abs_ki_error: Option<f64>,
    /// max |a_v_resim - a_v_target| / a_v_target over the `ok` rows.
    pub max_rel_a_v_error: Option<f64>,
    /// mean of the same relative error.
    pub mean_rel_a_v_error: Option<f64>,
}

/// Database rows grouped by speed (ascending).
pub fn by_speed(db: &[DatabaseRow]) -> Vec<(f64, Vec<&DatabaseRow>)> {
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

/// Per standard `a_rst`, the database speeds where no `ok` row meets it.
pub fn infeasible(db: &[DatabaseRow]) -> Vec<InfeasibleSpeeds> {
    let groups = by_speed(db);
    A_RST
        .iter()
        .map(|&a_rst| {
            let mut speeds_kmh = Vec::new();
            let mut best_a_v_max = Vec::new();
            for (speed, rows) in &groups {
                let ok = rows.iter().filter(|r| r.is_ok());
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

/// The metrics rows: per model, its protocols in order (paper, then honest).
pub fn metrics_rows(evaluations: &[Evaluation]) -> Vec<MetricsRow> {
    let mut out = Vec::new();
    for e in evaluations {
        let mut scores: Vec<&ProtocolReport> = e.protocols.iter().collect();
        scores.sort_by_key(|s| s.protocol);
        out.extend(scores.into_iter().map(|s| MetricsRow {
            model: e.model,
            scores: s.clone(),
        }));
    }
    out
}

/// The Fig. 13-14 check summary of `rows`.
pub fn fig13_summary(rows: &[CheckRow]) -> Fig13Summary {
    let rel: Vec<f64> = rows
        .iter()
        .filter(|r| r.is_ok())
        .map(|r| (r.a_v_resim - r.a_v_target).abs() / r.a_v_target.abs())
        .filter(|x| x.is_finite())
        .collect();
    Fig13Summary {
        n_rows: rows.len(),
        n_ok: rows.iter().filter(|r| r.is_ok()).count(),
        max_abs_kp_error: max(rows.iter().map(|r| (r.kp_pred - r.kp_target).abs())),
        max_abs_ki_error: max(rows.iter().map(|r| (r.ki_pred - r.ki_target).abs())),
        max_rel_a_v_error: max(rel.iter().copied()),
        mean_rel_a_v_error: mean(&rel),
    }
}

/// A metric value: integers as such, others with four significant digits.
pub fn value(x: f64) -> String {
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
