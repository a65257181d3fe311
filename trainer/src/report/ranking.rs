//! The benchmark sections of the report: the tables that rank the methods by the paper's
//! question (meet a_rst, with no more control than needed), the goals of the benchmark with
//! their numbers, and how the RL rows were trained.

use std::fmt::Write as _;

use super::inputs::Inputs;
use super::ReportSummary;
use crate::studies::paper::evaluation::benchmark::{
    a_rst_values, mean, num, same_a_rst, BenchmarkRow,
};
use crate::studies::paper::evaluation::best_constant::{best_at_speed, BEST_CONSTANT, KI_RANGE};
use crate::studies::paper::evaluation::neuro_pi::{CONSTANT_HIGH, CONSTANT_LOW, DATABASE_BASELINE};
use crate::studies::paper::files::{CONSTANT_BOX_FILE, EXTRA_DIR, NEURO_PI_FILE};
use maglev_env::benchmark::{Condition, NeuroPiRow, A_RST};

macro_rules! md {
    ($dst:expr) => { $dst.push('\n') };
    ($dst:expr, $($arg:tt)*) => {{ let _ = writeln!($dst, $($arg)*); }};
}

/// Method-name prefix of the model-based reference (`lqr-...`).
pub const MODEL_BASED_PREFIX: &str = "lqr";
/// The resonant speed of the goals (km/h).
pub const GOAL_SPEED_KMH: f64 = 360.0;
/// The a_rst of the effort goal (m/s²).
pub const GOAL_A_RST: f64 = 0.10;
/// The a_v,max cut of the first goal: at most this share of the best constant gain's.
pub const GOAL_RATIO: f64 = 0.75;

/// What a method is, for the tables: learned, a baseline, an oracle or the model-based bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A constant PI pair (the configured low and high gains).
    Constant,
    /// The best pair of the action box, chosen on the cases it is scored on.
    Tuned,
    /// The database baseline, which on the training condition re-simulates exactly a
    /// database point.
    Oracle,
    /// The model-based reference (LQR full-state feedback), not a PI method.
    ModelBased,
    /// A learned method (networks, RL).
    Learned,
}

/// The role of `method` on `condition`.
pub fn role(method: &str, condition: Condition) -> Role {
    match method {
        CONSTANT_LOW | CONSTANT_HIGH => Role::Constant,
        BEST_CONSTANT => Role::Tuned,
        DATABASE_BASELINE if condition == Condition::Training => Role::Oracle,
        DATABASE_BASELINE => Role::Constant,
        m if m.starts_with(MODEL_BASED_PREFIX) => Role::ModelBased,
        _ => Role::Learned,
    }
}

/// The first row of `method` on `condition` and `a_rst`.
fn first_row<'a>(
    rows: &'a [NeuroPiRow],
    method: &str,
    condition: Condition,
    a_rst: f64,
) -> Option<&'a NeuroPiRow> {
    rows.iter()
        .find(|r| r.method == method && r.condition == condition && same_a_rst(r.a_rst, a_rst))
}

/// The method cell: the name and what it is.
fn label(inputs: &Inputs, b: &BenchmarkRow) -> String {
    match role(&b.method, b.condition) {
        Role::Oracle => format!("{} (oracle)", b.method),
        Role::Tuned => match first_row(&inputs.neuro, &b.method, b.condition, b.a_rst) {
            Some(r) => format!(
                "{} (Kp {:.3}, Ki {:.3}; tuned in hindsight)",
                b.method, r.kp, r.ki
            ),
            None => b.method.clone(),
        },
        Role::ModelBased => format!("{} (model-based)", b.method),
        _ if b.seeds > 1 => format!("{} ({} seeds)", b.method, b.seeds),
        _ => b.method.clone(),
    }
}

fn pct(x: f64) -> String {
    format!("{:.0}%", 100.0 * x)
}

fn signed_pct(x: Option<f64>) -> String {
    x.map_or("—".into(), |x| format!("{:+.2}%", 100.0 * x))
}

