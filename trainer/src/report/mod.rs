//! The results report: reads the CSV/JSON outputs of the other `trainer` steps from
//! `results/` and `artifacts/` (through the row types of [`crate::results`]), draws the
//! paper's Figs. 8-16 as PNGs and writes `results/REPORT.md` with the neuro-PI benchmark
//! tables, the infeasible speeds of the database, the model metrics and the Fig. 13-14 check
//! (Yau, Sec. 5).
//!
//! - [`inputs`]: what is read;
//! - [`figures`]: the figure groups ([`figures::FIGURES`]);
//! - [`tables`]: the tables computed from the inputs (the benchmark is
//!   [`crate::studies::paper::evaluation::benchmark`]);
//! - [`sections`]: the Markdown sections ([`sections::SECTIONS`]).
//!
//! Every input except `results/paper/neuro_pi.csv` is optional: a figure or section whose inputs are
//! missing is skipped and the report says so. A malformed input is a [`ReportError`] naming the
//! file. All outputs are written atomically.

pub mod external;
pub mod figures;
pub mod inputs;
mod lever;
pub mod ranking;
pub mod sections;
pub mod tables;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::plots;
use crate::results::{FileError, REPORT_FILE};
use crate::studies::paper::evaluation::benchmark::{self, BenchmarkRow};
use inputs::Inputs;
use tables::{Fig13Summary, InfeasibleSpeeds, MetricsRow};

/// An error while writing the report; each variant names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The one required input, `results/paper/neuro_pi.csv`, is missing.
    #[error("required input {path} is missing{}", crate::results::next_step(path))]
    MissingInput {
        /// The missing file.
        path: PathBuf,
    },
    /// A result file is malformed or cannot be read or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// A history CSV lacks a column or holds a bad value.
    #[error("malformed CSV {path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] plots::render::PlotError),
}

impl ReportError {
    /// Whether the error is bad input (exit 2) rather than a failure while running.
    pub fn is_input(&self) -> bool {
        match self {
            ReportError::MissingInput { .. } | ReportError::Format { .. } => true,
            ReportError::File(e) => e.is_input(),
            ReportError::Plot(_) => false,
        }
    }
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportSummary {
    /// Path of `REPORT.md`.
    pub report: PathBuf,
    /// Paths of the PNG figures written, in report order.
    pub figures: Vec<PathBuf>,
    /// `(path, caption)` of the figures written with a caption.
    pub captions: Vec<(PathBuf, String)>,
    /// Figures and sections skipped, each with the reason (missing inputs).
    pub skipped: Vec<String>,
    /// The benchmark-table rows, by condition, then `a_rst`, then method.
    pub benchmark: Vec<BenchmarkRow>,
    /// Per `a_rst`, the database speeds where no gain meets it (empty without a database).
    pub infeasible: Vec<InfeasibleSpeeds>,
    /// The model-metrics rows.
    pub metrics: Vec<MetricsRow>,
    /// The Fig. 13-14 check (`None` without `fig13_check.csv`).
    pub fig13: Option<Fig13Summary>,
}

/// Read the results in `results/` and the model metrics in `artifacts/<model>/evaluation.json`,
/// write the paper's PNG figures into `results/paper/` and `results/REPORT.md`, and return
/// what was written.
///
/// Only `results/paper/neuro_pi.csv` is required ([`ReportError::MissingInput`] otherwise); every
/// other input may be missing, in which case its figure or section is skipped and listed
/// in [`ReportSummary::skipped`] and in the report.
pub fn write_report(results: &Path, artifacts: &Path) -> Result<ReportSummary, ReportError> {
    let inputs = Inputs::read(results, artifacts)?;
    let paper = crate::study::folder(results, crate::studies::paper::files::DIR);
    let mut figures = Vec::new();
    let mut captions = Vec::new();
    let mut skipped = Vec::new();
    for group in figures::FIGURES {
        let drawn = group(&inputs);
        for (name, fig) in drawn.figures {
            let path = paper.join(name);
            plots::render::render_png(&path, &fig)?;
            figures.push(path);
        }
        captions.extend(drawn.captions.into_iter().map(|(n, c)| (paper.join(n), c)));
        skipped.extend(drawn.skipped);
    }
    skipped.extend(sections::skip_notes(&inputs));
    let summary = ReportSummary {
        report: results.join(REPORT_FILE),
        figures,
        captions,
        skipped,
        benchmark: benchmark::summarise(&inputs.neuro),
        infeasible: inputs
            .database
            .as_deref()
            .map(tables::infeasible)
            .unwrap_or_default(),
        metrics: tables::metrics_rows(&inputs.evaluations),
        fig13: inputs.check.as_deref().map(tables::fig13_summary),
    };
    let mut s = String::new();
    for section in sections::SECTIONS {
        section(&inputs, &summary, &mut s);
    }
    crate::io::write_atomically(&summary.report, |w| w.write_all(s.as_bytes())).map_err(
        |source| FileError::Io {
            path: summary.report.clone(),
            source,
        },
    )?;
    Ok(summary)
}
