//! `trainer line`: the arguments of the line study (`docs/studies.md` 5), checked and handed
//! to [`crate::studies::line::run::run`], which writes `results/line/`.

use super::{CliError, ConfigArgs};
use crate::studies::line::files::DEFAULT_OUT;
use crate::studies::line::run::{self, Study};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `trainer line`.
#[derive(Debug, Clone, Args)]
pub struct LineArgs {
    /// Base configuration (default: the resonance preset; the cases set the law, the gap, the
    /// speed, the 10-span line and its settlement, and a smooth rail).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output folder.
    #[arg(long, default_value = DEFAULT_OUT)]
    pub out: PathBuf,
}

/// Entry point of `trainer line`.
pub fn run(args: &LineArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let section = run::run(&Study {
        base,
        out: args.out.clone(),
    })?;
    print!("{}", section.markdown);
    for g in &section.goals {
        eprintln!("line: {g}");
    }
    Ok(())
}
