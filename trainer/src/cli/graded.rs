//! `trainer graded`: the arguments of the study of gains that adapt to the track
//! (`docs/model.md` 5.10), checked and handed to [`crate::studies::graded::run`], which
//! writes `results/graded/`.

use super::{CliError, ConfigArgs, Context, Folders};
use crate::studies::graded::run::{self, Study};
use clap::Args;
use maglev_env::benchmark::{
    parse_range, AV_SCALE_LEVELS, A_RST, GRADED_DATABASE_SEEDS, GRADED_SEEDS, GRADED_SPEEDS,
};

/// Arguments of `trainer graded`.
#[derive(Debug, Clone, Args)]
pub struct GradedArgs {
    /// Base configuration (default: the resonance preset).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The results and models folders.
    #[command(flatten)]
    pub folders: Folders,
    /// Speeds (km/h).
    #[arg(long, default_value = GRADED_SPEEDS)]
    pub speeds: String,
    /// Track-quality levels (factors on Av), comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = AV_SCALE_LEVELS)]
    pub levels: Vec<f64>,
    /// Irregularity seeds of the database (the models and the level schedule are chosen on
    /// these).
    #[arg(long = "database-seeds", value_delimiter = ',', default_values_t = GRADED_DATABASE_SEEDS)]
    pub database_seeds: Vec<u64>,
    /// Hold-out irregularity seeds of the benchmark (never in the database).
    #[arg(long, value_delimiter = ',', default_values_t = GRADED_SEEDS)]
    pub seeds: Vec<u64>,
    /// Prescribed accelerations a_rst (m/s^2); the goals use 0.05 and 0.20.
    #[arg(long = "a-rst", value_delimiter = ',', default_values_t = A_RST)]
    pub a_rst: Vec<f64>,
    /// Learning cycles of every model (default: each model's own).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Rebuild the tables even when matching ones exist.
    #[arg(long)]
    pub force: bool,
}

/// The track levels `levels` of the flag `flag`: finite numbers >= 0.
pub fn check_levels(flag: &str, levels: &[f64]) -> Result<(), CliError> {
    match levels.iter().find(|l| !(l.is_finite() && **l >= 0.0)) {
        Some(bad) => Err(CliError::Input(format!(
            "invalid argument: {flag} {bad}: finite numbers >= 0 (factors on Av)"
        ))),
        None => Ok(()),
    }
}

/// Entry point of `trainer graded`.
pub fn run(args: &GradedArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let speeds = parse_range(&args.speeds).input(|| "--speeds")?;
    check_levels("--levels", &args.levels)?;
    if let Some(bad) = args.a_rst.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
        return Err(CliError::Input(format!(
            "invalid argument: --a-rst {bad}: finite numbers > 0 (m/s^2)"
        )));
    }
    if let Some(s) = args.seeds.iter().find(|s| args.database_seeds.contains(s)) {
        return Err(CliError::Input(format!(
            "invalid argument: --seeds {s}: a hold-out seed must not be a database seed ({:?})",
            args.database_seeds
        )));
    }
    let section = run::run(&Study {
        base,
        speeds,
        levels: args.levels.clone(),
        database_seeds: args.database_seeds.clone(),
        seeds: args.seeds.clone(),
        a_rst: args.a_rst.clone(),
        epochs: args.epochs,
        force: args.force,
        results: args.folders.results.clone(),
        artifacts: args.folders.artifacts.clone(),
    })?;
    for g in &section.goals {
        eprintln!("{g}");
    }
    Ok(())
}
