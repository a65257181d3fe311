//! Prediction quality: the correlation coefficient of Eq. 27, RMSE, and the two evaluation
//! protocols.
//!
//! - [`Protocol::Paper`]: train on all `ok` rows and test on a seeded random subset of them
//!   (the paper: 1020 of 2040). Test rows are seen in training, so this measures fit only.
//! - [`Protocol::Honest`]: hold out whole speeds (every `speed_every`-th grid speed) and whole
//!   gains (every `ki_every`-th grid `Ki`); train on rows with neither, test on rows with a
//!   held-out speed or gain.

use std::time::Instant;

use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::data::{ok_rows, NnError};
use super::GainModel;
use crate::results::{DatabaseRow, ModelKind, PredictionRow, ProtocolName, ProtocolReport};

/// Correlation coefficient of Eq. 27,
/// `rho = sum (T_i - T̄)(P_i - P̄) / ((n - 1) sigma_T sigma_P)` with sample standard deviations.
///
/// Returns 0 when either series has zero spread or fewer than two points; rounding is
/// clamped to `[-1, 1]`.
pub fn correlation(targets: &[f64], predictions: &[f64]) -> f64 {
    let n = targets.len().min(predictions.len());
    if n < 2 {
        return 0.0;
    }
    let (t, p) = (&targets[..n], &predictions[..n]);
    let mean = |x: &[f64]| x.iter().sum::<f64>() / n as f64;
    let (mt, mp) = (mean(t), mean(p));
    let std = |x: &[f64], m: f64| {
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    };
    let (st, sp) = (std(t, mt), std(p, mp));
    if st == 0.0 || sp == 0.0 {
        return 0.0;
    }
    let cov: f64 = t.iter().zip(p).map(|(a, b)| (a - mt) * (b - mp)).sum();
    (cov / ((n - 1) as f64 * st * sp)).clamp(-1.0, 1.0)
}

/// Root-mean-square error between `targets` and `predictions` (0 for empty input).
pub fn rmse(targets: &[f64], predictions: &[f64]) -> f64 {
    let n = targets.len().min(predictions.len());
    if n == 0 {
        return 0.0;
    }
    (targets
        .iter()
        .zip(predictions)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt()
}

/// Scores of a gain model on a set of test rows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Eq. 27 correlation of predicted vs target `Kp`.
    pub rho_kp: f64,
    /// Eq. 27 correlation of predicted vs target `Ki`.
    pub rho_ki: f64,
    /// RMSE of `Kp`.
    pub rmse_kp: f64,
    /// RMSE of `Ki`.
    pub rmse_ki: f64,
}

/// The model inputs `[v, a_v_max, a_g_max]` of `rows`.
pub fn inputs(rows: &[DatabaseRow]) -> Vec<[f64; 3]> {
    rows.iter()
        .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
        .collect()
}

/// The gains `(Kp, Ki)` `model` predicts for each of `test` (one batched forward pass).
pub fn predict(model: &dyn GainModel, test: &[DatabaseRow]) -> Vec<(f64, f64)> {
    model.predict_batch(&inputs(test))
}

/// Score the predictions `pred` of `test` rows (in order) against their targets `(Kp, Ki)`.
pub fn scores(test: &[DatabaseRow], pred: &[(f64, f64)]) -> Scores {
    let (pk, pi): (Vec<f64>, Vec<f64>) = pred.iter().copied().unzip();
    let tk: Vec<f64> = test.iter().map(|r| r.kp).collect();
    let ti: Vec<f64> = test.iter().map(|r| r.ki).collect();
    Scores {
        rho_kp: correlation(&tk, &pk),
        rho_ki: correlation(&ti, &pi),
        rmse_kp: rmse(&tk, &pk),
        rmse_ki: rmse(&ti, &pi),
    }
}

/// Score `model` on `test` rows: inputs `(v, a_v_max, a_g_max)`, targets `(Kp, Ki)`.
pub fn evaluate(model: &dyn GainModel, test: &[DatabaseRow]) -> Scores {
    scores(test, &predict(model, test))
}

