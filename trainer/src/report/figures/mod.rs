//! The report's figures (Figs. 8-16 analogues and the benchmark's Figs. 17-18), each built
//! from the inputs, one file per family: [`histories`] (Figs. 8-9), [`database`] (10-11),
//! [`predictions`] (12), [`check`] (13-14), [`methods`] (15-16), [`benchmark`] (17-18) and
//! [`lever`] (the gain lever).
//!
//! A figure group is a [`FigureGroup`] in [`FIGURES`]: it returns the figures it can draw (file
//! name and [`Figure`]), their captions and the notes of what it skips. To add a figure, write
//! a group function and add it to [`FIGURES`]; the report embeds whatever is drawn, in list
//! order, each figure followed by its caption if it has one.

mod benchmark;
mod check;
mod database;
mod histories;
mod lever;
mod methods;
pub(crate) mod predictions;

use super::inputs::Inputs;
use crate::plots::Figure;

/// What a figure group produced: the figures to write, their captions and the notes of what
/// was skipped.
#[derive(Debug, Default)]
pub struct Drawn {
    /// `(file name under results/, figure)`, in report order.
    pub figures: Vec<(&'static str, Figure)>,
    /// One note per figure (or part) skipped, with the reason.
    pub skipped: Vec<String>,
    /// `(file name, one-line caption)` of the figures that have one (written under the figure
    /// in the report).
    pub captions: Vec<(&'static str, String)>,
}

impl Drawn {
    fn skip_all(files: &[&str], reason: &str) -> Self {
        Drawn {
            figures: Vec::new(),
            skipped: files.iter().map(|f| format!("{f}: {reason}")).collect(),
            captions: Vec::new(),
        }
    }
}

/// A group of figures drawn from the inputs.
pub type FigureGroup = fn(&Inputs) -> Drawn;

/// Every figure group, in report order.
pub const FIGURES: [FigureGroup; 8] = [
    lever::figure,
    histories::resonance_histories,
    database::learning_database,
    predictions::fig12,
    check::reference_check,
    methods::methods_vs_speed,
    benchmark::methods_vs_a_rst,
    benchmark::pareto,
];

/// The speed axis label.
const SPEED: &str = "speed v (km/h)";

/// `pts` sorted by x.
fn sorted(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}
