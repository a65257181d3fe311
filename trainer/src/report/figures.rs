//! The report's figures (Figs. 8-16 analogues), each built from the inputs.
//!
//! A figure group is a [`FigureGroup`] in [`FIGURES`]: it returns the figures it can draw (file
//! name and [`Figure`]) and the notes of what it skips. To add a figure, write a group
//! function and add it to [`FIGURES`]; the report embeds whatever is drawn, in list order.

use super::inputs::{History, Inputs};
use crate::benchmark::{methods, same_a_rst};
use crate::defaults::{FIGURE_A_RST, REFERENCE_GAINS};
use crate::plots::{Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};
use crate::results::{
    CheckRow, Condition, DatabaseRow, NeuroPiRow, DATABASE_FILE, FIG13_CHECK_FILE,
};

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
pub const FIGURES: [FigureGroup; 6] = [
    super::lever::figure,
    resonance_histories,
    learning_database,
    fig12_note,
    reference_check,
    methods_vs_speed,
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

const SPEED: &str = "speed v (km/h)";

fn sorted(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

fn fig08(histories: &[(String, History)]) -> Figure {
    let mut panel = Panel::new(
        "Mid-span acceleration of the guideway at 360 km/h",
        "time t (s)",
        "mid-span acceleration a_mid (m/s²)",
    );
    for (i, (label, h)) in histories.iter().enumerate() {
        let pts = h.t.iter().copied().zip(h.a_mid.iter().copied()).collect();
        panel
            .series
            .push(Series::new(label.clone(), pts, SeriesKind::Line, i));
    }
    Figure::single("Fig. 8: resonant response of the guideway", panel)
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
                (r.speed_kmh, if r.is_ok() { y } else { f64::NAN })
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
            for (i, m) in methods.iter().enumerate() {
                let pts = method_points(rows, m, a_rst, get);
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
    for a_rst in FIGURE_A_RST {
        let mut p = Panel::new(
            format!("a_rst = {a_rst:.2} m/s² (training; gaps: runs not ok)"),
            SPEED,
            "max vehicle acceleration a_v,max (m/s², log scale)",
        );
        p.log_y = true;
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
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
