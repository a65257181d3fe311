//! The schedule part's section: every method on the hold-out and confirmation lines
//! (infeasible passages, cases meeting a_rst, mean a_v,max against the best constant and the
//! best per-passage choice), per speed, the goals and the figure.

use super::files::SCHEDULE_FIGURE;
use super::report::speed_header;
use super::schedule::{
    ScheduleRow, Schedules, Sensing, A_RST, CONFIRMATION_SEEDS, DATABASE_SEEDS, HOLDOUT_SEEDS,
    LAWS, QUALITY_CHANGE, SPANS, SPEEDS, TUNING_SEEDS, WINDOW_M,
};
use crate::plots::{Figure, Panel, Series, SeriesKind};
use crate::study::Goal;
use maglev_env::benchmark::AV_SCALE_LEVELS;
use std::fmt::Write;

/// The per-span schedule's goals: at least this many times the best constant's cases meeting
/// a_rst, at most this fraction of the best per-passage choice's mean a_v,max.
pub const GOAL_CASES: f64 = 1.3;
/// See [`GOAL_CASES`].
pub const GOAL_A_V: f64 = 0.9;

/// One method's passage per case (speed, seed) of a part: `None` where it has none.
type Passages<'a> = Vec<Option<&'a ScheduleRow>>;

/// The cases of a part: (speed, seed), speeds inner.
fn cases(seeds: &[u64]) -> Vec<(f64, u64)> {
    seeds
        .iter()
        .flat_map(|&s| SPEEDS.iter().map(move |&v| (v, s)))
        .collect()
}

/// The passages of `method` (a schedule's name, or a constant's label) on `part`'s cases.
fn passages<'a>(s: &'a Schedules, part: &str, method: &str, seeds: &[u64]) -> Passages<'a> {
    cases(seeds)
        .iter()
        .map(|&(v, seed)| {
            s.rows.iter().find(|r| {
                r.part == part
                    && r.speed_kmh == v
                    && r.seed == seed
                    && (r.method == method || (r.method == "constant" && r.setting == method))
            })
        })
        .collect()
}

/// The best per-passage choice on `part`'s cases: the feasible constant of least a_v,max on
/// that passage (a hindsight oracle), else the constant with the largest margin (infeasible).
fn best_per_passage<'a>(s: &'a Schedules, part: &str, seeds: &[u64]) -> Passages<'a> {
    cases(seeds)
        .iter()
        .map(|&(v, seed)| {
            let all = s.rows.iter().filter(|r| {
                r.part == part && r.method == "constant" && r.speed_kmh == v && r.seed == seed
            });
            all.clone()
                .filter(|r| r.feasible())
                .min_by(|a, b| a.a_v_max.total_cmp(&b.a_v_max))
                .or_else(|| {
                    all.max_by(|a, b| a.outcome().margin().total_cmp(&b.outcome().margin()))
                })
        })
        .collect()
}

/// Infeasible passages (a missing one counts), cases meeting a_rst, and the mean a_v,max
/// over the cases where `p` and `q` are both feasible, of p and of q.
fn compare(p: &Passages, q: &Passages) -> (usize, usize, f64, f64) {
    let bad = p
        .iter()
        .filter(|r| !r.is_some_and(|r| r.feasible()))
        .count();
    let meets = p
        .iter()
        .filter(|r| r.is_some_and(|r| r.outcome().meets(A_RST)))
        .count();
    let both: Vec<(f64, f64)> = p
        .iter()
        .zip(q)
        .filter_map(|(a, b)| match (a, b) {
            (Some(a), Some(b)) if a.feasible() && b.feasible() => Some((a.a_v_max, b.a_v_max)),
            _ => None,
        })
        .collect();
    let n = both.len().max(1) as f64;
    (
        bad,
        meets,
        both.iter().map(|x| x.0).sum::<f64>() / n,
        both.iter().map(|x| x.1).sum::<f64>() / n,
    )
}

