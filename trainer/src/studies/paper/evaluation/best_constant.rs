//! The strongest simple baseline: the best constant PI pair of the RL action box, found by
//! search for each condition and `a_rst`.
//!
//! The box is the `gains` action of Maglev-v0, the PI laws' gain vector
//! (`maglev_env::control::gains::PI_GAINS`): Ki in
//! [0.25, 10] V m/A/s on a log scale and zeta in [0.2, 1], Kp = 2 zeta sqrt(Gamma0 Ki)
//! (Eq. 10). Every pair of a [`BOX_KIS`] x [`BOX_ZETAS`] grid over it runs on every case
//! (`results/paper/constant_box.csv`); for a condition and an `a_rst` the best pair is the one that
//! meets `a_rst` at the most cases, then has the fewest runs that were not ok, then the least
//! mean energy. It is chosen on the cases it is scored on, so it is tuned in hindsight (the
//! report says so): a learned method is worth something only where it beats it.

use crate::studies::paper::evaluation::benchmark::same_a_rst;
use crate::studies::paper::evaluation::neuro_pi::Method;
use crate::studies::paper::nn::KpRule;
use maglev_env::benchmark::{Case, Condition, NeuroPiRow};
use maglev_env::control::gains::PI_GAINS;

/// The Ki range (V m/A/s) of the box: the PI gain vector's (the RL `gains` box).
pub const KI_RANGE: (f64, f64) = (PI_GAINS[0].low, PI_GAINS[0].high);
/// The zeta range of the box: the PI gain vector's.
const ZETA_RANGE: (f64, f64) = (PI_GAINS[1].low, PI_GAINS[1].high);

/// Grid points in Ki over [`KI_RANGE`], log-spaced (Ki = 0.25 * 40^(j/8)).
pub const BOX_KIS: usize = 9;
/// Grid points in zeta over [`ZETA_RANGE`], evenly spaced.
pub const BOX_ZETAS: usize = 5;
/// Method name of the best constant pair in `neuro_pi.csv`.
pub const BEST_CONSTANT: &str = "best-constant";

/// The (Ki, zeta) pairs of the box grid, Ki outer, both ascending.
pub fn box_pairs() -> Vec<(f64, f64)> {
    let (k0, k1) = KI_RANGE;
    let (z0, z1) = ZETA_RANGE;
    let mut out = Vec::with_capacity(BOX_KIS * BOX_ZETAS);
    for j in 0..BOX_KIS {
        let s = j as f64 / (BOX_KIS - 1) as f64;
        let ki = (k0.ln() + s * (k1.ln() - k0.ln())).exp();
        for l in 0..BOX_ZETAS {
            let zeta = z0 + (z1 - z0) * l as f64 / (BOX_ZETAS - 1) as f64;
            out.push((ki, zeta));
        }
    }
    out
}

/// The method name of one box pair, e.g. `constant ki=2.5 zeta=0.6`.
pub fn pair_name(ki: f64, zeta: f64) -> String {
    format!("constant ki={ki:.4} zeta={zeta:.2}")
}

/// The box grid as constant-PI methods (Kp from zeta with the configuration's Gamma0).
pub fn box_methods(gamma0: f64) -> Vec<(String, Method<'static>)> {
    box_pairs()
        .into_iter()
        .map(|(ki, zeta)| {
            let kp = KpRule { zeta, gamma0 }.kp(ki);
            (pair_name(ki, zeta), Method::Constant(kp, ki))
        })
        .collect()
}

/// How well one pair does on one condition and `a_rst`: larger is better.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
struct Score {
    met: usize,
    /// minus the runs that were not ok
    ok: isize,
    /// minus the mean energy (J)
    thrift: f64,
}

fn score(runs: &[&NeuroPiRow], a_rst: f64) -> Score {
    let energy: Vec<f64> = runs.iter().filter_map(|r| r.energy_j).collect();
    Score {
        met: runs.iter().filter(|r| r.meets(a_rst)).count(),
        ok: -(runs.iter().filter(|r| !r.is_ok()).count() as isize),
        thrift: if energy.len() == runs.len() && !energy.is_empty() {
            -energy.iter().sum::<f64>() / energy.len() as f64
        } else {
            f64::NEG_INFINITY
        },
    }
}

