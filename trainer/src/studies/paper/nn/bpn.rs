//! The paper's back-propagation network (Yau, Sec. 4 and 5.3).
//!
//! - Architecture 3:16:2: inputs `(v, a_v_max, a_g_max)`, 16 sigmoid hidden neurons, 2 sigmoid
//!   outputs `(Kp, Ki)` (Eq. 24; the bias sign of Eq. 24 is absorbed in the learnt bias).
//! - Inputs are min-max scaled into [`BpnConfig::input_range`] (default `[0, 1]`); targets are
//!   min-max scaled into [`BpnConfig::target_range`] (default `[0.1, 0.9]`) so that the sigmoid
//!   outputs never have to saturate to reach them.
//! - Error: the half-sum of squared errors of Eq. 23, **averaged over the patterns**
//!   (`E = 1/N sum_p 1/2 sum_j (T_pj - Y_pj)^2`), so that the paper's `eta = 0.95` is a stable
//!   full-batch step.
//! - Update, Eq. 25 `dw(k+1) = -eta dE/dw + alpha dw(k)` with `eta = 0.95`, `alpha = 0.5`,
//!   in one of two readings of a "learning cycle" ([`BpnConfig::update`]):
//!   - `pattern` (default): the classical BPN (Hassoun 1995, the paper's ref. [27]): every cycle
//!     presents all patterns in a seeded random order and updates after each one (the
//!     gradient of that pattern's half-sum). 1000 cycles are 2.04 million updates of a
//!     66-weight network, so this loop is written out on host arrays (per-update framework
//!     overhead would dominate by three orders of magnitude); the weights start from and end in
//!     the burn module [`BpnNet`], which does all inference and is what is saved. The noise
//!     factor multiplies each weight change by `(1 + 0.01 N(0, 1))`: an additive 0.01 per update
//!     would random-walk the weights by 0.01 sqrt(2e6) = 14 and swamp the learning.
//!   - `batch`: one full-batch update per cycle on the pattern-averaged error, burn's `Sgd`
//!     with momentum `alpha` and zero dampening via autodiff; after every update each weight
//!     receives an independent Gaussian perturbation of standard deviation
//!     [`BpnConfig::noise`] (not fed back into the momentum term).
//! - Initial weights and biases are Gaussian, `N(0, init_std^2)`; 1000 learning cycles.
//!
//! On the resonance database the `pattern` reading reaches rho ~ 0.95 where `batch` stays near
//! 0.4 after 1000 cycles. In `batch` mode gradients come from burn's autodiff and the update
//! rule is a small custom burn `Optimizer`.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::nn::Linear;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{
    GradientsParams, LearningRate, ModuleOptimizer, Optimizer, Sgd, SgdConfig, SgdState,
};
use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Tensor, TensorData};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::artifact::{Architecture, Fit, Normalisers, Trained};
use super::data::{NnError, Normaliser, Scaling};
use crate::results::DatabaseRow;
use crate::results::ModelKind;

/// When the BPN's weights are updated (a "learning cycle" of Eq. 25).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BpnUpdate {
    /// The classical BPN: one update after each pattern, patterns in a seeded random order
    /// every cycle.
    Pattern,
    /// One full-batch update per cycle through burn's autodiff.
    Batch,
}

