//! `trainer reproduce`: the main job, the paper's study end to end; the arguments, handed to
//! [`crate::studies::paper::run`] (database, gain models, neuro-PI evaluation, the graded
//! study, report).

use super::graded::check_levels;
use super::{CliError, ConfigArgs, Context, Folders};
use crate::studies::paper::database::Grid;
use crate::studies::paper::run::{self, Paper};
use clap::Args;
use maglev_env::benchmark::{
    parse_range, AV_SCALE_LEVELS, GRADED_SPEEDS, PAPER_KIS, PAPER_SPEEDS, ZETA,
};

/// Arguments of `trainer reproduce`.
#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Base configuration (default: the resonance preset, Tables 1-2).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The results and models folders.
    #[command(flatten)]
    pub folders: Folders,
    /// Database speeds (km/h).
    #[arg(long, default_value = PAPER_SPEEDS)]
    pub speeds: String,
    /// Database integral gains.
    #[arg(long, default_value = PAPER_KIS)]
    pub kis: String,
    /// Learning cycles for every model (default: each model's own).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Rebuild the database even when a matching one exists.
    #[arg(long)]
    pub force: bool,
    /// Speeds of the graded study (km/h).
    #[arg(long = "graded-speeds", default_value = GRADED_SPEEDS)]
    pub graded_speeds: String,
    /// Track levels of the graded study (factors on Av), comma separated.
    #[arg(long = "graded-levels", value_delimiter = ',', default_values_t = AV_SCALE_LEVELS)]
    pub graded_levels: Vec<f64>,
}

/// Entry point of `trainer reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let grid = Grid {
        speeds: parse_range(&args.speeds).input(|| "--speeds")?,
        kis: parse_range(&args.kis).input(|| "--kis")?,
        zeta: ZETA,
    };
    let base = args.config.load()?;
    let graded_speeds = parse_range(&args.graded_speeds).input(|| "--graded-speeds")?;
    check_levels("--graded-levels", &args.graded_levels)?;
    run::run(&Paper {
        base,
        grid,
        epochs: args.epochs,
        force: args.force,
        graded_speeds,
        graded_levels: args.graded_levels.clone(),
        results: args.folders.results.clone(),
        artifacts: args.folders.artifacts.clone(),
    })?;
    Ok(())
}