/// The rows of the best box pair for each condition of `cases` and each of `a_rst`, named
/// [`BEST_CONSTANT`], from the box rows (`a_rst`-free, one per pair and case).
pub fn best_constant(box_rows: &[NeuroPiRow], a_rst: &[f64]) -> Vec<NeuroPiRow> {
    let mut names: Vec<&str> = Vec::new();
    for r in box_rows {
        if !names.contains(&r.method.as_str()) {
            names.push(&r.method);
        }
    }
    let mut out = Vec::new();
    for condition in Condition::ALL {
        let here: Vec<&NeuroPiRow> = box_rows
            .iter()
            .filter(|r| r.condition == condition)
            .collect();
        if here.is_empty() {
            continue;
        }
        for &target in a_rst {
            let mut best: Option<(Score, &str)> = None;
            for name in &names {
                let runs: Vec<&NeuroPiRow> =
                    here.iter().copied().filter(|r| r.method == *name).collect();
                let s = score(&runs, target);
                // Strictly better only: the first (smallest Ki, zeta) pair wins ties.
                if !matches!(best, Some((b, _)) if s <= b) {
                    best = Some((s, name));
                }
            }
            let Some((_, name)) = best else { continue };
            out.extend(
                here.iter()
                    .filter(|r| r.method == name)
                    .map(|r| NeuroPiRow {
                        method: BEST_CONSTANT.to_string(),
                        a_rst: target,
                        ..(*r).clone()
                    }),
            );
        }
    }
    out
}

/// The box pair with the smallest `a_v,max` among the ok runs of `condition` at `speed_kmh`
/// (the best constant gain of the grid at one speed), as its row.
pub fn best_at_speed(
    box_rows: &[NeuroPiRow],
    condition: Condition,
    speed_kmh: f64,
) -> Option<&NeuroPiRow> {
    box_rows
        .iter()
        .filter(|r| r.condition == condition && r.is_ok() && same_a_rst(r.speed_kmh, speed_kmh))
        .min_by(|a, b| a.a_v_max.total_cmp(&b.a_v_max))
}

/// The cases' box rows: every box pair on every case (one passage each).
pub fn run_box(
    base: &maglev_env::Params,
    cases: &[Case],
) -> Result<Vec<NeuroPiRow>, maglev_env::ConfigError> {
    let methods = box_methods(base.gamma0_inductance());
    crate::studies::paper::evaluation::neuro_pi::evaluate(base, cases, &methods, &[f64::NAN])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::Status;

    fn row(method: &str, speed: f64, a_v: f64, energy: f64, status: Status) -> NeuroPiRow {
        NeuroPiRow {
            speed_kmh: speed,
            status,
            energy_j: Some(energy),
            ..NeuroPiRow::example(method, f64::NAN, a_v)
        }
    }

    #[test]
    fn the_box_spans_the_action_ranges() {
        let pairs = box_pairs();
        assert_eq!(pairs.len(), BOX_KIS * BOX_ZETAS);
        assert_eq!(pairs[0], (KI_RANGE.0, ZETA_RANGE.0));
        let (ki, zeta) = pairs[pairs.len() - 1];
        assert!((ki - KI_RANGE.1).abs() < 1e-12 && (zeta - ZETA_RANGE.1).abs() < 1e-12);
        // Ki = 0.25 * 40^(1/2) at the middle of the log grid.
        assert!((pairs[4 * BOX_ZETAS].0 - 0.25 * 40f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn best_pair_meets_most_then_is_ok_more_then_spends_least() {
        let ok = Status::Ok;
        let rows = vec![
            // a: meets at 1 of 2
            row("a", 100.0, 0.05, 10.0, ok),
            row("a", 200.0, 0.20, 10.0, ok),
            // b: meets at 2 of 2, more energy
            row("b", 100.0, 0.05, 12.0, ok),
            row("b", 200.0, 0.08, 12.0, ok),
            // c: meets at 2 of 2, less energy than b
            row("c", 100.0, 0.06, 11.0, ok),
            row("c", 200.0, 0.09, 11.0, ok),
            // d: meets at 2, least energy, but one run lost (it cannot meet there)
            row("d", 100.0, 0.01, 1.0, ok),
            row("d", 200.0, 0.01, 1.0, Status::LevitationLost),
        ];
        let best = best_constant(&rows, &[0.1, 0.5]);
        let names: Vec<(f64, f64)> = best.iter().map(|r| (r.a_rst, r.a_v_max)).collect();
        // a_rst 0.1: b and c meet both, c with less energy. 0.5: a, b and c meet both and
        // a spends least (d's lost run cannot meet).
        assert_eq!(names, [(0.1, 0.06), (0.1, 0.09), (0.5, 0.05), (0.5, 0.20)]);
        assert!(best.iter().all(|r| r.method == BEST_CONSTANT));
        // d's 0.01 at 200 km/h lost levitation: b's 0.08 is the best ok run there.
        let b = best_at_speed(&rows, Condition::Training, 200.0).unwrap();
        assert_eq!((b.method.as_str(), b.a_v_max), ("b", 0.08));
        let b = best_at_speed(&rows, Condition::Training, 100.0).unwrap();
        assert_eq!((b.method.as_str(), b.a_v_max), ("d", 0.01));
        assert!(best_at_speed(&rows, Condition::Irregular, 200.0).is_none());
    }
}
