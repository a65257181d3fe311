//! A modern MLP gain model: standardised inputs `(v, a_v_max, a_g_max)` and targets
//! `(Kp, Ki)`, GELU hidden layers (default 3 -> 64 -> 64 -> 2), MSE on standardised targets,
//! Adam on seeded-shuffled mini-batches.
//!
//! [`MlpNet`], [`MlpConfig`] and [`fit_regression`] are shared with the forward surrogate.

use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::nn::Linear;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::activation::gelu;
use burn::tensor::{Device, Tensor};
use rand::seq::SliceRandom;

use super::artifact::{Architecture, Fit, Normalisers, Trained};
use super::data::{NnError, Normaliser, Scaling};
use crate::results::DatabaseRow;
use crate::results::ModelKind;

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

/// Fit standardisers on `inputs` and `targets` and train an [`MlpNet`]
/// `3 -> hidden -> D` on the standardised data (see [`train_regression`]).
pub fn fit_regression<const D: usize>(
    inputs: &[[f64; 3]],
    targets: &[[f64; D]],
    settings: &MlpConfig,
) -> Result<(MlpNet, Normalisers, Fit), NnError> {
    let norms = Normalisers {
        input: Normaliser::fit(inputs, Scaling::Standard)?,
        output: Normaliser::fit(targets, Scaling::Standard)?,
    };
    let x = norms.input.transform_flat(inputs);
    let y = norms.output.transform_flat(targets);
    let device = super::train_device();
    let net = MlpNet::init(3, &settings.hidden, D, settings.seed, &device);
    let initial_loss = mse(&net.valid(), &x, &y, 3, D);
    let (net, loss_history) = train_regression(net, &x, &y, 3, D, settings, &device);
    let final_loss = mse(&net, &x, &y, 3, D);
    let fit = Fit {
        initial_loss,
        final_loss,
        loss_history,
    };
    Ok((net, norms, fit))
}

/// Train `net` by Adam on the MSE between `net(x)` and `y` (row-major buffers of `n` rows of
/// `d_in` / `d_out` normalised values), on mini-batches shuffled with `settings.seed + 1`.
/// Returns the trained
/// network (in inference mode) and the per-epoch mean mini-batch loss.
pub fn train_regression(
    net: MlpNet,
    x: &[f32],
    y: &[f32],
    d_in: usize,
    d_out: usize,
    settings: &MlpConfig,
    device: &Device,
) -> (MlpNet, Vec<f64>) {
    let n = x.len() / d_in;
    let batch = settings.batch_size.clamp(1, n.max(1));
    let mut optim = AdamConfig::new().init();
    let mut rng = super::rng(settings.seed.wrapping_add(1));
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

/// Hyper-parameters of the MLP gain model (and of the surrogate's forward MLP): architecture
/// `3 -> hidden -> outputs` and Adam on mini-batches.
#[derive(Config, Debug)]
pub struct MlpConfig {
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
    /// Seed of the initial weights; the shuffling uses `seed + 1`.
    #[config(default = 42)]
    pub seed: u64,
}

/// The MLP as an [`Architecture`]: fitted state are the input and target standardisers.
#[derive(Debug)]
pub struct MlpArchitecture;

/// A trained (or loaded) MLP gain model.
pub type Mlp = Trained<MlpArchitecture>;

impl Architecture for MlpArchitecture {
    const KIND: ModelKind = ModelKind::Mlp;
    type Config = MlpConfig;
    type Fitted = Normalisers;
    type Net = MlpNet;

    fn init(config: &MlpConfig, device: &Device) -> MlpNet {
        MlpNet::init(3, &config.hidden, 2, config.seed, device)
    }

    /// Train on the `ok` rows of `rows` (the standardisers are fitted here).
    fn fit(config: &MlpConfig, rows: &[DatabaseRow]) -> Result<Mlp, NnError> {
        let start = Instant::now();
        let rows = super::training_rows(rows)?;
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        let targets: Vec<[f64; 2]> = rows.iter().map(|r| [r.kp, r.ki]).collect();
        let (net, norms, fit) = fit_regression(&inputs, &targets, config)?;
        let report = fit.report(ModelKind::Mlp, rows.len(), start);
        Ok(Trained::new(config.clone(), norms, net, report))
    }

    fn predict(model: &Mlp, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        model
            .fitted()
            .gains(inputs, model.device(), |x| model.net().forward(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::paper::nn::{grid, synthetic_database, GainModel, NnError};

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
        let scores = crate::studies::paper::nn::metrics::evaluate(&mlp, &rows);
        assert!(scores.rho_ki > 0.9, "{scores:?}");
    }

    #[test]
    fn save_then_load_gives_identical_predictions_and_checks_kind() {
        let rows = small_db();
        let mlp = Mlp::train(&MlpConfig::new().with_epochs(3), &rows).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        mlp.save(dir).unwrap();
        let loaded = Mlp::load(dir).unwrap();
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        assert_eq!(mlp.predict_batch(&inputs), loaded.predict_batch(&inputs));
        assert_eq!(loaded.config().hidden, vec![64, 64]);
        let err = crate::studies::paper::nn::bpn::Bpn::load(dir).unwrap_err();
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
