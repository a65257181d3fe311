//! Choices that know their risk (issue 33, `docs/studies.md` 2): a margin on the forward
//! surrogate's predicted gap excursion calibrated on the database by conformal prediction, and
//! the risk filter every learned chooser's choice passes through.
//!
//! - **The score** of a (case, setting) pair is s = e - ê: the excursion the passage reached,
//!   e = |h / h0 - 1| (clipped at 1.2, and 1.2 for a lost passage: [`target_excursion`]), less
//!   the surrogate's prediction ê for it.
//! - **Leave one seed out** (cross-conformal, the CV+ kind): for each database seed, a surrogate
//!   trained on the other seeds predicts every pair of that seed; the scores of all seeds
//!   together are the calibration set, so each score is of a seed its model never saw, as a
//!   hold-out seed is to the final surrogate (trained on every seed).
//! - **The margin** q is the ceil((n + 1)(1 - alpha))-th smallest of the n scores
//!   ([`conformal_quantile`]); for a new pair exchangeable with the calibration pairs,
//!   P(e <= ê + q) >= 1 - alpha. alpha = [`RISK_ALPHA`] = 0.001 was set before any run: the
//!   hold-out benchmark makes 528 choices a method (132 cases x 4 a_rst), so a miss rate of
//!   1e-3 per pair means about half a miss expected among them even if every choice sat at the
//!   margin (and a miss leaves the band only where ê + q was close to its edge).
//! - **Safe**: ê + q < 0.7, the band's half-width ([`GAP_BAND`]). The surrogate's target rule
//!   takes only safe settings; the filter ([`filter`]) keeps any chooser's choice that is safe
//!   and replaces one that is not by the safe setting nearest to it in the box's joint
//!   coordinates (the chooser's intent, made safe), or, with none safe, by the least predicted
//!   excursion.

use serde::Serialize;

use super::choice::Table;
use super::models::{target_excursion, Chooser, ChooserKind, Query};
use super::Setting;
use crate::defaults::TRAIN_SEED;
use crate::studies::paper::nn::NnError;
use maglev_env::outcome::GAP_BAND;

/// The miss rate alpha of the conformal margin per (case, setting) pair (set before any run:
/// module doc).
pub const RISK_ALPHA: f64 = 0.001;

/// The ceil((n + 1)(1 - alpha))-th smallest of the n `scores` (the split-conformal quantile
/// with its finite-sample correction); infinite when that rank exceeds n (too few scores for
/// alpha) or there are none. NaN scores count as infinite.
pub fn conformal_quantile(scores: &[f64], alpha: f64) -> f64 {
    let n = scores.len();
    let rank = ((n as f64 + 1.0) * (1.0 - alpha)).ceil() as usize;
    if n == 0 || rank > n || rank == 0 {
        return f64::INFINITY;
    }
    let mut sorted: Vec<f64> = scores
        .iter()
        .map(|&s| if s.is_nan() { f64::INFINITY } else { s })
        .collect();
    sorted.sort_by(f64::total_cmp);
    sorted[rank - 1]
}

/// The queries of a table's cases at one a_rst (the surrogate ignores a_rst).
pub fn queries(table: &Table, a_rst: f64) -> Vec<Query> {
    table
        .cases
        .iter()
        .zip(&table.features)
        .map(|(c, f)| Query {
            speed_kmh: c.speed_kmh,
            features: *f,
            a_rst,
        })
        .collect()
}

/// The scores s = e - ê of every (case, setting) pair of `table` under `surrogate`.
pub fn scores(surrogate: &Chooser, table: &Table) -> Vec<f64> {
    let pred = surrogate.forward(&queries(table, 0.0)).unwrap_or_default();
    let n = table.settings;
    (0..table.cases.len())
        .flat_map(|c| (0..n).map(move |s| (c, s)))
        .map(|(c, s)| match pred.get(c * n + s) {
            Some(p) => target_excursion(table.at(c, s)) - p[1],
            None => f64::INFINITY,
        })
        .collect()
}

/// One database seed left out of the calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedScores {
    /// The seed left out.
    pub seed: u64,
    /// Its (case, setting) pairs.
    pub pairs: usize,
    /// The 1 - alpha conformal quantile of its scores alone (fraction of h0).
    pub quantile: f64,
    /// The largest of its scores (fraction of h0).
    pub max_score: f64,
}

