//! The report's figures (Figs. 8-16 analogues), each built from the inputs.
//!
//! A figure group is a [`FigureGroup`] in [`FIGURES`]: it returns the figures it can draw (file
//! name and [`Figure`]) and the notes of what it skips. To add a figure, write a group
//! function and add it to [`FIGURES`]; the report embeds whatever is drawn, in list order.

use super::inputs::{History, Inputs};
use super::ranking::{role, Role};
use crate::benchmark::{methods, same_a_rst, summarise};
use crate::plots::{merge_identical, Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};
use crate::results::{CheckRow, DatabaseRow, DATABASE_FILE, FIG13_CHECK_FILE};
use maglev_env::benchmark::{Condition, NeuroPiRow, A_RST, FIGURE_A_RST, REFERENCE_GAINS};

/// What a figure group produced: the figures to write and the notes of what was skipped.
#[derive(Debug, Default)]
pub struct Drawn {
    /// `(file name under results/, figure)`, in report order.
    pub figures: Vec<(&'static str, Figure)>,
    /// One note per figure (or part) skipped, with the reason.
    pub skipped: Vec<String>,
}

impl Drawn {
    fn skip_all(files: &[&str], reason: &str) -> Self {
        Drawn {
            figures: Vec::new(),
            skipped: files.iter().map(|f| format!("{f}: {reason}")).collect(),
        }
    }
}

/// A group of figures drawn from the inputs.
pub type FigureGroup = fn(&Inputs) -> Drawn;

/// Every figure group, in report order.
pub const FIGURES: [FigureGroup; 8] = [
    super::lever::figure,
    resonance_histories,
    learning_database,
    fig12_note,
    reference_check,
    methods_vs_speed,
    methods_vs_a_rst,
    pareto,
];

/// Figs. 8-9: the Section 5.2 histories at the resonant speed.
fn resonance_histories(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = [
        "fig08_mid_span_acceleration.png",
        "fig09_vehicle_acceleration.png",
    ];
    let h = &inputs.histories;
    let missing = inputs.missing_histories.join(" and ");
    if h.is_empty() {
        return Drawn::skip_all(&FILES, &format!("missing {missing}"));
    }
    let mut drawn = Drawn {
        figures: vec![(FILES[0], fig08(h)), (FILES[1], fig09(h))],
        skipped: Vec::new(),
    };
    if !inputs.missing_histories.is_empty() {
        drawn.skipped.push(format!(
            "figs. 8-9 show one gain pair only: missing {missing}"
        ));
    }
    drawn
}

/// Figs. 10-11: the learning database.
fn learning_database(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = ["fig10_database_a_g.png", "fig11_database_a_v.png"];
    match &inputs.database {
        Some(db) => Drawn {
            figures: vec![
                (FILES[0], fig_database(db, true)),
                (FILES[1], fig_database(db, false)),
            ],
            skipped: Vec::new(),
        },
        None => Drawn::skip_all(&FILES, &format!("missing {DATABASE_FILE}")),
    }
}

/// Fig. 12 is not reproduced; say why.
fn fig12_note(_inputs: &Inputs) -> Drawn {
    Drawn {
        figures: Vec::new(),
        skipped: vec![
            "fig12 (scatter of predicted vs target gains on the test patterns): not reproduced, \
             the per-pattern predictions are not in the result CSVs (see the metrics table)"
                .into(),
        ],
    }
}

/// Figs. 13-14: the BPN fed with the reference constant PI's response.
fn reference_check(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = ["fig13_gains_vs_speed.png", "fig14_a_v_check.png"];
    match &inputs.check {
        Some(rows) => Drawn {
            figures: vec![
                (FILES[0], fig13_figure(rows)),
                (FILES[1], fig14_figure(rows)),
            ],
            skipped: Vec::new(),
        },
        None => Drawn::skip_all(&FILES, &format!("missing {FIG13_CHECK_FILE}")),
    }
}

/// Figs. 15-16: every method's gains and a_v,max against speed.
fn methods_vs_speed(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = ["fig15_gains_vs_speed.png", "fig16_a_v_vs_speed.png"];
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
    }
}