/// How to split a database into training and test rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Protocol {
    /// The paper's: train on all `ok` rows, test on `n_test` of them drawn with `seed`.
    Paper {
        /// Test rows (paper: 1020); capped at the number of `ok` rows.
        n_test: usize,
        /// Seed of the draw.
        seed: u64,
    },
    /// Hold out whole speeds and whole gains.
    Honest {
        /// Every `speed_every`-th distinct speed (counting from the `speed_every / 2`-th, so
        /// the end points stay in training) is held out.
        speed_every: usize,
        /// Every `ki_every`-th distinct `Ki`, likewise.
        ki_every: usize,
    },
}

impl Protocol {
    /// The paper's protocol: 1020 test rows, seed 7.
    pub fn paper() -> Self {
        Protocol::Paper {
            n_test: 1020,
            seed: 7,
        }
    }

    /// The honest protocol holding out every 5th speed and every 5th `Ki`.
    pub fn honest() -> Self {
        Protocol::Honest {
            speed_every: 5,
            ki_every: 5,
        }
    }

    /// The protocol's name.
    pub fn name(&self) -> ProtocolName {
        match self {
            Protocol::Paper { .. } => ProtocolName::Paper,
            Protocol::Honest { .. } => ProtocolName::Honest,
        }
    }
}

/// Training and test rows of a protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// Rows to train on.
    pub train: Vec<DatabaseRow>,
    /// Rows to test on.
    pub test: Vec<DatabaseRow>,
}

/// Distinct values of `values`, sorted (exact float equality).
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn held_out(values: &[f64], every: usize) -> Vec<f64> {
    if every == 0 {
        return Vec::new();
    }
    values
        .iter()
        .enumerate()
        .filter(|(i, _)| i % every == every / 2)
        .map(|(_, v)| *v)
        .collect()
}

/// Split the `ok` rows of `rows` according to `protocol`.
pub fn split(rows: &[DatabaseRow], protocol: &Protocol) -> Split {
    let ok = ok_rows(rows);
    match *protocol {
        Protocol::Paper { n_test, seed } => {
            let mut idx: Vec<usize> = (0..ok.len()).collect();
            idx.shuffle(&mut super::rng(seed));
            idx.truncate(n_test.min(ok.len()));
            idx.sort_unstable();
            let test = idx.iter().map(|&i| ok[i].clone()).collect();
            Split { train: ok, test }
        }
        Protocol::Honest {
            speed_every,
            ki_every,
        } => {
            let speeds = held_out(&distinct(ok.iter().map(|r| r.speed_kmh)), speed_every);
            let kis = held_out(&distinct(ok.iter().map(|r| r.ki)), ki_every);
            let (test, train) = ok
                .into_iter()
                .partition(|r| speeds.contains(&r.speed_kmh) || kis.contains(&r.ki));
            Split { train, test }
        }
    }
}

/// A protocol run: its scores and, per test row in split order, the row and the gains the
/// model trained on the protocol's training rows predicted for it (the data of Fig. 12).
#[derive(Debug, Clone, PartialEq)]
pub struct ProtocolRun {
    /// The scores, computed from [`ProtocolRun::predictions`].
    pub report: ProtocolReport,
    /// The protocol's test rows (inputs and target gains), in [`split`] order.
    pub test: Vec<DatabaseRow>,
    /// The predicted gains `(Kp, Ki)` of each test row.
    pub predictions: Vec<(f64, f64)>,
}

impl ProtocolRun {
    /// The rows of `results/paper/fig12_predictions.csv` for this run of model `kind`: one per test
    /// row, in split order.
    pub fn prediction_rows(&self, kind: ModelKind) -> Vec<PredictionRow> {
        self.test
            .iter()
            .zip(&self.predictions)
            .map(|(r, &(kp, ki))| PredictionRow {
                model: kind,
                protocol: self.report.protocol,
                speed_kmh: r.speed_kmh,
                a_v_max: r.a_v_max,
                a_g_max: r.a_g_max,
                kp_target: r.kp,
                ki_target: r.ki,
                kp_pred: kp,
                ki_pred: ki,
            })
            .collect()
    }
}

