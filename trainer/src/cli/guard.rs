//! `trainer guard`: the arguments of the gap-guard study (`docs/model.md` 5.16), checked and
//! handed to [`crate::studies::guard::run::run`], which writes `results/guard/`.

use super::{CliError, ConfigArgs};
use crate::studies::guard::files::DEFAULT_OUT;
use crate::studies::guard::run::{self, Study};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `trainer guard`.
#[derive(Debug, Clone, Args)]
pub struct GuardArgs {
    /// Base configuration (default: the resonance preset; the cases set the PSD guideway, its
    /// level, the seed and the speed, the settings the law, the study the guard).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output folder.
    #[arg(long, default_value = DEFAULT_OUT)]
    pub out: PathBuf,
    /// The rough study's hold-out rows, whose chosen settings are re-run with the guard (left
    /// out when the file does not exist).
    #[arg(long, default_value = "results/rough/rough.csv")]
    pub rough: PathBuf,
}

/// Entry point of `trainer guard`.
pub fn run(args: &GuardArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let section = run::run(&Study {
        base,
        rough: Some(args.rough.clone()),
        out: args.out.clone(),
    })?;
    print!("{}", section.markdown);
    for g in &section.goals {
        eprintln!("guard: {g}");
    }
    Ok(())
}