/// The calibrated margin and how it came about.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The database seeds calibrated on.
    pub seeds: Vec<u64>,
    /// The miss rate alpha per pair.
    pub alpha: f64,
    /// The margin q (fraction of h0).
    pub margin: f64,
    /// The calibration scores (pairs).
    pub scores: usize,
    /// Per seed left out.
    pub per_seed: Vec<SeedScores>,
}

/// The leave-one-seed-out conformal margin of the surrogate on the database `db` (module
/// doc): one surrogate per seed, trained on the others (`epochs` as the chooser's).
pub fn calibrate(
    db: &Table,
    gain_box: &[Setting],
    epochs: Option<usize>,
    alpha: f64,
) -> Result<Calibration, NnError> {
    let mut seeds: Vec<u64> = db.cases.iter().map(|c| c.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut all = Vec::new();
    let mut per_seed = Vec::new();
    if seeds.len() >= 2 {
        for &seed in &seeds {
            let rest = db.subset(|c| c.seed != seed);
            let left_out = db.subset(|c| c.seed == seed);
            let model = Chooser::train(
                ChooserKind::Surrogate,
                &rest,
                gain_box,
                &[],
                epochs,
                TRAIN_SEED,
            )?;
            let s = scores(&model, &left_out);
            per_seed.push(SeedScores {
                seed,
                pairs: s.len(),
                quantile: conformal_quantile(&s, alpha),
                max_score: s.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            });
            all.extend(s);
        }
    }
    Ok(Calibration {
        seeds,
        alpha,
        margin: conformal_quantile(&all, alpha),
        scores: all.len(),
        per_seed,
    })
}

/// Whether a predicted excursion `predicted` with `margin` stays inside the band.
pub fn safe(predicted: f64, margin: f64) -> bool {
    predicted + margin < GAP_BAND.half_width()
}

/// `chosen` (one setting per query) through the risk filter of the calibrated surrogate, given
/// its predictions `pred` for the same queries (query-major, [`Chooser::forward`]) and its
/// `margin`: kept where safe, else the nearest safe setting in joint coordinates, else the
/// least predicted excursion (module doc).
pub fn filter(
    pred: &[Vec<f64>],
    margin: f64,
    gain_box: &[Setting],
    chosen: &[usize],
) -> Vec<usize> {
    let n = gain_box.len();
    let coords: Vec<_> = gain_box.iter().map(Setting::coordinates).collect();
    chosen
        .iter()
        .enumerate()
        .map(|(i, &s)| match pred.get(i * n..(i + 1) * n) {
            Some(p) => replacement(p, &coords, s, margin),
            None => s,
        })
        .collect()
}

/// Per query of the predictions `pred` (query-major, `settings` per query), whether no
/// setting is predicted safe under `margin`: the cases a risk-aware choice flags before the
/// passage (where the filter can only take the least predicted excursion).
pub fn flags(pred: &[Vec<f64>], settings: usize, margin: f64) -> Vec<bool> {
    pred.chunks(settings.max(1))
        .map(|p| !p.iter().any(|p| safe(p[1], margin)))
        .collect()
}

/// [`flags`] of the calibrated `surrogate` on `queries`; all false for another chooser.
pub fn flagged(surrogate: &Chooser, queries: &[Query]) -> Vec<bool> {
    match surrogate.forward(queries) {
        Some(pred) => flags(&pred, pred.len() / queries.len().max(1), surrogate.margin()),
        None => vec![false; queries.len()],
    }
}

/// The filter's rule for one query: `s` if safe under `pred` (per setting: ln a_v, excursion,
/// ln v), else the safe setting nearest to it in `coords`, else the least excursion.
fn replacement(pred: &[Vec<f64>], coords: &[[f64; super::COORDINATES]], s: usize, m: f64) -> usize {
    if safe(pred[s][1], m) {
        return s;
    }
    let dist = |t: usize| -> f64 {
        coords[t]
            .iter()
            .zip(&coords[s])
            .map(|(a, b)| (a - b) * (a - b))
            .sum()
    };
    (0..pred.len())
        .filter(|&t| safe(pred[t][1], m))
        .min_by(|&a, &b| dist(a).total_cmp(&dist(b)))
        .or_else(|| (0..pred.len()).min_by(|&a, &b| pred[a][1].total_cmp(&pred[b][1])))
        .unwrap_or(s)
}

/// What a speed restriction would do on the flagged cases: for each flagged hold-out case, the
/// highest speed of the table below the case's, on the same rail (seed) and level, at which the
/// surrogate predicts some setting safe, and the surrogate's choice there (fed the features the
/// reference run measures at that speed). A railway's answer to a track it cannot trust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpeedRestriction {
    /// Flagged passages (cases x a_rst).
    pub flagged: usize,
    /// Of them, those with a lower speed predicted safe.
    pub restricted: usize,
    /// Of those, feasible at the restricted speed with the surrogate's choice there.
    pub feasible: usize,
    /// Mean speed given up over the restricted passages (km/h).
    pub mean_cut_kmh: f64,
}

