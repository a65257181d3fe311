//! `trainer report`: the resonance histories, then `results/REPORT.md` and the PNG figures.

use super::{CliError, ConfigArgs, Context, Folders};
use crate::cli::simulate::run_passage;
use crate::report::inputs::history_specs;
use crate::studies::paper::evaluation::lever::LEVER_KIS;
use crate::studies::paper::files::{GAIN_LEVER_FILE, HISTORIES_DIR, NEURO_PI_FILE};
use clap::Args;
use maglev_env::benchmark::PSD_SEEDS;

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

/// The lever of the PI gains at the configured speed (`crate::studies::paper::evaluation::lever`), smooth and irregular.
pub fn write_gain_lever(args: &ReportArgs) -> Result<(), CliError> {
    let base = args.config.load()?;
    let rows = crate::studies::paper::evaluation::lever::gain_lever(&base, &LEVER_KIS, &PSD_SEEDS)?;
    let path = args.folders.results.join(GAIN_LEVER_FILE);
    crate::results::write_csv(&path, &rows).runtime(|| format!("cannot write {}", path.display()))
}

/// Entry point of `trainer report`. The inputs are checked before anything is written: the
/// configuration and the one required input, `neuro_pi.csv`.
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    args.config.load()?;
    let neuro = args.folders.results.join(NEURO_PI_FILE);
    if !neuro.is_file() {
        return Err(CliError::Input(
            crate::report::ReportError::MissingInput { path: neuro }.to_string(),
        ));
    }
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
    eprintln!("{}", summary_line(&summary));
    Ok(())
}

/// The closing line of `trainer report`: what was written and what was skipped.
pub fn summary_line(summary: &crate::report::ReportSummary) -> String {
    let skipped = match summary.skipped.len() {
        0 => String::new(),
        1 => "; 1 figure or section skipped (its reason is in the report)".to_string(),
        n => format!("; {n} figures or sections skipped (their reasons are in the report)"),
    };
    format!(
        "report: wrote {} and {} figures{skipped}",
        summary.report.display(),
        summary.figures.len(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::ReportSummary;
    use std::path::PathBuf;

    #[test]
    fn the_closing_line_says_what_was_written_and_skipped() {
        let mut s = ReportSummary {
            report: PathBuf::from("results/REPORT.md"),
            figures: vec![PathBuf::from("a.png"); 8],
            captions: Vec::new(),
            skipped: vec!["fig13_gains_vs_speed.png: missing fig13_check.csv".into()],
            benchmark: Vec::new(),
            infeasible: Vec::new(),
            metrics: Vec::new(),
            fig13: None,
        };
        assert_eq!(
            summary_line(&s),
            "report: wrote results/REPORT.md and 8 figures; 1 figure or section skipped \
             (its reason is in the report)"
        );
        s.skipped.clear();
        assert_eq!(
            summary_line(&s),
            "report: wrote results/REPORT.md and 8 figures"
        );
    }
}
