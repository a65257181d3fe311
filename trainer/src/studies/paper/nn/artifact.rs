//! One trained-model artifact for every gain model: hyper-parameters (a burn `Config`), the
//! state fitted by training (normalisers, ranges), the burn network and the training report,
//! saved and loaded in one way.
//!
//! A model folder holds [`CONFIG_FILE`] (`{"kind", "config", "fitted"}`), the weights
//! [`WEIGHTS_FILE`] (burn burnpack record) and [`METRICS_FILE`] (the [`TrainReport`]). A model
//! is an [`Architecture`]; [`Trained`] does the rest.

use std::fmt::Debug;
use std::path::Path;
use std::time::Instant;

use burn::module::Module;
use burn::tensor::{Device, Tensor};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::data::{NnError, Normaliser};
use super::GainModel;
use crate::results::{read_json, write_json, DatabaseRow, FileError, ModelKind};

/// File name of a model's configuration: kind, hyper-parameters and fitted state.
pub const CONFIG_FILE: &str = "config.json";
/// File name of a model's weights (burn burnpack record).
pub const WEIGHTS_FILE: &str = "model.bpk";
/// File name of a model's training report.
pub const METRICS_FILE: &str = "metrics.json";

/// What a training run reports; saved as [`METRICS_FILE`] beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Model kind.
    pub model: ModelKind,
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

/// The loss record of a fit, completed into a [`TrainReport`] by [`Fit::report`].
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Loss before the first update.
    pub initial_loss: f64,
    /// Loss after the last epoch.
    pub final_loss: f64,
    /// Loss after each epoch.
    pub loss_history: Vec<f64>,
}

impl Fit {
    /// The report of a fit of `kind` on `n_train` patterns that started at `start`.
    pub fn report(self, kind: ModelKind, n_train: usize, start: Instant) -> TrainReport {
        TrainReport {
            model: kind,
            epochs: self.loss_history.len(),
            n_train,
            initial_loss: self.initial_loss,
            final_loss: self.final_loss,
            loss_history: self.loss_history,
            train_seconds: start.elapsed().as_secs_f64(),
        }
    }
}

/// Input and output normalisers fitted by training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisers {
    /// Input normaliser.
    pub input: Normaliser,
    /// Output (target) normaliser.
    pub output: Normaliser,
}

impl Normalisers {
    /// Normalise `inputs`, run `forward` on them as one `[n, 3]` tensor on `device` and map
    /// each output row back to raw units.
    pub fn apply(
        &self,
        inputs: &[[f64; 3]],
        device: &Device,
        forward: impl FnOnce(Tensor<2>) -> Tensor<2>,
    ) -> Vec<Vec<f64>> {
        if inputs.is_empty() {
            return Vec::new();
        }
        let x = super::tensor2(self.input.transform_flat(inputs), inputs.len(), 3, device);
        super::to_vec(forward(x))
            .chunks(self.output.dim().max(1))
            .map(|o| self.output.inverse(o))
            .collect()
    }

    /// [`Normalisers::apply`] for a model whose outputs are the gains `(Kp, Ki)`.
    pub fn gains(
        &self,
        inputs: &[[f64; 3]],
        device: &Device,
        forward: impl FnOnce(Tensor<2>) -> Tensor<2>,
    ) -> Vec<(f64, f64)> {
        self.apply(inputs, device, forward)
            .iter()
            .map(|g| (g[0], g[1]))
            .collect()
    }
}

/// A gain model's type-level description: its hyper-parameters, fitted state, network, how
/// it is trained and how it predicts.
pub trait Architecture: Sized {
    /// The model kind recorded in [`CONFIG_FILE`].
    const KIND: ModelKind;
    /// Hyper-parameters (a burn `Config`).
    type Config: burn::config::Config + Clone + Send + Sync;
    /// State fitted by training (normalisers, ranges).
    type Fitted: Serialize + DeserializeOwned + Clone + Debug + Send + Sync;
    /// The burn network.
    type Net: Module + Sync;

    /// A fresh network of the configured architecture (weights are overwritten on load).
    fn init(config: &Self::Config, device: &Device) -> Self::Net;

    /// Train on the `ok` rows of `rows`.
    fn fit(config: &Self::Config, rows: &[DatabaseRow]) -> Result<Trained<Self>, NnError>;

