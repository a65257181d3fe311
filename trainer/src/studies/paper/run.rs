//! The paper's pipeline as `trainer reproduce` runs it: the database (reused when present and
//! matching), the three gain models, the neuro-PI evaluation, the graded study (`trainer
//! graded`, [`crate::studies::graded`]) and the report, each step the subcommand of its name
//! (`trainer database`, `bpn`/`mlp`/`surrogate`, `neuro-pi`, `graded`, `report`), in that
//! order, writing the files of [`super::files`] at the top of the results folder.

use super::database::DatabaseMeta;
use super::files::{DATABASE_FILE, FIG12_PREDICTIONS_FILE};
use crate::cli::database::{DatabaseArgs, Irregularity};
use crate::cli::graded::GradedArgs;
use crate::cli::neuro_pi::NeuroPiArgs;
use crate::cli::report::ReportArgs;
use crate::cli::reproduce::ReproduceArgs;
use crate::cli::train::{train, TrainArgs};
use crate::cli::CliError;
use crate::defaults::TRAIN_SEED;
use crate::results::{self, meta_path, ModelKind, REPORT_FILE};
use maglev_env::benchmark::{
    A_RST, DATABASE_SEEDS, GRADED_DATABASE_SEEDS, GRADED_SEEDS, LQR_BODY_WEIGHTS, PSD_AV,
    PSD_SEEDS, PSD_SPEEDS, UNSEEN_SPEEDS, ZETA,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Every step of `trainer reproduce`, in order: [`database`], [`train_models`], [`neuro_pi`],
/// [`graded`], [`report`].
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let start = Instant::now();
    let database = database(args)?;
    train_models(args, &database)?;
    neuro_pi(args, &database)?;
    graded(args)?;
    report(args)?;
    eprintln!(
        "[6/6] done in {:.1} s: {}",
        start.elapsed().as_secs_f64(),
        args.folders.results.join(REPORT_FILE).display()
    );
    Ok(())
}

/// Step 1: the learning database `results/database.csv` (Section 5.3), reused when it exists
/// and its metadata matches the configuration and the grid (unless `--force`); its path.
pub fn database(args: &ReproduceArgs) -> Result<PathBuf, CliError> {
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
        crate::cli::database::build(&db_args)?;
    }
    Ok(database)
}

/// Step 2: the three gain models ([`ModelKind::ALL`]) on `database`, each under both protocols,
/// into `artifacts/<model>/`, and their Fig. 12 predictions.
pub fn train_models(args: &ReproduceArgs, database: &Path) -> Result<(), CliError> {
    for (i, kind) in ModelKind::ALL.iter().enumerate() {
        eprintln!("[2/6] training {} ({}/3)", kind.name(), i + 1);
        let t = TrainArgs {
            database: database.to_path_buf(),
            out: Some(args.folders.artifacts.join(kind.name())),
            epochs: args.epochs,
            seed: TRAIN_SEED,
            predictions: args.folders.results.join(FIG12_PREDICTIONS_FILE),
        };
        train(*kind, &t)?;
    }
    Ok(())
}

/// Step 3: the neuro-PI evaluation of every method (Section 5.4, Figs. 13-16), the constant
/// box and the Fig. 13-14 check.
pub fn neuro_pi(args: &ReproduceArgs, database: &Path) -> Result<(), CliError> {
    eprintln!("[3/6] neuro-PI evaluation");
    crate::cli::neuro_pi::run(&NeuroPiArgs {
        config: args.config.clone(),
        a_rst: A_RST.to_vec(),
        models: Vec::new(),
        database: database.to_path_buf(),
        folders: args.folders.clone(),
        speeds: args.speeds.clone(),
        unseen_speeds: UNSEEN_SPEEDS.into(),
        psd_speeds: PSD_SPEEDS.into(),
        psd_seeds: PSD_SEEDS.to_vec(),
        psd_av: PSD_AV,
        lqr_weights: LQR_BODY_WEIGHTS.to_vec(),
        extra: Vec::new(),
    })
}

/// Step 4: the graded study ([`crate::studies::graded`], `results/graded/`).
pub fn graded(args: &ReproduceArgs) -> Result<(), CliError> {
    eprintln!("[4/6] graded study: gains that adapt to the track");
    crate::cli::graded::run(&GradedArgs {
        config: args.config.clone(),
        folders: args.folders.clone(),
        speeds: args.graded_speeds.clone(),
        levels: args.graded_levels.clone(),
        database_seeds: GRADED_DATABASE_SEEDS.to_vec(),
        seeds: GRADED_SEEDS.to_vec(),
        a_rst: A_RST.to_vec(),
        epochs: args.epochs,
        force: args.force,
    })
}

/// Step 5: the report (`results/REPORT.md`, the histories, the gain lever and the figures).
pub fn report(args: &ReproduceArgs) -> Result<(), CliError> {
    eprintln!("[5/6] report");
    crate::cli::report::run(&ReportArgs {
        config: args.config.clone(),
        folders: args.folders.clone(),
    })
}
