//! The graded study's report: `results/graded/graded.md` (included in `REPORT.md` by the
//! report step) and its figures.

use maglev_env::GAP_BAND;
use std::fmt::Write as _;

use super::bench::{Goal, Kind, LevelRow};
use super::choice::Table;
use super::files::{DIR, FRONTIER_FIGURE, LEVELS_FIGURE, ROWS_FILE};
use super::Setting;
use crate::plots::{Figure, Panel, Series, SeriesKind};
use crate::study::{self, Goal as StudyGoal};

fn cell(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "–".to_string()
    }
}

fn kind_word(k: Kind) -> &'static str {
    match k {
        Kind::Constant => "constant",
        Kind::Hindsight => "tuned in hindsight",
        Kind::Condition => "knows the level",
        Kind::Oracle => "oracle",
        Kind::Learned => "learned",
    }
}

/// Everything the section reports.
pub struct Report<'a> {
    /// The per-level rows of the hold-out benchmark.
    pub levels_rows: &'a [LevelRow],
    /// The goals.
    pub goals: &'a [Goal],
    /// The levels.
    pub levels: &'a [f64],
    /// The prescribed accelerations.
    pub a_rst: &'a [f64],
    /// The gain box.
    pub gain_box: &'a [Setting],
    /// The chosen setting label of the best constant and the level schedule per a_rst.
    pub constants: Vec<(String, f64, String)>,
    /// Roughness index per level and speed on the hold-out seeds: (level, speed, min, max).
    pub roughness: Vec<(f64, f64, f64, f64)>,
    /// The honest protocol's rows (models trained without the held-out levels).
    pub honest: &'a [LevelRow],
    /// The held-out levels of the honest protocol.
    pub held_out_levels: &'a [f64],
    /// The paper's protocol: per learned method, the share of database (case, a_rst) whose
    /// choice is the database's target, and its infeasible database cases.
    pub paper: Vec<(String, f64, usize, usize)>,
    /// Database and hold-out sizes and the seeds.
    pub sizes: String,
    /// The hold-out table (every setting on every hold-out case), for the frontier figure.
    pub holdout: &'a Table,
    /// The a_rst of the levels figure's panels (the tightest and the loosest).
    pub figure_a_rst: [f64; 2],
}

/// The study's section: the Markdown, the two figures and the goals.
pub fn section(r: &Report) -> study::Section {
    study::Section {
        markdown: markdown(r),
        figures: vec![
            (
                LEVELS_FIGURE,
                levels_figure(r.levels_rows, r.levels, &r.figure_a_rst),
            ),
            (
                FRONTIER_FIGURE,
                frontier_figure(r.holdout, r.gain_box, r.levels),
            ),
        ],
        goals: r
            .goals
            .iter()
            .map(|g| StudyGoal {
                text: format!("{} {}: {:.3} (mark {})", g.goal, g.method, g.value, g.mark),
                met: g.met,
            })
            .collect(),
    }
}