/// The speed restriction of every case `surrogate` flags on `table`, at each of `a_rst`.
pub fn speed_restriction(surrogate: &Chooser, table: &Table, a_rst: &[f64]) -> SpeedRestriction {
    let flags = flagged(surrogate, &queries(table, 0.0));
    let mut out = SpeedRestriction {
        flagged: 0,
        restricted: 0,
        feasible: 0,
        mean_cut_kmh: 0.0,
    };
    let mut cut = 0.0;
    for (c, case) in table.cases.iter().enumerate() {
        if !flags[c] {
            continue;
        }
        // The same rail and level at a lower speed, highest first, not flagged.
        let lower = (0..table.cases.len())
            .filter(|&d| {
                let o = &table.cases[d];
                o.seed == case.seed && o.av_scale == case.av_scale && o.speed_kmh < case.speed_kmh
            })
            .filter(|&d| !flags[d])
            .max_by(|&a, &b| {
                table.cases[a]
                    .speed_kmh
                    .total_cmp(&table.cases[b].speed_kmh)
            });
        for &a in a_rst {
            out.flagged += 1;
            let Some(d) = lower else { continue };
            out.restricted += 1;
            cut += case.speed_kmh - table.cases[d].speed_kmh;
            let q = Query {
                speed_kmh: table.cases[d].speed_kmh,
                features: table.features[d],
                a_rst: a,
            };
            let s = surrogate.choose(&[q])[0];
            out.feasible += usize::from(table.at(d, s).is_feasible());
        }
    }
    out.mean_cut_kmh = if out.restricted == 0 {
        f64::NAN
    } else {
        cut / out.restricted as f64
    };
    out
}

/// How well the margin covered pairs it was not calibrated on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coverage {
    /// (case, setting) pairs.
    pub pairs: usize,
    /// Pairs whose excursion exceeded the prediction plus the margin (the misses).
    pub missed: usize,
    /// Pairs predicted safe.
    pub predicted_safe: usize,
    /// Of those, the pairs that were infeasible (left the band or lost levitation).
    pub safe_but_infeasible: usize,
    /// Infeasible pairs in all.
    pub infeasible: usize,
}

/// The coverage of the calibrated `surrogate` on the pairs of `table` (the hold-out seeds).
pub fn coverage(surrogate: &Chooser, table: &Table) -> Coverage {
    let pred = surrogate.forward(&queries(table, 0.0)).unwrap_or_default();
    let m = surrogate.margin();
    let mut c = Coverage {
        pairs: 0,
        missed: 0,
        predicted_safe: 0,
        safe_but_infeasible: 0,
        infeasible: 0,
    };
    for (i, p) in pred.iter().enumerate() {
        let o = table.at(i / table.settings, i % table.settings);
        c.pairs += 1;
        c.missed += usize::from(target_excursion(o) > p[1] + m);
        let feasible = o.is_feasible();
        c.infeasible += usize::from(!feasible);
        if safe(p[1], m) {
            c.predicted_safe += 1;
            c.safe_but_infeasible += usize::from(!feasible);
        }
    }
    c
}

/// One (case, setting) pair of a table under the calibrated surrogate (a row of
/// `graded_risk_pairs.csv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairRow {
    /// Irregularity seed.
    pub seed: u64,
    /// Track level (factor on Av).
    pub av_scale: f64,
    /// Speed (km/h).
    pub speed_kmh: f64,
    /// The setting's label.
    pub setting: String,
    /// The excursion e reached (fraction of h0; 1.2 for a lost passage).
    pub excursion: f64,
    /// The surrogate's prediction ê (fraction of h0).
    pub predicted: f64,
    /// Whether ê + q < the band's half-width.
    pub predicted_safe: bool,
    /// Whether the passage was feasible.
    pub feasible: bool,
}

