//! Figs. 10-11: the learning database, a_g,max and a_v,max against speed.

use super::{sorted, Drawn, SPEED};
use crate::plots::{merge_identical, Figure, Panel, Series, SeriesKind, DEFAULT_SIZE};
use crate::report::inputs::Inputs;
use crate::results::DatabaseRow;
use crate::studies::paper::files::DATABASE_FIGURES;
use crate::studies::paper::files::DATABASE_FILE;

/// Figs. 10-11: the learning database.
pub(super) fn learning_database(inputs: &Inputs) -> Drawn {
    const FILES: [&str; 2] = DATABASE_FIGURES;
    match &inputs.database {
        Some(db) => Drawn {
            figures: vec![
                (FILES[0], fig_database(db, true)),
                (FILES[1], fig_database(db, false)),
            ],
            skipped: Vec::new(),
            captions: Vec::new(),
        },
        None => Drawn::skip_all(&FILES, &format!("missing {DATABASE_FILE}")),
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