/// The methods of the tables: (name in the table, method key), the two baselines first.
fn methods(s: &Schedules) -> Vec<(String, String)> {
    let mut out = vec![
        (
            format!("best constant (`{}`, tuning lines)", s.best_constant),
            s.best_constant.clone(),
        ),
        (
            "best per-passage choice (hindsight oracle)".into(),
            "per-passage".into(),
        ),
    ];
    for sensing in [Sensing::Window, Sensing::Oracle] {
        for law in LAWS {
            let key = format!("{} {}", sensing.name(), law.name());
            let chosen = if sensing == Sensing::Window && law == s.law {
                " (the per-span schedule)"
            } else {
                ""
            };
            out.push((format!("{key}{chosen}"), key));
        }
    }
    out
}

/// The passages of a method key on a part (the best per-passage choice for `per-passage`).
fn of<'a>(s: &'a Schedules, part: &str, key: &str, seeds: &[u64]) -> Passages<'a> {
    if key == "per-passage" {
        best_per_passage(s, part, seeds)
    } else {
        passages(s, part, key, seeds)
    }
}

/// The section's Markdown, goals and figure.
pub fn section(s: &Schedules) -> (String, Vec<Goal>, Figure) {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## A line of spans: schedules that follow the track\n\n\
         Lines of {SPANS} spans whose quality changes at the piers (the printed Av graded per \
         span by the seeded Markov chain of the levels, change probability {QUALITY_CHANGE}), \
         the train measuring its roughness index over the last {WINDOW_M} m (pooled over its \
         vehicles: the track under the train). Database: every setting of the gain box on \
         uniform lines of every level (seeds {}); per law, speed and level the robust setting \
         of least mean a_v,max. A schedule starts on the roughest level's setting and \
         re-chooses at every pier, from the level the windowed index reads once it has read a \
         full window of the line (`window`) or from the true roughest level under the train and \
         on the span ahead (`level oracle`, which the train cannot know); one law each (gain \
         changes within a law are bumpless). The best constant is chosen over the whole box on \
         the tuning lines (seeds {}), as is the per-span schedule's law (`{}`). The best \
         per-passage choice is, per passage, the feasible setting of the box with the least \
         a_v,max on that very passage: a hindsight oracle. Hold-out lines {} and confirmation \
         lines {}, {} speeds each, were never tuned on. Mean a_v,max is over the cases where the \
         method and the reference are both feasible; an infeasible passage (left the band or \
         lost levitation) is counted, never averaged.\n",
        DATABASE_SEEDS.map(|x| x.to_string()).join(", "),
        TUNING_SEEDS.map(|x| x.to_string()).join(", "),
        s.law.name(),
        HOLDOUT_SEEDS.map(|x| x.to_string()).join(", "),
        CONFIRMATION_SEEDS.map(|x| x.to_string()).join(", "),
        SPEEDS.len(),
    );
    let mut goals = Vec::new();
    for (part, seeds) in [
        ("holdout", &HOLDOUT_SEEDS[..]),
        ("confirmation", &CONFIRMATION_SEEDS[..]),
    ] {
        let n = cases(seeds).len();
        let constant = of(s, part, &s.best_constant, seeds);
        let oracle = of(s, part, "per-passage", seeds);
        let _ = writeln!(
            md,
            "**{part} lines** ({n} passages a method):\n\n\
             | method | infeasible | meeting a_rst {A_RST} | mean a_v,max (m/s^2) | vs best constant | \
             vs best per-passage | largest gap excursion |\n|---|---:|---:|---:|---:|---:|---:|"
        );
        let (_, c_meets, _, _) = compare(&constant, &oracle);
        let rows = methods(s);
        for (name, key) in &rows {
            let p = of(s, part, key, seeds);
            let (bad, meets, mean, _) = compare(&p, &p);
            let (_, _, a, c) = compare(&p, &constant);
            let (_, _, b, o) = compare(&p, &oracle);
            let excursion = p
                .iter()
                .flatten()
                .map(|r| r.outcome().excursion())
                .fold(0.0, f64::max);
            let _ = writeln!(
                md,
                "| {name} | {bad} | {meets} | {mean:.4} | {:.2}x | {:.2}x | {excursion:.2} h0 |",
                a / c,
                b / o
            );
        }
        md.push('\n');
        if part == "holdout" {
            let key = format!("{} {}", Sensing::Window.name(), s.law.name());
            let p = of(s, part, &key, seeds);
            let (bad, meets, _, _) = compare(&p, &p);
            let (_, _, a, o) = compare(&p, &oracle);
            let ratio = meets as f64 / c_meets.max(1) as f64;
            goals.push(Goal {
                text: format!(
                    "line schedule: the per-span schedule (`{key}`) meets a_rst {A_RST} on {meets} \
                     hold-out passages, the best constant on {c_meets} ({ratio:.2}x; goal at least \
                     {GOAL_CASES}x)"
                ),
                met: meets as f64 >= GOAL_CASES * c_meets as f64 && meets > 0,
            });
            goals.push(Goal {
                text: format!(
                    "line schedule: its mean a_v,max is {:.2}x the best per-passage choice's \
                     ({a:.4} against {o:.4} m/s^2; goal at most {GOAL_A_V}x)",
                    a / o
                ),
                met: a <= GOAL_A_V * o,
            });
            goals.push(Goal {
                text: format!("line schedule: {bad} infeasible hold-out passages (goal 0)"),
                met: bad == 0,
            });
        }
    }
    // What the database chose.
    let settings = super::super::graded::gain_box();
    for t in &s.tables {
        let _ = writeln!(
            md,
            "The database's choice for `{}` (the gain vector, per level and speed):\n",
            t.law.name()
        );
        speed_header(&mut md, "| level |", "|---|", "---|", &SPEEDS);
        for (j, level) in AV_SCALE_LEVELS.iter().enumerate() {
            let _ = write!(md, "| {level} |");
            for i in 0..SPEEDS.len() {
                let values: Vec<String> = settings[t.choice[i][j]]
                    .values
                    .iter()
                    .map(|x| format!("{x}"))
                    .collect();
                let _ = write!(md, " {} |", values.join(" / "));
            }
            md.push('\n');
        }
        md.push('\n');
    }
    // Per speed on the hold-out lines.
    let _ = writeln!(
        md,
        "Mean a_v,max (m/s^2) per speed on the hold-out lines (feasible passages):\n"
    );
    speed_header(&mut md, "| method |", "|---|", "---:|", &SPEEDS);
    let all = methods(s);
    let mut panel = Panel::new(
        "hold-out lines".to_string(),
        "speed (km/h)",
        "mean a_v,max (m/s^2)",
    );
    for (colour, (name, key)) in all.iter().enumerate() {
        let p = of(s, "holdout", key, &HOLDOUT_SEEDS);
        let _ = write!(md, "| {name} |");
        let mut points = Vec::new();
        for (i, &v) in SPEEDS.iter().enumerate() {
            let at: Vec<f64> = p
                .iter()
                .skip(i)
                .step_by(SPEEDS.len())
                .filter_map(|r| r.filter(|r| r.feasible()).map(|r| r.a_v_max))
                .collect();
            if at.is_empty() {
                md.push_str(" infeasible |");
            } else {
                let mean = at.iter().sum::<f64>() / at.len() as f64;
                let _ = write!(md, " {mean:.4} |");
                points.push((v, mean));
            }
        }
        md.push('\n');
        panel.series.push(Series::new(
            name.clone(),
            points,
            SeriesKind::LinePoints,
            colour,
        ));
    }
    let changes: Vec<usize> = s
        .rows
        .iter()
        .filter(|r| r.part == "holdout" && r.method != "constant")
        .map(|r| r.changes)
        .collect();
    let _ = writeln!(
        md,
        "\nThe schedules changed the gains {:.1} times a passage on average ({} piers a line).\n",
        changes.iter().sum::<usize>() as f64 / changes.len().max(1) as f64,
        SPANS - 1
    );
    for g in &goals {
        let _ = writeln!(md, "- {g}");
    }
    let _ = writeln!(md, "\n![schedules on the line]({SCHEDULE_FIGURE})");
    let figure = Figure {
        title: format!("Schedules on lines of {SPANS} spans of changing quality (hold-out lines)"),
        panels: vec![panel],
        grid: (1, 1),
        size: (1100, 600),
    };
    (md, goals, figure)
}