/// The Markdown of the section.
pub fn markdown(s: &Report) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "## Gains that adapt to the track (graded condition)\n");
    let (gap_lo, gap_hi) = (GAP_BAND.lower, GAP_BAND.upper);
    let _ = writeln!(
        o,
        "The gain box holds {} settings of the `ems` and `lqr` comfort gain vectors \
         (`maglev_env::control::gains`); the track is graded by `irregularity.av_scale` over \
         the levels {:?} (0: smooth, 1: Eq. 26 as printed). {} Every row of the table is a \
         passage of its setting on a hold-out case: `results/{DIR}/{ROWS_FILE}` (the `neuro_pi.csv` \
         header, condition `graded`) has its `settings`, which `trainer simulate --set` \
         re-simulates bit for bit. Feasible: status ok and every gap in ({gap_lo}, {gap_hi}) h0; an \
         infeasible case counts as failed and is never averaged (means are over feasible \
         cases, the failures counted beside them).\n",
        s.gain_box.len(),
        s.levels,
        s.sizes
    );
    let _ = writeln!(o, "### Goals (hold-out seeds)\n");
    let _ = writeln!(o, "| goal | method | measured | value | mark | met |");
    let _ = writeln!(o, "|---:|---|---|---:|---:|---|");
    for g in s.goals {
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} |",
            g.goal,
            g.method,
            g.what,
            cell(g.value, 3),
            g.mark,
            if g.met { "**met**" } else { "not met" }
        );
    }
    for &a in s.a_rst {
        let _ = writeln!(
            o,
            "\n### a_rst = {a} m/s²: mean a_v,max (m/s²) per level, feasible cases; \
             `k inf.` = infeasible cases, `met` = cases meeting a_rst\n"
        );
        let mut header = "| method | kind |".to_string();
        let mut rule = "|---|---|".to_string();
        for l in s.levels {
            header.push_str(&format!(" x{l} |"));
            rule.push_str("---:|");
        }
        header.push_str(" all: met / cases | ratio to oracle | v_rms_dev (V) | min gap / h0 |");
        rule.push_str("---:|---:|---:|---:|");
        let _ = writeln!(o, "{header}\n{rule}");
        let mut methods: Vec<&str> = Vec::new();
        for r in s.levels_rows.iter().filter(|r| r.a_rst == a) {
            if !methods.contains(&r.method.as_str()) {
                methods.push(&r.method);
            }
        }
        for m in methods {
            let mine: Vec<&LevelRow> = s
                .levels_rows
                .iter()
                .filter(|r| r.a_rst == a && r.method == m)
                .collect();
            let Some(all) = mine.iter().find(|r| r.av_scale.is_nan()) else {
                continue;
            };
            let mut line = format!("| {m} | {} |", kind_word(all.kind));
            for &l in s.levels {
                let r = mine.iter().find(|r| r.av_scale == l);
                let text = r.map_or("–".to_string(), |r| {
                    let inf = if r.infeasible > 0 {
                        format!(" ({} inf.)", r.infeasible)
                    } else {
                        String::new()
                    };
                    format!("{}{inf}", cell(r.mean_a_v_max, 4))
                });
                line.push_str(&format!(" {text} |"));
            }
            let inf = if all.infeasible > 0 {
                format!(", **{} inf.**", all.infeasible)
            } else {
                String::new()
            };
            line.push_str(&format!(
                " {} / {}{inf} | {} | {} | {} |",
                all.met,
                all.cases,
                cell(all.mean_ratio_to_oracle, 3),
                cell(all.mean_v_rms_dev, 2),
                cell(all.min_gap_ratio, 3)
            ));
            let _ = writeln!(o, "{line}");
        }
    }
    let _ = writeln!(o, "\n### The constants and schedules chosen\n");
    let _ = writeln!(o, "| method | a_rst | setting |");
    let _ = writeln!(o, "|---|---:|---|");
    for (m, a, label) in &s.constants {
        let _ = writeln!(o, "| {m} | {a} | {label} |");
    }
    let _ = writeln!(
        o,
        "\n### The models on the paper's and the honest protocol\n\n\
         Paper's protocol: in-sample on the database, the share of (case, a_rst) where the \
         model picks the database's own target, and the database cases its choices leave \
         infeasible. Honest protocol: the models retrained without the levels {:?}, scored on \
         the hold-out seeds at those levels.\n",
        s.held_out_levels
    );
    let _ = writeln!(o, "| model | paper: target picked | paper: infeasible / cases | honest a_rst | honest: met / cases | honest: infeasible | honest: ratio to oracle |");
    let _ = writeln!(o, "|---|---:|---:|---:|---:|---:|---:|");
    for (m, share, inf, n) in &s.paper {
        for r in s
            .honest
            .iter()
            .filter(|r| &r.method == m && r.av_scale.is_nan())
        {
            let _ = writeln!(
                o,
                "| {m} | {:.1} % | {inf} / {n} | {} | {} / {} | {} | {} |",
                100.0 * share,
                r.a_rst,
                r.met,
                r.cases,
                r.infeasible,
                cell(r.mean_ratio_to_oracle, 3)
            );
        }
    }
    let _ = writeln!(
        o,
        "\n### The roughness index on the hold-out seeds (m/s², reference run; min–max over \
         the seeds)\n"
    );
    let mut speeds: Vec<f64> = s.roughness.iter().map(|r| r.1).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let mut header = "| level |".to_string();
    let mut rule = "|---:|".to_string();
    for v in &speeds {
        header.push_str(&format!(" {v} km/h |"));
        rule.push_str("---:|");
    }
    let _ = writeln!(o, "{header}\n{rule}");
    for &l in s.levels {
        let mut line = format!("| x{l} |");
        for &v in &speeds {
            let r = s.roughness.iter().find(|r| r.0 == l && r.1 == v);
            line.push_str(&match r {
                Some(r) => format!(" {:.3}–{:.3} |", r.2, r.3),
                None => " – |".to_string(),
            });
        }
        let _ = writeln!(o, "{line}");
    }
    let _ = writeln!(
        o,
        "\n![graded levels]({LEVELS_FIGURE})\n\n![graded frontier]({FRONTIER_FIGURE})\n"
    );
    o
}

