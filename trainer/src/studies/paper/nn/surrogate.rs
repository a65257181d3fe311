//! Inverse-by-forward-model gain selection.
//!
//! A forward MLP learns `log a_v_max = f(v, a_g_max, Ki)` (standardised inputs and target).
//! The gains for a prescribed acceleration `a_rst` are then the smallest `Ki` in
//! `[ki_min, ki_max]` with `f(v, a_g, Ki) <= a_rst`: the grid of [`SurrogateConfig::grid_points`]
//! values is scanned upward for the first point that meets `a_rst`, and the crossing is refined
//! by [`SurrogateConfig::bisection_steps`] bisections. If no grid point meets `a_rst`, `ki_max`
//! is returned with `met = false`. `Kp` follows the database's [`KpRule`].

use std::time::Instant;

use burn::config::Config;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use super::artifact::{Architecture, Normalisers, Trained};
use super::data::NnError;
use super::mlp::{fit_regression, MlpConfig, MlpNet};
use super::{GainChoice, KpRule};
use crate::results::DatabaseRow;
use crate::results::ModelKind;

/// Hyper-parameters of the forward surrogate and its inverse search.
#[derive(Config, Debug)]
pub struct SurrogateConfig {
    /// The forward MLP `(v, a_g_max, Ki) -> a_v_max` and its training.
    #[config(default = "MlpConfig::new()")]
    pub forward: MlpConfig,
    /// Learn `log a_v_max` (true) or `a_v_max` itself.
    #[config(default = true)]
    pub log_target: bool,
    /// Number of `Ki` grid points of the inverse search.
    #[config(default = 200)]
    pub grid_points: usize,
    /// Bisection refinements of the first crossing.
    #[config(default = 12)]
    pub bisection_steps: usize,
    /// The database's Kp rule, `Kp = 2 zeta sqrt(Gamma0 Ki)`.
    #[config(default = "KpRule::paper()")]
    pub kp_rule: KpRule,
    /// Lower end of the searched `Ki` range (V m/A/s); the data's smallest `Ki` when unset.
    pub ki_min: Option<f64>,
    /// Upper end of the searched `Ki` range (V m/A/s); the data's largest `Ki` when unset.
    pub ki_max: Option<f64>,
}

/// What training fits for the surrogate: the standardisers of `(v, a_g_max, Ki)` and of the
/// target (`log a_v_max` or `a_v_max`), and the searched `Ki` range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurrogateFitted {
    /// Input and target standardisers.
    pub norms: Normalisers,
    /// The searched `Ki` range `(ki_min, ki_max)` (V m/A/s).
    pub ki_range: (f64, f64),
}

/// The forward surrogate as an [`Architecture`].
#[derive(Debug)]
pub struct SurrogateArchitecture;

/// A trained (or loaded) forward surrogate.
pub type Surrogate = Trained<SurrogateArchitecture>;

impl Architecture for SurrogateArchitecture {
    const KIND: ModelKind = ModelKind::Surrogate;
    type Config = SurrogateConfig;
    type Fitted = SurrogateFitted;
    type Net = MlpNet;

    fn init(config: &SurrogateConfig, device: &Device) -> MlpNet {
        MlpNet::init(3, &config.forward.hidden, 1, config.forward.seed, device)
    }

    /// Train the forward model on the `ok` rows of `rows` (rows with `a_v_max <= 0` are
    /// skipped when learning the logarithm).
    fn fit(config: &SurrogateConfig, rows: &[DatabaseRow]) -> Result<Surrogate, NnError> {
        let start = Instant::now();
        let mut rows = super::training_rows(rows)?;
        if config.log_target {
            rows.retain(|r| r.a_v_max > 0.0);
            if rows.len() < 2 {
                return Err(NnError::InvalidInput(
                    "need at least 2 ok rows with a_v_max > 0 for a log target".into(),
                ));
            }
        }
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_g_max, r.ki])
            .collect();
        let targets: Vec<[f64; 1]> = rows
            .iter()
            .map(|r| {
                [if config.log_target {
                    r.a_v_max.ln()
                } else {
                    r.a_v_max
                }]
            })
            .collect();
        let ki_lo = rows.iter().map(|r| r.ki).fold(f64::INFINITY, f64::min);
        let ki_hi = rows.iter().map(|r| r.ki).fold(f64::NEG_INFINITY, f64::max);
        let (net, norms, fit) = fit_regression(&inputs, &targets, &config.forward)?;
        let fitted = SurrogateFitted {
            norms,
            ki_range: (
                config.ki_min.unwrap_or(ki_lo),
                config.ki_max.unwrap_or(ki_hi),
            ),
        };
        let report = fit.report(ModelKind::Surrogate, rows.len(), start);
        Ok(Trained::new(config.clone(), fitted, net, report))
    }

    /// `a_v` is the prescribed acceleration `a_rst`; the gains come from the inverse search.
    fn predict(model: &Surrogate, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        let queries: Vec<[f64; 3]> = inputs.iter().map(|&[v, a_v, a_g]| [v, a_g, a_v]).collect();
        model
            .inverse_batch(&queries)
            .into_iter()
            .map(|c| (c.kp, c.ki))
            .collect()
    }
}

impl Surrogate {
    /// The searched `Ki` range `(ki_min, ki_max)`.
    pub fn ki_range(&self) -> (f64, f64) {
        self.fitted().ki_range
    }

