//! The neuro-PI benchmark summary, computed once for `trainer neuro-pi` (its stdout table)
//! and `trainer report` (its benchmark tables): per condition, `a_rst` and method, how many
//! runs meet `a_rst`, the worst and mean `a_v,max / a_rst`, the effort relative to the largest
//! constant gain ([`CONSTANT_HIGH`]) on the same case, how often `a_rst` is met with less energy
//! than it, the margins and the mean `Ki`. A method evaluated for several training seeds
//! (`train_seed`) pools its runs and reports the spread of the share over the seeds.

use std::collections::HashMap;

use serde::Serialize;

use crate::studies::paper::evaluation::neuro_pi::CONSTANT_HIGH;
use maglev_env::benchmark::{Condition, NeuroPiRow, A_RST};

/// Tolerance when matching `a_rst` values read from CSV (m/s²).
pub const A_RST_TOL: f64 = 1e-6;

/// One benchmark-table row: a method at one condition and `a_rst`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchmarkRow {
    /// The guideway condition.
    pub condition: Condition,
    /// Restricted acceleration a_rst (m/s²).
    pub a_rst: f64,
    /// Method name.
    pub method: String,
    /// Runs (speeds) of this method, condition and `a_rst`.
    pub n_runs: usize,
    /// Runs meeting a_rst: feasible (status `ok`, every gap in `maglev_env::GAP_BAND`) and
    /// `a_v_max <= a_rst`.
    pub n_met: usize,
    /// `n_met / n_runs` (0 when there are no runs).
    pub share_met: f64,
    /// Largest `a_v_max / a_rst` over the `ok` runs (`None` without an `ok` run).
    pub worst_ratio: Option<f64>,
    /// Mean `a_v_max / a_rst` over the `ok` runs.
    pub mean_ratio: Option<f64>,
    /// Mean `Ki` (V m/A/s) over all runs with a finite `Ki`.
    pub mean_ki: Option<f64>,
    /// Runs whose status is not `ok` (`levitation_lost`, `not_converged`, ...).
    pub non_ok: usize,
    /// Training seeds pooled in the row (1 for a method with one instance).
    pub seeds: usize,
    /// Smallest and largest `share_met` over the training seeds (`None` for one seed).
    pub share_met_range: Option<(f64, f64)>,
    /// Mean over the ok runs of energy / energy of [`CONSTANT_HIGH`] on the same case, minus 1
    /// (runs without either energy, or where either was not ok, are left out).
    pub energy_vs_high: Option<f64>,
    /// Share of the runs that meet `a_rst` with less energy than [`CONSTANT_HIGH`] on the
    /// same case ("meets a_rst at least effort"; 0 for [`CONSTANT_HIGH`] itself).
    pub share_met_below_high: f64,
    /// Mean magnet energy over the ok runs (J).
    pub mean_energy_j: Option<f64>,
    /// Mean RMS coil-voltage deviation from R0 i0 (V).
    pub mean_v_rms_dev: Option<f64>,
    /// Mean share of vehicle-steps at the voltage limit.
    pub mean_saturated_fraction: Option<f64>,
    /// Smallest gap over h0 over the ok runs.
    pub min_gap_ratio: Option<f64>,
    /// Mean Sperling Wz (worst car body) over the ok runs.
    pub mean_sperling_wz: Option<f64>,
}

/// Whether two `a_rst` values are the same within [`A_RST_TOL`].
pub fn same_a_rst(a: f64, b: f64) -> bool {
    (a - b).abs() <= A_RST_TOL
}

/// The mean of `v` (`None` when empty).
pub fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// The largest non-NaN value (`None` when there is none).
pub fn max(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    v.into_iter().fold(None, |m, x| match m {
        Some(m) if m >= x => Some(m),
        _ if x.is_nan() => m,
        _ => Some(x),
    })
}

/// The method names of `rows` in order of first appearance.
pub fn methods(rows: &[NeuroPiRow]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !out.contains(&r.method) {
            out.push(r.method.clone());
        }
    }
    out
}

/// The standard `a_rst` set plus any other value found, ascending.
pub fn a_rst_values(rows: &[NeuroPiRow]) -> Vec<f64> {
    let mut out: Vec<f64> = A_RST.to_vec();
    for r in rows {
        if r.a_rst.is_finite() && !out.iter().any(|&a| same_a_rst(a, r.a_rst)) {
            out.push(r.a_rst);
        }
    }
    out.sort_by(f64::total_cmp);
    out
}

/// Where a case is: condition, irregularity seed and speed (the key of the energy reference).
type CaseKey = (Condition, Option<u64>, u64);

fn case_key(r: &NeuroPiRow) -> CaseKey {
    (r.condition, r.seed, r.speed_kmh.to_bits())
}