/// Hyper-parameters of the paper's BPN.
#[derive(Config, Debug)]
pub struct BpnConfig {
    /// Hidden sigmoid neurons (paper: 16).
    #[config(default = 16)]
    pub hidden: usize,
    /// Learning rate `eta` of Eq. 25 (paper: 0.95).
    #[config(default = 0.95)]
    pub learning_rate: f64,
    /// Momentum term `alpha` of Eq. 25 (paper: 0.5).
    #[config(default = 0.5)]
    pub momentum: f64,
    /// Standard deviation of the Gaussian noise added to each weight after each update
    /// (paper's noise factor: 0.01).
    #[config(default = 0.01)]
    pub noise: f64,
    /// Standard deviation of the Gaussian initial weights and biases.
    #[config(default = 0.5)]
    pub init_std: f64,
    /// When the weights are updated (default: per pattern, the classical BPN).
    #[config(default = "BpnUpdate::Pattern")]
    pub update: BpnUpdate,
    /// Learning cycles `k` (paper: 1000).
    #[config(default = 1000)]
    pub epochs: usize,
    /// Seed of the initial weights and of the noise.
    #[config(default = 42)]
    pub seed: u64,
    /// Range the inputs are min-max scaled into.
    #[config(default = "[0.0, 1.0]")]
    pub input_range: [f64; 2],
    /// Range the targets are min-max scaled into (inside the sigmoid's open interval).
    #[config(default = "[0.1, 0.9]")]
    pub target_range: [f64; 2],
}

/// The 3:H:2 network: sigmoid hidden layer, sigmoid output layer.
#[derive(Module, Debug)]
pub struct BpnNet {
    /// Input -> hidden weights `W_h` and biases.
    pub hidden: Linear,
    /// Hidden -> output weights `W_o` and biases.
    pub output: Linear,
}

impl BpnNet {
    /// A network with Gaussian initial weights drawn from `seed`.
    pub fn init(config: &BpnConfig, device: &Device) -> Self {
        Self::init_dims(config, 3, 2, device)
    }

    /// A `d_input:H:d_output` network with Gaussian initial weights drawn from `seed` (the
    /// graded study's BPN maps 4 inputs to a 7-coordinate gain vector).
    pub fn init_dims(config: &BpnConfig, d_input: usize, d_output: usize, device: &Device) -> Self {
        let mut rng = super::rng(config.seed);
        let std = config.init_std;
        Self {
            hidden: super::linear(d_input, config.hidden, std, true, &mut rng, device),
            output: super::linear(config.hidden, d_output, std, true, &mut rng, device),
        }
    }

    /// Forward pass on scaled inputs `[n, 3]`, giving scaled outputs `[n, 2]` in (0, 1).
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        sigmoid(self.output.forward(sigmoid(self.hidden.forward(x))))
    }
}

/// Eq. 25 with the noise factor: burn's momentum SGD (zero dampening) followed by a Gaussian
/// perturbation of every updated weight.
#[derive(Clone)]
struct NoisyMomentumSgd {
    sgd: Sgd,
    noise: f64,
    rng: Arc<Mutex<ChaCha8Rng>>,
}

impl NoisyMomentumSgd {
    fn new(momentum: f64, noise: f64, seed: u64) -> Self {
        let momentum = MomentumConfig::new()
            .with_momentum(momentum)
            .with_dampening(0.0)
            .with_nesterov(false);
        Self {
            sgd: SgdConfig::new().with_momentum(Some(momentum)).build(),
            noise,
            rng: Arc::new(Mutex::new(super::rng(seed))),
        }
    }
}

impl Optimizer for NoisyMomentumSgd {
    type State<const D: usize> = SgdState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let (updated, state) = self.sgd.step(lr, tensor, grad, state);
        if self.noise <= 0.0 {
            return (updated, state);
        }
        let dims = updated.dims();
        let count: usize = dims.iter().product();
        let noise: Vec<f32> = {
            // A poisoned lock only means another step panicked; the generator is still valid.
            let mut rng = self.rng.lock().unwrap_or_else(|e| e.into_inner());
            (0..count)
                .map(|_| (self.noise * super::gaussian(&mut rng)) as f32)
                .collect()
        };
        let noise = Tensor::from_data(TensorData::new(noise, dims), &updated.device());
        (updated + noise, state)
    }

    fn to_device<const D: usize>(state: Self::State<D>, device: &Device) -> Self::State<D> {
        <Sgd as Optimizer>::to_device(state, device)
    }
}

/// The BPN as an [`Architecture`]: fitted state are the min-max input and target
/// normalisers.
#[derive(Debug)]
pub struct BpnArchitecture;

/// A trained (or loaded) BPN gain model.
pub type Bpn = Trained<BpnArchitecture>;

