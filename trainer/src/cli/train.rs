//! `trainer bpn | mlp | surrogate`: the arguments of a training, handed to
//! [`crate::studies::paper::train::train`] (the model's folder, its metrics and its rows of
//! `results/paper/fig12_predictions.csv`, Fig. 12).

use super::CliError;
use crate::defaults::TRAIN_SEED;
use crate::results::{self, ModelKind};
use crate::studies::paper::files::{DIR, FIG12_PREDICTIONS_FILE};
use crate::studies::paper::train::{self, Training};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments shared by the three training commands.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// The learning database (from `trainer database`).
    #[arg(long, default_value_os_t = results::default_database())]
    pub database: PathBuf,
    /// Output folder (default: artifacts/<model>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Learning cycles (default: 1000 for the BPN, 200 for the MLP and the surrogate).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Seed of the initial weights, the noise and the shuffling.
    #[arg(long, default_value_t = TRAIN_SEED)]
    pub seed: u64,
    /// The per-pattern predictions on the test patterns (Fig. 12): this model's rows are
    /// replaced, the other models' kept.
    #[arg(long, default_value_os_t = default_predictions())]
    pub predictions: PathBuf,
}

/// The default predictions file, `results/paper/fig12_predictions.csv`.
pub fn default_predictions() -> PathBuf {
    Path::new(results::RESULTS_DIR)
        .join(DIR)
        .join(FIG12_PREDICTIONS_FILE)
}

/// Entry point of `trainer bpn`, `mlp` and `surrogate`: train `kind`.
pub fn run(kind: ModelKind, args: &TrainArgs) -> Result<(), CliError> {
    train::train(
        kind,
        &Training {
            database: args.database.clone(),
            out: args
                .out
                .clone()
                .unwrap_or_else(|| Path::new(results::ARTIFACTS_DIR).join(kind.name())),
            epochs: args.epochs,
            seed: args.seed,
            predictions: args.predictions.clone(),
        },
    )?;
    Ok(())
}
