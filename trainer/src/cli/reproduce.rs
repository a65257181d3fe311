//! `trainer reproduce`: the main job. Database (reused when present and matching), BPN,
//! alternatives, neuro-PI evaluation, the graded study (`trainer graded`), report.

use super::database::{DatabaseArgs, Irregularity};
use super::graded::GradedArgs;
use super::neuro_pi::NeuroPiArgs;
use super::report::ReportArgs;
use super::train::{train, TrainArgs};
use super::{CliError, ConfigArgs, Folders};
use crate::database::DatabaseMeta;
use crate::defaults::TRAIN_SEED;
use crate::results::ModelKind;
use crate::results::{self, meta_path, DATABASE_FILE, FIG12_PREDICTIONS_FILE, REPORT_FILE};
use clap::Args;
use maglev_env::benchmark::{
    AV_SCALE_LEVELS, A_RST, DATABASE_SEEDS, GRADED_DATABASE_SEEDS, GRADED_SEEDS, GRADED_SPEEDS,
    LQR_BODY_WEIGHTS, PAPER_KIS, PAPER_SPEEDS, PSD_AV, PSD_SEEDS, PSD_SPEEDS, UNSEEN_SPEEDS, ZETA,
};
use std::time::Instant;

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
    let start = Instant::now();
    let database = args.folders.results.join(DATABASE_FILE);
    let db_args = DatabaseArgs {
        config: args.config.clone(),
        out: database.clone(),
        speeds: args.speeds.clone(),
        kis: args.kis.clone(),
        zeta: ZETA,
        irregularity: Irregularity::Config,
        seeds: DATABASE_SEEDS.to_vec(),
    };
    let (grid, seeds) = db_args.grid()?;
    let wanted = DatabaseMeta {
        params: args.config.load()?,
        grid,
        seeds,
    };
    let existing = results::read_json::<DatabaseMeta>(&meta_path(&database)).ok();
    if !args.force && database.exists() && existing.as_ref() == Some(&wanted) {
        eprintln!(
            "[1/6] database: reusing {} (same configuration and grid)",
            database.display()
        );
    } else {
        eprintln!(
            "[1/6] database: building {} ({} runs)",
            database.display(),
            wanted.grid.len()
        );
        super::database::build(&db_args)?;
    }
    for (i, kind) in ModelKind::ALL.iter().enumerate() {
        eprintln!("[2/6] training {} ({}/3)", kind.name(), i + 1);
        let t = TrainArgs {
            database: database.clone(),
            out: Some(args.folders.artifacts.join(kind.name())),
            epochs: args.epochs,
            seed: TRAIN_SEED,
            predictions: args.folders.results.join(FIG12_PREDICTIONS_FILE),
        };
        train(*kind, &t)?;
    }
    eprintln!("[3/6] neuro-PI evaluation");
    let np = NeuroPiArgs {
        config: args.config.clone(),
        a_rst: A_RST.to_vec(),
        models: Vec::new(),
        database: database.clone(),
        folders: args.folders.clone(),
        speeds: args.speeds.clone(),
        unseen_speeds: UNSEEN_SPEEDS.into(),
        psd_speeds: PSD_SPEEDS.into(),
        psd_seeds: PSD_SEEDS.to_vec(),
        psd_av: PSD_AV,
        lqr_weights: LQR_BODY_WEIGHTS.to_vec(),
        extra: Vec::new(),
    };
    super::neuro_pi::run(&np)?;
    eprintln!("[4/6] graded study: gains that adapt to the track");
    super::graded::run(&GradedArgs {
        config: args.config.clone(),
        folders: args.folders.clone(),
        speeds: args.graded_speeds.clone(),
        levels: args.graded_levels.clone(),
        database_seeds: GRADED_DATABASE_SEEDS.to_vec(),
        seeds: GRADED_SEEDS.to_vec(),
        a_rst: A_RST.to_vec(),
        epochs: args.epochs,
        force: args.force,
    })?;
    eprintln!("[5/6] report");
    super::report::run(&ReportArgs {
        config: args.config.clone(),
        folders: args.folders.clone(),
    })?;
    eprintln!(
        "[6/6] done in {:.1} s: {}",
        start.elapsed().as_secs_f64(),
        args.folders.results.join(REPORT_FILE).display()
    );
    Ok(())
}
