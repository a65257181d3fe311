//! Neural gain models for the neuro-PI controller (Yau, Sec. 4 and 5.3-5.4), built on burn.
//!
//! Three models map the operating point of a vehicle to PI gains `(Kp, Ki)`:
//!
//! - [`bpn::Bpn`]: the paper's 3:16:2 sigmoid back-propagation network (Eq. 23-25);
//! - [`mlp::Mlp`]: a modern MLP (standardised data, GELU, Adam, mini-batches);
//! - [`surrogate::Surrogate`]: a forward model `a_v_max = f(v, a_g_max, Ki)` inverted by a
//!   monotone search for the smallest `Ki` meeting a prescribed acceleration.
//!
//! Each is an [`artifact::Architecture`]; [`artifact::Trained`] holds the hyper-parameters,
//! fitted state, weights and report of any of them and implements [`GainModel`]. Inputs follow
//! the paper: `(v, a_v, a_g)` where, for the neuro-PI use (Sec. 5.4), `a_v` is the restricted
//! acceleration `a_rst`.
//!
//! Tensors live on burn's NdArray CPU backend ([`device`], [`train_device`]); weights are
//! initialised from seeded ChaCha generators on the host, so fixed seeds give identical
//! results.

pub mod artifact;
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

pub use artifact::{TrainReport, Trained};
pub use data::{NnError, Normaliser, Scaling};

use crate::results::{DatabaseRow, ModelKind};

/// The Kp rule of the learning database, `Kp = 2 zeta sqrt(Gamma0 Ki)` (Eq. 10, Sec. 5.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KpRule {
    /// Equivalent damping ratio zeta.
    pub zeta: f64,
    /// The plant constant Gamma0 = 2 p0 (h0/i0)^2 (H m, from `Params::gamma0_inductance`).
    pub gamma0: f64,
}

impl KpRule {
    /// The paper's rule: zeta = 0.4 and the resonance preset's Gamma0 (0.04096).
    pub fn paper() -> Self {
        Self {
            zeta: maglev_env::benchmark::ZETA,
            gamma0: maglev_env::Params::resonance().gamma0_inductance(),
        }
    }

    /// The rule a database was built with, from its metadata (the paper's without it).
    pub fn of_database(database: &Path) -> Self {
        crate::results::read_json::<crate::studies::paper::database::DatabaseMeta>(
            &crate::results::meta_path(database),
        )
        .map(|m| Self {
            zeta: m.grid.zeta,
            gamma0: m.params.gamma0_inductance(),
        })
        .unwrap_or_else(|_| Self::paper())
    }

    /// The proportional gain Kp (V m/A) paired with `ki` (V m/A/s; negative is taken as 0).
    pub fn kp(&self, ki: f64) -> f64 {
        maglev_env::params::kp_from_zeta(self.zeta, self.gamma0, ki.max(0.0))
    }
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

/// Load any saved gain model, dispatching on the `kind` recorded in `dir/config.json`.
pub fn load_gain_model(dir: impl AsRef<Path>) -> Result<Box<dyn GainModel>, NnError> {
    let dir = dir.as_ref();
    Ok(match artifact::read_kind(dir)? {
        ModelKind::Bpn => Box::new(bpn::Bpn::load(dir)?),
        ModelKind::Mlp => Box::new(mlp::Mlp::load(dir)?),
        ModelKind::Surrogate => Box::new(surrogate::Surrogate::load(dir)?),
    })
}

/// A standard normal sample from `rng` (rand_distr's ziggurat).
pub(crate) fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(rand_distr::StandardNormal)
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
pub(crate) fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f64> {
    t.into_data().iter::<f32>().map(f64::from).collect()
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
        .map(|b| to_vec(b.val()))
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
                kp: KpRule::paper().kp(ki),
                ki,
                status: maglev_env::Status::Ok,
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
        let rule = KpRule::paper();
        assert!((rule.gamma0 - 0.04096).abs() < 1e-12, "{rule:?}");
        assert!((rule.kp(10.0) - 0.512).abs() < 1e-12);
        assert_eq!(rule.kp(-1.0), 0.0);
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
        check::<crate::studies::paper::evaluation::baseline::DatabaseBaseline>();
    }

    #[test]
    fn loading_an_unknown_folder_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = load_gain_model(dir.path()).err().unwrap();
        assert!(err.is_input());
        assert!(err.to_string().contains("config.json"), "{err}");
        std::fs::write(dir.path().join("config.json"), r#"{"kind":"svm"}"#).unwrap();
        let err = load_gain_model(dir.path()).err().unwrap();
        assert!(
            err.to_string().contains("svm") && err.to_string().contains("surrogate"),
            "{err}"
        );
        assert!(err.to_string().contains("config.json"), "{err}");
    }
}