fn inputs_of(rows: &[DatabaseRow]) -> Vec<[f64; 3]> {
    rows.iter()
        .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
        .collect()
}

fn targets_of(rows: &[DatabaseRow]) -> Vec<[f64; 2]> {
    rows.iter().map(|r| [r.kp, r.ki]).collect()
}

/// Full-batch training through burn's autodiff (the `batch` reading of a learning cycle).
/// Returns the inference-device network, the initial loss and the loss per cycle.
fn batch_fit(config: &BpnConfig, x: Vec<f32>, y: Vec<f32>, n: usize) -> (BpnNet, f64, Vec<f64>) {
    let device = super::train_device();
    let x = super::tensor2(x, n, 3, &device);
    let y = super::tensor2(y, n, 2, &device);
    let mut net = BpnNet::init(config, &device);
    let mut optim = ModuleOptimizer::from(NoisyMomentumSgd::new(
        config.momentum,
        config.noise,
        config.seed.wrapping_add(1),
    ));
    let half_over_n = 0.5 / n as f64;
    let mut history = Vec::with_capacity(config.epochs);
    let mut initial_loss = f64::NAN;
    for epoch in 0..config.epochs {
        let loss = (net.forward(x.clone()) - y.clone())
            .square()
            .sum()
            .mul_scalar(half_over_n);
        let value = f64::from(loss.clone().into_scalar::<f32>());
        if epoch == 0 {
            initial_loss = value;
        }
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        net = optim.step(config.learning_rate, net, grads);
        history.push(value);
    }
    (net.valid(), initial_loss, history)
}