/// One ranking table (a condition and an `a_rst`).
fn table(inputs: &Inputs, s: &mut String, rows: &[&BenchmarkRow]) {
    md!(
        s,
        "| method | runs | meets a_rst | meets a_rst with less energy than Ki = 10 | mean a_v,max/a_rst | worst a_v,max/a_rst | energy vs Ki = 10 | V rms dev (V) | at V limit | min gap/h0 | mean Wz | mean Ki | not ok |"
    );
    md!(
        s,
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for b in rows {
        let met = match b.share_met_range {
            Some((lo, hi)) => format!(
                "{}/{} ({}; seeds {}..{})",
                b.n_met,
                b.n_runs,
                pct(b.share_met),
                pct(lo),
                pct(hi)
            ),
            None => format!("{}/{} ({})", b.n_met, b.n_runs, pct(b.share_met)),
        };
        md!(
            s,
            "| {} | {} | {met} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            label(inputs, b),
            b.n_runs,
            pct(b.share_met_below_high),
            num(b.mean_ratio, 2),
            num(b.worst_ratio, 2),
            signed_pct(b.energy_vs_high),
            num(b.mean_v_rms_dev, 2),
            b.mean_saturated_fraction
                .map_or("—".into(), |x| format!("{:.2}%", 100.0 * x)),
            num(b.min_gap_ratio, 3),
            num(b.mean_sperling_wz, 3),
            num(b.mean_ki, 2),
            b.non_ok
        );
    }
    md!(s);
}

/// The rows of one condition and `a_rst`, in table order.
fn rows_of(summary: &ReportSummary, condition: Condition, a_rst: f64) -> Vec<&BenchmarkRow> {
    summary
        .benchmark
        .iter()
        .filter(|b| b.condition == condition && same_a_rst(b.a_rst, a_rst))
        .collect()
}

/// The headline table: the training condition at the effort goal's a_rst (at the top of the
/// goals; the README shows it).
pub fn headline(inputs: &Inputs, summary: &ReportSummary) -> String {
    let mut s = String::new();
    table(
        inputs,
        &mut s,
        &rows_of(summary, Condition::Training, GOAL_A_RST),
    );
    s
}

/// The benchmark tables, per condition and `a_rst`.
pub fn benchmark(inputs: &Inputs, summary: &ReportSummary, s: &mut String) {
    md!(s, "## Benchmark");
    md!(s);
    let (gap_lo, gap_hi) = (maglev_env::GAP_BAND.lower, maglev_env::GAP_BAND.upper);
    md!(
        s,
        "The paper's question: does a method hold a_v,max at a_rst with no more control than \
         needed? Conditions: `training` (the database speeds, smooth guideway), `unseen` \
         (off-grid speeds, smooth guideway) and `irregular` (the paper's guideway, Eq. 26 as \
         printed, seeds the database never used); every method runs the same speeds and seeds. \
         Columns: runs; runs meeting a_rst (feasible: status ok and every gap in ({gap_lo}, {gap_hi}) h0, \
         and a_v,max <= a_rst; a run that was not feasible never meets); runs meeting a_rst with less magnet energy than the largest constant \
         gain (`{CONSTANT_HIGH}`, Ki = 10) on the same case; the mean and worst a_v,max/a_rst \
         over the ok runs; the mean energy (sum over magnets of int V i dt) relative to \
         `{CONSTANT_HIGH}` on the same case; the RMS coil-voltage deviation from R0 i0; the \
         share of vehicle-steps at the 440 V amplifier limit; the smallest gap over h0; the \
         mean Sperling Wz; the mean Ki; runs not ok."
    );
    md!(s);
    md!(
        s,
        "What the rows are: `{CONSTANT_LOW}` and `{CONSTANT_HIGH}` are the grid's smallest and \
         largest Ki at zeta = 0.4; `{BEST_CONSTANT}` is the best constant (Kp, Ki) of the \
         whole action box (Ki {}..{} on a log grid, zeta 0.2..1), searched on each condition \
         and a_rst and scored on the same cases, so it is tuned in hindsight (every pair on \
         every case: `{CONSTANT_BOX_FILE}`); `{DATABASE_BASELINE}` is marked `oracle` on the \
         training condition, where it re-simulates exactly a database point; `{MODEL_BASED_PREFIX}-*` \
         rows are the model-based reference (LQR full-state feedback, docs/model.md), not PI \
         methods (their Kp, Ki are not used); a learned method trained with several seeds pools \
         them and gives the spread of the share over the seeds. The energy is dominated by the \
         static R0 i0^2 of the magnets (about 19.8 kJ over a passage), so the energy differences \
         are small in per cent: the V rms column shows the control part.",
        KI_RANGE.0,
        KI_RANGE.1
    );
    md!(s);
    md!(
        s,
        "Every row re-simulates bit for bit with the gains printed in `{NEURO_PI_FILE}`: \
         `trainer simulate --set train.speed_kmh=V --set control.kp=KP --set control.ki=KI` \
         (on the irregular condition add `--set irregularity.kind=psd --set \
         irregularity.seed=SEED`; an `lqr-qa<q>` row is `--set control.law=lqr --set \
         control.lqr_body_weight=<q>`); the RL rows need their policy (`{EXTRA_DIR}/README.md`)."
    );
    md!(s);
    for condition in Condition::ALL {
        for a_rst in a_rst_values(&inputs.neuro) {
            let rows = rows_of(summary, condition, a_rst);
            if rows.is_empty() && !A_RST.iter().any(|&a| same_a_rst(a, a_rst)) {
                continue;
            }
            md!(s, "### {condition}, a_rst = {a_rst:.2} m/s²");
            md!(s);
            if rows.is_empty() {
                md!(
                    s,
                    "No runs in {NEURO_PI_FILE} for this condition and a_rst."
                );
                md!(s);
                continue;
            }
            table(inputs, s, &rows);
        }
    }
}

/// The lowest a_v,max of `method` at `speed_kmh` on the training condition over every a_rst,
/// per training seed, among the runs that count for the first goal: ok, never at the voltage
/// limit, and (for a PI method) Ki inside the grid's range. `None` for a seed without one.
fn lowest_a_v(rows: &[NeuroPiRow], method: &str, speed_kmh: f64) -> Vec<(Option<u64>, f64)> {
    let mut seeds: Vec<Option<u64>> = rows
        .iter()
        .filter(|r| r.method == method)
        .map(|r| r.train_seed)
        .collect();
    seeds.sort();
    seeds.dedup();
    seeds
        .into_iter()
        .filter_map(|seed| {
            rows.iter()
                .filter(|r| {
                    r.method == method
                        && r.train_seed == seed
                        && r.condition == Condition::Training
                        && same_a_rst(r.speed_kmh, speed_kmh)
                        && counts_for_goal(r)
                })
                .map(|r| r.a_v_max)
                .min_by(f64::total_cmp)
                .map(|a| (seed, a))
        })
        .collect()
}

/// Whether a run counts for the first goal: ok, never at the voltage limit, Ki in the grid's
/// range (a model-based run has no Ki).
fn counts_for_goal(r: &NeuroPiRow) -> bool {
    let in_range = !r.ki.is_finite() || (KI_RANGE.0 - 1e-9..=KI_RANGE.1 + 1e-9).contains(&r.ki);
    r.is_ok() && !matches!(r.saturated_fraction, Some(f) if f != 0.0) && in_range
}

fn seeds_text(v: &[(Option<u64>, f64)], scale: f64) -> String {
    let xs: Vec<f64> = v.iter().map(|(_, a)| a / scale).collect();
    let m = mean(&xs).unwrap_or(f64::NAN);
    if xs.len() > 1 {
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{m:.3} (seeds {lo:.3}..{hi:.3})")
    } else {
        format!("{m:.3}")
    }
}

/// A goal table's last cell: a model-based row is the reference, a learned one meets the goal
/// or not.
fn verdict(is_learned: bool, met: bool) -> &'static str {
    match (is_learned, met) {
        (false, _) => "reference",
        (true, true) => "yes",
        (true, false) => "no",
    }
}

