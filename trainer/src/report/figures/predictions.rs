//! Fig. 12: the scatter of predicted against target gains on the test patterns, from
//! `results/paper/fig12_predictions.csv` (written by the training commands).
//!
//! One row of panels per evaluation protocol (the paper's, whose test patterns were seen in
//! training, then the honest one's held-out speeds and gains), one column per gain, one colour
//! per model, and the line y = x. The legends and the caption give each model's Eq. 27
//! correlation and RMSE, computed from the file's rows exactly as the training command
//! computed the model-metrics table (same rows, same order, same functions).

use super::Drawn;
use crate::plots::{Figure, Panel, Series, SeriesKind};
use crate::report::inputs::Inputs;
use crate::results::{ModelKind, PredictionRow, ProtocolName};
use crate::studies::paper::files::FIG12_PREDICTIONS_FILE;
use crate::studies::paper::files::PREDICTIONS_FIGURE;
use crate::studies::paper::nn::metrics::{correlation, rmse};

/// The file name of Fig. 12.
pub(crate) const FILE: &str = PREDICTIONS_FIGURE;

/// The protocols in drawing order.
const PROTOCOLS: [ProtocolName; 2] = [ProtocolName::Paper, ProtocolName::Honest];

/// Fig. 12 with its caption, or a skip note without predictions.
pub(super) fn fig12(inputs: &Inputs) -> Drawn {
    match inputs.predictions.as_deref() {
        Some(rows) if !rows.is_empty() => Drawn {
            figures: vec![(FILE, figure(rows))],
            skipped: Vec::new(),
            captions: vec![(FILE, caption(rows))],
        },
        Some(_) => Drawn::skip_all(&[FILE], &format!("{FIG12_PREDICTIONS_FILE} has no rows")),
        None => Drawn::skip_all(
            &[FILE],
            &format!("missing {FIG12_PREDICTIONS_FILE} (run `trainer bpn`, `mlp`, `surrogate`)"),
        ),
    }
}

/// A gain of the figure: its name, unit and how to read its target and prediction.
struct Gain {
    name: &'static str,
    unit: &'static str,
    target: fn(&PredictionRow) -> f64,
    pred: fn(&PredictionRow) -> f64,
}

const GAINS: [Gain; 2] = [
    Gain {
        name: "Kp",
        unit: "V m/A",
        target: |r| r.kp_target,
        pred: |r| r.kp_pred,
    },
    Gain {
        name: "Ki",
        unit: "V m/A/s",
        target: |r| r.ki_target,
        pred: |r| r.ki_pred,
    },
];

/// The rows of one model under one protocol, in file order (the split's order).
fn of(rows: &[PredictionRow], model: ModelKind, protocol: ProtocolName) -> Vec<&PredictionRow> {
    rows.iter()
        .filter(|r| r.model == model && r.protocol == protocol)
        .collect()
}

/// `(rho, rmse)` of one gain over `rows`: Eq. 27 and the RMSE, as in the metrics table.
pub(crate) fn gain_scores(rows: &[&PredictionRow], gain: usize) -> (f64, f64) {
    let g = &GAINS[gain];
    let t: Vec<f64> = rows.iter().map(|r| (g.target)(r)).collect();
    let p: Vec<f64> = rows.iter().map(|r| (g.pred)(r)).collect();
    (correlation(&t, &p), rmse(&t, &p))
}

/// The models present under `protocol`, in training order.
fn models(rows: &[PredictionRow], protocol: ProtocolName) -> Vec<ModelKind> {
    ModelKind::ALL
        .into_iter()
        .filter(|&m| rows.iter().any(|r| r.model == m && r.protocol == protocol))
        .collect()
}

/// The protocols present, in drawing order.
fn protocols(rows: &[PredictionRow]) -> Vec<ProtocolName> {
    PROTOCOLS
        .into_iter()
        .filter(|&p| rows.iter().any(|r| r.protocol == p))
        .collect()
}

/// How many test patterns a protocol has (those of its first model).
fn n_test(rows: &[PredictionRow], protocol: ProtocolName) -> usize {
    models(rows, protocol)
        .first()
        .map_or(0, |&m| of(rows, m, protocol).len())
}

fn protocol_words(protocol: ProtocolName) -> &'static str {
    match protocol {
        ProtocolName::Paper => "paper protocol (test patterns seen in training)",
        ProtocolName::Honest => "honest protocol (held-out speeds and gains)",
    }
}

/// The figure of `rows` (one row of panels per protocol present, a column per gain).
pub(crate) fn figure(rows: &[PredictionRow]) -> Figure {
    let protocols = protocols(rows);
    let mut panels = Vec::new();
    for &protocol in &protocols {
        for (gi, g) in GAINS.iter().enumerate() {
            let mut p = Panel::new(
                format!(
                    "{}, {}: {} test patterns",
                    g.name,
                    protocol_words(protocol),
                    n_test(rows, protocol)
                ),
                format!("target {} ({})", g.name, g.unit),
                format!("predicted {} ({})", g.name, g.unit),
            );
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for model in models(rows, protocol) {
                let mine = of(rows, model, protocol);
                let pts: Vec<(f64, f64)> =
                    mine.iter().map(|r| ((g.target)(r), (g.pred)(r))).collect();
                for &(t, q) in &pts {
                    for v in [t, q].into_iter().filter(|v| v.is_finite()) {
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
                let (rho, e) = gain_scores(&mine, gi);
                let color = ModelKind::ALL.iter().position(|&k| k == model).unwrap_or(0);
                p.series.push(Series::new(
                    format!("{}: rho = {rho:.3}, RMSE = {e:.3}", model.name()),
                    pts,
                    SeriesKind::Points,
                    color,
                ));
            }
            p.series.push(Series {
                label: "y = x".into(),
                points: vec![(lo, lo), (hi, hi)],
                kind: SeriesKind::Dashed,
                color: None,
            });
            panels.push(p);
        }
    }
    Figure {
        title: "Fig. 12: predicted vs target PI gains on the test patterns".into(),
        grid: (protocols.len().max(1), GAINS.len()),
        size: (1200, 500 * protocols.len().max(1) as u32),
        panels,
    }
}

/// The one-line caption: what the figure shows and each model's Eq. 27 correlation and RMSE.
fn caption(rows: &[PredictionRow]) -> String {
    let parts: Vec<String> = protocols(rows)
        .into_iter()
        .map(|protocol| {
            let per_model: Vec<String> = models(rows, protocol)
                .into_iter()
                .map(|m| {
                    let mine = of(rows, m, protocol);
                    let (rk, ek) = gain_scores(&mine, 0);
                    let (ri, ei) = gain_scores(&mine, 1);
                    format!("{} rho {rk:.3} / {ri:.3}, RMSE {ek:.3} / {ei:.3}", m.name())
                })
                .collect();
            format!(
                "{} {} patterns: {}",
                protocol_words(protocol),
                n_test(rows, protocol),
                per_model.join("; ")
            )
        })
        .collect();
    format!(
        "Fig. 12: predicted against target Kp and Ki on the test patterns, one colour per \
         model, dashed y = x (the paper's BPN lies close to it). Eq. 27 rho and RMSE of Kp / Ki \
         (V m/A / V m/A/s), as in the model-metrics table: {}.",
        parts.join("; ")
    )
}