/// Split `rows` by `protocol`, train a model with `train` on the training rows (timed) and
/// score it on the test rows.
pub fn run_protocol<F>(
    rows: &[DatabaseRow],
    protocol: &Protocol,
    train: F,
) -> Result<ProtocolReport, NnError>
where
    F: FnOnce(&[DatabaseRow]) -> Result<Box<dyn GainModel>, NnError>,
{
    run_protocol_predicting(rows, protocol, train).map(|run| run.report)
}

/// [`run_protocol`], also returning the test rows and the model's predictions for them.
pub fn run_protocol_predicting<F>(
    rows: &[DatabaseRow],
    protocol: &Protocol,
    train: F,
) -> Result<ProtocolRun, NnError>
where
    F: FnOnce(&[DatabaseRow]) -> Result<Box<dyn GainModel>, NnError>,
{
    let split = split(rows, protocol);
    if split.test.is_empty() || split.train.is_empty() {
        return Err(NnError::InvalidInput(format!(
            "protocol {} leaves {} training and {} test rows",
            protocol.name().as_str(),
            split.train.len(),
            split.test.len()
        )));
    }
    let start = Instant::now();
    let model = train(&split.train)?;
    let train_seconds = start.elapsed().as_secs_f64();
    let predictions = predict(model.as_ref(), &split.test);
    let scores = scores(&split.test, &predictions);
    let report = ProtocolReport {
        protocol: protocol.name(),
        model: model.name().into(),
        rho_kp: scores.rho_kp,
        rho_ki: scores.rho_ki,
        rmse_kp: scores.rmse_kp,
        rmse_ki: scores.rmse_ki,
        n_train: split.train.len(),
        n_test: split.test.len(),
        train_seconds,
    };
    Ok(ProtocolRun {
        report,
        test: split.test,
        predictions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::paper::nn::{grid, synthetic_database};

    /// The Eq. 27 correlation of Ki that every model must reach on the synthetic grid under
    /// either protocol (measured: 0.9996-1.0 on the paper's, 0.9991-0.9998 on the honest one).
    const RHO_KI: f64 = 0.995;

    #[test]
    fn correlation_of_identical_is_one_and_of_reversed_is_minus_one() {
        let a = [0.1, 0.5, 0.2, 0.9, 1.3];
        assert!((correlation(&a, &a) - 1.0).abs() < 1e-12);
        // A sorted series against its reverse (a linear reversal) is exactly -1.
        let lin = [1.0, 2.0, 3.0, 4.0, 5.0];
        let rev: Vec<f64> = lin.iter().rev().copied().collect();
        assert!((correlation(&lin, &rev) + 1.0).abs() < 1e-12);
        let neg: Vec<f64> = a.iter().map(|x| -x).collect();
        assert!((correlation(&a, &neg) + 1.0).abs() < 1e-12);
        assert_eq!(correlation(&a, &[1.0; 5]), 0.0);
        assert_eq!(rmse(&a, &a), 0.0);
        assert!((rmse(&[0.0, 0.0], &[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn protocols_split_as_documented() {
        let (speeds, kis) = grid(10.0, 0.25);
        let rows = synthetic_database(&speeds, &kis);
        let s = split(&rows, &Protocol::paper());
        assert_eq!((s.train.len(), s.test.len()), (2040, 1020));
        assert_eq!(s, split(&rows, &Protocol::paper()));
        let s = split(&rows, &Protocol::honest());
        // 51 speeds -> 10 held out (indices 2, 7, ..., 47); 40 Ki -> 8 held out.
        assert_eq!(s.train.len(), 41 * 32);
        assert_eq!(s.test.len(), 2040 - 41 * 32);
        let held: Vec<f64> = s.test.iter().map(|r| r.speed_kmh).collect();
        assert!(!s.train.iter().any(|r| r.speed_kmh == 120.0 || r.ki == 0.75));
        assert!(held.contains(&120.0));
    }

    #[test]
    fn run_protocol_reports_sizes_and_scores() {
        struct Oracle;
        impl GainModel for Oracle {
            fn name(&self) -> &str {
                "oracle"
            }
            fn predict_gains(&self, v: f64, a_v: f64, _a_g: f64) -> (f64, f64) {
                // invert the synthetic a_v = 0.5/(1+ki) * peak(v)
                let peak = 1.0 + 0.5 * (-((v - 360.0) / 30.0f64).powi(2)).exp();
                let ki = 0.5 * peak / a_v - 1.0;
                (crate::studies::paper::nn::KpRule::paper().kp(ki), ki)
            }
        }
        let (speeds, kis) = grid(50.0, 1.0);
        let rows = synthetic_database(&speeds, &kis);
        let report = run_protocol(&rows, &Protocol::honest(), |_| Ok(Box::new(Oracle))).unwrap();
        assert_eq!(report.model, "oracle");
        assert!(
            report.rho_ki > 0.999999 && report.rmse_ki < 1e-9,
            "{report:?}"
        );
        assert_eq!(report.n_train + report.n_test, rows.len());
    }

    /// Both protocols for every model on the 2040-row synthetic paper grid: each report
    /// counts every `ok` row once (train + test), scores finite correlations in [-1, 1] and a
    /// finite RMSE, every model and the database baseline learn Ki well (the synthetic a_v
    /// inverts exactly), and the paper's protocol (whose test rows were seen in training) never
    /// scores a model's Ki worse than the honest one, which tests on held-out speeds and gains.
    /// `cargo test --release -p maglev-trainer --lib nn::metrics -- --ignored --nocapture`
    #[test]
    #[ignore = "slow: trains three models and the baseline under both protocols on 2040 rows"]
    fn both_protocols_for_all_models_on_the_paper_grid() {
        use crate::studies::paper::evaluation::baseline::DatabaseBaseline;
        use crate::studies::paper::nn::bpn::{Bpn, BpnConfig};
        use crate::studies::paper::nn::mlp::{Mlp, MlpConfig};
        use crate::studies::paper::nn::surrogate::{Surrogate, SurrogateConfig};
        let (speeds, kis) = grid(10.0, 0.25);
        let rows = synthetic_database(&speeds, &kis);
        let run = |protocol: &Protocol| -> Vec<ProtocolReport> {
            vec![
                run_protocol(&rows, protocol, |r| {
                    Ok(Box::new(Bpn::train(&BpnConfig::new(), r)?))
                }),
                run_protocol(&rows, protocol, |r| {
                    Ok(Box::new(Mlp::train(&MlpConfig::new(), r)?))
                }),
                run_protocol(&rows, protocol, |r| {
                    Ok(Box::new(Surrogate::train(&SurrogateConfig::new(), r)?))
                }),
                run_protocol(&rows, protocol, |r| {
                    Ok(Box::new(DatabaseBaseline::from_rows(r)?))
                }),
            ]
            .into_iter()
            .map(Result::unwrap)
            .collect()
        };
        let (paper, honest) = (run(&Protocol::paper()), run(&Protocol::honest()));
        for (p, h) in paper.iter().zip(&honest) {
            eprintln!("{}", serde_json::to_string(p).unwrap());
            eprintln!("{}", serde_json::to_string(h).unwrap());
            assert_eq!(p.model, h.model);
            for r in [p, h] {
                assert!(r.n_train > 0 && r.n_test > 0, "{r:?}");
                for rho in [r.rho_kp, r.rho_ki] {
                    assert!((-1.0..=1.0).contains(&rho), "{r:?}");
                }
                assert!(r.rmse_kp.is_finite() && r.rmse_ki.is_finite(), "{r:?}");
            }
            assert_eq!(h.n_train + h.n_test, rows.len(), "{h:?}");
            assert_eq!(p.n_train, rows.len(), "{p:?}");
            assert!(p.rho_ki > RHO_KI && h.rho_ki > RHO_KI, "{p:?} {h:?}");
            assert!(p.rho_ki >= h.rho_ki - 1e-9, "{}: {p:?} vs {h:?}", p.model);
        }
    }
}
