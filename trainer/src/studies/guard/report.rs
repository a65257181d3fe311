//! The gap-guard study's goals, tables and figure (`docs/model.md` 5.16).

use super::files::FIGURE_FILE;
use super::run::Labelled;
use super::{GuardRow, Role, GRADED_BEST_INDEX, LEVELS, POOR_LEVELS, SPEEDS};
use crate::plots::{Figure, Panel, Series, SeriesKind};
use crate::study::{Goal, Section};
use maglev_env::outcome::ConstantChoice;
use serde::Serialize;
use std::collections::BTreeMap;

/// A best constant of the box, chosen with the guard on or off.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Chosen {
    /// Whether it was chosen (and is run) with the guard.
    pub guard: bool,
    /// Its label (`box-<index>`).
    pub label: String,
    /// Its overrides.
    pub settings: String,
    /// The choice on the tuning cases.
    pub choice: ConstantChoice,
}

/// The goals' numbers (`guard_goals.json`), over the hold-out and confirmation seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Goals {
    /// The best constant chosen with the guard: its infeasible cases (of `cases`).
    pub best_constant_infeasible: Option<usize>,
    /// The cases of the best constant's count.
    pub cases: usize,
    /// The graded study's best constant with the guard: its infeasible cases.
    pub graded_best_infeasible: usize,
    /// Poorer track (levels 2 and 3): the cases where some setting of the box keeps the band
    /// without the guard.
    pub poor_cases_some_constant_holds: usize,
    /// Of those, the cases where every setting keeps it with the guard.
    pub poor_cases_all_hold_with_guard: usize,
    /// Of those cases, the (setting, case) pairs that leave it with the guard.
    pub poor_pairs_failing_with_guard: usize,
    /// Every level: the (setting, case) pairs infeasible without and with the guard.
    pub infeasible_without: usize,
    /// With the guard.
    pub infeasible_with: usize,
    /// Pairs feasible without the guard and not with it.
    pub made_infeasible: usize,
    /// Mean a_v,max with the guard over that without, on the pairs feasible without it (the
    /// guard's comfort cost; those it made infeasible count with their a_v,max).
    pub comfort_ratio: f64,
    /// The goals, met or not.
    #[serde(skip)]
    pub lines: Vec<Goal>,
}

/// Whether a row counts in the goals: hold-out and confirmation seeds.
fn reported(r: &GuardRow) -> bool {
    r.role != Role::Tuning
}

/// Each passage of `rows` without the guard for which `keep` holds, with the same setting on the
/// same case with the guard: (without, with), in the order of `rows`.
fn pairs(rows: &[GuardRow], keep: impl Fn(&GuardRow) -> bool) -> Vec<[&GuardRow; 2]> {
    let with: BTreeMap<(&str, (u64, u64, u64)), &GuardRow> = rows
        .iter()
        .filter(|r| r.guard)
        .map(|r| ((r.setting.as_str(), r.case_key()), r))
        .collect();
    rows.iter()
        .filter(|r| !r.guard && keep(r))
        .filter_map(|r| {
            with.get(&(r.setting.as_str(), r.case_key()))
                .map(|g| [r, *g])
        })
        .collect()
}

/// What passages give without and with the guard (index 0 without, 1 with).
struct Compared {
    /// Infeasible passages.
    infeasible: [usize; 2],
    /// Mean a_v,max (m/s^2) over the passages feasible both ways.
    mean_a_v_max: [f64; 2],
    /// Summed a_v,max (m/s^2) over the passages feasible without the guard.
    sum_feasible_without: [f64; 2],
    /// Passages feasible without the guard and not with it.
    made_infeasible: usize,
    /// The guard's mean share of the vehicle-steps.
    guard_share: f64,
    /// The largest gap excursion (h0).
    excursion: [f64; 2],
}