/// The energy of [`CONSTANT_HIGH`] on each case where it finished ok (J): a passage cut
/// short by a loss of levitation has no comparable energy.
fn reference_energy(rows: &[NeuroPiRow]) -> HashMap<CaseKey, f64> {
    rows.iter()
        .filter(|r| r.method == CONSTANT_HIGH && r.is_ok())
        .filter_map(|r| Some((case_key(r), r.energy_j?)))
        .collect()
}

fn finite(v: impl Iterator<Item = Option<f64>>) -> Vec<f64> {
    v.flatten().filter(|x| x.is_finite()).collect()
}

fn row(
    condition: Condition,
    a_rst: f64,
    method: &str,
    runs: &[&NeuroPiRow],
    reference: &HashMap<CaseKey, f64>,
) -> BenchmarkRow {
    let ok: Vec<&&NeuroPiRow> = runs.iter().filter(|r| r.is_ok()).collect();
    let n_met = runs.iter().filter(|r| r.meets(a_rst)).count();
    let ratios: Vec<f64> = ok
        .iter()
        .map(|r| r.a_v_max / a_rst)
        .filter(|x| x.is_finite())
        .collect();
    let kis: Vec<f64> = runs
        .iter()
        .map(|r| r.ki)
        .filter(|x| x.is_finite())
        .collect();
    // Only ok runs against an ok reference: both passages complete.
    let vs_high = |r: &NeuroPiRow| {
        r.is_ok()
            .then_some(r.energy_j? / *reference.get(&case_key(r))?)
    };
    let energy_ratios = finite(runs.iter().map(|r| vs_high(r)));
    let below_high = runs
        .iter()
        .filter(|r| r.meets(a_rst) && vs_high(r).is_some_and(|q| q < 1.0))
        .count();
    let mut seeds: Vec<Option<u64>> = runs.iter().map(|r| r.train_seed).collect();
    seeds.sort();
    seeds.dedup();
    let shares: Vec<f64> = seeds
        .iter()
        .map(|s| {
            let mine: Vec<_> = runs.iter().filter(|r| r.train_seed == *s).collect();
            mine.iter().filter(|r| r.meets(a_rst)).count() as f64 / mine.len() as f64
        })
        .collect();
    let share = |n: usize| {
        if runs.is_empty() {
            0.0
        } else {
            n as f64 / runs.len() as f64
        }
    };
    BenchmarkRow {
        condition,
        a_rst,
        method: method.to_string(),
        n_runs: runs.len(),
        n_met,
        share_met: share(n_met),
        worst_ratio: max(ratios.iter().copied()),
        mean_ratio: mean(&ratios),
        mean_ki: mean(&kis),
        non_ok: runs.len() - ok.len(),
        seeds: seeds.len(),
        share_met_range: (seeds.len() > 1).then(|| {
            shares
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                    (lo.min(x), hi.max(x))
                })
        }),
        energy_vs_high: mean(&energy_ratios).map(|q| q - 1.0),
        share_met_below_high: share(below_high),
        mean_energy_j: mean(&finite(ok.iter().map(|r| r.energy_j))),
        mean_v_rms_dev: mean(&finite(runs.iter().map(|r| r.v_rms_dev))),
        mean_saturated_fraction: mean(&finite(runs.iter().map(|r| r.saturated_fraction))),
        min_gap_ratio: max(finite(ok.iter().map(|r| r.gap_min_ratio))
            .iter()
            .map(|x| -x))
        .map(|x| -x),
        mean_sperling_wz: mean(&finite(ok.iter().map(|r| r.sperling_wz))),
    }
}

/// The benchmark rows of `rows`, by condition, then `a_rst`, then method (first-appearance
/// order); combinations without runs are left out.
pub fn summarise(rows: &[NeuroPiRow]) -> Vec<BenchmarkRow> {
    let methods = methods(rows);
    let reference = reference_energy(rows);
    let mut out = Vec::new();
    for condition in Condition::ALL {
        for a_rst in a_rst_values(rows) {
            for method in &methods {
                let runs: Vec<&NeuroPiRow> = rows
                    .iter()
                    .filter(|r| {
                        r.condition == condition
                            && &r.method == method
                            && same_a_rst(r.a_rst, a_rst)
                    })
                    .collect();
                if !runs.is_empty() {
                    out.push(row(condition, a_rst, method, &runs, &reference));
                }
            }
        }
    }
    out
}

/// A number with `decimals` decimals, or `—` when absent or not finite.
pub fn num(x: Option<f64>, decimals: usize) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => "—".into(),
    }
}