fn sigmoid_f64(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

/// Per-pattern back-propagation (the `pattern` reading, see the module docs): starts from
/// [`BpnNet::init`]'s weights and returns them in a [`BpnNet`] on the inference device, with
/// the initial loss and the loss (pattern-averaged half-sum) after each cycle.
fn pattern_fit(config: &BpnConfig, x: &[f32], y: &[f32], n: usize) -> (BpnNet, f64, Vec<f64>) {
    pattern_fit_dims(config, x, y, n, (3, 2))
}

/// [`pattern_fit`] for a `d_in:H:d_out` network on row-major buffers of `n` patterns (the same
/// operations in the same order: the 3:H:2 case is bit for bit the paper's BPN).
pub(crate) fn pattern_fit_dims(
    config: &BpnConfig,
    x: &[f32],
    y: &[f32],
    n: usize,
    (d_in, d_out): (usize, usize),
) -> (BpnNet, f64, Vec<f64>) {
    use rand::seq::SliceRandom;
    let device = super::device();
    let init = BpnNet::init_dims(config, d_in, d_out, &device);
    let h = config.hidden;
    let (mut w1, mut b1) = super::linear_parts(&init.hidden); // [d_in, h], [h]
    let (mut w2, mut b2) = super::linear_parts(&init.output); // [h, d_out], [d_out]
    let (mut vw1, mut vb1, mut vw2, mut vb2) = (
        vec![0.0; d_in * h],
        vec![0.0; h],
        vec![0.0; d_out * h],
        vec![0.0; d_out],
    );
    let (eta, alpha, noise) = (config.learning_rate, config.momentum, config.noise);
    let mut rng = super::rng(config.seed.wrapping_add(1));
    let mut order: Vec<usize> = (0..n).collect();
    let mut hid = vec![0.0; h];
    let mut dh = vec![0.0; h];
    let mut out = vec![0.0; d_out];
    let mut dy = vec![0.0; d_out];
    let forward = |w1: &[f64],
                   b1: &[f64],
                   w2: &[f64],
                   b2: &[f64],
                   p: usize,
                   hid: &mut [f64],
                   out: &mut [f64]| {
        let xp = &x[d_in * p..d_in * (p + 1)];
        for j in 0..h {
            let z = b1[j]
                + (0..d_in)
                    .map(|i| f64::from(xp[i]) * w1[i * h + j])
                    .sum::<f64>();
            hid[j] = sigmoid_f64(z);
        }
        for (o, v) in out.iter_mut().enumerate() {
            *v = sigmoid_f64(b2[o] + (0..h).map(|j| hid[j] * w2[j * d_out + o]).sum::<f64>());
        }
    };
    let loss =
        |w1: &[f64], b1: &[f64], w2: &[f64], b2: &[f64], hid: &mut [f64], out: &mut [f64]| {
            (0..n)
                .map(|p| {
                    forward(w1, b1, w2, b2, p, hid, out);
                    (0..d_out)
                        .map(|o| 0.5 * (out[o] - f64::from(y[d_out * p + o])).powi(2))
                        .sum::<f64>()
                })
                .sum::<f64>()
                / n as f64
        };
    // One momentum update with the multiplicative noise factor.
    let update = |w: &mut f64, v: &mut f64, g: f64, rng: &mut rand_chacha::ChaCha8Rng| {
        *v = (-eta * g + alpha * *v) * (1.0 + noise * super::gaussian(rng));
        *w += *v;
    };
    let initial_loss = loss(&w1, &b1, &w2, &b2, &mut hid, &mut out);
    let mut history = Vec::with_capacity(config.epochs);
    for _ in 0..config.epochs {
        order.shuffle(&mut rng);
        for &p in &order {
            forward(&w1, &b1, &w2, &b2, p, &mut hid, &mut out);
            for o in 0..d_out {
                dy[o] = (out[o] - f64::from(y[d_out * p + o])) * out[o] * (1.0 - out[o]);
            }
            for j in 0..h {
                let back: f64 = (0..d_out).map(|o| w2[j * d_out + o] * dy[o]).sum();
                dh[j] = back * hid[j] * (1.0 - hid[j]);
            }
            for j in 0..h {
                for o in 0..d_out {
                    update(
                        &mut w2[j * d_out + o],
                        &mut vw2[j * d_out + o],
                        hid[j] * dy[o],
                        &mut rng,
                    );
                }
            }
            for o in 0..d_out {
                update(&mut b2[o], &mut vb2[o], dy[o], &mut rng);
            }
            let xp = &x[d_in * p..d_in * (p + 1)];
            for i in 0..d_in {
                for j in 0..h {
                    update(
                        &mut w1[i * h + j],
                        &mut vw1[i * h + j],
                        f64::from(xp[i]) * dh[j],
                        &mut rng,
                    );
                }
            }
            for j in 0..h {
                update(&mut b1[j], &mut vb1[j], dh[j], &mut rng);
            }
        }
        history.push(loss(&w1, &b1, &w2, &b2, &mut hid, &mut out));
    }
    let net = BpnNet {
        hidden: super::linear_from(&w1, &b1, d_in, h, &device),
        output: super::linear_from(&w2, &b2, h, d_out, &device),
    };
    (net, initial_loss, history)
}

/// The pattern-averaged half-sum of squared errors of `net` on normalised buffers.
fn half_sum_loss(net: &BpnNet, x: Vec<f32>, y: Vec<f32>, n: usize) -> f64 {
    let device = super::device();
    let (x, y) = (
        super::tensor2(x, n, 3, &device),
        super::tensor2(y, n, 2, &device),
    );
    let loss = (net.forward(x) - y)
        .square()
        .sum()
        .mul_scalar(0.5 / n as f64);
    f64::from(loss.into_scalar::<f32>())
}

impl Architecture for BpnArchitecture {
    const KIND: ModelKind = ModelKind::Bpn;
    type Config = BpnConfig;
    type Fitted = Normalisers;
    type Net = BpnNet;

    fn init(config: &BpnConfig, device: &Device) -> BpnNet {
        BpnNet::init(config, device)
    }

    /// Train on the `ok` rows of `rows` (the normalisers are fitted here).
    fn fit(config: &BpnConfig, rows: &[DatabaseRow]) -> Result<Bpn, NnError> {
        let start = Instant::now();
        let rows = super::training_rows(rows)?;
        let n = rows.len();
        let [in_lo, in_hi] = config.input_range;
        let [out_lo, out_hi] = config.target_range;
        let inputs = inputs_of(&rows);
        let targets = targets_of(&rows);
        let norms = Normalisers {
            input: Normaliser::fit(
                &inputs,
                Scaling::MinMax {
                    lo: in_lo,
                    hi: in_hi,
                },
            )?,
            output: Normaliser::fit(
                &targets,
                Scaling::MinMax {
                    lo: out_lo,
                    hi: out_hi,
                },
            )?,
        };
        let x = norms.input.transform_flat(&inputs);
        let y = norms.output.transform_flat(&targets);
        let (net, initial_loss, loss_history) = match config.update {
            BpnUpdate::Pattern => pattern_fit(config, &x, &y, n),
            BpnUpdate::Batch => batch_fit(config, x.clone(), y.clone(), n),
        };
        let final_loss = half_sum_loss(&net, x, y, n);
        let fit = Fit {
            initial_loss: if config.epochs == 0 {
                final_loss
            } else {
                initial_loss
            },
            final_loss,
            loss_history,
        };
        let report = fit.report(ModelKind::Bpn, n, start);
        Ok(Trained::new(config.clone(), norms, net, report))
    }

    fn predict(model: &Bpn, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        model
            .fitted()
            .gains(inputs, model.device(), |x| model.net().forward(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::paper::nn::{self, grid, synthetic_database, GainModel};

    /// What the 1000-epoch run must bring the loss down to, as a fraction of its start
    /// (measured: 0.12184 -> 0.00003, 2.5e-4; the training is seeded, so the same every run).
    const LOSS_FRACTION: f64 = 1e-3;

    fn small_db() -> Vec<DatabaseRow> {
        let (speeds, kis) = grid(50.0, 1.0);
        synthetic_database(&speeds, &kis)
    }

    #[test]
    fn training_reduces_the_loss_on_a_synthetic_problem() {
        let rows = small_db();
        let config = BpnConfig::new().with_epochs(300);
        let bpn = Bpn::train(&config, &rows).unwrap();
        let report = bpn.report().unwrap();
        assert_eq!(report.loss_history.len(), 300);
        assert!(
            report.final_loss < 0.5 * report.initial_loss,
            "{} -> {}",
            report.initial_loss,
            report.final_loss
        );
        // Ki is a monotone function of a_v at a fixed speed: the fit must follow it.
        let lo = bpn.predict_gains(200.0, nn::synthetic_a_v(200.0, 8.0), 0.5);
        let hi = bpn.predict_gains(200.0, nn::synthetic_a_v(200.0, 2.0), 0.5);
        assert!(lo.1 > hi.1, "{lo:?} {hi:?}");
    }

    #[test]
    fn training_is_deterministic() {
        let rows = small_db();
        let config = BpnConfig::new().with_epochs(20);
        let a = Bpn::train(&config, &rows).unwrap();
        let b = Bpn::train(&config, &rows).unwrap();
        assert_eq!(
            a.report().unwrap().loss_history,
            b.report().unwrap().loss_history
        );
        assert_eq!(
            a.predict_gains(300.0, 0.1, 0.5),
            b.predict_gains(300.0, 0.1, 0.5)
        );
    }

    #[test]
    fn save_then_load_gives_identical_predictions() {
        let rows = small_db();
        let bpn = Bpn::train(&BpnConfig::new().with_epochs(30), &rows).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        bpn.save(dir).unwrap();
        for file in ["config.json", "model.bpk", "metrics.json"] {
            assert!(dir.join(file).exists(), "{file}");
        }
        let loaded = Bpn::load(dir).unwrap();
        let inputs: Vec<[f64; 3]> = rows
            .iter()
            .map(|r| [r.speed_kmh, r.a_v_max, r.a_g_max])
            .collect();
        assert_eq!(bpn.predict_batch(&inputs), loaded.predict_batch(&inputs));
        assert_eq!(loaded.report(), bpn.report());

        assert_eq!(loaded.fitted(), bpn.fitted());
        let err = nn::mlp::Mlp::load(dir).unwrap_err();
        assert!(matches!(err, NnError::ModelMismatch { .. }), "{err}");
        let msg = err.to_string();
        assert!(msg.contains("bpn") && msg.contains("mlp"), "{msg}");

        let any = nn::load_gain_model(dir).unwrap();
        assert_eq!(any.name(), "bpn");
    }

    #[test]
    fn batch_update_trains_and_the_artifact_keeps_choices_apart_from_fitted_state() {
        let rows = small_db();
        let config = BpnConfig::new()
            .with_update(BpnUpdate::Batch)
            .with_epochs(50);
        let bpn = Bpn::train(&config, &rows).unwrap();
        let report = bpn.report().unwrap();
        assert!(report.final_loss < report.initial_loss, "{report:?}");
        let tmp = tempfile::tempdir().unwrap();
        bpn.save(tmp.path()).unwrap();
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join(nn::artifact::CONFIG_FILE)).unwrap(),
        )
        .unwrap();
        assert_eq!(json["kind"], "bpn");
        assert_eq!(json["config"]["update"], "batch");
        assert!(json["config"].get("input_norm").is_none(), "{json}");
        assert_eq!(json["fitted"]["input"]["min"].as_array().unwrap().len(), 3);
        // Weights missing: a clear error naming the file, not a panic.
        std::fs::remove_file(tmp.path().join(nn::artifact::WEIGHTS_FILE)).unwrap();
        let err = Bpn::load(tmp.path()).unwrap_err();
        assert!(err.to_string().contains("model.bpk"), "{err}");
    }

    /// The paper's training run (1000 epochs over the 2040-row grid of Section 5.3, here the
    /// synthetic database whose a_v = 0.5 / (1 + Ki) peak(v) inverts exactly): the loss falls
    /// to a small fraction of its start and stays there, and the fitted Ki follows a_v the
    /// right way round at every speed checked.
    /// `cargo test --release -p maglev-trainer --lib nn::bpn -- --ignored --nocapture`
    #[test]
    #[ignore = "slow: 1000 BPN epochs on the 2040-row paper grid"]
    fn trains_1000_epochs_on_the_paper_grid() {
        let (speeds, kis) = grid(10.0, 0.25);
        let rows = synthetic_database(&speeds, &kis);
        assert_eq!(rows.len(), 2040);
        let bpn = Bpn::train(&BpnConfig::new(), &rows).unwrap();
        let report = bpn.report().unwrap();
        eprintln!(
            "BPN 1000 epochs on {} rows: {:.2} s, loss {:.5} -> {:.5}",
            report.n_train, report.train_seconds, report.initial_loss, report.final_loss
        );
        assert_eq!((report.epochs, report.loss_history.len()), (1000, 1000));
        assert_eq!(report.n_train, 2040);
        assert!(report.train_seconds.is_finite() && report.train_seconds > 0.0);
        assert!(report.loss_history.iter().all(|l| l.is_finite()));
        assert!(
            report.final_loss < LOSS_FRACTION * report.initial_loss,
            "{} -> {}",
            report.initial_loss,
            report.final_loss
        );
        // No late divergence: the last 100 epochs stay below 1 % of the initial loss.
        let tail = &report.loss_history[900..];
        assert!(
            tail.iter().all(|&l| l < 0.01 * report.initial_loss),
            "{tail:?}"
        );
        for v in [150.0, 300.0, 360.0, 450.0, 550.0] {
            let lo = bpn.predict_gains(v, nn::synthetic_a_v(v, 8.0), 0.5);
            let hi = bpn.predict_gains(v, nn::synthetic_a_v(v, 1.0), 0.5);
            eprintln!(
                "{v} km/h: Ki {} at a_v(Ki = 1), {} at a_v(Ki = 8)",
                hi.1, lo.1
            );
            assert!(lo.1 > hi.1, "{v} km/h: {lo:?} {hi:?}");
        }
    }
}