/// A goal's outcome over the learned methods.
fn outcome(any_learned_met: bool) -> &'static str {
    if any_learned_met {
        "met"
    } else {
        "not met by any learned method"
    }
}

/// The goals of the benchmark, each met or not, with the numbers.
pub fn goals(inputs: &Inputs, summary: &ReportSummary, s: &mut String) {
    md!(
        s,
        "## Headline: training condition, a_rst = {GOAL_A_RST:.2} m/s² (all tables: Benchmark)"
    );
    md!(s);
    s.push_str(&headline(inputs, summary));
    md!(s, "## Goals of the benchmark, met or not");
    md!(s);
    let methods = crate::studies::paper::evaluation::benchmark::methods(&inputs.neuro);
    let learned: Vec<&String> = methods
        .iter()
        .filter(|m| role(m, Condition::Training) == Role::Learned)
        .collect();
    let model_based: Vec<&String> = methods
        .iter()
        .filter(|m| role(m, Condition::Training) == Role::ModelBased)
        .collect();
    // Goal 1: 25 % below the best constant gain at the resonant speed.
    md!(
        s,
        "**1. At {GOAL_SPEED_KMH} km/h on the smooth guideway, a learned method keeps a_v,max at \
         least {:.0} % below the best constant PI gain of the grid**, with no loss of \
         levitation, never at the voltage limit and its Ki inside the grid's range \
         ({}..{}); each method's lowest a_v,max over the a_rst values it was asked for.",
        100.0 * (1.0 - GOAL_RATIO),
        KI_RANGE.0,
        KI_RANGE.1
    );
    md!(s);
    let best = inputs
        .constant_box
        .as_deref()
        .and_then(|b| best_at_speed(b, Condition::Training, GOAL_SPEED_KMH));
    match best {
        None => md!(
            s,
            "Not evaluated: {CONSTANT_BOX_FILE} has no ok run at {GOAL_SPEED_KMH} km/h."
        ),
        Some(b) => {
            md!(
                s,
                "The best constant pair of the box there: Kp {:.3}, Ki {:.3}, a_v,max = {:.4} \
                 m/s² (the goal: <= {:.4}).",
                b.kp,
                b.ki,
                b.a_v_max,
                GOAL_RATIO * b.a_v_max
            );
            md!(s);
            md!(
                s,
                "| method | a_v,max (m/s²) | / best constant | goal met |"
            );
            md!(s, "| --- | ---: | ---: | --- |");
            let mut any = false;
            for m in learned.iter().chain(&model_based) {
                let v = lowest_a_v(&inputs.neuro, m, GOAL_SPEED_KMH);
                if v.is_empty() {
                    md!(s, "| {m} | no run that counts | — | no |");
                    continue;
                }
                let ratios: Vec<f64> = v.iter().map(|(_, a)| a / b.a_v_max).collect();
                let met = mean(&ratios).is_some_and(|r| r <= GOAL_RATIO);
                let is_learned = role(m, Condition::Training) == Role::Learned;
                any |= met && is_learned;
                md!(
                    s,
                    "| {m}{} | {} | {} | {} |",
                    if is_learned { "" } else { " (model-based)" },
                    seeds_text(&v, 1.0),
                    seeds_text(&v, b.a_v_max),
                    verdict(is_learned, met)
                );
            }
            md!(s);
            md!(s, "Goal 1: **{}**.", outcome(any));
        }
    }
    md!(s);
    // Goal 2: more speeds than the best constant, with less energy.
    md!(
        s,
        "**2. At a_rst = {GOAL_A_RST:.2} on the training condition, a learned method meets a_rst \
         at more speeds than the best constant gains and with less energy on average.**"
    );
    md!(s);
    let here = rows_of(summary, Condition::Training, GOAL_A_RST);
    let best = here.iter().find(|b| b.method == BEST_CONSTANT);
    match best {
        None => md!(s, "Not evaluated: no `{BEST_CONSTANT}` rows."),
        Some(bc) => {
            md!(
                s,
                "`{BEST_CONSTANT}` meets a_rst at {}/{} speeds with a mean energy of {} J.",
                bc.n_met,
                bc.n_runs,
                num(bc.mean_energy_j, 1)
            );
            md!(s);
            md!(
                s,
                "| method | share meeting a_rst | mean energy (J) | vs best constant | goal met |"
            );
            md!(s, "| --- | ---: | ---: | ---: | --- |");
            let mut any = false;
            for b in here.iter().filter(|b| {
                matches!(
                    role(&b.method, b.condition),
                    Role::Learned | Role::ModelBased
                )
            }) {
                let is_learned = role(&b.method, b.condition) == Role::Learned;
                let less = match (b.mean_energy_j, bc.mean_energy_j) {
                    (Some(e), Some(r)) => Some(e / r - 1.0),
                    _ => None,
                };
                let met = b.share_met > bc.share_met && less.is_some_and(|q| q < 0.0);
                any |= met && is_learned;
                md!(
                    s,
                    "| {} | {} | {} | {} | {} |",
                    label(inputs, b),
                    pct(b.share_met),
                    num(b.mean_energy_j, 1),
                    signed_pct(less),
                    verdict(is_learned, met)
                );
            }
            md!(s);
            md!(s, "Goal 2: **{}**.", outcome(any));
        }
    }
    md!(s);
    // Goal 3: the model-based reference bounds the learned methods.
    md!(
        s,
        "**3. The model-based reference bounds what the learned methods reach.** At \
         {GOAL_SPEED_KMH} km/h (smooth guideway), the lowest a_v,max of any model-based row \
         against the lowest of any learned method (each under the rules of goal 1):"
    );
    md!(s);
    let lowest = |ms: &[&String]| {
        ms.iter()
            .flat_map(|m| {
                lowest_a_v(&inputs.neuro, m, GOAL_SPEED_KMH)
                    .into_iter()
                    .map(move |(_, a)| (a, m.to_string()))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    };
    match (lowest(&model_based), lowest(&learned)) {
        (Some((r, rm)), Some((l, lm))) => {
            md!(
                s,
                "- model-based: {r:.4} m/s² (`{rm}`); learned: {l:.4} m/s² (`{lm}`); the learned \
                 method is {:.0} % above the bound{}.",
                100.0 * (l / r - 1.0),
                if l < r {
                    " — below it: the reference is not a bound here (it is one linear design, \
                     not the optimum of the nonlinear, saturating plant)"
                } else {
                    ""
                }
            );
        }
        (None, _) => md!(s, "- no model-based rows in {NEURO_PI_FILE}."),
        (_, None) => md!(s, "- no learned run that counts."),
    }
    md!(s);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::Status;

    fn run(ki: f64, status: Status, saturated: Option<f64>) -> NeuroPiRow {
        NeuroPiRow {
            speed_kmh: GOAL_SPEED_KMH,
            ki,
            status,
            saturated_fraction: saturated,
            ..NeuroPiRow::example("rl", 0.1, 0.05)
        }
    }

    #[test]
    fn roles_mark_the_oracle_only_on_the_training_condition() {
        assert_eq!(role(DATABASE_BASELINE, Condition::Training), Role::Oracle);
        assert_eq!(
            role(DATABASE_BASELINE, Condition::Irregular),
            Role::Constant
        );
        assert_eq!(role(BEST_CONSTANT, Condition::Unseen), Role::Tuned);
        assert_eq!(role("lqr-w1", Condition::Training), Role::ModelBased);
        assert_eq!(role("rl-ppo-voltage", Condition::Training), Role::Learned);
        assert_eq!(role(CONSTANT_HIGH, Condition::Training), Role::Constant);
    }

    #[test]
    fn the_first_goal_counts_only_ok_unsaturated_runs_inside_the_gain_range() {
        assert!(counts_for_goal(&run(2.0, Status::Ok, Some(0.0))));
        assert!(counts_for_goal(&run(f64::NAN, Status::Ok, None)));
        assert!(!counts_for_goal(&run(21.0, Status::Ok, Some(0.0))));
        assert!(!counts_for_goal(&run(2.0, Status::Ok, Some(0.01))));
        assert!(!counts_for_goal(&run(2.0, Status::LevitationLost, None)));
        let rows = vec![
            NeuroPiRow {
                a_v_max: 0.04,
                train_seed: Some(0),
                ..run(2.0, Status::Ok, None)
            },
            NeuroPiRow {
                a_v_max: 0.01,
                train_seed: Some(0),
                ..run(30.0, Status::Ok, None)
            },
            NeuroPiRow {
                a_v_max: 0.06,
                train_seed: Some(1),
                ..run(2.0, Status::Ok, None)
            },
        ];
        // seed 0: the out-of-range 0.01 does not count, 0.04 does.
        assert_eq!(
            lowest_a_v(&rows, "rl", GOAL_SPEED_KMH),
            vec![(Some(0), 0.04), (Some(1), 0.06)]
        );
    }
}