/// Mean a_v,max per level, one line per method (feasible cases; a level with an infeasible
/// case is drawn as a cross at its feasible mean, in a series labelled FAILED), one panel per
/// a_rst.
pub fn levels_figure(rows: &[LevelRow], levels: &[f64], a_rst: &[f64]) -> Figure {
    let x_of = |l: f64| {
        levels
            .iter()
            .position(|&m| m == l)
            .map_or(f64::NAN, |i| i as f64)
    };
    let mut panels = Vec::new();
    for &a in a_rst {
        let mut p = Panel::new(
            format!("a_rst = {a} m/s² (x: level index of {levels:?})"),
            "track level (index)",
            "mean a_v,max over feasible cases (m/s²)",
        );
        p.log_y = true;
        let mut methods: Vec<&str> = Vec::new();
        for r in rows.iter().filter(|r| r.a_rst == a) {
            if !methods.contains(&r.method.as_str()) {
                methods.push(&r.method);
            }
        }
        for (i, m) in methods.iter().enumerate() {
            let mine: Vec<&LevelRow> = rows
                .iter()
                .filter(|r| r.a_rst == a && r.method == *m && !r.av_scale.is_nan())
                .collect();
            let ok: Vec<(f64, f64)> = mine
                .iter()
                .filter(|r| r.infeasible == 0)
                .map(|r| (x_of(r.av_scale), r.mean_a_v_max))
                .collect();
            let failed: Vec<(f64, f64)> = mine
                .iter()
                .filter(|r| r.infeasible > 0)
                .map(|r| (x_of(r.av_scale), r.mean_a_v_max))
                .collect();
            p.series
                .push(Series::new(m.to_string(), ok, SeriesKind::LinePoints, i));
            if !failed.is_empty() {
                p.series.push(Series::new(
                    format!("FAILED {m} (levels with infeasible cases)"),
                    failed,
                    SeriesKind::Points,
                    i,
                ));
            }
        }
        p.series.push(Series::hline(
            "a_rst",
            a,
            0.0,
            (levels.len().max(2) - 1) as f64,
        ));
        panels.push(p);
    }
    Figure {
        title: "Graded track, hold-out seeds: mean a_v,max per level and method".into(),
        grid: (2, panels.len().div_ceil(2)),
        panels,
        size: (1400, 1100),
    }
}

