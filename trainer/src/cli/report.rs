//! `trainer report`: the arguments of the report, handed to
//! [`crate::studies::paper::report::run`] (the resonance histories, then `results/REPORT.md`
//! and the PNG figures).

use super::{CliError, ConfigArgs, Folders};
use crate::studies::paper::report;
use clap::Args;

/// Arguments of `trainer report`.
#[derive(Debug, Clone, Args)]
pub struct ReportArgs {
    /// Base configuration for the Section 5.2 histories.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// The results folder (read; REPORT.md is written there) and the models folder.
    #[command(flatten)]
    pub folders: Folders,
}

/// Entry point of `trainer report`.
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    report::run(&base, &args.folders.results, &args.folders.artifacts)?;
    Ok(())
}
