//! `trainer reproduce`: the main job. Database (reused when present and matching), BPN,
//! alternatives, neuro-PI evaluation, report.

use super::database::{meta_path, DatabaseArgs, Irregularity};
use super::neuro_pi::NeuroPiArgs;
use super::report::ReportArgs;
use super::train::{train, ModelKind, TrainArgs};
use super::{CliError, ConfigArgs};
use crate::database::DatabaseMeta;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `trainer reproduce`.
#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Base configuration (default: the resonance preset, Tables 1-2).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Results folder.
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// Models folder.
    #[arg(long, default_value = "artifacts")]
    pub artifacts: PathBuf,
    /// Database speeds (km/h).
    #[arg(long, default_value = "100:600:10")]
    pub speeds: String,
    /// Database integral gains.
    #[arg(long, default_value = "0.25:10:0.25")]
    pub kis: String,
    /// Learning cycles for every model (default: each model's own).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Rebuild the database even when a matching one exists.
    #[arg(long)]
    pub force: bool,
}

/// Entry point of `trainer reproduce`.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let start = Instant::now();
    let database = args.results.join("database.csv");
    let db_args = DatabaseArgs {
        config: args.config.clone(),
        out: database.clone(),
        speeds: args.speeds.clone(),
        kis: args.kis.clone(),
        zeta: 0.4,
        irregularity: Irregularity::Config,
        seeds: vec![1],
    };
    let (grid, seeds) = db_args.grid()?;
    let wanted = DatabaseMeta {
        params: args.config.load()?,
        grid,
        seeds,
    };
    let existing = std::fs::read_to_string(meta_path(&database))
        .ok()
        .and_then(|t| serde_json::from_str::<DatabaseMeta>(&t).ok());
    if !args.force && database.exists() && existing.as_ref() == Some(&wanted) {
        eprintln!(
            "[1/5] database: reusing {} (same configuration and grid)",
            database.display()
        );
    } else {
        eprintln!(
            "[1/5] database: building {} ({} runs)",
            database.display(),
            wanted.grid.len()
        );
        super::database::build(&db_args)?;
    }
    for (i, kind) in ModelKind::ALL.iter().enumerate() {
        eprintln!("[2/5] training {} ({}/3)", kind.name(), i + 1);
        let t = TrainArgs {
            database: database.clone(),
            out: Some(args.artifacts.join(kind.name())),
            epochs: args.epochs,
            seed: 42,
        };
        train(*kind, &t)?;
    }
    eprintln!("[3/5] neuro-PI evaluation");
    let np = NeuroPiArgs {
        config: args.config.clone(),
        a_rst: vec![0.05, 0.10, 0.15, 0.20],
        models: Vec::new(),
        artifacts: args.artifacts.clone(),
        database: database.clone(),
        results: args.results.clone(),
        speeds: args.speeds.clone(),
        unseen_speeds: "105,255,355,365,595".into(),
        psd_speeds: "100:600:50".into(),
        psd_seeds: vec![1001, 1002],
        psd_av: 1.5e-9,
        extra: Vec::new(),
    };
    super::neuro_pi::run(&np)?;
    eprintln!("[4/5] report");
    super::report::run(&ReportArgs {
        config: args.config.clone(),
        results: args.results.clone(),
        artifacts: args.artifacts.clone(),
    })?;
    eprintln!(
        "[5/5] done in {:.1} s: {}",
        start.elapsed().as_secs_f64(),
        args.results.join("REPORT.md").display()
    );
    Ok(())
}