fn compare(pairs: &[[&GuardRow; 2]]) -> Compared {
    let feasible: Vec<[bool; 2]> = pairs.iter().map(|p| p.map(GuardRow::feasible)).collect();
    let both = || {
        pairs
            .iter()
            .zip(&feasible)
            .filter(|(_, f)| f[0] && f[1])
            .map(|(p, _)| p)
    };
    let count = |i: usize| feasible.iter().filter(|f| !f[i]).count();
    let sum = |i: usize| {
        pairs
            .iter()
            .zip(&feasible)
            .filter(|(_, f)| f[0])
            .map(|(p, _)| p[i].a_v_max)
            .sum()
    };
    let excursion = |i: usize| {
        pairs
            .iter()
            .map(|p| p[i].outcome().excursion())
            .fold(0.0f64, f64::max)
    };
    Compared {
        infeasible: [count(0), count(1)],
        mean_a_v_max: [0, 1].map(|i| mean(both().map(|p| p[i].a_v_max))),
        sum_feasible_without: [sum(0), sum(1)],
        made_infeasible: feasible.iter().filter(|f| f[0] && !f[1]).count(),
        guard_share: mean(pairs.iter().map(|p| p[1].guard_interventions)),
        excursion: [excursion(0), excursion(1)],
    }
}