/// The frontier on rough track: for every setting of the box, its mean a_v,max against the
/// smallest gap margin min(h/h0 - 0.3, 1.7 - h/h0) over the level's hold-out cases, one panel
/// per level; a setting with an infeasible case has margin <= 0 and is drawn in the FAILED
/// series.
pub fn frontier_figure(holdout: &Table, gain_box: &[Setting], levels: &[f64]) -> Figure {
    let mut panels = Vec::new();
    let lv = holdout.levels();
    for &l in levels {
        let Some(cases) = lv.get(&l.to_bits()) else {
            continue;
        };
        let mut p = Panel::new(
            format!("level x{l}"),
            format!(
                "smallest gap margin to the band ({}, {}) h0 (h0)",
                GAP_BAND.lower, GAP_BAND.upper
            ),
            "mean a_v,max (m/s²)",
        );
        p.log_y = true;
        let mut by_law: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
        let mut failed = Vec::new();
        for (s, setting) in gain_box.iter().enumerate() {
            let outcomes: Vec<_> = cases.iter().map(|&c| holdout.at(c, s)).collect();
            let margin = outcomes
                .iter()
                .map(|o| {
                    if o.status == maglev_env::Status::Ok {
                        o.margin()
                    } else {
                        -0.3
                    }
                })
                .fold(f64::INFINITY, f64::min);
            let ok: Vec<f64> = outcomes
                .iter()
                .filter(|o| o.status == maglev_env::Status::Ok)
                .map(|o| o.a_v_max)
                .collect();
            let mean = if ok.is_empty() {
                f64::NAN
            } else {
                ok.iter().sum::<f64>() / ok.len() as f64
            };
            let point = (margin, mean);
            if outcomes.iter().all(|o| o.is_feasible()) {
                by_law[usize::from(setting.law == maglev_env::ControlLaw::Lqr)].push(point);
            } else {
                failed.push((margin.max(-0.05), mean));
            }
        }
        p.series.push(Series::new(
            "ems settings",
            by_law[0].clone(),
            SeriesKind::Points,
            0,
        ));
        p.series.push(Series::new(
            "lqr settings",
            by_law[1].clone(),
            SeriesKind::Points,
            1,
        ));
        p.series.push(Series::new(
            "FAILED: an infeasible case (margin <= 0; mean of its ok runs)",
            failed,
            SeriesKind::Points,
            3,
        ));
        panels.push(p);
    }
    Figure {
        title: "Graded track, hold-out seeds: a_v,max against the gap margin, every setting".into(),
        grid: (3, panels.len().div_ceil(3)),
        panels,
        size: (1500, 1000),
    }
}

/// The table of every method's choices without and with the gap guard (`graded_guard.csv`).
pub fn guard_table(rows: &[super::bench::GuardRow]) -> String {
    let mut md = String::from(
        "\n### Every method with and without the gap guard\n\n\
         Each method's settings on the same hold-out cases and a_rst, without and with \
         `control.guard = band` under them (`docs/model.md` 5.16, the `trainer guard` study); \
         a_v,max means over the passages feasible both ways.\n\n\
         | method | kind | passages | infeasible without / with | meeting a_rst without / with | mean a_v,max without / with (m/s^2) | guard's share of vehicle-steps |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        md.push_str(&format!(
            "| {} | {:?} | {} | {} / {} | {} / {} | {:.4} / {:.4} | {:.5} |\n",
            r.method,
            r.kind,
            r.passages,
            r.infeasible_without,
            r.infeasible_with,
            r.meets_without,
            r.meets_with,
            r.mean_a_v_max_without,
            r.mean_a_v_max_with,
            r.guard_interventions
        ));
    }
    md
}

/// The margin's calibration on one set of database seeds and its coverage on the hold-out
/// seeds (a row of the seeds table of [`risk_table`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MarginRow {
    /// The calibration: seeds, alpha, margin, per seed left out.
    pub calibration: super::risk::Calibration,
    /// The hold-out coverage of the surrogate trained on those seeds with that margin.
    pub holdout: super::risk::Coverage,
    /// Database passages those seeds cost (cases x settings).
    pub passages: usize,
}

