//! The rough-track study's report (`trainer rough`): the goals (`rough_goals.json`), the
//! Markdown section (`rough.md`) and the figure (`rough.png`).

use super::files::FIGURE_FILE;
use super::{
    band_of, mean, BoundRow, Choice, RoughCase, RoughRow, BOUND_BANDS, FAMILIES, FEEDBACK, MPC,
    MPC_MAP, PREVIEW_FAMILIES, ZERO_BOUND,
};
use crate::plots::{Figure, Panel, Series, SeriesKind};
use crate::study::{self, Goal as StudyGoal};
use serde::Serialize;

/// The share by which a run may lie below the bound (`docs/model.md` 5.11: the linearised
/// amplifier and the deflection of another run move the bound by at most 8.5 % of it on the
/// cases measured there; 9 % is asked).
pub const BOUND_TOLERANCE: f64 = 0.09;

/// The goals of the study, met or not, with their numbers.
#[derive(Debug, Clone, Serialize)]
pub struct Goals {
    /// Hold-out cases with a bound.
    pub cases_with_bound: usize,
    /// The least ratio a_v,max / bound over every feasible hold-out run of every family
    /// (train maximum).
    pub least_ratio_to_bound: f64,
    /// The tolerance below the bound allowed ([`BOUND_TOLERANCE`]).
    pub bound_tolerance: f64,
    /// Whether no run lies below the bound by more than the tolerance.
    pub bound_below_every_run: bool,
    /// The best causal reference: the preview family with the fewest hold-out failures, then
    /// the least mean.
    pub best_causal: String,
    /// Its hold-out failures.
    pub best_causal_infeasible: usize,
    /// Its mean a_v,max over the hold-out cases (m/s^2).
    pub best_causal_mean: f64,
    /// The best constant feedback setting's mean over every hold-out case, its failures
    /// included (m/s^2).
    pub feedback_mean: f64,
    /// Its hold-out failures.
    pub feedback_infeasible: usize,
    /// best causal / feedback.
    pub ratio_to_feedback: f64,
    /// The band of [`BOUND_BANDS`] the best causal reference kept on every hold-out case (its
    /// largest gap excursion rounded up to the next listed band).
    pub best_causal_band: f64,
    /// The bound per band: its mean and largest value over the hold-out cases.
    pub bound_by_band: Vec<BandBound>,
    /// The bound's mean over the hold-out cases in the best causal reference's band (m/s^2).
    pub bound_mean: f64,
    /// best causal / bound (NaN where the bound is zero: [`ZERO_BOUND`]).
    pub ratio_to_bound: f64,
    /// Zero failures and (ratio_to_feedback <= 0.6 or ratio_to_bound <= 1.3).
    pub causal_goal_met: bool,
    /// The stepper's time per vehicle and step with the best causal reference (us), the whole
    /// step of which the law is part (360 km/h, one thread, the least of three passages).
    pub step_us_per_vehicle: f64,
    /// The same for the best constant feedback setting (us).
    pub feedback_step_us_per_vehicle: f64,
    /// The best MPC family's median solve time per vehicle and control period (us; NaN
    /// without MPC rows), from the same passages.
    pub mpc_median_solve_us: f64,
    /// The MPC family it was measured on.
    pub mpc_family: String,
    /// Whether the real-time goal is met: the best causal reference's step, and the MPC's
    /// median solve, under 1 ms per vehicle.
    pub real_time_goal_met: bool,
}

/// The bound in one band over the hold-out cases.
#[derive(Debug, Clone, Serialize)]
pub struct BandBound {
    /// The band's half-width (fraction of h0).
    pub band: f64,
    /// Cases with a bound in this band (a feasible program).
    pub cases: usize,
    /// Its mean (m/s^2).
    pub mean: f64,
    /// Its largest value (m/s^2).
    pub max: f64,
    /// Feasible hold-out runs, of every family, whose gap stayed in this band.
    pub runs_in_band: usize,
    /// The least a_v,max / bound over those runs (NaN where the bound is zero).
    pub least_ratio: f64,
}

/// The rows of `family`.
pub fn of_family<'a>(rows: &'a [RoughRow], family: &'a str) -> impl Iterator<Item = &'a RoughRow> {
    rows.iter().filter(move |r| r.family == family)
}

