//! `trainer report`: the resonance histories, then `results/REPORT.md` and the PNG figures.

use super::{CliError, ConfigArgs, Context, Folders};
use crate::cli::simulate::run_passage;
use crate::defaults::PSD_SEEDS;
use crate::lever::LEVER_KIS;
use crate::report::inputs::history_specs;
use crate::results::{GAIN_LEVER_FILE, HISTORIES_DIR};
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

/// Section 5.2's two constant PI pairs at the resonant speed: histories for Figs. 8-9.
pub fn write_histories(args: &ReportArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    for (file, (kp, ki)) in history_specs() {
        let mut p = base.clone();
        p.control.kp = Some(kp);
        p.control.ki = ki;
        let sim = run_passage(&p, true)?;
        let path = args.folders.results.join(HISTORIES_DIR).join(file);
        if let Some(h) = sim.history() {
            crate::io::write_atomically(&path, |w| h.write_csv(w))
                .runtime(|| format!("cannot write {}", path.display()))?;
        }
    }
    Ok(())
}

/// The lever of the PI gains at the configured speed (`crate::lever`), smooth and irregular.
pub fn write_gain_lever(args: &ReportArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let rows = crate::lever::gain_lever(&base, &LEVER_KIS, &PSD_SEEDS)?;
    let path = args.folders.results.join(GAIN_LEVER_FILE);
    crate::results::write_csv(&path, &rows).runtime(|| format!("cannot write {}", path.display()))
}

/// Entry point of `trainer report`.
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    write_histories(args)?;
    write_gain_lever(args)?;
    let summary = crate::report::write_report(&args.folders.results, &args.folders.artifacts)
        .map_err(|e| {
            if e.is_input() {
                CliError::Input(e.to_string())
            } else {
                CliError::Runtime(e.to_string())
            }
        })?;
    eprintln!(
        "report: {} figures, {} -> {}",
        summary.figures.len(),
        summary.skipped.len(),
        summary.report.display()
    );
    Ok(())
}
