//! Neural gain models for the neuro-PI controller (Yau, Sec. 4 and 5.3-5.4), built on burn.
//!
//! Three models map the operating point of a vehicle to PI gains `(Kp, Ki)`:
//!
//! - [`bpn::Bpn`]: the paper's 3:16:2 sigmoid back-propagation network, trained by full-batch
//!   gradient descent with momentum (Eq. 23-25);
//! - [`mlp::Mlp`]: a modern MLP (standardised data, GELU, Adam, mini-batches);
//! - [`surrogate::Surrogate`]: a forward model `a_v_max = f(v, a_g_max, Ki)` inverted by a
//!   monotone search for the smallest `Ki` meeting a prescribed acceleration.
//!
//! All implement [`GainModel`]. Inputs follow the paper: `(v, a_v, a_g)` where, for the
//! neuro-PI use (Sec. 5.4), `a_v` is the restricted acceleration `a_rst`.
//!
//! Tensors live on burn's NdArray CPU backend ([`device`], [`train_device`]); weights are
//! initialised from seeded ChaCha generators on the host, so fixed seeds give identical
//! results.

pub mod bpn;
pub mod data;
pub mod metrics;
pub mod mlp;
pub mod surrogate;

use std::path::Path;

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use data::{DatabaseRow, NnError, Normaliser, Scaling};

/// Equivalent damping ratio of the neuro-PI controller used for the database (Sec. 5.3).
pub const ZETA: f64 = 0.4;
/// The plant constant `Gamma0` in `Kp = 2 zeta sqrt(Gamma0 Ki)`.
pub const GAMMA0: f64 = 0.041;

/// File name of a model's configuration (the burn `Config`, with normalisers).
pub const CONFIG_FILE: &str = "config.json";
/// File name of a model's weights (burn burnpack record).
pub const WEIGHTS_FILE: &str = "model.bpk";
/// File name of a model's training metrics.
pub const METRICS_FILE: &str = "metrics.json";

/// `Kp = 2 zeta sqrt(Gamma0 Ki)`, the proportional gain paired with `ki` (Sec. 5.3).
pub fn kp_from_ki(ki: f64, zeta: f64, gamma0: f64) -> f64 {
    maglev_env::params::kp_from_zeta(zeta, gamma0, ki.max(0.0))
}

/// The inference device: burn's NdArray CPU backend.
///
/// NdArray is deprecated in burn 0.22 in favour of `Device::flex()`; the project asks for
/// NdArray, and this is the only place that names it.
#[allow(deprecated)]
pub fn device() -> Device {
    Device::ndarray()
}

/// The training device: [`device`] with autodiff enabled.
pub fn train_device() -> Device {
    device().autodiff()
}

/// A model that proposes PI gains for an operating point (`Send + Sync`, so a loaded model
/// can be shared across rayon workers).
pub trait GainModel: Send + Sync {
    /// Short name of the model kind (`bpn`, `mlp`, `surrogate`, `baseline`).
    fn name(&self) -> &str;

    /// Gains `(kp, ki)` for speed `speed_kmh` (km/h), vehicle acceleration `a_v` (m/s^2; the
    /// restricted acceleration `a_rst` in neuro-PI use) and guideway mid-span acceleration
    /// `a_g` (m/s^2).
    fn predict_gains(&self, speed_kmh: f64, a_v: f64, a_g: f64) -> (f64, f64);

    /// Gains for many `[speed_kmh, a_v, a_g]` inputs; models override this with one batched
    /// forward pass.
    fn predict_batch(&self, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        inputs
            .iter()
            .map(|&[v, a_v, a_g]| self.predict_gains(v, a_v, a_g))
            .collect()
    }
}

/// Gains chosen by an inverse search (surrogate or database baseline).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainChoice {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain.
    pub ki: f64,
    /// Whether the chosen gains meet the prescribed acceleration (false: none in range did,
    /// and the largest `Ki` was returned).
    pub met: bool,
}

/// What a training run reports; saved as `metrics.json` beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Model kind.
    pub model: String,
    /// Number of epochs (learning cycles) run.
    pub epochs: usize,
    /// Number of training patterns.
    pub n_train: usize,
    /// Loss before the first update (model's own loss definition).
    pub initial_loss: f64,
    /// Loss after the last epoch.
    pub final_loss: f64,
    /// Loss after each epoch.
    pub loss_history: Vec<f64>,
    /// Wall-clock training time (s).
    pub train_seconds: f64,
}

/// Load any saved gain model, dispatching on the `kind` recorded in `dir/config.json`.
pub fn load_gain_model(dir: impl AsRef<Path>) -> Result<Box<dyn GainModel>, NnError> {
    let dir = dir.as_ref();
    match read_kind(dir)?.as_str() {
        bpn::KIND => Ok(Box::new(bpn::Bpn::load(dir)?)),
        mlp::KIND => Ok(Box::new(mlp::Mlp::load(dir)?)),
        surrogate::KIND => Ok(Box::new(surrogate::Surrogate::load(dir)?)),
        other => Err(NnError::ModelMismatch {
            dir: dir.to_path_buf(),
            expected: "bpn, mlp or surrogate".into(),
            found: other.into(),
        }),
    }
}