/// Fig. 17 (not in the paper): the benchmark's own axis, the worst a_v,max of each method
/// against the prescribed a_rst, per condition (training, unseen, irregular).
fn methods_vs_a_rst(inputs: &Inputs) -> Drawn {
    const FILE: &str = "fig17_a_v_vs_a_rst.png";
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
    }
}

/// The Pareto figures: per condition, one panel per a_rst of the mean a_v,max / a_rst against
/// the mean energy relative to the largest constant gain, a point per method, the model-based
/// sweep as a line.
fn pareto(inputs: &Inputs) -> Drawn {
    let rows = summarise(&inputs.neuro);
    let names = methods(&inputs.neuro);
    let mut drawn = Drawn::default();
    for cond in Condition::ALL {
        let file = match cond {
            Condition::Training => "fig18_pareto_training.png",
            Condition::Unseen => "fig18_pareto_unseen.png",
            Condition::Irregular => "fig18_pareto_irregular.png",
        };
        let mut panels = Vec::new();
        for &a_rst in &A_RST {
            let here: Vec<_> = rows
                .iter()
                .filter(|r| r.condition == cond && same_a_rst(r.a_rst, a_rst))
                .collect();
            let point = |r: &&crate::benchmark::BenchmarkRow| {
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
            for (i, m) in names.iter().enumerate() {
                let pts: Vec<(f64, f64)> =
                    here.iter().filter(|r| &r.method == m).map(point).collect();
                if role(m, cond) == Role::ModelBased {
                    sweep.extend(pts);
                } else {
                    p.series
                        .push(Series::new(m.clone(), pts, SeriesKind::Points, i));
                }
            }
            if !sweep.is_empty() {
                // In the order of the sweep (the weight grows along the line); its mean is over
                // the ok runs, and on the irregular guideway the large weights lose most runs.
                p.series.push(Series::new(
                    "LQR sweep, q_a ascending (model-based; mean over its ok runs)",
                    sweep,
                    SeriesKind::LinePoints,
                    names.len(),
                ));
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

const SPEED: &str = "speed v (km/h)";

fn sorted(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

/// Fig. 8: the mid-span acceleration under the reference gains and, below, how much the other
/// gain pair changes it (the two curves would lie on top of each other: the gains barely move
/// the guideway).
fn fig08(histories: &[(String, History)]) -> Figure {
    let t_label = "time t (s)";
    let series = |h: &History| -> Vec<(f64, f64)> {
        h.t.iter().copied().zip(h.a_mid.iter().copied()).collect()
    };
    // The reference gains (the last history) on top; the others as differences from them.
    let Some((ref_label, reference)) = histories.last() else {
        return Figure::single(
            "Fig. 8: resonant response of the guideway",
            Panel::new("no history", t_label, "a_mid (m/s²)"),
        );
    };
    let mut top = Panel::new(
        format!("mid-span acceleration at 360 km/h, {ref_label} (modes up to max(30 Hz, f3))"),
        t_label,
        "mid-span acceleration a_mid (m/s²)",
    );
    top.series.push(Series::new(
        ref_label.clone(),
        series(reference),
        SeriesKind::Line,
        0,
    ));
    let mut panels = vec![top];
    let others = &histories[..histories.len() - 1];
    if !others.is_empty() {
        let mut diff = Panel::new(
            format!("the other gains minus {ref_label}"),
            t_label,
            "difference in a_mid (m/s²)",
        );
        for (i, (label, h)) in others.iter().enumerate() {
            let pts =
                h.t.iter()
                    .zip(&h.a_mid)
                    .zip(&reference.a_mid)
                    .map(|((&t, &a), &b)| (t, a - b))
                    .collect();
            diff.series.push(Series::new(
                format!("{label} minus {ref_label}"),
                pts,
                SeriesKind::Line,
                i + 1,
            ));
        }
        panels.push(diff);
    }
    Figure {
        title: "Fig. 8: resonant response of the guideway".into(),
        grid: (panels.len(), 1),
        panels,
        size: DEFAULT_SIZE,
    }
}

fn fig09(histories: &[(String, History)]) -> Figure {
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

/// `(speed, value)` of the `ok` runs at `ki` (NaN for the others: a gap in the line).
fn database_points(db: &[DatabaseRow], ki: f64, a_g: bool) -> Vec<(f64, f64)> {
    sorted(
        db.iter()
            .filter(|r| r.ki == ki)
            .map(|r| {
                let y = if a_g { r.a_g_max } else { r.a_v_max };
                (r.speed_kmh, if r.is_ok() { y } else { f64::NAN })
            })
            .collect(),
    )
}

/// The largest relative spread (max - min) / max of a_g,max over every Ki of the database at
/// each speed (`ok` runs), in %.
fn a_g_spread(db: &[DatabaseRow]) -> Vec<(f64, f64)> {
    let mut speeds: Vec<f64> = db.iter().map(|r| r.speed_kmh).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    speeds
        .into_iter()
        .map(|v| {
            let (lo, hi) = db
                .iter()
                .filter(|r| r.speed_kmh == v && r.is_ok() && r.a_g_max.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                    (lo.min(r.a_g_max), hi.max(r.a_g_max))
                });
            let spread = if hi > 0.0 && hi.is_finite() {
                100.0 * (hi - lo) / hi
            } else {
                f64::NAN
            };
            (v, spread)
        })
        .collect()
}

fn fig_database(db: &[DatabaseRow], a_g: bool) -> Figure {
    let kis = pick_kis(db);
    let label = |ki: f64| {
        let kp = db.iter().find(|r| r.ki == ki).map_or(f64::NAN, |r| r.kp);
        if kp.is_finite() {
            format!("Ki = {ki} (Kp = {kp:.3})")
        } else {
            format!("Ki = {ki}")
        }
    };
    if a_g {
        // a_g,max hardly depends on the gains: one curve, and the spread over all Ki below
        // (five curves would lie on top of each other).
        let ki = kis
            .iter()
            .copied()
            .min_by(|a, b| (a - 2.5).abs().total_cmp(&(b - 2.5).abs()))
            .unwrap_or(f64::NAN);
        let mut top = Panel::new(
            format!(
                "a_g,max of the learning database (status ok), {}",
                label(ki)
            ),
            SPEED,
            "max mid-span acceleration a_g,max (m/s²)",
        );
        top.series.push(Series::new(
            label(ki),
            database_points(db, ki, true),
            SeriesKind::LinePoints,
            0,
        ));
        let mut spread = Panel::new(
            "spread of a_g,max over every Ki of the database at each speed",
            SPEED,
            "(max - min) / max over Ki (%)",
        );
        spread.series.push(Series::new(
            "spread over Ki",
            a_g_spread(db),
            SeriesKind::LinePoints,
            1,
        ));
        return Figure {
            title: "Fig. 10: database a_g,max vs speed (the same for every Ki; gaps: runs not ok)"
                .into(),
            panels: vec![top, spread],
            grid: (2, 1),
            size: DEFAULT_SIZE,
        };
    }
    let mut panel = Panel::new(
        "a_v,max of the learning database (status ok), by integral gain",
        SPEED,
        "max vehicle acceleration a_v,max (m/s², log scale)",
    );
    panel.log_y = true;
    let series = kis
        .into_iter()
        .enumerate()
        .map(|(i, ki)| {
            Series::new(
                label(ki),
                database_points(db, ki, false),
                SeriesKind::LinePoints,
                i,
            )
        })
        .collect();
    panel.series = merge_identical(series);
    Figure::single(
        "Fig. 11: database a_v,max vs speed (gaps: runs not ok)",
        panel,
    )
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