/// The goals of the study.
pub fn goals(rows: &[GuardRow], chosen: &[Option<Chosen>; 2]) -> Goals {
    let of = |guard: bool, label: &str| -> Vec<&GuardRow> {
        rows.iter()
            .filter(|r| r.guard == guard && r.setting == label && reported(r))
            .collect()
    };
    let best = chosen[1].as_ref().map(|c| of(true, &c.label));
    let best_constant_infeasible = best
        .as_ref()
        .map(|b| b.iter().filter(|r| !r.feasible()).count());
    let cases = best.as_ref().map_or(0, Vec::len);
    let graded_best = format!("box-{GRADED_BEST_INDEX}");
    let graded_best_infeasible = of(true, &graded_best)
        .iter()
        .filter(|r| !r.feasible())
        .count();
    // Cases of the poorer track and whether some setting holds without the guard.
    let mut by_case: BTreeMap<(u64, u64, u64), (bool, usize, usize)> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| reported(r) && POOR_LEVELS.contains(&r.av_scale))
    {
        let e = by_case.entry(r.case_key()).or_insert((false, 0, 0));
        if r.guard {
            e.2 += usize::from(!r.feasible());
        } else {
            e.0 |= r.feasible();
            e.1 += 1;
        }
    }
    let holding: Vec<&(bool, usize, usize)> = by_case.values().filter(|e| e.0).collect();
    let poor_cases_all_hold_with_guard = holding.iter().filter(|e| e.2 == 0).count();
    let poor_pairs_failing_with_guard = holding.iter().map(|e| e.2).sum();
    let all = compare(&pairs(rows, reported));
    let [without, with] = all.infeasible;
    let made = all.made_infeasible;
    let comfort_ratio = all.sum_feasible_without[1] / all.sum_feasible_without[0];
    let lines = vec![
        Goal {
            text: format!(
                "zero infeasible for the best constant with the guard (chosen on the tuning \
                 seeds): {} of {cases} hold-out and confirmation cases; the graded study's \
                 best constant with the guard: {graded_best_infeasible}",
                best_constant_infeasible.map_or("-".to_string(), |n| n.to_string())
            ),
            met: best_constant_infeasible == Some(0),
        },
        Goal {
            text: format!(
                "poorer track (2 and 3 x the printed Av): wherever some constant of the box keeps \
                 the band, every law keeps it with the guard: {poor_cases_all_hold_with_guard} of \
                 {} such cases ({poor_pairs_failing_with_guard} law-case pairs still leave it)",
                holding.len()
            ),
            met: poor_pairs_failing_with_guard == 0,
        },
        Goal {
            text: format!(
                "the guard's comfort cost at most 5 % on the mean a_v,max of the passages \
                 feasible without it: {:+.1} % ({made} of them made infeasible)",
                100.0 * (comfort_ratio - 1.0)
            ),
            met: comfort_ratio <= 1.05,
        },
    ];
    Goals {
        best_constant_infeasible,
        cases,
        graded_best_infeasible,
        poor_cases_some_constant_holds: holding.len(),
        poor_cases_all_hold_with_guard,
        poor_pairs_failing_with_guard,
        infeasible_without: without,
        infeasible_with: with,
        made_infeasible: made,
        comfort_ratio,
        lines,
    }
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// The study's section: the goals, the tables per seed role and level, per speed, the best
/// constants and the rough study's choices, and the figure.
pub fn section(
    rows: &[GuardRow],
    rough: &[GuardRow],
    settings: &[Labelled],
    chosen: &[Option<Chosen>; 2],
    goals: &Goals,
) -> Section {
    let mut md = String::new();
    md.push_str(
        "## Safe by construction: the gap guard (`trainer guard`)\n\n\
         Every setting of the graded study's gain box (42 settings of `ems` and `lqr`) on the \
         printed Av and on twice and three times it, 100..600 km/h, without and with the gap \
         guard (`control.guard = band`, `docs/model.md` 5.16: near the band's edges the guard \
         shifts each coil's flux reference in proportion to the predicted excess; its margin \
         0.1 h0 and horizon 5 ms were chosen on the tuning seeds 1-2). A passage is feasible \
         when it ends ok with every gap inside (0.3, 1.7) h0; an infeasible one counts in every \
         row, never averaged. Means of a_v,max are over the (setting, case) pairs feasible \
         both without and with the guard.\n\n",
    );
    md.push_str("**Goals** (hold-out seeds 1001-1002 and confirmation seeds 2001-2002):\n\n");
    for g in &goals.lines {
        md.push_str(&format!("- {g}\n"));
    }
    md.push_str(
        "\n### Per seed role and track level\n\n\
         | seeds | level (x Av) | infeasible without / with (of 504) | cases where some constant holds | where every law holds with the guard | mean a_v,max without / with (m/s^2) | guard's share of vehicle-steps |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for role in Role::ALL {
        for level in LEVELS {
            let these = pairs(rows, |r| r.role == role && r.av_scale == level);
            // Per case: whether some setting holds without the guard, every one with it.
            let mut cases: BTreeMap<(u64, u64, u64), [bool; 2]> = BTreeMap::new();
            for [r, g] in &these {
                let c = cases.entry(r.case_key()).or_insert([false, true]);
                c[0] |= r.feasible();
                c[1] &= g.feasible();
            }
            let some = cases.values().filter(|c| c[0]).count();
            let all = cases.values().filter(|c| c[0] && c[1]).count();
            let c = compare(&these);
            md.push_str(&format!(
                "| {} | {level} | {} / {} | {some} of {} | {all} | {:.4} / {:.4} | {:.4} |\n",
                role.name(),
                c.infeasible[0],
                c.infeasible[1],
                cases.len(),
                c.mean_a_v_max[0],
                c.mean_a_v_max[1],
                c.guard_share,
            ));
        }
    }
    md.push_str(
        "\n### Per speed (hold-out and confirmation seeds): infeasible settings without / with \
         the guard (of 168)\n\n| speed (km/h) |",
    );
    for level in LEVELS {
        md.push_str(&format!(" {level} x Av |"));
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(LEVELS.len()));
    md.push('\n');
    for speed in SPEEDS {
        md.push_str(&format!("| {speed} |"));
        for level in LEVELS {
            let bad = |guard: bool| {
                rows.iter()
                    .filter(|r| {
                        reported(r)
                            && r.guard == guard
                            && r.speed_kmh == speed
                            && r.av_scale == level
                            && !r.feasible()
                    })
                    .count()
            };
            md.push_str(&format!(" {} / {} |", bad(false), bad(true)));
        }
        md.push('\n');
    }
    md.push_str(
        "\n### The best constants, without and with the guard\n\n\
         Each chosen feasibility first, then by the least mean a_v,max, on the tuning cases of \
         every level; the graded study's best constant (chosen on its levels <= 1 without a \
         guard) beside them.\n\n\
         | constant | settings | tuning: infeasible, mean a_v,max | seeds | infeasible without / with the guard (of 36) | mean a_v,max without / with (feasible both) | guard's share |\n\
         |---|---|---|---|---|---|---|\n",
    );
    // (name, label, settings, tuning figures)
    let mut constants: Vec<(String, String, String, String)> = Vec::new();
    for c in chosen.iter().flatten() {
        let name = if c.guard {
            "best constant with the guard"
        } else {
            "best constant without the guard"
        };
        constants.push((
            format!("{name} ({})", c.label),
            c.label.clone(),
            c.settings.clone(),
            format!("{}, {:.4}", c.choice.infeasible, c.choice.mean_a_v_max),
        ));
    }
    if let Some(s) = settings.get(GRADED_BEST_INDEX) {
        constants.push((
            format!("graded study's best constant ({})", s.label),
            s.label.clone(),
            s.settings.clone(),
            "-".into(),
        ));
    }
    for (name, label, text, tuning) in &constants {
        for role in [Role::Holdout, Role::Confirmation] {
            let c = compare(&pairs(rows, |r| r.setting == *label && r.role == role));
            md.push_str(&format!(
                "| {name} | `{text}` | {tuning} | {} | {} / {} | {:.4} / {:.4} | {:.4} |\n",
                role.name(),
                c.infeasible[0],
                c.infeasible[1],
                c.mean_a_v_max[0],
                c.mean_a_v_max[1],
                c.guard_share,
            ));
        }
    }
    if !rough.is_empty() {
        md.push_str(
            "\n### The rough study's choices with the guard\n\n\
             Its families' settings (chosen on its seeds 1-2, `results/rough/`) on its hold-out \
             cases (the printed Av, its 11 speeds, seeds 1001-1002) and on the same speeds of \
             the confirmation seeds 2001-2002, re-run without and with the guard; the MPC \
             families left out (a passage costs about a thousand plain ones).\n\n\
             | family | seeds | infeasible without / with | mean a_v,max without / with (m/s^2, feasible both) | largest gap excursion without / with (h0) | guard's share |\n\
             |---|---|---|---|---|---|\n",
        );
        let families: Vec<&str> = {
            let mut f: Vec<&str> = rough.iter().map(|r| r.setting.as_str()).collect();
            f.dedup();
            f
        };
        for family in families {
            for role in [Role::Holdout, Role::Confirmation] {
                let p = pairs(rough, |r| r.setting == family && r.role == role);
                if p.is_empty() {
                    continue;
                }
                let c = compare(&p);
                md.push_str(&format!(
                    "| {family} | {} | {} / {} of {} | {:.4} / {:.4} | {:.2} / {:.2} | {:.4} |\n",
                    role.name(),
                    c.infeasible[0],
                    c.infeasible[1],
                    p.len(),
                    c.mean_a_v_max[0],
                    c.mean_a_v_max[1],
                    c.excursion[0],
                    c.excursion[1],
                    c.guard_share,
                ));
            }
        }
    }
    md.push_str(&format!(
        "\n![Infeasible settings of the box per speed, without and with the guard]({FIGURE_FILE})\n"
    ));
    Section {
        markdown: md,
        figures: vec![(FIGURE_FILE, figure(rows))],
        goals: goals.lines.clone(),
    }
}

