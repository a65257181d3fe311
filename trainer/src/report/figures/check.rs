//! Figs. 13-14: the BPN fed with the response of the reference constant PI (from
//! `results/paper/fig13_check.csv`; Fig. 12 is [`super::predictions`]).

use super::{sorted, Drawn, SPEED};
use crate::plots::{Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};
use crate::report::inputs::Inputs;
use crate::results::CheckRow;
use crate::studies::paper::files::CHECK_FIGURES;
use crate::studies::paper::files::FIG13_CHECK_FILE;
use maglev_env::benchmark::REFERENCE_GAINS;

/// Figs. 13-14: the BPN fed with the reference constant PI's response.
pub(super) fn reference_check(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = CHECK_FIGURES;
    match &inputs.check {
        Some(rows) => Drawn {
            figures: vec![
                (FILES[0], fig13_figure(rows)),
                (FILES[1], fig14_figure(rows)),
            ],
            skipped: Vec::new(),
            captions: Vec::new(),
        },
        None => Drawn::skip_all(&FILES, &format!("missing {FIG13_CHECK_FILE}")),
    }
}

fn fig13_figure(rows: &[CheckRow]) -> Figure {
    let x0 = rows
        .iter()
        .map(|r| r.speed_kmh)
        .fold(f64::INFINITY, f64::min);
    let x1 = rows
        .iter()
        .map(|r| r.speed_kmh)
        .fold(f64::NEG_INFINITY, f64::max);
    let panel = |gain: &str, pred: fn(&CheckRow) -> f64, target: fn(&CheckRow) -> f64| {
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
            REFERENCE_GAINS.0, REFERENCE_GAINS.1
        ),
        panels: vec![
            panel("Kp", |r| r.kp_pred, |r| r.kp_target),
            panel("Ki", |r| r.ki_pred, |r| r.ki_target),
        ],
        grid: (2, 1),
        size: DEFAULT_SIZE,
    }
}

fn fig14_figure(rows: &[CheckRow]) -> Figure {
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
                .map(|r| (r.speed_kmh, if r.is_ok() { r.a_v_resim } else { f64::NAN }))
                .collect(),
        ),
        SeriesKind::LinePoints,
        1,
    ));
    Figure::single("Fig. 14: a_v,max-v check of the trained neuro-PI", p)
}