/// The step cost (us per vehicle) and the MPC's median solve (us) of a family's chosen setting.
pub type Timing<'a, E> = dyn Fn(&str) -> Result<(f64, f64), E> + 'a;

/// The goals from the hold-out rows and bounds.
pub fn goals<E>(
    holdout: &[RoughRow],
    bounds: &[BoundRow],
    cases: &[RoughCase],
    timing: &Timing<'_, E>,
) -> Result<Goals, E> {
    let bound_of = |speed: f64, seed: u64, band: f64| {
        bounds
            .iter()
            .find(|b| b.speed_kmh == speed && b.seed == seed && b.band == band)
            .map(|b| b.a_v_max_bound)
            .filter(|b| b.is_finite())
    };
    // Every feasible run against the bound of every band its gap stayed in.
    let bound_by_band: Vec<BandBound> = BOUND_BANDS
        .iter()
        .map(|&band| {
            let values: Vec<f64> = cases
                .iter()
                .filter_map(|c| bound_of(c.speed_kmh, c.seed, band))
                .collect();
            let runs: Vec<&RoughRow> = holdout
                .iter()
                .filter(|r| r.feasible && r.gap_excursion() <= band)
                .collect();
            let least_ratio = runs
                .iter()
                .filter_map(|r| {
                    bound_of(r.speed_kmh, r.seed, band)
                        .filter(|&b| b > ZERO_BOUND)
                        .map(|b| r.a_v_max / b)
                })
                .fold(f64::NAN, f64::min);
            BandBound {
                band,
                cases: values.len(),
                mean: mean(&values),
                max: values.iter().copied().fold(f64::NAN, f64::max),
                runs_in_band: runs.len(),
                least_ratio,
            }
        })
        .collect();
    let least_ratio_to_bound = bound_by_band
        .iter()
        .map(|b| b.least_ratio)
        .fold(f64::NAN, f64::min);
    let family_stats = |f: &str| {
        let rows: Vec<&RoughRow> = of_family(holdout, f).collect();
        let bad = rows.iter().filter(|r| !r.feasible).count();
        let m = mean(&rows.iter().map(|r| r.a_v_max).collect::<Vec<_>>());
        (bad, m)
    };
    let best_causal = PREVIEW_FAMILIES
        .iter()
        .map(|f| (*f, family_stats(f)))
        .min_by(|a, b| a.1 .0.cmp(&b.1 .0).then(a.1 .1.total_cmp(&b.1 .1)))
        .map(|(f, _)| f)
        .unwrap_or(PREVIEW_FAMILIES[0]);
    let (bad, causal_mean) = family_stats(best_causal);
    let (feedback_infeasible, feedback_mean) = family_stats(FEEDBACK);
    let best_causal_band = band_of(
        of_family(holdout, best_causal)
            .filter(|r| r.feasible)
            .map(RoughRow::gap_excursion)
            .fold(0.0, f64::max),
    );
    let bound_values: Vec<f64> = cases
        .iter()
        .filter_map(|c| bound_of(c.speed_kmh, c.seed, best_causal_band))
        .collect();
    let bound_mean = if bound_values.len() == cases.len() {
        mean(&bound_values)
    } else {
        f64::NAN
    };
    let ratio_to_feedback = causal_mean / feedback_mean;
    let ratio_to_bound = if bound_mean > ZERO_BOUND {
        causal_mean / bound_mean
    } else {
        f64::NAN
    };
    let (step, _) = timing(best_causal)?;
    let mpc_family = [MPC, MPC_MAP]
        .into_iter()
        .map(|f| (f, family_stats(f)))
        .filter(|(_, (_, m))| m.is_finite())
        .min_by(|a, b| a.1 .0.cmp(&b.1 .0).then(a.1 .1.total_cmp(&b.1 .1)))
        .map(|(f, _)| f);
    let mpc_median_solve_us = match mpc_family {
        Some(f) => timing(f)?.1,
        None => f64::NAN,
    };
    Ok(Goals {
        cases_with_bound: bound_values.len(),
        least_ratio_to_bound,
        bound_tolerance: BOUND_TOLERANCE,
        bound_below_every_run: !bounds.is_empty()
            && (least_ratio_to_bound.is_nan() || least_ratio_to_bound >= 1.0 - BOUND_TOLERANCE),
        best_causal: best_causal.to_string(),
        best_causal_infeasible: bad,
        best_causal_mean: causal_mean,
        feedback_mean,
        feedback_infeasible,
        ratio_to_feedback,
        best_causal_band,
        bound_by_band,
        bound_mean,
        ratio_to_bound,
        causal_goal_met: bad == 0 && (ratio_to_feedback <= 0.6 || ratio_to_bound <= 1.3),
        step_us_per_vehicle: step,
        feedback_step_us_per_vehicle: timing(FEEDBACK)?.0,
        mpc_median_solve_us,
        mpc_family: mpc_family.unwrap_or("-").to_string(),
        real_time_goal_met: step < 1000.0
            && (mpc_median_solve_us.is_nan() || mpc_median_solve_us < 1000.0),
    })
}

