//! `trainer report`: the resonance histories, then `results/REPORT.md` and the PNG figures.

use super::{CliError, ConfigArgs};
use crate::cli::simulate::run_passage;
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `trainer report`.
#[derive(Debug, Clone, Args)]
pub struct ReportArgs {
    /// Base configuration for the Section 5.2 histories.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Folder with database.csv, neuro_pi.csv, fig13_check.csv; REPORT.md is written there.
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// Folder with the trained models.
    #[arg(long, default_value = "artifacts")]
    pub artifacts: PathBuf,
}

/// Section 5.2's two constant PI pairs at the resonant speed: histories for Figs. 8-9.
pub fn write_histories(args: &ReportArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    for (name, kp, ki) in [
        ("resonance_low", 0.12, 0.56),
        ("resonance_high", 0.24, 2.28),
    ] {
        let mut p = base.clone();
        p.control.kp = Some(kp);
        p.control.ki = ki;
        let sim = run_passage(&p, true)?;
        let path = args.results.join("histories").join(format!("{name}.csv"));
        if let Some(h) = sim.history() {
            crate::io::write_atomically(&path, |w| h.write_csv(w))
                .map_err(|e| CliError::Runtime(format!("cannot write {}: {e}", path.display())))?;
        }
    }
    Ok(())
}

/// Entry point of `trainer report`.
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    write_histories(args)?;
    let summary =
        crate::report::write_report(&args.results, &args.artifacts).map_err(|e| match e {
            crate::report::ReportError::MissingInput { .. } => CliError::Input(e.to_string()),
            _ => CliError::Runtime(e.to_string()),
        })?;
    eprintln!(
        "report: {} figures, {} -> {}",
        summary.figures.len(),
        summary.skipped.len(),
        Path::new(&summary.report).display()
    );
    Ok(())
}