    /// Predicted `a_v_max` (m/s^2) for each `[speed_kmh, a_g_max, ki]`.
    pub fn predict_a_v_batch(&self, inputs: &[[f64; 3]]) -> Vec<f64> {
        let log_target = self.config().log_target;
        self.fitted()
            .norms
            .apply(inputs, self.device(), |x| self.net().forward(x))
            .iter()
            .map(|t| if log_target { t[0].exp() } else { t[0] })
            .collect()
    }

    /// Predicted `a_v_max` (m/s^2) at speed `speed_kmh`, guideway acceleration `a_g`, gain `ki`.
    pub fn predict_a_v(&self, speed_kmh: f64, a_g: f64, ki: f64) -> f64 {
        self.predict_a_v_batch(&[[speed_kmh, a_g, ki]])[0]
    }

    /// The smallest `Ki` whose predicted `a_v_max` meets `a_rst` at `(speed_kmh, a_g)`.
    pub fn inverse(&self, speed_kmh: f64, a_g: f64, a_rst: f64) -> GainChoice {
        self.inverse_batch(&[[speed_kmh, a_g, a_rst]])[0]
    }

    /// [`Surrogate::inverse`] for many `[speed_kmh, a_g, a_rst]` queries, batched.
    pub fn inverse_batch(&self, queries: &[[f64; 3]]) -> Vec<GainChoice> {
        let (ki_min, ki_max) = self.ki_range();
        let m = self.config().grid_points.max(2);
        let grid: Vec<f64> = (0..m)
            .map(|k| ki_min + (ki_max - ki_min) * k as f64 / (m - 1) as f64)
            .collect();
        let inputs: Vec<[f64; 3]> = queries
            .iter()
            .flat_map(|&[v, a_g, _]| grid.iter().map(move |&ki| [v, a_g, ki]))
            .collect();
        let a_v = self.predict_a_v_batch(&inputs);
        // (lo, hi) brackets of the first crossing, or None when the grid start already meets.
        let mut result: Vec<(f64, bool)> = Vec::with_capacity(queries.len());
        let mut brackets: Vec<(usize, f64, f64)> = Vec::new();
        for (q, &[_, _, a_rst]) in queries.iter().enumerate() {
            let row = &a_v[q * m..(q + 1) * m];
            match row.iter().position(|&a| a <= a_rst) {
                None => result.push((ki_max, false)),
                Some(0) => result.push((ki_min, true)),
                Some(k) => {
                    result.push((grid[k], true));
                    brackets.push((q, grid[k - 1], grid[k]));
                }
            }
        }
        for _ in 0..self.config().bisection_steps {
            if brackets.is_empty() {
                break;
            }
            let mids: Vec<[f64; 3]> = brackets
                .iter()
                .map(|&(q, lo, hi)| [queries[q][0], queries[q][1], 0.5 * (lo + hi)])
                .collect();
            let a_mid = self.predict_a_v_batch(&mids);
            for ((q, lo, hi), a) in brackets.iter_mut().zip(a_mid) {
                let mid = 0.5 * (*lo + *hi);
                if a <= queries[*q][2] {
                    *hi = mid;
                } else {
                    *lo = mid;
                }
            }
        }
        for (q, _, hi) in brackets {
            result[q].0 = hi;
        }
        result
            .into_iter()
            .map(|(ki, met)| GainChoice {
                kp: self.config().kp_rule.kp(ki),
                ki,
                met,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::paper::nn::{
        grid, synthetic_a_g, synthetic_a_v, synthetic_database, GainModel, NnError,
    };

    fn small_db() -> Vec<DatabaseRow> {
        let (speeds, kis) = grid(25.0, 0.5);
        synthetic_database(&speeds, &kis)
    }

    #[test]
    fn training_reduces_the_loss_and_the_inverse_recovers_ki() {
        let rows = small_db();
        let s = Surrogate::train(
            &SurrogateConfig::new().with_forward(MlpConfig::new().with_epochs(60)),
            &rows,
        )
        .unwrap();
        let report = s.report().unwrap();
        assert!(
            report.final_loss < 0.1 * report.initial_loss,
            "{} -> {}",
            report.initial_loss,
            report.final_loss
        );
        assert_eq!(s.ki_range(), (0.5, 10.0));
        // Known answer: the smallest Ki meeting a_rst = a_v(v, 4) is about 4.
        for v in [200.0, 360.0, 500.0] {
            let c = s.inverse(v, synthetic_a_g(v), synthetic_a_v(v, 4.0));
            assert!(c.met);
            assert!((c.ki - 4.0).abs() < 0.8, "v={v}: {c:?}");
            assert!((c.kp - KpRule::paper().kp(c.ki)).abs() < 1e-12);
        }
        // Unreachable target: largest Ki, not met; trivial target: smallest Ki.
        let c = s.inverse(360.0, synthetic_a_g(360.0), 1e-4);
        assert_eq!((c.ki, c.met), (10.0, false));
        let c = s.inverse(360.0, synthetic_a_g(360.0), 10.0);
        assert_eq!((c.ki, c.met), (0.5, true));
    }

    #[test]
    fn save_then_load_gives_identical_predictions() {
        let rows = small_db();
        let s = Surrogate::train(
            &SurrogateConfig::new().with_forward(MlpConfig::new().with_epochs(2)),
            &rows,
        )
        .unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        s.save(dir).unwrap();
        let loaded = Surrogate::load(dir).unwrap();
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        assert_eq!(s.predict_batch(&inputs), loaded.predict_batch(&inputs));
        assert!(matches!(
            crate::studies::paper::nn::mlp::Mlp::load(dir),
            Err(NnError::ModelMismatch { .. })
        ));
    }
}