/// Infeasible settings of the box (of 42 per case, summed over the hold-out and confirmation
/// seeds) per speed, one panel per level, without (dashed) and with the guard.
fn figure(rows: &[GuardRow]) -> Figure {
    let mut panels = Vec::new();
    for (i, level) in LEVELS.into_iter().enumerate() {
        let mut panel = Panel::new(
            format!("{level} x the printed Av"),
            "speed (km/h)",
            "infeasible settings (of 168)",
        );
        for guard in [false, true] {
            let points: Vec<(f64, f64)> = SPEEDS
                .iter()
                .map(|&v| {
                    let n = rows
                        .iter()
                        .filter(|r| {
                            reported(r)
                                && r.guard == guard
                                && r.speed_kmh == v
                                && r.av_scale == level
                                && !r.feasible()
                        })
                        .count();
                    (v, n as f64)
                })
                .collect();
            let (label, kind) = if guard {
                ("with the guard", SeriesKind::LinePoints)
            } else {
                ("without the guard", SeriesKind::Dashed)
            };
            panel
                .series
                .push(Series::new(label, points, kind, usize::from(guard) + 2 * i));
        }
        panels.push(panel);
    }
    Figure {
        title: "The gap guard: settings of the box that leave the gap band".into(),
        panels,
        grid: (1, LEVELS.len()),
        size: (1500, 500),
    }
}
