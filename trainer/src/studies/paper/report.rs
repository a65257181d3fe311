//! The report step (`trainer report`, step 5 of `trainer reproduce`): the resonance histories
//! and the gain lever, then `REPORT.md` and the PNG figures ([`crate::report`]).

use super::evaluation::lever::{gain_lever, LEVER_KIS};
use super::files::{DIR, GAIN_LEVER_FILE, HISTORIES_DIR, NEURO_PI_FILE};
use super::Context;
use crate::report::inputs::history_specs;
use crate::study::{self, StudyError};
use maglev_env::benchmark::PSD_SEEDS;
use maglev_env::{Params, Simulation};
use std::path::Path;

/// Section 5.2's two constant PI pairs at the resonant speed: histories for Figs. 8-9, into
/// `<results>/paper/histories/`.
pub fn write_histories(base: &Params, results: &Path) -> Result<(), StudyError> {
    for (file, (kp, ki)) in history_specs() {
        let mut p = base.clone();
        p.control.kp = Some(kp);
        p.control.ki = ki;
        let mut sim = Simulation::from_params(&p)?;
        sim.record_history();
        sim.advance(usize::MAX);
        let path = study::folder(results, DIR).join(HISTORIES_DIR).join(file);
        if let Some(h) = sim.history() {
            crate::io::write_atomically(&path, |w| h.write_csv(w))
                .runtime(|| format!("cannot write {}", path.display()))?;
        }
    }
    Ok(())
}

/// The lever of the PI gains at the configured speed ([`super::evaluation::lever`]), smooth
/// and irregular, into `<results>/paper/`.
pub fn write_gain_lever(base: &Params, results: &Path) -> Result<(), StudyError> {
    let rows = gain_lever(base, &LEVER_KIS, &PSD_SEEDS)?;
    let path = study::folder(results, DIR).join(GAIN_LEVER_FILE);
    crate::results::write_csv(&path, &rows).runtime(|| format!("cannot write {}", path.display()))
}

/// The report of `base`, `results` and `artifacts`. The one required input,
/// `paper/neuro_pi.csv`,
/// is checked before anything is written.
pub fn run(base: &Params, results: &Path, artifacts: &Path) -> Result<(), StudyError> {
    let neuro = study::folder(results, DIR).join(NEURO_PI_FILE);
    if !neuro.is_file() {
        return Err(StudyError::Input(
            crate::report::ReportError::MissingInput { path: neuro }.to_string(),
        ));
    }
    write_histories(base, results)?;
    write_gain_lever(base, results)?;
    let summary = crate::report::write_report(results, artifacts).map_err(|e| {
        if e.is_input() {
            StudyError::Input(e.to_string())
        } else {
            StudyError::Runtime(e.to_string())
        }
    })?;
    eprintln!("{}", summary_line(&summary));
    Ok(())
}

/// The closing line of the report step: what was written and what was skipped.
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
