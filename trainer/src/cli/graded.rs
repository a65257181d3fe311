//! `trainer graded`: the study of gains that adapt to the track (`docs/model.md` 5.10).

use super::{CliError, ConfigArgs, Context, Folders};
use crate::graded::database::{self, GradedCase};
use crate::graded::gain_box;
use crate::results;
use clap::Args;
use maglev_env::benchmark::{parse_range, AV_SCALE_LEVELS, GRADED_DATABASE_SEEDS, GRADED_SPEEDS};
use std::time::Instant;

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
    /// Irregularity seeds of the database.
    #[arg(long = "database-seeds", value_delimiter = ',', default_values_t = GRADED_DATABASE_SEEDS)]
    pub database_seeds: Vec<u64>,
}

/// Entry point of `trainer graded`.
pub fn run(args: &GradedArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let speeds = parse_range(&args.speeds).input(|| "--speeds")?;
    let cases = GradedCase::grid(&speeds, &args.levels, &args.database_seeds);
    let start = Instant::now();
    let rows = database::run(&base, &cases, &gain_box(), "graded database")?;
    let out = args.folders.results.join("graded_database.csv");
    results::write_csv(&out, &rows)?;
    eprintln!("graded: {} rows in {:.1} s -> {}", rows.len(), start.elapsed().as_secs_f64(), out.display());
    Ok(())
}
