//! Figs. 17-18 (not in the paper): the benchmark's own axes, the worst a_v,max of each method
//! against a_rst and the Pareto front of a_v,max / a_rst against magnet energy.

use super::{sorted, Drawn};
use crate::plots::{merge_identical, Figure, Panel, Series, SeriesKind};
use crate::report::inputs::Inputs;
use crate::report::ranking::{role, Role};
use crate::studies::paper::evaluation::benchmark::{methods, same_a_rst, summarise, BenchmarkRow};
use crate::studies::paper::files::{pareto_figure, A_RST_FIGURE};
use maglev_env::benchmark::{Condition, A_RST};

/// Fig. 17 (not in the paper): the benchmark's own axis, the worst a_v,max of each method
/// against the prescribed a_rst, per condition (training, unseen, irregular).
pub(super) fn methods_vs_a_rst(inputs: &Inputs) -> Drawn {
    const FILE: &str = A_RST_FIGURE;
    let rows = summarise(&inputs.neuro);
    let mut panels = Vec::new();
    for cond in Condition::ALL {
        let here: Vec<_> = rows.iter().filter(|r| r.condition == cond).collect();
        if here.iter().all(|r| r.worst_ratio.is_none()) {
            continue;
        }
        let mut p = Panel::new(
            format!("{} (worst over speeds, status ok)", cond.as_str()),
            "prescribed acceleration a_rst (m/s²)",
            "worst vehicle acceleration a_v,max (m/s², log scale)",
        );
        p.log_y = true;
        let mut series = Vec::new();
        let names = methods(&inputs.neuro);
        for (i, m) in names.iter().enumerate() {
            let pts = sorted(
                here.iter()
                    .filter(|r| &r.method == m)
                    .map(|r| (r.a_rst, r.worst_ratio.map_or(f64::NAN, |q| q * r.a_rst)))
                    .collect(),
            );
            series.push(Series::new(m.clone(), pts, SeriesKind::LinePoints, i));
        }
        p.series = merge_identical(series);
        let a: Vec<f64> = here.iter().map(|r| r.a_rst).collect();
        let (a0, a1) = (
            a.iter().copied().fold(f64::INFINITY, f64::min),
            a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        p.series.push(Series {
            label: "a_v,max = a_rst (met on and below)".into(),
            points: vec![(a0, a0), (a1, a1)],
            kind: SeriesKind::Dashed,
            color: None,
        });
        panels.push(p);
    }
    if panels.is_empty() {
        return Drawn::skip_all(&[FILE], "neuro_pi.csv has no ok runs");
    }
    Drawn {
        figures: vec![(
            FILE,
            Figure {
                title: "Fig. 17: worst a_v,max against the prescribed a_rst, per method".into(),
                grid: (1, panels.len()),
                size: (600 * panels.len() as u32, 600),
                panels,
            },
        )],
        skipped: Vec::new(),
        captions: Vec::new(),
    }
}

/// The Pareto figures: per condition, one panel per a_rst of the mean a_v,max / a_rst against
/// the mean energy relative to the largest constant gain, a point per method, the model-based
/// sweep as a line.
pub(super) fn pareto(inputs: &Inputs) -> Drawn {
    let rows = summarise(&inputs.neuro);
    let names = methods(&inputs.neuro);
    let mut drawn = Drawn::default();
    for cond in Condition::ALL {
        let file = pareto_figure(cond);
        let mut panels = Vec::new();
        for &a_rst in &A_RST {
            let here: Vec<_> = rows
                .iter()
                .filter(|r| r.condition == cond && same_a_rst(r.a_rst, a_rst))
                .collect();
            let point = |r: &&BenchmarkRow| {
                (
                    r.energy_vs_high.map_or(f64::NAN, |q| 100.0 * q),
                    r.mean_ratio.unwrap_or(f64::NAN),
                )
            };
            let mut p = Panel::new(
                format!("a_rst = {a_rst:.2} m/s²"),
                "mean magnet energy vs constant Ki = 10 on the same case (%)",
                "mean a_v,max / a_rst (ok runs)",
            );
            let mut sweep = Vec::new();
            let mut failed = Vec::new();
            for (i, m) in names.iter().enumerate() {
                let mine: Vec<&&BenchmarkRow> = here.iter().filter(|r| &r.method == m).collect();
                let pts: Vec<(f64, f64)> = mine.iter().map(|r| point(r)).collect();
                // Feasibility first: a method that lost runs here is drawn as failed (at
                // the mean of its ok runs, labelled with the count), never as a point of the
                // frontier.
                let lost: usize = mine.iter().map(|r| r.non_ok).sum();
                let runs: usize = mine.iter().map(|r| r.n_runs).sum();
                if lost > 0 {
                    failed.push((format!("FAILED {m}: {lost} of {runs} runs lost"), pts, i));
                } else if role(m, cond) == Role::ModelBased {
                    sweep.extend(pts);
                } else {
                    p.series
                        .push(Series::new(m.clone(), pts, SeriesKind::Points, i));
                }
            }
            if !sweep.is_empty() {
                // In the order of the sweep (the weight grows along the line), the weights
                // that kept every run.
                p.series.push(Series::new(
                    "LQR sweep, q_a ascending (model-based; weights that kept every run)",
                    sweep,
                    SeriesKind::LinePoints,
                    names.len(),
                ));
            }
            for (label, pts, i) in failed {
                p.series
                    .push(Series::new(label, pts, SeriesKind::Points, i));
            }
            if !p.has_data() {
                continue;
            }
            let xs: Vec<f64> = p
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|q| q.0))
                .filter(|x| x.is_finite())
                .collect();
            let (x0, x1) = (
                xs.iter().copied().fold(f64::INFINITY, f64::min),
                xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            );
            if x0.is_finite() {
                p.series
                    .push(Series::hline("a_v,max = a_rst", 1.0, x0, x1.max(x0 + 1e-3)));
            }
            panels.push(p);
        }
        if panels.is_empty() {
            drawn.skipped.push(format!(
                "{file}: no {cond} runs with energy in neuro_pi.csv"
            ));
            continue;
        }
        drawn.figures.push((
            file,
            Figure {
                title: format!(
                    "Fig. 18 ({cond}): a_v,max / a_rst against magnet energy, per method"
                ),
                grid: (2, panels.len().div_ceil(2)),
                panels,
                size: (1400, 1100),
            },
        ));
    }
    drawn
}
