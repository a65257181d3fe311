//! A modern MLP gain model: standardised inputs `(v, a_v_max, a_g_max)` and targets
//! `(Kp, Ki)`, GELU hidden layers (default 3 -> 64 -> 64 -> 2), MSE on standardised targets,
//! Adam on seeded-shuffled mini-batches.
//!
//! [`MlpNet`] and [`train_regression`] are shared with the forward surrogate.

use std::path::Path;
use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::nn::Linear;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::activation::gelu;
use burn::tensor::{Device, Tensor};
use rand::seq::SliceRandom;

use super::data::{DatabaseRow, NnError, Normaliser, Scaling};
use super::{GainModel, TrainReport};

/// The `kind` recorded in an MLP folder's `config.json`.
pub const KIND: &str = "mlp";

/// A fully connected network with GELU between layers and a linear output.
#[derive(Module, Debug)]
pub struct MlpNet {
    /// The layers, input first.
    pub layers: Vec<Linear>,
}

impl MlpNet {
    /// `d_input -> hidden... -> d_output` with seeded Gaussian (He) weights and zero biases.
    pub fn init(
        d_input: usize,
        hidden: &[usize],
        d_output: usize,
        seed: u64,
        device: &Device,
    ) -> Self {
        let mut rng = super::rng(seed);
        let mut sizes = vec![d_input];
        sizes.extend_from_slice(hidden);
        sizes.push(d_output);
        let layers = sizes
            .windows(2)
            .map(|w| {
                let std = (2.0 / w[0] as f64).sqrt();
                super::linear(w[0], w[1], std, false, &mut rng, device)
            })
            .collect();
        Self { layers }
    }

    /// Forward pass `[n, d_input] -> [n, d_output]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        let mut x = x;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = gelu(x);
            }
        }
        x
    }
}

/// Optimisation settings of [`train_regression`].
#[derive(Debug, Clone, PartialEq)]
pub struct RegressionSettings {
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Mini-batch size.
    pub batch_size: usize,
    /// Passes over the data.
    pub epochs: usize,
    /// Seed of the shuffling.
    pub seed: u64,
}

/// Train `net` by Adam on the MSE between `net(x)` and `y` (row-major buffers of `n` rows of
/// `d_in` / `d_out` normalised values), on seeded-shuffled mini-batches. Returns the trained
/// network (in inference mode) and the per-epoch mean mini-batch loss.
pub fn train_regression(
    net: MlpNet,
    x: &[f32],
    y: &[f32],
    d_in: usize,
    d_out: usize,
    settings: &RegressionSettings,
    device: &Device,
) -> (MlpNet, Vec<f64>) {
    let n = x.len() / d_in;
    let batch = settings.batch_size.clamp(1, n.max(1));
    let mut optim = AdamConfig::new().init();
    let mut rng = super::rng(settings.seed);
    let mut order: Vec<usize> = (0..n).collect();
    let mut net = net;
    let mut history = Vec::with_capacity(settings.epochs);
    for _ in 0..settings.epochs {
        order.shuffle(&mut rng);
        let mut total = 0.0;
        for chunk in order.chunks(batch) {
            let bx: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| x[i * d_in..(i + 1) * d_in].iter().copied())
                .collect();
            let by: Vec<f32> = chunk
                .iter()
                .flat_map(|&i| y[i * d_out..(i + 1) * d_out].iter().copied())
                .collect();
            let bx = super::tensor2(bx, chunk.len(), d_in, device);
            let by = super::tensor2(by, chunk.len(), d_out, device);
            let loss = (net.forward(bx) - by).square().mean();
            total += f64::from(loss.clone().into_scalar::<f32>()) * chunk.len() as f64;
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(settings.learning_rate, net, grads);
        }
        history.push(total / n as f64);
    }
    (net.valid(), history)
}

/// Mean squared error of `net` on normalised buffers (inference device).
pub(crate) fn mse(net: &MlpNet, x: &[f32], y: &[f32], d_in: usize, d_out: usize) -> f64 {
    let n = x.len() / d_in;
    let device = super::device();
    let x = super::tensor2(x.to_vec(), n, d_in, &device);
    let y = super::tensor2(y.to_vec(), n, d_out, &device);
    f64::from((net.forward(x) - y).square().mean().into_scalar::<f32>())
}

/// Hyper-parameters of the MLP gain model, plus the normalisers fitted by training.
#[derive(Config, Debug)]
pub struct MlpConfig {
    /// Model kind tag, always `mlp`.
    #[config(default = "String::from(\"mlp\")")]
    pub kind: String,
    /// Hidden layer widths.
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
    /// Input standardiser `(v, a_v_max, a_g_max)`, set by training.
    pub input_norm: Option<Normaliser>,
    /// Target standardiser `(Kp, Ki)`, set by training.
    pub output_norm: Option<Normaliser>,
}

/// A trained (or loaded) MLP gain model.
#[derive(Debug)]
pub struct Mlp {
    config: MlpConfig,
    net: MlpNet,
    device: Device,
    report: Option<TrainReport>,
}