/// The `kind` field of `dir/config.json`.
pub fn read_kind(dir: &Path) -> Result<String, NnError> {
    let path = dir.join(CONFIG_FILE);
    let text = read_text(&path)?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| NnError::Config {
        path: path.clone(),
        message: e.to_string(),
    })?;
    value
        .get("kind")
        .and_then(|k| k.as_str())
        .map(str::to_string)
        .ok_or_else(|| NnError::Config {
            path,
            message: "no string field `kind`".into(),
        })
}

fn read_text(path: &Path) -> Result<String, NnError> {
    std::fs::read_to_string(path).map_err(|e| data::open_error(path, e))
}

/// Check that `dir` holds a model of kind `expected` and parse its config.
pub(crate) fn load_config<C: burn::config::Config>(
    dir: &Path,
    expected: &str,
) -> Result<C, NnError> {
    let found = read_kind(dir)?;
    if found != expected {
        return Err(NnError::ModelMismatch {
            dir: dir.to_path_buf(),
            expected: expected.into(),
            found,
        });
    }
    let path = dir.join(CONFIG_FILE);
    C::load(&path).map_err(|e| NnError::Config {
        path,
        message: e.to_string(),
    })
}

/// Write `config.json`, the weights and `metrics.json` into `dir` (created if needed).
pub(crate) fn save_parts<C: burn::config::Config, M: burn::module::Module>(
    dir: &Path,
    config: &C,
    module: M,
    report: Option<&TrainReport>,
) -> Result<(), NnError> {
    std::fs::create_dir_all(dir).map_err(|e| NnError::Io {
        path: dir.to_path_buf(),
        source: e,
    })?;
    let path = dir.join(CONFIG_FILE);
    config
        .save(&path)
        .map_err(|e| NnError::Io { path, source: e })?;
    let path = dir.join(WEIGHTS_FILE);
    module.save_file(&path).map_err(|e| NnError::Record {
        path: path.clone(),
        message: e.to_string(),
    })?;
    if let Some(report) = report {
        let path = dir.join(METRICS_FILE);
        let text = serde_json::to_string_pretty(report).map_err(|e| NnError::Config {
            path: path.clone(),
            message: e.to_string(),
        })?;
        std::fs::write(&path, text).map_err(|e| NnError::Io { path, source: e })?;
    }
    Ok(())
}

/// Load weights from `dir` into `module` (same architecture) and read `metrics.json` if any.
/// Load a trained model of `kind` from `dir`: its config (which must carry fitted normalisers,
/// `has_norms`), a module built by `init` from it, the weights into that module and the report.
pub(crate) fn load_trained<C: burn::config::Config, M: burn::module::Module>(
    dir: &Path,
    kind: &str,
    has_norms: impl Fn(&C) -> bool,
    init: impl FnOnce(&C, &Device) -> M,
) -> Result<(C, M, Device, Option<TrainReport>), NnError> {
    let config: C = load_config(dir, kind)?;
    if !has_norms(&config) {
        return Err(NnError::Config {
            path: dir.join(CONFIG_FILE),
            message: format!("untrained {kind} config: no normalisers"),
        });
    }
    let device = device();
    let module = init(&config, &device);
    let (net, report) = load_parts(dir, module)?;
    Ok((config, net, device, report))
}

pub(crate) fn load_parts<M: burn::module::Module>(
    dir: &Path,
    module: M,
) -> Result<(M, Option<TrainReport>), NnError> {
    let path = dir.join(WEIGHTS_FILE);
    if !path.exists() {
        return Err(NnError::MissingFile { path });
    }
    let module = module.try_load_file(&path).map_err(|e| NnError::Record {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let path = dir.join(METRICS_FILE);
    let report = if path.exists() {
        let text = read_text(&path)?;
        Some(serde_json::from_str(&text).map_err(|e| NnError::Config {
            path,
            message: e.to_string(),
        })?)
    } else {
        None
    };
    Ok((module, report))
}

/// A standard normal sample (Box-Muller) from `rng`.
pub(crate) fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// A seeded generator.
pub(crate) fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A `[rows, cols]` tensor from a row-major buffer.
pub(crate) fn tensor2(data: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [rows, cols]), device)
}

/// The values of a tensor as `f64`.
pub(crate) fn to_vec(t: Tensor<2>) -> Vec<f64> {
    t.into_data()
        .try_into_vec::<f32>()
        .expect("float tensor holds f32")
        .into_iter()
        .map(f64::from)
        .collect()
}