/// A cell: the mean over the seeds of `values` when every run was feasible, else the failures.
fn cell(rows: &[&RoughRow], value: impl Fn(&RoughRow) -> f64) -> String {
    if rows.is_empty() {
        return "-".into();
    }
    let bad = rows.iter().filter(|r| !r.feasible).count();
    if bad > 0 {
        return format!("failed {bad}/{}", rows.len());
    }
    format!(
        "{:.4}",
        mean(&rows.iter().map(|r| value(r)).collect::<Vec<_>>())
    )
}

/// The study's section: the Markdown, the figure and the goals.
pub fn section(
    choices: &[Choice],
    holdout: &[RoughRow],
    bounds: &[BoundRow],
    speeds: &[f64],
    g: &Goals,
) -> study::Section {
    study::Section {
        markdown: markdown(choices, holdout, bounds, speeds, g),
        figures: vec![(FIGURE_FILE, figure(holdout, bounds, speeds))],
        goals: vec![
            StudyGoal {
                text: format!(
                    "bound below every run within {:.0} % (least ratio {:.3})",
                    g.bound_tolerance * 100.0,
                    g.least_ratio_to_bound
                ),
                met: g.bound_below_every_run,
            },
            StudyGoal {
                text: format!(
                    "best causal `{}`: {} failures, {:.2}x the feedback setting",
                    g.best_causal, g.best_causal_infeasible, g.ratio_to_feedback
                ),
                met: g.causal_goal_met,
            },
            StudyGoal {
                text: format!(
                    "real time: step {:.2} us, MPC median solve {:.0} us",
                    g.step_us_per_vehicle, g.mpc_median_solve_us
                ),
                met: g.real_time_goal_met,
            },
        ],
    }
}

