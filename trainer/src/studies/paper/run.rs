//! The paper's pipeline as `trainer reproduce` runs it: the database (reused when present and
//! matching), the three gain models, the neuro-PI evaluation, the graded study (`trainer
//! graded`, [`crate::studies::graded`]) and the report, each step the work of the subcommand
//! of its name (`trainer database`, `bpn`/`mlp`/`surrogate`, `neuro-pi`, `graded`, `report`),
//! in that order, writing the files of [`super::files`] into `results/paper/` (the graded
//! study into `results/graded/`, the report `results/REPORT.md`).

use super::database::{DatabaseMeta, Grid};
use super::files::{DATABASE_FILE, DIR, FIG12_PREDICTIONS_FILE};
use super::neuro_pi::NeuroPi;
use super::train::{train, Training};
use super::Context;
use crate::defaults::TRAIN_SEED;
use crate::results::{self, meta_path, ModelKind, REPORT_FILE};
use crate::studies::graded;
use crate::study::{self, StudyError};
use maglev_env::benchmark::{
    parse_range, A_RST, GRADED_DATABASE_SEEDS, GRADED_SEEDS, LQR_BODY_WEIGHTS, PSD_AV, PSD_SEEDS,
    PSD_SPEEDS, UNSEEN_SPEEDS,
};
use maglev_env::Params;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `trainer reproduce` runs on: the configuration, the database's grid, the graded
/// study's grid and the folders.
#[derive(Debug, Clone)]
pub struct Paper {
    /// Base configuration (default: the resonance preset, Tables 1-2).
    pub base: Params,
    /// The database's grid (speeds, integral gains, zeta).
    pub grid: Grid,
    /// Learning cycles for every model (`None`: each model's own).
    pub epochs: Option<usize>,
    /// Rebuild the database (and the graded tables) even when matching ones exist.
    pub force: bool,
    /// Speeds of the graded study (km/h).
    pub graded_speeds: Vec<f64>,
    /// Track levels of the graded study (factors on Av).
    pub graded_levels: Vec<f64>,
    /// The results folder.
    pub results: PathBuf,
    /// The models folder.
    pub artifacts: PathBuf,
}

/// Every step of `trainer reproduce`, in order: [`database`], [`train_models`], [`neuro_pi`],
/// [`graded`], [`report`].
pub fn run(args: &Paper) -> Result<(), StudyError> {
    let start = Instant::now();
    let database = database(args)?;
    train_models(args, &database)?;
    neuro_pi(args, &database)?;
    graded(args)?;
    report(args)?;
    eprintln!(
        "[6/6] done in {:.1} s: {}",
        start.elapsed().as_secs_f64(),
        args.results.join(REPORT_FILE).display()
    );
    Ok(())
}

/// Step 1: the learning database `results/paper/database.csv` (Section 5.3), reused when it exists
/// and its metadata matches the configuration and the grid (unless `force`); its path.
pub fn database(args: &Paper) -> Result<PathBuf, StudyError> {
    let database = study::folder(&args.results, DIR).join(DATABASE_FILE);
    let wanted = DatabaseMeta {
        params: args.base.clone(),
        grid: args.grid.clone(),
        seeds: vec![None],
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
        wanted.build(&database)?;
    }
    Ok(database)
}

/// Step 2: the three gain models ([`ModelKind::ALL`]) on `database`, each under both protocols,
/// into `artifacts/<model>/`, and their Fig. 12 predictions.
pub fn train_models(args: &Paper, database: &Path) -> Result<(), StudyError> {
    for (i, kind) in ModelKind::ALL.iter().enumerate() {
        eprintln!("[2/6] training {} ({}/3)", kind.name(), i + 1);
        let t = Training {
            database: database.to_path_buf(),
            out: args.artifacts.join(kind.name()),
            epochs: args.epochs,
            seed: TRAIN_SEED,
            predictions: study::folder(&args.results, DIR).join(FIG12_PREDICTIONS_FILE),
        };
        train(*kind, &t)?;
    }
    Ok(())
}

/// Step 3: the neuro-PI evaluation of every method (Section 5.4, Figs. 13-16), the constant
/// box and the Fig. 13-14 check.
pub fn neuro_pi(args: &Paper, database: &Path) -> Result<(), StudyError> {
    eprintln!("[3/6] neuro-PI evaluation");
    super::neuro_pi::run(&NeuroPi {
        base: args.base.clone(),
        a_rst: A_RST.to_vec(),
        models: Vec::new(),
        database: database.to_path_buf(),
        results: args.results.clone(),
        artifacts: args.artifacts.clone(),
        speeds: args.grid.speeds.clone(),
        unseen_speeds: parse_range(UNSEEN_SPEEDS).input(|| "--unseen-speeds")?,
        psd_speeds: parse_range(PSD_SPEEDS).input(|| "--psd-speeds")?,
        psd_seeds: PSD_SEEDS.to_vec(),
        psd_av: PSD_AV,
        lqr_weights: LQR_BODY_WEIGHTS.to_vec(),
        extra: Vec::new(),
    })
}

/// Step 4: the graded study ([`crate::studies::graded`], `results/graded/`).
pub fn graded(args: &Paper) -> Result<(), StudyError> {
    eprintln!("[4/6] graded study: gains that adapt to the track");
    let section = graded::run::run(&graded::run::Study {
        base: args.base.clone(),
        speeds: args.graded_speeds.clone(),
        levels: args.graded_levels.clone(),
        database_seeds: GRADED_DATABASE_SEEDS.to_vec(),
        seeds: GRADED_SEEDS.to_vec(),
        a_rst: A_RST.to_vec(),
        epochs: args.epochs,
        force: args.force,
        results: args.results.clone(),
        artifacts: args.artifacts.clone(),
    })?;
    for g in &section.goals {
        eprintln!("{g}");
    }
    Ok(())
}

/// Step 5: the report (`results/REPORT.md`; the histories, the gain lever and the figures in
/// `results/paper/`).
pub fn report(args: &Paper) -> Result<(), StudyError> {
    eprintln!("[5/6] report");
    super::report::run(&args.base, &args.results, &args.artifacts)
}