    /// Gains `(Kp, Ki)` for each `[speed_kmh, a_v, a_g]`.
    fn predict(model: &Trained<Self>, inputs: &[[f64; 3]]) -> Vec<(f64, f64)>;
}

/// A trained (or loaded) gain model of architecture `A`.
#[derive(Debug)]
pub struct Trained<A: Architecture> {
    config: A::Config,
    fitted: A::Fitted,
    net: A::Net,
    device: Device,
    report: Option<TrainReport>,
}

/// The contents of [`CONFIG_FILE`].
#[derive(Debug, Serialize, Deserialize)]
struct Header<C, F> {
    kind: ModelKind,
    config: C,
    fitted: F,
}

#[derive(Deserialize)]
struct KindOnly {
    kind: ModelKind,
}

impl<A: Architecture> Trained<A> {
    /// A model from its parts (the network on the inference device).
    pub fn new(config: A::Config, fitted: A::Fitted, net: A::Net, report: TrainReport) -> Self {
        Self {
            config,
            fitted,
            net,
            device: super::device(),
            report: Some(report),
        }
    }

    /// Train on the `ok` rows of `rows` with `config`.
    pub fn train(config: &A::Config, rows: &[DatabaseRow]) -> Result<Self, NnError> {
        A::fit(config, rows)
    }

    /// The hyper-parameters.
    pub fn config(&self) -> &A::Config {
        &self.config
    }

    /// The fitted state.
    pub fn fitted(&self) -> &A::Fitted {
        &self.fitted
    }

    /// The network.
    pub fn net(&self) -> &A::Net {
        &self.net
    }

    /// The device the network lives on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The training report (`None` for a loaded model without [`METRICS_FILE`]).
    pub fn report(&self) -> Option<&TrainReport> {
        self.report.as_ref()
    }

    /// Save [`CONFIG_FILE`], [`WEIGHTS_FILE`] and [`METRICS_FILE`] into `dir` (created if
    /// needed).
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), NnError> {
        let dir = dir.as_ref();
        let header = Header {
            kind: A::KIND,
            config: &self.config,
            fitted: &self.fitted,
        };
        write_json(&dir.join(CONFIG_FILE), &header)?;
        let path = dir.join(WEIGHTS_FILE);
        self.net
            .clone()
            .save_file(&path)
            .map_err(|e| NnError::Record {
                path: path.clone(),
                message: e.to_string(),
            })?;
        if let Some(report) = &self.report {
            write_json(&dir.join(METRICS_FILE), report)?;
        }
        Ok(())
    }

    /// Load a model saved by [`Trained::save`]; a folder of another model kind is an
    /// [`NnError::ModelMismatch`].
    pub fn load(dir: impl AsRef<Path>) -> Result<Self, NnError> {
        let dir = dir.as_ref();
        let found = read_kind(dir)?;
        if found != A::KIND {
            return Err(NnError::ModelMismatch {
                dir: dir.to_path_buf(),
                expected: A::KIND.name().into(),
                found: found.name().into(),
            });
        }
        let header: Header<A::Config, A::Fitted> = read_json(&dir.join(CONFIG_FILE))?;
        let device = super::device();
        let path = dir.join(WEIGHTS_FILE);
        if !path.is_file() {
            return Err(FileError::Missing { path }.into());
        }
        let net = A::init(&header.config, &device)
            .try_load_file(&path)
            .map_err(|e| NnError::Record {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let metrics = dir.join(METRICS_FILE);
        let report = if metrics.is_file() {
            Some(read_json(&metrics)?)
        } else {
            None
        };
        Ok(Self {
            config: header.config,
            fitted: header.fitted,
            net,
            device,
            report,
        })
    }
}

impl<A: Architecture> GainModel for Trained<A> {
    fn name(&self) -> &str {
        A::KIND.name()
    }

    fn predict_gains(&self, speed_kmh: f64, a_v: f64, a_g: f64) -> (f64, f64) {
        A::predict(self, &[[speed_kmh, a_v, a_g]])[0]
    }

    fn predict_batch(&self, inputs: &[[f64; 3]]) -> Vec<(f64, f64)> {
        A::predict(self, inputs)
    }
}

/// The model kind recorded in `dir/config.json`.
pub fn read_kind(dir: &Path) -> Result<ModelKind, NnError> {
    Ok(read_json::<KindOnly>(&dir.join(CONFIG_FILE))?.kind)
}