/// A linear layer `[d_in -> d_out]` whose weights are `N(0, std^2)` and biases zero (or also
/// Gaussian when `gaussian_bias`), drawn from `rng`.
pub(crate) fn linear(
    d_in: usize,
    d_out: usize,
    std: f64,
    gaussian_bias: bool,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> Linear {
    let w: Vec<f64> = (0..d_in * d_out).map(|_| std * gaussian(rng)).collect();
    let b: Vec<f64> = (0..d_out)
        .map(|_| {
            if gaussian_bias {
                std * gaussian(rng)
            } else {
                0.0
            }
        })
        .collect();
    linear_from(&w, &b, d_in, d_out, device)
}

/// A linear layer `[d_in -> d_out]` with the given row-major weights `[d_in, d_out]` and biases.
pub(crate) fn linear_from(
    w: &[f64],
    b: &[f64],
    d_in: usize,
    d_out: usize,
    device: &Device,
) -> Linear {
    let w: Vec<f32> = w.iter().map(|&x| x as f32).collect();
    let b: Vec<f32> = b.iter().map(|&x| x as f32).collect();
    Linear {
        weight: Param::from_tensor(tensor2(w, d_in, d_out, device)),
        bias: Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b, [d_out]),
            device,
        ))),
    }
}

/// The weights `[d_in, d_out]` (row major) and biases of a linear layer, as `f64`.
pub(crate) fn linear_parts(layer: &Linear) -> (Vec<f64>, Vec<f64>) {
    let w = to_vec(layer.weight.val());
    let b = layer
        .bias
        .as_ref()
        .map(|b| {
            b.val()
                .into_data()
                .try_into_vec::<f32>()
                .expect("float tensor holds f32")
                .into_iter()
                .map(f64::from)
                .collect()
        })
        .unwrap_or_default();
    (w, b)
}

/// The `ok` rows of `rows`, or an error naming what is missing.
pub(crate) fn training_rows(rows: &[DatabaseRow]) -> Result<Vec<DatabaseRow>, NnError> {
    let ok = data::ok_rows(rows);
    if ok.len() < 2 {
        return Err(NnError::InvalidInput(format!(
            "need at least 2 rows with status `ok` to train, got {} of {}",
            ok.len(),
            rows.len()
        )));
    }
    Ok(ok)
}

/// A fresh, empty folder for a test.
#[cfg(test)]
pub(crate) fn test_dir(tag: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("maglev_nn_{tag}_{}_{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A synthetic learning database with a known structure: the vehicle acceleration falls with
/// `Ki` and peaks at the 360 km/h resonance, the guideway acceleration depends on speed only.
#[cfg(test)]
pub(crate) fn synthetic_database(speeds: &[f64], kis: &[f64]) -> Vec<DatabaseRow> {
    let mut rows = Vec::new();
    for &v in speeds {
        for &ki in kis {
            rows.push(DatabaseRow {
                speed_kmh: v,
                a_v_max: synthetic_a_v(v, ki),
                a_g_max: synthetic_a_g(v),
                kp: kp_from_ki(ki, ZETA, GAMMA0),
                ki,
                status: data::STATUS_OK.into(),
            });
        }
    }
    rows
}

/// `a_v = 0.5/(1+ki) * (1 + 0.5 exp(-((v-360)/30)^2))`.
#[cfg(test)]
pub(crate) fn synthetic_a_v(v: f64, ki: f64) -> f64 {
    0.5 / (1.0 + ki) * (1.0 + 0.5 * (-((v - 360.0) / 30.0).powi(2)).exp())
}

/// `a_g = 0.3 + 0.1 v/100 + exp(-((v-360)/40)^2)`.
#[cfg(test)]
pub(crate) fn synthetic_a_g(v: f64) -> f64 {
    0.3 + 0.1 * v / 100.0 + (-((v - 360.0) / 40.0).powi(2)).exp()
}

/// The paper's grid: speeds 100..600 step `dv`, Ki 0.25..10 step `dki`.
#[cfg(test)]
pub(crate) fn grid(v_step: f64, ki_step: f64) -> (Vec<f64>, Vec<f64>) {
    let speeds = (0..)
        .map(|i| 100.0 + v_step * i as f64)
        .take_while(|v| *v <= 600.0 + 1e-9)
        .collect();
    let kis = (1..)
        .map(|i| ki_step * i as f64)
        .take_while(|k| *k <= 10.0 + 1e-9)
        .collect();
    (speeds, kis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kp_formula_matches_paper_extremes() {
        // Sec. 5.3: the largest gains are Kp = 0.51, Ki = 10.
        assert!((kp_from_ki(10.0, ZETA, GAMMA0) - 0.512).abs() < 1e-3);
        let (speeds, kis) = grid(10.0, 0.25);
        assert_eq!(speeds.len(), 51);
        assert_eq!(kis.len(), 40);
    }

    #[test]
    fn models_are_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<bpn::Bpn>();
        check::<mlp::Mlp>();
        check::<surrogate::Surrogate>();
        check::<crate::baseline::DatabaseBaseline>();
    }

    #[test]
    fn loading_an_unknown_folder_is_a_clear_error() {
        let dir = test_dir("unknown");
        let err = load_gain_model(&dir).err().unwrap();
        assert!(err.to_string().contains("config.json"), "{err}");
    }
}
