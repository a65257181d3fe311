//! Inverse-by-forward-model gain selection.
//!
//! A forward MLP learns `log a_v_max = f(v, a_g_max, Ki)` (standardised inputs and target).
//! The gains for a prescribed acceleration `a_rst` are then the smallest `Ki` in
//! `[ki_min, ki_max]` with `f(v, a_g, Ki) <= a_rst`: the grid of [`SurrogateConfig::grid_points`]
//! values is scanned upward for the first point that meets `a_rst`, and the crossing is refined
//! by [`SurrogateConfig::bisection_steps`] bisections. If no grid point meets `a_rst`, `ki_max`
//! is returned with `met = false`. `Kp = 2 zeta sqrt(Gamma0 Ki)`.

use std::path::Path;
use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::tensor::Device;

use super::data::{DatabaseRow, NnError, Normaliser, Scaling};
use super::mlp::{mse, train_regression, MlpNet, RegressionSettings};
use super::{GainChoice, GainModel, TrainReport};

/// The `kind` recorded in a surrogate folder's `config.json`.
pub const KIND: &str = "surrogate";

/// Hyper-parameters of the forward surrogate and its inverse search, plus the fitted
/// normalisers and `Ki` range.
#[derive(Config, Debug)]
pub struct SurrogateConfig {
    /// Model kind tag, always `surrogate`.
    #[config(default = "String::from(\"surrogate\")")]
    pub kind: String,
    /// Hidden layer widths of the forward MLP.
    #[config(default = "vec![64, 64]")]
    pub hidden: Vec<usize>,
    /// Adam learning rate.
    #[config(default = 3e-3)]
    pub learning_rate: f64,
    /// Mini-batch size.
    #[config(default = 64)]
    pub batch_size: usize,
    /// Passes over the data.
    #[config(default = 200)]
    pub epochs: usize,
    /// Seed of the initial weights and of the shuffling.
    #[config(default = 42)]
    pub seed: u64,
    /// Learn `log a_v_max` (true) or `a_v_max` itself.
    #[config(default = true)]
    pub log_target: bool,
    /// Number of `Ki` grid points of the inverse search.
    #[config(default = 200)]
    pub grid_points: usize,
    /// Bisection refinements of the first crossing.
    #[config(default = 12)]
    pub bisection_steps: usize,
    /// Damping ratio `zeta` of `Kp = 2 zeta sqrt(Gamma0 Ki)`.
    #[config(default = 0.4)]
    pub zeta: f64,
    /// `Gamma0` of `Kp = 2 zeta sqrt(Gamma0 Ki)`.
    #[config(default = 0.041)]
    pub gamma0: f64,
    /// Lower end of the searched `Ki` range; training sets it to the data's smallest `Ki`
    /// when unset.
    pub ki_min: Option<f64>,
    /// Upper end of the searched `Ki` range; training sets it to the data's largest `Ki`
    /// when unset.
    pub ki_max: Option<f64>,
    /// Input standardiser `(v, a_g_max, Ki)`, set by training.
    pub input_norm: Option<Normaliser>,
    /// Target standardiser (`log a_v_max` or `a_v_max`), set by training.
    pub output_norm: Option<Normaliser>,
}

/// A trained (or loaded) forward surrogate.
#[derive(Debug)]
pub struct Surrogate {
    config: SurrogateConfig,
    net: MlpNet,
    device: Device,
    report: Option<TrainReport>,
}

impl Surrogate {
    /// Train the forward model on the `ok` rows of `rows` (rows with `a_v_max <= 0` are skipped
    /// when learning the logarithm).
    pub fn train(config: &SurrogateConfig, rows: &[DatabaseRow]) -> Result<Self, NnError> {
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
        let n = rows.len();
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
        let input_norm = Normaliser::fit(&inputs, Scaling::Standard)?;
        let output_norm = Normaliser::fit(&targets, Scaling::Standard)?;
        let config = config
            .clone()
            .with_kind(KIND.into())
            .with_ki_min(Some(config.ki_min.unwrap_or(ki_lo)))
            .with_ki_max(Some(config.ki_max.unwrap_or(ki_hi)))
            .with_input_norm(Some(input_norm.clone()))
            .with_output_norm(Some(output_norm.clone()));
        let x = input_norm.transform_flat(&inputs);
        let y = output_norm.transform_flat(&targets);
        let device = super::train_device();
        let net = MlpNet::init(3, &config.hidden, 1, config.seed, &device);
        let initial_loss = mse(&net.valid(), &x, &y, 3, 1);
        let settings = RegressionSettings {
            learning_rate: config.learning_rate,
            batch_size: config.batch_size,
            epochs: config.epochs,
            seed: config.seed.wrapping_add(1),
        };
        let (net, history) = train_regression(net, &x, &y, 3, 1, &settings, &device);
        let final_loss = mse(&net, &x, &y, 3, 1);
        let report = TrainReport {
            model: KIND.into(),
            epochs: config.epochs,
            n_train: n,
            initial_loss,
            final_loss,
            loss_history: history,
            train_seconds: start.elapsed().as_secs_f64(),
        };
        Ok(Self {
            config,
            net,
            device: super::device(),
            report: Some(report),
        })
    }