/// The Markdown section.
fn markdown(
    choices: &[Choice],
    holdout: &[RoughRow],
    bounds: &[BoundRow],
    speeds: &[f64],
    g: &Goals,
) -> String {
    let mut out = String::from(
        "## The rough track: the bound, preview and the best constant feedback\n\n\
         The paper's irregular guideway (Eq. 26 as printed), 12 vehicles; each family's setting \
         is chosen on the tuning seeds (feasible on every case first, then the least mean \
         a_v,max) and run on hold-out seeds it never saw. Every passage runs in first (600 m \
         from rest, the irregularity faded in; docs/model.md 4) and is measured from the lead \
         vehicle's arrival at the span. Feasible: status ok and the gap within (0.3, 1.7) h0; a \
         failed run is shown as a failure, never averaged. The bound is the clairvoyant one \
         (`trainer bound`, docs/model.md 5.11: the whole rail known, a free start, the gap band \
         and the 440 V amplifier), per band B (|h - h0| <= B h0): an oracle, not a law.\n\n\
         | family | chosen setting | tuning: feasible settings / searched | tuning mean a_v,max (m/s^2) |\n|---|---|---|---|\n",
    );
    for c in choices {
        out.push_str(&format!(
            "| {} | `{}` | {} / {} | {:.4}{} |\n",
            c.family,
            c.settings,
            c.feasible_settings,
            c.searched,
            c.tuning_mean,
            if c.tuning_infeasible > 0 {
                format!(" ({} failed)", c.tuning_infeasible)
            } else {
                String::new()
            }
        ));
    }
    out.push_str(
        "\nHold-out a_v,max of the train (m/s^2, mean over the seeds), beside the bound of each band B:\n\n| speed (km/h) |",
    );
    for band in BOUND_BANDS {
        out.push_str(&format!(" bound B = {band} |"));
    }
    for f in FAMILIES {
        out.push_str(&format!(" {f} |"));
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(BOUND_BANDS.len() + FAMILIES.len()));
    out.push('\n');
    for &v in speeds {
        out.push_str(&format!("| {v} |"));
        for band in BOUND_BANDS {
            let b: Vec<f64> = bounds
                .iter()
                .filter(|b| b.speed_kmh == v && b.band == band)
                .map(|b| b.a_v_max_bound)
                .collect();
            out.push_str(&format!(" {} |", bound_cell(&b)));
        }
        for f in FAMILIES {
            let rows: Vec<&RoughRow> = of_family(holdout, f).filter(|r| r.speed_kmh == v).collect();
            out.push_str(&format!(" {} |", cell(&rows, |r| r.a_v_max)));
        }
        out.push('\n');
    }
    out.push_str("| band kept (largest excursion) |");
    out.push_str(&" |".repeat(BOUND_BANDS.len()));
    for f in FAMILIES {
        let rows: Vec<&RoughRow> = of_family(holdout, f).filter(|r| r.feasible).collect();
        let x = rows.iter().map(|r| r.gap_excursion()).fold(0.0, f64::max);
        out.push_str(&format!(" {} ({x:.2}) |", band_of(x)));
    }
    out.push('\n');
    out.push_str("\nThe lead vehicle (no `train` preview) and the others apart, over every hold-out case (m/s^2, mean of the per-case maxima):\n\n| | lead vehicle | vehicles 2..N | failures |\n|---|---|---|---|\n");
    for band in BOUND_BANDS {
        let of_band: Vec<&BoundRow> = bounds.iter().filter(|b| b.band == band).collect();
        if of_band.is_empty() {
            continue;
        }
        let lead: Vec<f64> = of_band.iter().map(|b| b.a_v_max_bound_lead).collect();
        let rest: Vec<f64> = of_band.iter().map(|b| b.a_v_max_bound_followers).collect();
        out.push_str(&format!(
            "| bound, B = {band} | {} | {} | - |\n",
            bound_cell(&lead),
            bound_cell(&rest)
        ));
    }
    for f in FAMILIES {
        let rows: Vec<&RoughRow> = of_family(holdout, f).collect();
        let bad = rows.iter().filter(|r| !r.feasible).count();
        out.push_str(&format!(
            "| {f} | {} | {} | {bad} / {} |\n",
            cell_all(&rows, |r| r.a_v_max_lead),
            cell_all(&rows, |r| r.a_v_max_followers),
            rows.len()
        ));
    }
    let yes = |b: bool| if b { "met" } else { "not met" };
    out.push_str("\nThe bound per band over the hold-out cases, and every feasible run whose gap stayed in the band against it:\n\n| band B | cases | mean bound (m/s^2) | largest | runs in the band | least a_v,max / bound |\n|---|---|---|---|---|---|\n");
    for b in &g.bound_by_band {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            b.band,
            b.cases,
            bound_cell(&[b.mean]),
            bound_cell(&[b.max]),
            b.runs_in_band,
            if b.least_ratio.is_finite() {
                format!("{:.2}", b.least_ratio)
            } else if b.runs_in_band == 0 {
                "- (no run kept this band)".into()
            } else {
                "- (bound ~0)".into()
            }
        ));
    }
    out.push_str(&format!(
        "\nA bound of ~0 (below {ZERO_BOUND:.0e} m/s^2, the solver's tolerance) means the rail's excursions under every vehicle fit in the band: knowing the rail, the car body can fly straight, so no ratio is shown.\n"
    ));
    let bound_text = if g.ratio_to_bound.is_finite() {
        format!(
            "{:.2}x the bound's mean {:.4} in its band B = {}",
            g.ratio_to_bound, g.bound_mean, g.best_causal_band
        )
    } else {
        format!("the bound in its band B = {} is ~0", g.best_causal_band)
    };
    out.push_str(&format!(
        "\nGoals (hold-out seeds):\n\
         - the bound below every run within {:.0} %: **{}** (least a_v,max / bound {:.3} over the runs in each band);\n\
         - the best causal reference (`{}`): {} failures, mean a_v,max {:.4} m/s^2 = {:.2}x the best constant feedback setting's {:.4} (its mean over every case, {} of which it failed) and {}: **{}** (asked: no failure and at most 0.6x, or within 1.3x of the bound);\n\
         - its step costs {:.2} us per vehicle (the feedback setting's {:.2} us; the whole stepper, one thread, 360 km/h), and the MPC's median solve per vehicle and control period (`{}`) {:.0} us: **{}** (asked: under 1 ms).\n",
        g.bound_tolerance * 100.0,
        yes(g.bound_below_every_run),
        g.least_ratio_to_bound,
        g.best_causal,
        g.best_causal_infeasible,
        g.best_causal_mean,
        g.ratio_to_feedback,
        g.feedback_mean,
        g.feedback_infeasible,
        bound_text,
        yes(g.causal_goal_met),
        g.step_us_per_vehicle,
        g.feedback_step_us_per_vehicle,
        g.mpc_family,
        g.mpc_median_solve_us,
        yes(g.real_time_goal_met),
    ));
    out.push_str(&format!("\n![a_v,max against speed]({FIGURE_FILE})\n"));
    out
}

