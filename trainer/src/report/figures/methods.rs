//! Figs. 15-16: every method's gains and a_v,max against speed on the training condition.

use super::{sorted, Drawn, SPEED};
use crate::plots::{merge_identical, Figure, Panel, Series, SeriesKind};
use crate::report::inputs::Inputs;
use crate::studies::paper::evaluation::benchmark::{methods, same_a_rst};
use crate::studies::paper::files::METHODS_FIGURES;
use maglev_env::benchmark::{Condition, NeuroPiRow, FIGURE_A_RST};

/// Figs. 15-16: every method's gains and a_v,max against speed.
pub(super) fn methods_vs_speed(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = METHODS_FIGURES;
    let neuro = &inputs.neuro;
    let has_training = neuro.iter().any(|r| {
        r.condition == Condition::Training && FIGURE_A_RST.iter().any(|&a| same_a_rst(r.a_rst, a))
    });
    if !has_training {
        return Drawn::skip_all(
            &FILES,
            "neuro_pi.csv has no training rows at a_rst = 0.05 or 0.10",
        );
    }
    let methods = methods(neuro);
    Drawn {
        figures: vec![
            (FILES[0], fig15_figure(neuro, &methods)),
            (FILES[1], fig16_figure(neuro, &methods)),
        ],
        skipped: Vec::new(),
        captions: Vec::new(),
    }
}

/// `(speed, y(row))` of one method's training rows at `a_rst`, sorted by speed.
fn method_points(
    rows: &[NeuroPiRow],
    method: &str,
    a_rst: f64,
    y: impl Fn(&NeuroPiRow) -> f64,
) -> Vec<(f64, f64)> {
    sorted(
        rows.iter()
            .filter(|r| {
                r.condition == Condition::Training
                    && r.method == method
                    && same_a_rst(r.a_rst, a_rst)
            })
            .map(|r| (r.speed_kmh, y(r)))
            .collect(),
    )
}

fn fig15_figure(rows: &[NeuroPiRow], methods: &[String]) -> Figure {
    let mut panels = Vec::new();
    for (gain, get) in [
        ("Ki", (|r: &NeuroPiRow| r.ki) as fn(&NeuroPiRow) -> f64),
        ("Kp", |r| r.kp),
    ] {
        for a_rst in FIGURE_A_RST {
            let mut p = Panel::new(
                format!("{gain} per method, a_rst = {a_rst:.2} m/s² (training)"),
                SPEED,
                format!("{gain} (-)"),
            );
            let series = methods
                .iter()
                .enumerate()
                .map(|(i, m)| {
                    let pts = method_points(rows, m, a_rst, get);
                    Series::new(m.clone(), pts, SeriesKind::LinePoints, i)
                })
                .collect();
            p.series = merge_identical(series);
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
    for a_rst in FIGURE_A_RST {
        let mut p = Panel::new(
            format!("a_rst = {a_rst:.2} m/s² (training; gaps: runs not ok)"),
            SPEED,
            "max vehicle acceleration a_v,max (m/s², log scale)",
        );
        p.log_y = true;
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut series = Vec::new();
        for (i, m) in methods.iter().enumerate() {
            let pts = method_points(
                rows,
                m,
                a_rst,
                |r| {
                    if r.is_ok() {
                        r.a_v_max
                    } else {
                        f64::NAN
                    }
                },
            );
            for &(x, _) in pts.iter().filter(|p| p.1.is_finite()) {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
            series.push(Series::new(m.clone(), pts, SeriesKind::LinePoints, i));
        }
        p.series = merge_identical(series);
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