    /// The configuration (with fitted normalisers and `Ki` range).
    pub fn config(&self) -> &SurrogateConfig {
        &self.config
    }

    /// The training report (`None` for a loaded model without `metrics.json`).
    pub fn report(&self) -> Option<&TrainReport> {
        self.report.as_ref()
    }

    /// The searched `Ki` range `(ki_min, ki_max)`.
    pub fn ki_range(&self) -> (f64, f64) {
        (
            self.config.ki_min.unwrap_or(0.25),
            self.config.ki_max.unwrap_or(10.0),
        )
    }

    /// Predicted `a_v_max` (m/s^2) for each `[speed_kmh, a_g_max, ki]`.
    pub fn predict_a_v_batch(&self, inputs: &[[f64; 3]]) -> Vec<f64> {
        if inputs.is_empty() {
            return Vec::new();
        }
        let input_norm = self.config.input_norm.as_ref().expect("trained surrogate");
        let output_norm = self.config.output_norm.as_ref().expect("trained surrogate");
        let x = super::tensor2(
            input_norm.transform_flat(inputs),
            inputs.len(),
            3,
            &self.device,
        );
        super::to_vec(self.net.forward(x))
            .into_iter()
            .map(|z| {
                let t = output_norm.inverse(&[z])[0];
                if self.config.log_target {
                    t.exp()
                } else {
                    t
                }
            })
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
        let m = self.config.grid_points.max(2);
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
        for _ in 0..self.config.bisection_steps {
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
                kp: super::kp_from_ki(ki, self.config.zeta, self.config.gamma0),
                ki,
                met,
            })
            .collect()
    }

    /// Save `config.json`, `model.bpk` and `metrics.json` into `dir`.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), NnError> {
        super::save_parts(
            dir.as_ref(),
            &self.config,
            self.net.clone(),
            self.report.as_ref(),
        )
    }

    /// Load a surrogate saved by [`Surrogate::save`]; a folder of another model kind is an
    /// [`NnError::ModelMismatch`].
    pub fn load(dir: impl AsRef<Path>) -> Result<Self, NnError> {
        let (config, net, device, report) = super::load_trained(
            dir.as_ref(),
            KIND,
            |c: &SurrogateConfig| c.input_norm.is_some() && c.output_norm.is_some(),
            |c, d| MlpNet::init(3, &c.hidden, 1, c.seed, d),
        )?;
        Ok(Self {
            config,
            net,
            device,
            report,
        })
    }
}

impl GainModel for Surrogate {
    fn name(&self) -> &str {
        KIND
    }

    /// `a_v` is the prescribed acceleration `a_rst`; the gains come from the inverse search.
    fn predict_gains(&self, speed_kmh: f64, a_v: f64, a_g: f64) -> (f64, f64) {
        let c = self.inverse(speed_kmh, a_g, a_v);
        (c.kp, c.ki)
    }

    fn predict_batch(&self, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        let queries: Vec<[f64; 3]> = inputs.iter().map(|&[v, a_v, a_g]| [v, a_g, a_v]).collect();
        self.inverse_batch(&queries)
            .into_iter()
            .map(|c| (c.kp, c.ki))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{grid, synthetic_a_g, synthetic_a_v, synthetic_database, test_dir};

    fn small_db() -> Vec<DatabaseRow> {
        let (speeds, kis) = grid(25.0, 0.5);
        synthetic_database(&speeds, &kis)
    }

    #[test]
    fn training_reduces_the_loss_and_the_inverse_recovers_ki() {
        let rows = small_db();
        let s = Surrogate::train(&SurrogateConfig::new().with_epochs(60), &rows).unwrap();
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
            assert!((c.kp - crate::nn::kp_from_ki(c.ki, 0.4, 0.041)).abs() < 1e-12);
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
        let s = Surrogate::train(&SurrogateConfig::new().with_epochs(2), &rows).unwrap();
        let dir = test_dir("surrogate_save");
        s.save(&dir).unwrap();
        let loaded = Surrogate::load(&dir).unwrap();
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        assert_eq!(s.predict_batch(&inputs), loaded.predict_batch(&inputs));
        assert!(matches!(
            crate::nn::mlp::Mlp::load(&dir),
            Err(NnError::ModelMismatch { .. })
        ));
    }
}