/// The mean of bounds `b` (m/s^2): `~0` below [`ZERO_BOUND`], `-` without any.
fn bound_cell(b: &[f64]) -> String {
    let m = mean(b);
    if b.is_empty() || !m.is_finite() {
        "-".into()
    } else if m < ZERO_BOUND {
        "~0".into()
    } else {
        format!("{m:.4}")
    }
}

/// The mean over every row, failures included (the count is shown beside it).
fn cell_all(rows: &[&RoughRow], value: impl Fn(&RoughRow) -> f64) -> String {
    let ok: Vec<f64> = rows
        .iter()
        .filter(|r| r.feasible)
        .map(|r| value(r))
        .collect();
    if ok.is_empty() {
        return "-".into();
    }
    format!("{:.4} (feasible runs)", mean(&ok))
}

/// a_v,max against speed: the bound as a dashed line, each family's mean where every seed was
/// feasible, and its failures as crosses on the axis.
fn figure(holdout: &[RoughRow], bounds: &[BoundRow], speeds: &[f64]) -> Figure {
    let mut panel = Panel::new(
        "Hold-out a_v,max of the train on the printed-Av track (mean over the seeds)",
        "speed (km/h)",
        "a_v,max (m/s^2)",
    );
    // Each band's bound dashed in its own colour after the families' (black for the widest).
    for (i, band) in BOUND_BANDS.into_iter().enumerate() {
        let bound_points: Vec<(f64, f64)> = speeds
            .iter()
            .filter_map(|&v| {
                let b: Vec<f64> = bounds
                    .iter()
                    .filter(|b| b.speed_kmh == v && b.band == band)
                    .map(|b| b.a_v_max_bound)
                    .collect();
                (!b.is_empty()).then(|| (v, mean(&b)))
            })
            .collect();
        if !bound_points.is_empty() && bound_points.iter().any(|p| p.1 > ZERO_BOUND) {
            panel.series.push(Series {
                label: format!("clairvoyant bound, band {band} h0 (oracle)"),
                points: bound_points,
                kind: SeriesKind::Dashed,
                color: (i > 0).then_some(FAMILIES.len() + i),
            });
        }
    }
    for (i, f) in FAMILIES.iter().enumerate() {
        let mut ok = Vec::new();
        let mut failed = Vec::new();
        for &v in speeds {
            let rows: Vec<&RoughRow> = of_family(holdout, f).filter(|r| r.speed_kmh == v).collect();
            if rows.is_empty() {
                continue;
            }
            if rows.iter().all(|r| r.feasible) {
                ok.push((v, mean(&rows.iter().map(|r| r.a_v_max).collect::<Vec<_>>())));
            } else {
                failed.push((v, 0.0));
            }
        }
        panel
            .series
            .push(Series::new(*f, ok, SeriesKind::LinePoints, i));
        if !failed.is_empty() {
            panel.series.push(Series::new(
                format!("{f}: failed"),
                failed,
                SeriesKind::Points,
                i,
            ));
        }
    }
    Figure::single("Rough track: bound, preview, feedback", panel)
}