/// The compact Markdown table `trainer neuro-pi` prints: per method (in the order of `rows`)
/// and `a_rst` of the training condition, the speeds meeting `a_rst`, the worst
/// `a_v,max / a_rst` and the mean `Ki`.
pub fn training_table(rows: &[NeuroPiRow]) -> String {
    let methods = methods(rows);
    let mut summary: Vec<BenchmarkRow> = summarise(rows)
        .into_iter()
        .filter(|b| b.condition == Condition::Training)
        .collect();
    let rank = |b: &BenchmarkRow| methods.iter().position(|m| *m == b.method);
    summary.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.a_rst.total_cmp(&b.a_rst)));
    let mut out = String::from(
        "| method | a_rst (m/s^2) | speeds meeting a_rst | worst a_v,max/a_rst | mean Ki |\n\
         |---|---|---|---|---|\n",
    );
    for b in summary {
        out.push_str(&format!(
            "| {} | {:.2} | {}/{} | {} | {} |\n",
            b.method,
            b.a_rst,
            b.n_met,
            b.n_runs,
            num(b.worst_ratio, 2),
            num(b.mean_ki, 2)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::Status;

    fn run(method: &str, a_rst: f64, a_v: f64, ki: f64, status: Status) -> NeuroPiRow {
        NeuroPiRow {
            ki,
            status,
            ..NeuroPiRow::example(method, a_rst, a_v)
        }
    }

    #[test]
    fn summary_counts_met_runs_and_ratios_over_ok_runs_only() {
        let rows = vec![
            run("b", 0.1, 0.05, 1.0, Status::Ok),
            run("b", 0.1, 0.15, 3.0, Status::Ok),
            run("b", 0.1, 9.0, 5.0, Status::LevitationLost),
            run("a", 0.1, 0.01, 2.0, Status::Ok),
            run("a", 0.07, 0.01, 2.0, Status::Ok),
        ];
        let s = summarise(&rows);
        let b = s.iter().find(|r| r.method == "b").unwrap();
        assert_eq!((b.n_runs, b.n_met, b.non_ok), (3, 1, 1));
        assert!((b.worst_ratio.unwrap() - 1.5).abs() < 1e-12);
        assert!((b.mean_ratio.unwrap() - 1.0).abs() < 1e-12);
        assert!((b.mean_ki.unwrap() - 3.0).abs() < 1e-12);
        // The off-set a_rst 0.07 sorts between the standard ones.
        assert_eq!(a_rst_values(&rows)[1], 0.07);
        let table = training_table(&rows);
        let lines: Vec<&str> = table.lines().skip(2).collect();
        assert_eq!(
            lines,
            [
                "| b | 0.10 | 1/3 | 1.50 | 3.00 |",
                "| a | 0.07 | 1/1 | 0.14 | 2.00 |",
                "| a | 0.10 | 1/1 | 0.10 | 2.00 |"
            ]
        );
    }

    #[test]
    fn effort_is_paired_with_the_largest_constant_gain_on_the_same_case() {
        let with =
            |method: &str, speed: f64, a_v: f64, energy: f64, seed: Option<u64>| NeuroPiRow {
                speed_kmh: speed,
                energy_j: Some(energy),
                train_seed: seed,
                ..run(method, 0.1, a_v, 1.0, Status::Ok)
            };
        let rows = vec![
            with(CONSTANT_HIGH, 100.0, 0.05, 100.0, None),
            with(CONSTANT_HIGH, 200.0, 0.05, 200.0, None),
            // seed 0: meets at both, 10 % less energy at 100 km/h, 10 % more at 200 km/h
            with("rl", 100.0, 0.05, 90.0, Some(0)),
            with("rl", 200.0, 0.05, 220.0, Some(0)),
            // seed 1: meets at 100 km/h only, with 20 % less energy at both
            with("rl", 100.0, 0.09, 80.0, Some(1)),
            with("rl", 200.0, 0.30, 160.0, Some(1)),
            // a lost passage: its energy is left out, it never meets
            NeuroPiRow {
                status: Status::LevitationLost,
                ..with("rl", 300.0, 0.01, 1.0, Some(1))
            },
        ];
        let s = summarise(&rows);
        let high = s.iter().find(|r| r.method == CONSTANT_HIGH).unwrap();
        assert_eq!(high.energy_vs_high, Some(0.0));
        assert_eq!((high.share_met_below_high, high.seeds), (0.0, 1));
        assert_eq!(high.share_met_range, None);
        let rl = s.iter().find(|r| r.method == "rl").unwrap();
        assert_eq!((rl.n_runs, rl.n_met, rl.seeds, rl.non_ok), (5, 3, 2, 1));
        assert_eq!(rl.share_met_range, Some((1.0 / 3.0, 1.0)));
        // (0.9 + 1.1 + 0.8 + 0.8) / 4 - 1 = -0.1
        assert!((rl.energy_vs_high.unwrap() + 0.1).abs() < 1e-12);
        // met with less energy: seed 0 at 100 km/h, seed 1 at 100 km/h
        assert_eq!(rl.share_met_below_high, 0.4);
        assert_eq!(rl.mean_energy_j, Some(137.5));
    }
}