impl Mlp {
    /// Train on the `ok` rows of `rows` with `config` (its normalisers are fitted here).
    pub fn train(config: &MlpConfig, rows: &[DatabaseRow]) -> Result<Self, NnError> {
        let start = Instant::now();
        let rows = super::training_rows(rows)?;
        let n = rows.len();
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        let targets: Vec<[f64; 2]> = rows.iter().map(|r| [r.kp, r.ki]).collect();
        let input_norm = Normaliser::fit(&inputs, Scaling::Standard)?;
        let output_norm = Normaliser::fit(&targets, Scaling::Standard)?;
        let config = config
            .clone()
            .with_kind(KIND.into())
            .with_input_norm(Some(input_norm.clone()))
            .with_output_norm(Some(output_norm.clone()));
        let x = input_norm.transform_flat(&inputs);
        let y = output_norm.transform_flat(&targets);
        let device = super::train_device();
        let net = MlpNet::init(3, &config.hidden, 2, config.seed, &device);
        let initial_loss = mse(&net.valid(), &x, &y, 3, 2);
        let settings = RegressionSettings {
            learning_rate: config.learning_rate,
            batch_size: config.batch_size,
            epochs: config.epochs,
            seed: config.seed.wrapping_add(1),
        };
        let (net, history) = train_regression(net, &x, &y, 3, 2, &settings, &device);
        let final_loss = mse(&net, &x, &y, 3, 2);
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

    /// The configuration (with fitted normalisers).
    pub fn config(&self) -> &MlpConfig {
        &self.config
    }

    /// The training report (`None` for a loaded model without `metrics.json`).
    pub fn report(&self) -> Option<&TrainReport> {
        self.report.as_ref()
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

    /// Load an MLP saved by [`Mlp::save`]; a folder of another model kind is an
    /// [`NnError::ModelMismatch`].
    pub fn load(dir: impl AsRef<Path>) -> Result<Self, NnError> {
        let (config, net, device, report) = super::load_trained(
            dir.as_ref(),
            KIND,
            |c: &MlpConfig| c.input_norm.is_some() && c.output_norm.is_some(),
            |c, d| MlpNet::init(3, &c.hidden, 2, c.seed, d),
        )?;
        Ok(Self {
            config,
            net,
            device,
            report,
        })
    }
}

impl GainModel for Mlp {
    fn name(&self) -> &str {
        KIND
    }

    fn predict_gains(&self, speed_kmh: f64, a_v: f64, a_g: f64) -> (f64, f64) {
        self.predict_batch(&[[speed_kmh, a_v, a_g]])[0]
    }

    fn predict_batch(&self, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        if inputs.is_empty() {
            return Vec::new();
        }
        let input_norm = self.config.input_norm.as_ref().expect("trained MLP");
        let output_norm = self.config.output_norm.as_ref().expect("trained MLP");
        let x = super::tensor2(
            input_norm.transform_flat(inputs),
            inputs.len(),
            3,
            &self.device,
        );
        super::to_vec(self.net.forward(x))
            .chunks(2)
            .map(|o| {
                let g = output_norm.inverse(o);
                (g[0], g[1])
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{grid, synthetic_database, test_dir};

    fn small_db() -> Vec<DatabaseRow> {
        let (speeds, kis) = grid(50.0, 1.0);
        synthetic_database(&speeds, &kis)
    }

    #[test]
    fn training_reduces_the_loss_on_a_synthetic_problem() {
        let rows = small_db();
        let mlp = Mlp::train(&MlpConfig::new().with_epochs(40), &rows).unwrap();
        let report = mlp.report().unwrap();
        assert!(
            report.final_loss < 0.2 * report.initial_loss,
            "{} -> {}",
            report.initial_loss,
            report.final_loss
        );
        let scores = crate::nn::metrics::evaluate(&mlp, &rows);
        assert!(scores.rho_ki > 0.9, "{scores:?}");
    }

    #[test]
    fn save_then_load_gives_identical_predictions_and_checks_kind() {
        let rows = small_db();
        let mlp = Mlp::train(&MlpConfig::new().with_epochs(3), &rows).unwrap();
        let dir = test_dir("mlp_save");
        mlp.save(&dir).unwrap();
        let loaded = Mlp::load(&dir).unwrap();
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        assert_eq!(mlp.predict_batch(&inputs), loaded.predict_batch(&inputs));
        assert_eq!(loaded.config().hidden, vec![64, 64]);
        let err = crate::nn::bpn::Bpn::load(&dir).unwrap_err();
        assert!(matches!(err, NnError::ModelMismatch { .. }), "{err}");
    }

    #[test]
    fn training_is_deterministic() {
        let rows = small_db();
        let config = MlpConfig::new().with_epochs(3);
        let a = Mlp::train(&config, &rows).unwrap();
        let b = Mlp::train(&config, &rows).unwrap();
        assert_eq!(
            a.report().unwrap().loss_history,
            b.report().unwrap().loss_history
        );
    }
}
