//! The neuro-PI benchmark summary, computed once for `trainer neuro-pi` (its stdout table)
//! and `trainer report` (its benchmark tables): per condition, `a_rst` and method, how many
//! runs meet `a_rst`, the worst and mean `a_v,max / a_rst` and the mean `Ki`.

use serde::Serialize;

use crate::defaults::A_RST;
use crate::results::{Condition, NeuroPiRow};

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
    /// Runs with status `ok` and `a_v_max <= a_rst`.
    pub n_met: usize,
    /// `n_met / n_runs` (0 when there are no runs).
    pub share_met: f64,
    /// Largest `a_v_max / a_rst` over the `ok` runs (`None` without an `ok` run).
    pub worst_ratio: Option<f64>,
    /// Mean `a_v_max / a_rst` over the `ok` runs.
    pub mean_ratio: Option<f64>,
    /// Mean `Ki` (V m/A/s) over all runs with a finite `Ki` (the control effort).
    pub mean_ki: Option<f64>,
    /// Runs whose status is not `ok` (`levitation_lost`, `not_converged`, ...).
    pub non_ok: usize,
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

fn row(condition: Condition, a_rst: f64, method: &str, runs: &[&NeuroPiRow]) -> BenchmarkRow {
    let ok: Vec<&&NeuroPiRow> = runs.iter().filter(|r| r.is_ok()).collect();
    let n_met = ok.iter().filter(|r| r.a_v_max <= a_rst).count();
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
    BenchmarkRow {
        condition,
        a_rst,
        method: method.to_string(),
        n_runs: runs.len(),
        n_met,
        share_met: if runs.is_empty() {
            0.0
        } else {
            n_met as f64 / runs.len() as f64
        },
        worst_ratio: max(ratios.iter().copied()),
        mean_ratio: mean(&ratios),
        mean_ki: mean(&kis),
        non_ok: runs.len() - ok.len(),
    }
}

/// The benchmark rows of `rows`, by condition, then `a_rst`, then method (first-appearance
/// order); combinations without runs are left out.
pub fn summarise(rows: &[NeuroPiRow]) -> Vec<BenchmarkRow> {
    let methods = methods(rows);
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
                    out.push(row(condition, a_rst, method, &runs));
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
            method: method.into(),
            condition: Condition::Training,
            a_rst,
            speed_kmh: 300.0,
            kp: 0.2,
            ki,
            a_v_max: a_v,
            a_g_max: 1.0,
            status,
            seed: None,
            energy_j: None,
            v_rms_dev: None,
            saturated_fraction: None,
            gap_min_ratio: None,
            sperling_wz: None,
            iso2631_awk_rms: None,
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
}
