//! The frame every study shares: cases x settings -> rows through [`maglev_env::batch::run`]
//! (with a progress bar), a choice on the tuning seeds (feasibility first, through
//! [`maglev_env::outcome::choose_constant`] and [`maglev_env::outcome::GAP_BAND`]), the
//! choice confirmed on hold-out seeds, and a [`Section`] of the report written into the
//! study's folder of the results ([`folder`]).
//!
//! Only what at least two studies share lives here; each study (`crate::studies`) keeps its
//! cases, rows, choice and report.

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use maglev_env::{batch, ConfigError, Params, Summary};

use crate::plots::{self, Figure};
use crate::results::FileError;

/// The folder of the study `name` inside the results folder `results` (`results/<name>/`).
pub fn folder(results: &Path, name: &str) -> PathBuf {
    results.join(name)
}

/// A progress bar on stderr (hidden when stderr is not a terminal) of `len` steps labelled
/// `what` (cleared by the caller when done).
pub fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta})")
    {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar
}

/// Every passage of `params` on the batch runner (in parallel, default options) with a
/// progress bar labelled `what`: the summaries in the order of `params`.
pub fn run_batch(params: &[Params], what: &str) -> Vec<Result<Summary, ConfigError>> {
    let bar = progress(params.len(), what);
    let summaries = batch::run(params, batch::Options::default(), &|_| bar.inc(1));
    bar.finish_and_clear();
    summaries
}

/// Every `inner` on every `outer` (e.g. settings x cases) through [`run_batch`]: the rows
/// `row(outer, inner, params, summary)` in the order (outer, inner), `params(outer, inner)`
/// configuring each passage.
pub fn run_rows<A, B, R>(
    outer: &[A],
    inner: &[B],
    params: impl Fn(&A, &B) -> Result<Params, ConfigError>,
    what: &str,
    row: impl Fn(&A, &B, &Params, Summary) -> R,
) -> Result<Vec<R>, ConfigError> {
    let mut all = Vec::with_capacity(outer.len() * inner.len());
    for a in outer {
        for b in inner {
            all.push(params(a, b)?);
        }
    }
    let summaries = run_batch(&all, what);
    let mut rows = Vec::with_capacity(all.len());
    for (i, (p, s)) in all.iter().zip(summaries).enumerate() {
        let (a, b) = (&outer[i / inner.len()], &inner[i % inner.len()]);
        rows.push(row(a, b, p, s?));
    }
    Ok(rows)
}

/// One goal of a study, met or not, in one line (printed when the study ends).
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// The goal and its numbers.
    pub text: String,
    /// Whether it is met.
    pub met: bool,
}

impl std::fmt::Display for Goal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let met = if self.met { "met" } else { "not met" };
        write!(f, "goal {} {met}", self.text)
    }
}

/// What a study gives the report: its Markdown section (links relative to the study's
/// folder), its figures (file name in that folder, figure) and its goals.
#[derive(Debug, Clone)]
pub struct Section {
    /// The Markdown, written as the study's section file and pasted into `REPORT.md`.
    pub markdown: String,
    /// The figures the Markdown shows, by file name in the study's folder.
    pub figures: Vec<(&'static str, Figure)>,
    /// The goals, met or not.
    pub goals: Vec<Goal>,
}

impl Section {
    /// Write the Markdown to `dir/file` and draw every figure into `dir` (atomically).
    pub fn write(&self, dir: &Path, file: &str) -> Result<(), StudyError> {
        let path = dir.join(file);
        crate::io::write_atomically(&path, |w| w.write_all(self.markdown.as_bytes()))
            .map_err(|e| StudyError::Runtime(format!("cannot write {}: {e}", path.display())))?;
        for (name, fig) in &self.figures {
            let path = dir.join(name);
            plots::render::render_png(&path, fig)
                .map_err(|e| StudyError::Runtime(format!("cannot draw {}: {e}", path.display())))?;
        }
        Ok(())
    }
}

/// An error of a study: bad input (arguments, configuration, files) or a failure while
/// running.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Bad configuration, arguments or input files.
    #[error("{0}")]
    Input(String),
    /// I/O or another failure while running.
    #[error("{0}")]
    Runtime(String),
}

impl From<ConfigError> for StudyError {
    fn from(e: ConfigError) -> Self {
        StudyError::Input(e.to_string())
    }
}

impl From<FileError> for StudyError {
    fn from(e: FileError) -> Self {
        if e.is_input() {
            StudyError::Input(e.to_string())
        } else {
            StudyError::Runtime(e.to_string())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows come in the order (outer, inner), each from its own passage.
    #[test]
    fn rows_come_in_order_outer_then_inner() {
        let base = Params::resonance();
        let speeds = [400.0, 500.0];
        let kis = [1.0, 2.0, 3.0];
        let rows = run_rows(
            &speeds,
            &kis,
            |&v, &ki| {
                let mut p = base.clone();
                p.train.speed_kmh = v;
                p.control.ki = ki;
                Ok(p)
            },
            "test",
            |&v, &ki, p, s| (v, ki, p.train.speed_kmh, s.a_v_max),
        )
        .unwrap();
        assert_eq!(rows.len(), 6);
        assert_eq!((rows[1].0, rows[1].1), (400.0, 2.0));
        assert_eq!((rows[3].0, rows[3].1), (500.0, 1.0));
        assert!(rows.iter().all(|r| r.0 == r.2 && r.3.is_finite()));
    }
}