/// The section's part on choices that know their risk: the margin per set of database seeds
/// and its hold-out coverage (`margins`, the last the study's), and every learned chooser
/// without and with the filter (`rows`, `graded_risk.csv`).
pub fn risk_table(
    margins: &[MarginRow],
    rows: &[super::bench::RiskRow],
    restriction: &super::risk::SpeedRestriction,
    seconds_per_seed: Option<f64>,
) -> String {
    let mut md = String::new();
    let Some(last) = margins.last() else {
        return md;
    };
    let c = &last.calibration;
    let _ = write!(
        md,
        "\n### Choices that know their risk\n\n\
         The forward surrogate's predicted gap excursion carries a conformal margin q, \
         calibrated leave-one-seed-out on the database (each seed's (case, setting) pairs \
         scored by a surrogate trained on the other seeds; q the ceil((n + 1)(1 - alpha))-th \
         smallest of the n scores e - ê, alpha = {} per pair): q = {} h0 on seeds {:?} ({} \
         scores; per seed left out {}). A setting is safe when ê + q < {} h0; the surrogate \
         chooses among safe settings only, and every learned chooser's choice passes the \
         filter (kept when safe, else the nearest safe setting of the box, \
         `trainer/src/studies/graded/risk.rs`).\n\n\
         **The margin against the number of database seeds**, each surrogate trained on the \
         seeds it was calibrated on and scored on the hold-out pairs (never calibrated on); \
         a database seed costs {} passages ({}):\n\n\
         | database seeds | passages | q (h0) | hold-out pairs | missed (e > ê + q) | predicted safe | of them infeasible | infeasible pairs |\n\
         |---|---|---|---|---|---|---|---|\n",
        c.alpha,
        cell(c.margin, 3),
        c.seeds,
        c.scores,
        c.per_seed
            .iter()
            .map(|s| format!("{}: {}", s.seed, cell(s.quantile, 3)))
            .collect::<Vec<_>>()
            .join(", "),
        GAP_BAND.half_width(),
        last.passages / c.seeds.len().max(1),
        match seconds_per_seed {
            Some(t) => format!("{t:.1} s in this run"),
            None => "the database was reused, not timed, in this run".to_string(),
        },
    );
    for m in margins {
        let h = &m.holdout;
        let _ = writeln!(
            md,
            "| {:?} | {} | {} | {} | {} ({:.5}) | {} | {} | {} |",
            m.calibration.seeds,
            m.passages,
            cell(m.calibration.margin, 3),
            h.pairs,
            h.missed,
            h.missed as f64 / h.pairs.max(1) as f64,
            h.predicted_safe,
            h.safe_but_infeasible,
            h.infeasible
        );
    }
    md.push_str(
        "\n**Every learned chooser without and with the filter** (the hold-out cases, every \
         a_rst; a_v,max means over the passages feasible both ways; flagged: the passages of \
         cases where the surrogate predicts no setting of the box safe, known before the \
         passage, where the filter can only take the least predicted excursion):\n\n\
         | method | passages | choices changed | infeasible without / with | flagged (infeasible of them) | infeasible not flagged | meeting a_rst without / with | mean a_v,max without / with (m/s^2) |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} / {} | {} ({}) | {} | {} / {} | {} / {} |",
            r.method,
            r.passages,
            r.changed,
            r.infeasible_without,
            r.infeasible_with,
            r.flagged,
            r.infeasible_flagged,
            r.infeasible_with - r.infeasible_flagged,
            r.meets_without,
            r.meets_with,
            cell(r.mean_a_v_max_without, 4),
            cell(r.mean_a_v_max_with, 4)
        );
    }
    let r = restriction;
    if r.flagged > 0 {
        let _ = writeln!(
            md,
            "\n**A speed restriction on the flagged cases** (not a method of the tables above: the \
             train slows to the highest speed of the grid below its own at which, on the same \
             rail and level, the surrogate predicts some setting safe, fed what the reference \
             run measures there, and applies its choice): of {} flagged passages, {} find such a \
             speed (on average {} km/h lower), and {} of those keep the band there.",
            r.flagged,
            r.restricted,
            cell(r.mean_cut_kmh, 0),
            r.feasible
        );
    }
    md
}
