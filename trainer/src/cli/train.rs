//! `trainer bpn | mlp | surrogate`: train a gain model on the learning database, score it on
//! the paper's protocol and the honest one, and save weights, config and metrics.

use super::CliError;
use crate::cli::database::meta_path;
use crate::database::DatabaseMeta;
use crate::nn::bpn::{Bpn, BpnConfig};
use crate::nn::data::{ok_rows, read_database, DatabaseRow};
use crate::nn::metrics::{run_protocol, Protocol, ProtocolReport};
use crate::nn::mlp::{Mlp, MlpConfig};
use crate::nn::surrogate::{Surrogate, SurrogateConfig};
use crate::nn::{GainModel, NnError};
use clap::{Args, ValueEnum};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The model kinds trained by the `trainer` command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The paper's back-propagation network 3:16:2 (Section 4, Eq. 23-25).
    Bpn,
    /// A modern MLP (GELU, Adam, mini-batches, standardised inputs).
    Mlp,
    /// Inverse-by-forward-model: a_v,max = f(v, a_g,max, Ki), smallest Ki meeting a_rst.
    Surrogate,
}

impl ModelKind {
    /// The folder name under the artifacts folder.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Bpn => "bpn",
            ModelKind::Mlp => "mlp",
            ModelKind::Surrogate => "surrogate",
        }
    }

    /// All kinds.
    pub const ALL: [ModelKind; 3] = [ModelKind::Bpn, ModelKind::Mlp, ModelKind::Surrogate];
}

/// Arguments shared by the three training commands.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    /// The learning database (from `trainer database`).
    #[arg(long, default_value = "results/database.csv")]
    pub database: PathBuf,
    /// Output folder (default: artifacts/<model>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Learning cycles (default: 1000 for the BPN, 200 for the MLP and the surrogate).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Seed of the initial weights, the noise and the shuffling.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
}

/// What `evaluation.json` holds beside the weights.
#[derive(Debug, Serialize)]
pub struct Evaluation {
    /// Model kind.
    pub model: ModelKind,
    /// The database trained on.
    pub database: String,
    /// Paper protocol (train on all, test on a random 1020) and the honest one (held-out
    /// speeds and gains).
    pub protocols: Vec<ProtocolReport>,
}

fn nn_input(e: NnError) -> CliError {
    match e {
        NnError::Io { .. } | NnError::Record { .. } => CliError::Runtime(e.to_string()),
        _ => CliError::Input(e.to_string()),
    }
}

/// The Kp rule's (zeta, Gamma0) of the database, from its metadata (Table 2 values otherwise).
fn kp_rule(database: &Path) -> (f64, f64) {
    std::fs::read_to_string(meta_path(database))
        .ok()
        .and_then(|t| serde_json::from_str::<DatabaseMeta>(&t).ok())
        .map(|m| (m.grid.zeta, m.params.gamma0_inductance()))
        .unwrap_or_else(|| (0.4, maglev_env::Params::resonance().gamma0_inductance()))
}

/// The zeta of the database's Kp rule (0.4 when it has no metadata).
pub fn database_zeta(database: &Path) -> f64 {
    kp_rule(database).0
}

/// A trainer for `kind` with these arguments.
fn trainer_for(
    kind: ModelKind,
    args: &TrainArgs,
    rule: (f64, f64),
) -> impl Fn(&[DatabaseRow]) -> Result<Box<dyn TrainedModel>, NnError> {
    let (epochs, seed) = (args.epochs, args.seed);
    move |rows: &[DatabaseRow]| -> Result<Box<dyn TrainedModel>, NnError> {
        Ok(match kind {
            ModelKind::Bpn => {
                let c = BpnConfig::new().with_seed(seed);
                let c = if let Some(e) = epochs {
                    c.with_epochs(e)
                } else {
                    c
                };
                Box::new(Bpn::train(&c, rows)?)
            }
            ModelKind::Mlp => {
                let c = MlpConfig::new().with_seed(seed);
                let c = if let Some(e) = epochs {
                    c.with_epochs(e)
                } else {
                    c
                };
                Box::new(Mlp::train(&c, rows)?)
            }
            ModelKind::Surrogate => {
                let c = SurrogateConfig::new()
                    .with_seed(seed)
                    .with_zeta(rule.0)
                    .with_gamma0(rule.1);
                let c = if let Some(e) = epochs {
                    c.with_epochs(e)
                } else {
                    c
                };
                Box::new(Surrogate::train(&c, rows)?)
            }
        })
    }
}

/// A trained model that can also be saved.
pub trait TrainedModel: GainModel {
    /// Save into `dir`.
    fn save_to(&self, dir: &Path) -> Result<(), NnError>;
    /// As a plain gain model.
    fn as_gain_model(self: Box<Self>) -> Box<dyn GainModel>;
}

macro_rules! trained {
    ($t:ty) => {
        impl TrainedModel for $t {
            fn save_to(&self, dir: &Path) -> Result<(), NnError> {
                self.save(dir)
            }
            fn as_gain_model(self: Box<Self>) -> Box<dyn GainModel> {
                self
            }
        }
    };
}
trained!(Bpn);
trained!(Mlp);
trained!(Surrogate);

/// Train `kind`: both protocols, then the final model on every `ok` row; save it.
pub fn train(kind: ModelKind, args: &TrainArgs) -> Result<PathBuf, CliError> {
    if args.epochs == Some(0) {
        return Err(CliError::Input(
            "invalid argument: --epochs = 0: an integer >= 1".into(),
        ));
    }
    let rows = read_database(&args.database).map_err(nn_input)?;
    let rows = ok_rows(&rows);
    let fit = trainer_for(kind, args, kp_rule(&args.database));
    let mut protocols = Vec::new();
    for protocol in [Protocol::paper(), Protocol::honest()] {
        let report = run_protocol(&rows, &protocol, |r| fit(r).map(|m| m.as_gain_model()))
            .map_err(nn_input)?;
        eprintln!(
            "{} {:>6} protocol: rho_Kp = {:.4}, rho_Ki = {:.4} on {} test rows ({} train, {:.2} s)",
            kind.name(),
            report.protocol,
            report.rho_kp,
            report.rho_ki,
            report.n_test,
            report.n_train,
            report.train_seconds
        );
        protocols.push(report);
    }
    let model = fit(&rows).map_err(nn_input)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("artifacts").join(kind.name()));
    // Save into a fresh sibling folder, then swap it in: a crash never leaves half a model.
    let staging = out.with_extension("staging");
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging)
        .map_err(|e| CliError::Runtime(format!("cannot create {}: {e}", staging.display())))?;
    model
        .save_to(&staging)
        .map_err(|e| CliError::Runtime(e.to_string()))?;
    let evaluation = Evaluation {
        model: kind,
        database: args.database.display().to_string(),
        protocols,
    };
    let text =
        serde_json::to_string_pretty(&evaluation).map_err(|e| CliError::Runtime(e.to_string()))?;
    crate::io::write_atomically(&staging.join("evaluation.json"), |w| {
        w.write_all(text.as_bytes())
    })
    .map_err(|e| CliError::Runtime(e.to_string()))?;
    let _ = std::fs::remove_dir_all(&out);
    std::fs::rename(&staging, &out)
        .map_err(|e| CliError::Runtime(format!("cannot move model to {}: {e}", out.display())))?;
    eprintln!("{} saved to {}", kind.name(), out.display());
    Ok(out)
}
