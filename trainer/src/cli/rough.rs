//! `trainer rough`: the arguments of the rough-track study (`docs/model.md` 5.13), checked and
//! handed to [`crate::studies::rough::run`], which writes `results/rough/`.

use super::{CliError, ConfigArgs};
use crate::studies::rough::files::DEFAULT_OUT;
use crate::studies::rough::run::{self, Study};
use crate::studies::rough::TUNING_SEEDS;
use clap::Args;
use maglev_env::benchmark::{parse_range, PSD_SEEDS, PSD_SPEEDS};
use std::path::PathBuf;

/// Arguments of `trainer rough`.
#[derive(Debug, Clone, Args)]
pub struct RoughArgs {
    /// Base configuration (default: the resonance preset; the cases set the PSD guideway,
    /// the seed and the speed).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output folder.
    #[arg(long, default_value = DEFAULT_OUT)]
    pub out: PathBuf,
    /// Speeds (km/h).
    #[arg(long, default_value = PSD_SPEEDS)]
    pub speeds: String,
    /// Tuning seeds (the settings are chosen on these).
    #[arg(long = "tuning-seeds", value_delimiter = ',', default_values_t = TUNING_SEEDS)]
    pub tuning_seeds: Vec<u64>,
    /// Hold-out seeds (never used for a choice).
    #[arg(long, value_delimiter = ',', default_values_t = PSD_SEEDS)]
    pub seeds: Vec<u64>,
    /// Compute the clairvoyant bound of every hold-out case (about a minute per case on 2
    /// cores); without it, a `rough_bound.csv` in the output folder is reused.
    #[arg(long)]
    pub bound: bool,
}

/// Entry point of `trainer rough`.
pub fn run(args: &RoughArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let speeds = parse_range(&args.speeds)
        .map_err(|e| CliError::Input(format!("invalid argument: --speeds: {e}")))?;
    if let Some(s) = args.seeds.iter().find(|s| args.tuning_seeds.contains(s)) {
        return Err(CliError::Input(format!(
            "invalid argument: --seeds: seed {s} is also a tuning seed (the hold-out seeds must be \
             ones the choice never saw)"
        )));
    }
    if args.seeds.is_empty() || args.tuning_seeds.is_empty() {
        return Err(CliError::Input(
            "invalid argument: --seeds and --tuning-seeds need at least one seed each".into(),
        ));
    }
    let section = run::run(&Study {
        base,
        speeds,
        tuning_seeds: args.tuning_seeds.clone(),
        seeds: args.seeds.clone(),
        bound: args.bound,
        out: args.out.clone(),
    })?;
    print!("{}", section.markdown);
    for g in &section.goals {
        eprintln!("rough: {g}");
    }
    Ok(())
}
