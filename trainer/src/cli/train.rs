//! `trainer bpn | mlp | surrogate`: train a gain model on the learning database, score it on
//! the paper's protocol and the honest one, and save weights, config and metrics.

use super::{CliError, Context};
use crate::defaults::TRAIN_SEED;
use crate::nn::artifact::{Architecture, Trained};
use crate::nn::bpn::{BpnArchitecture, BpnConfig};
use crate::nn::data::{ok_rows, read_database};
use crate::nn::metrics::{run_protocol, Protocol};
use crate::nn::mlp::{MlpArchitecture, MlpConfig};
use crate::nn::surrogate::{SurrogateArchitecture, SurrogateConfig};
use crate::nn::{GainModel, KpRule, NnError};
use crate::results::{self, DatabaseRow, Evaluation, ModelKind, EVALUATION_FILE};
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
}

impl From<NnError> for CliError {
    fn from(e: NnError) -> Self {
        CliError::classify(e.is_input(), e)
    }
}

/// The hyper-parameters of a model trained by the command line: each model's defaults with the
/// command's seed and epochs, and the database's Kp rule.
pub trait CliConfig: Architecture {
    /// The configuration for `args` and the database's Kp `rule`.
    fn cli_config(args: &TrainArgs, rule: KpRule) -> Self::Config;
}

impl CliConfig for BpnArchitecture {
    fn cli_config(args: &TrainArgs, _rule: KpRule) -> BpnConfig {
        let c = BpnConfig::new().with_seed(args.seed);
        match args.epochs {
            Some(e) => c.with_epochs(e),
            None => c,
        }
    }
}

impl CliConfig for MlpArchitecture {
    fn cli_config(args: &TrainArgs, _rule: KpRule) -> MlpConfig {
        let c = MlpConfig::new().with_seed(args.seed);
        match args.epochs {
            Some(e) => c.with_epochs(e),
            None => c,
        }
    }
}

impl CliConfig for SurrogateArchitecture {
    fn cli_config(args: &TrainArgs, rule: KpRule) -> SurrogateConfig {
        SurrogateConfig::new()
            .with_forward(MlpArchitecture::cli_config(args, rule))
            .with_kp_rule(rule)
    }
}

/// Train `kind`: both protocols, then the final model on every `ok` row; save it with its
/// `evaluation.json`. Returns the model folder.
pub fn train(kind: ModelKind, args: &TrainArgs) -> Result<PathBuf, CliError> {
    match kind {
        ModelKind::Bpn => train_as::<BpnArchitecture>(args),
        ModelKind::Mlp => train_as::<MlpArchitecture>(args),
        ModelKind::Surrogate => train_as::<SurrogateArchitecture>(args),
    }
}

fn train_as<A: CliConfig + 'static>(args: &TrainArgs) -> Result<PathBuf, CliError>
where
    Trained<A>: GainModel,
{
    if args.epochs == Some(0) {
        return Err(CliError::Input(
            "invalid argument: --epochs = 0: an integer >= 1".into(),
        ));
    }
    let name = A::KIND.name();
    let rows = ok_rows(&read_database(&args.database)?);
    let config = A::cli_config(args, KpRule::of_database(&args.database));
    let fit = |r: &[DatabaseRow]| Trained::<A>::train(&config, r);
    let mut protocols = Vec::new();
    for protocol in [Protocol::paper(), Protocol::honest()] {
        let report = run_protocol(&rows, &protocol, |r| {
            fit(r).map(|m| Box::new(m) as Box<dyn GainModel>)
        })?;
        eprintln!(
            "{name} {:>6} protocol: rho_Kp = {:.4}, rho_Ki = {:.4} on {} test rows ({} train, {:.2} s)",
            report.protocol.as_str(),
            report.rho_kp,
            report.rho_ki,
            report.n_test,
            report.n_train,
            report.train_seconds
        );
        protocols.push(report);
    }
    let model = fit(&rows)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new(results::ARTIFACTS_DIR).join(name));
    let evaluation = Evaluation {
        model: A::KIND,
        database: args.database.display().to_string(),
        protocols,
    };
    save_folder(&out, |staging| {
        model.save(staging)?;
        Ok(results::write_json(
            &staging.join(EVALUATION_FILE),
            &evaluation,
        )?)
    })?;
    eprintln!("{name} saved to {}", out.display());
    Ok(out)
}

/// Fill a fresh sibling folder of `out` with `fill`, then swap it in: a crash never leaves half
/// a model.
fn save_folder(
    out: &Path,
    fill: impl FnOnce(&Path) -> Result<(), NnError>,
) -> Result<(), CliError> {
    let staging = out.with_extension("staging");
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging).runtime(|| format!("cannot create {}", staging.display()))?;
    fill(&staging).map_err(|e| CliError::Runtime(e.to_string()))?;
    let _ = std::fs::remove_dir_all(out);
    std::fs::rename(&staging, out).runtime(|| format!("cannot move model to {}", out.display()))
}