/// Every (case, setting) pair of `table` under `surrogate`.
pub fn pairs(surrogate: &Chooser, table: &Table, gain_box: &[Setting]) -> Vec<PairRow> {
    let pred = surrogate.forward(&queries(table, 0.0)).unwrap_or_default();
    pred.iter()
        .enumerate()
        .map(|(i, p)| {
            let (c, s) = (i / table.settings, i % table.settings);
            let (case, o) = (&table.cases[c], table.at(c, s));
            PairRow {
                seed: case.seed,
                av_scale: case.av_scale,
                speed_kmh: case.speed_kmh,
                setting: gain_box[s].label(),
                excursion: target_excursion(o),
                predicted: p[1],
                predicted_safe: safe(p[1], surrogate.margin()),
                feasible: o.is_feasible(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_conformal_quantile_has_its_finite_sample_rank() {
        let s: Vec<f64> = (1..=99).map(f64::from).collect();
        // n = 99, alpha 0.1: rank ceil(100 * 0.9) = 90.
        assert_eq!(conformal_quantile(&s, 0.1), 90.0);
        // alpha 0.001 needs n >= 999: too few scores, no finite margin.
        assert_eq!(conformal_quantile(&s, 0.001), f64::INFINITY);
        assert_eq!(conformal_quantile(&[], 0.1), f64::INFINITY);
        // Order does not matter; NaN counts as the largest.
        let mut r = s.clone();
        r.reverse();
        r[0] = f64::NAN;
        assert_eq!(conformal_quantile(&r, 0.5), 50.0);
    }

    /// The guarantee itself: scores drawn i.i.d., the margin of one half covers a fresh half
    /// at 1 - alpha or better (beyond the binomial's spread: 4 sigma).
    #[test]
    fn the_margin_covers_fresh_scores_at_one_minus_alpha() {
        let mut x: u64 = 12345;
        let mut draw = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = ((x >> 11) as f64) / ((1u64 << 53) as f64);
            -u.max(1e-300).ln() // exponential: a long upper tail
        };
        let calib: Vec<f64> = (0..20_000).map(|_| draw()).collect();
        let fresh: Vec<f64> = (0..200_000).map(|_| draw()).collect();
        for alpha in [0.1, 0.01, 0.001] {
            let q = conformal_quantile(&calib, alpha);
            let miss = fresh.iter().filter(|&&s| s > q).count() as f64 / fresh.len() as f64;
            let sigma = (alpha * (1.0 - alpha) / 20_000.0).sqrt();
            assert!(miss <= alpha + 4.0 * sigma, "alpha {alpha}: missed {miss}");
            // Not vacuous: the margin is near the exponential's quantile -ln(alpha).
            assert!(
                (q - (-alpha.ln())).abs() < 0.25 * (-alpha.ln()),
                "alpha {alpha}: q {q}"
            );
        }
    }

    #[test]
    fn the_filter_keeps_safe_choices_and_moves_unsafe_ones_to_the_nearest_safe() {
        let b = super::super::gain_box();
        let coords: Vec<_> = b.iter().map(Setting::coordinates).collect();
        // Excursions: setting 0 unsafe (0.65 + 0.1 > 0.7), all others safe except 41.
        let mut pred: Vec<Vec<f64>> = (0..b.len()).map(|_| vec![0.0, 0.3, 0.0]).collect();
        pred[0][1] = 0.65;
        pred[41][1] = 0.61;
        assert_eq!(replacement(&pred, &coords, 5, 0.1), 5, "safe: kept");
        let r = replacement(&pred, &coords, 0, 0.1);
        assert_ne!(r, 0);
        let d = |t: usize| -> f64 {
            coords[t]
                .iter()
                .zip(&coords[0])
                .map(|(a, c)| (a - c) * (a - c))
                .sum()
        };
        assert!((1..41).all(|t| d(r) <= d(t)), "the nearest safe setting");
        // None safe: the least predicted excursion.
        let none: Vec<Vec<f64>> = (0..b.len())
            .map(|s| vec![0.0, 0.9 - 0.001 * s as f64, 0.0])
            .collect();
        assert_eq!(replacement(&none, &coords, 3, 0.1), b.len() - 1);
        // The margin decides: 0.65 is safe with 0.04.
        assert_eq!(replacement(&pred, &coords, 0, 0.04), 0);
    }

    /// Calibration end to end on a synthetic database whose excursion is a smooth function of
    /// the features and the setting plus i.i.d. noise (so pairs are exchangeable): four seeds
    /// left out in turn give the margin, and a fifth seed never seen is covered at 1 - alpha
    /// within the binomial's spread.
    #[test]
    fn the_leave_one_seed_out_margin_covers_a_new_seed() {
        use super::super::database::{Features, GradedCase, Outcome};
        use maglev_env::Status;
        let b = super::super::gain_box();
        let mut x: u64 = 99;
        let mut noise = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
        };
        let mut make = |seeds: &[u64]| {
            let mut t = Table {
                cases: Vec::new(),
                features: Vec::new(),
                settings: b.len(),
                outcomes: Vec::new(),
                texts: Vec::new(),
                interventions: Vec::new(),
                v_nominal: 20.0,
                limit: 0.6,
            };
            for &seed in seeds {
                for level in [0.1, 0.3, 1.0] {
                    for v in [100.0, 250.0, 400.0, 550.0] {
                        t.cases.push(GradedCase {
                            speed_kmh: v,
                            av_scale: level,
                            seed,
                        });
                        t.features.push(Features {
                            a_g_max: 0.1 * v / 100.0,
                            roughness_index: level,
                        });
                        for s in &b {
                            let c = s.coordinates();
                            let e = 0.05
                                + 0.3 * level * (0.5 + 0.5 * c[1] + 0.3 * c[4])
                                + 0.15 * level * v / 550.0
                                + 0.06 * noise();
                            t.outcomes.push(Outcome {
                                status: Status::Ok,
                                a_v_max: 0.01,
                                a_g_max: 0.1,
                                gap_min_ratio: 1.0 - e,
                                gap_max_ratio: 1.0 + 0.5 * e,
                                v_rms_dev: 1.0,
                                roughness_index: level,
                            });
                            t.texts.push(String::new());
                            t.interventions.push(0.0);
                        }
                    }
                }
            }
            t
        };
        let db = make(&[1, 2, 3, 4]);
        let fresh = make(&[5, 6]);
        let alpha = 0.05;
        let cal = calibrate(&db, &b, Some(40), alpha).unwrap();
        assert_eq!(cal.seeds, vec![1, 2, 3, 4]);
        assert_eq!(cal.per_seed.len(), 4);
        assert_eq!(cal.scores, db.outcomes.len());
        // The noise is uniform with half-width 0.03: a margin near it, not vacuous.
        assert!(
            cal.margin > 0.0 && cal.margin < 0.15,
            "margin {}",
            cal.margin
        );
        let model = Chooser::train(ChooserKind::Surrogate, &db, &b, &[], Some(40), TRAIN_SEED)
            .unwrap()
            .with_margin(cal.margin);
        let c = coverage(&model, &fresh);
        let miss = c.missed as f64 / c.pairs as f64;
        let sigma = (alpha * (1.0 - alpha) / c.pairs as f64).sqrt();
        assert!(
            miss <= alpha + 4.0 * sigma,
            "missed {miss} of a new seed at alpha {alpha}"
        );
        // Uncalibrated (infinite margin): nothing is safe, every case is flagged.
        let raw =
            Chooser::train(ChooserKind::Surrogate, &db, &b, &[], Some(40), TRAIN_SEED).unwrap();
        assert!(flagged(&raw, &queries(&fresh, 0.1)).iter().all(|&f| f));
        assert!(flagged(&model, &queries(&fresh, 0.1)).iter().all(|&f| !f));
        // A wide margin flags the fast cases of the roughest level; a restriction finds a
        // lower speed on the same rail and level that the surrogate trusts, and every pair of
        // this database keeps the band, so every restricted passage is feasible.
        let wide = model.with_margin(0.7 - 0.25);
        let r = speed_restriction(&wide, &fresh, &[0.1, 0.2]);
        assert!(r.flagged > 0 && r.restricted > 0, "{r:?}");
        assert_eq!(r.feasible, r.restricted, "{r:?}");
        assert!(r.mean_cut_kmh >= 150.0, "one grid step at least: {r:?}");
    }
}
