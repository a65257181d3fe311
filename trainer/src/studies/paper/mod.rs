//! The paper's study (Yau, Sec. 5; `trainer reproduce`): neural gains for a PI levitation
//! controller, learned from a database of constant-PI passages and judged against the
//! constant laws and every other method.
//!
//! - **Cases**: the database's grid ([`database::Grid::paper`]: 51 speeds 100..600 km/h x 40
//!   integral gains Ki 0.25..10, Kp from zeta = 0.4; 2040 runs, Sec. 5.3) and the neuro-PI
//!   cases (the training speeds, the unseen speeds and the irregular guideway, each at every
//!   a_rst; [`maglev_env::benchmark::Conditions`]).
//! - **Rows**: [`crate::results::DatabaseRow`] (`database.csv`), the neuro-PI rows
//!   ([`maglev_env::benchmark::NeuroPiRow`], `neuro_pi.csv`, with the RL tables of `rl/`
//!   merged), the constant box (`constant_box.csv`), the Fig. 13-14 check
//!   ([`crate::results::CheckRow`]), the Fig. 12 predictions
//!   ([`crate::results::PredictionRow`]) and the gain lever ([`crate::results::GainLeverRow`]);
//!   every name in [`files`].
//! - **Choice**: the gain models of [`nn`] (the paper's BPN 3:16:2, Sec. 4, Eq. 23-25; a modern
//!   MLP; the inverse-by-forward surrogate), each scored under the paper's protocol and the
//!   honest one (held-out speeds and gains), and their yardsticks in [`evaluation`] (the
//!   database baseline, the best constant pair of the box, the constant PI at the grid's low
//!   and high gains, `lqr`).
//! - **Report**: the benchmark summary ([`evaluation::benchmark`]) and the paper's sections and
//!   Figs. 8-18 of `REPORT.md`, drawn by [`crate::report`] (which also pastes the other
//!   studies' sections, so it stays beside them, not in here).
//!
//! The paper's sections: 5.2 the time histories (Figs. 8-9, `histories/`), 5.3 the database
//! (Figs. 10-11) and the training (Fig. 12, the model metrics), 5.4 the neuro-PI evaluation
//! (Figs. 13-16: the check and the gains and a_v,max against speed); Figs. 17-18 and the
//! benchmark tables are the project's own.
//!
//! The pipeline, step by step, is [`run`]; each step's work is its module ([`database`],
//! [`train`], [`neuro_pi`], [`report`]), the `trainer` subcommands only parse their arguments;
//! its results are in `results/paper/` (see [`files`]).

pub mod database;
pub mod evaluation;
pub mod files;
pub mod neuro_pi;
pub mod nn;
pub mod report;
pub mod run;
pub mod train;

use crate::study::StudyError;

impl From<nn::NnError> for StudyError {
    fn from(e: nn::NnError) -> Self {
        if e.is_input() {
            StudyError::Input(e.to_string())
        } else {
            StudyError::Runtime(e.to_string())
        }
    }
}

/// Context for a fallible step of the study: the error becomes a one-line [`StudyError`]
/// `"{context}: {error}"` of the chosen class.
pub(crate) trait Context<T> {
    /// Bad input, described by `context`.
    fn input<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, StudyError>;
    /// A failure while running, described by `context`.
    fn runtime<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, StudyError>;
}

impl<T, E: std::fmt::Display> Context<T> for Result<T, E> {
    fn input<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, StudyError> {
        self.map_err(|e| StudyError::Input(format!("{}: {e}", context().into())))
    }

    fn runtime<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, StudyError> {
        self.map_err(|e| StudyError::Runtime(format!("{}: {e}", context().into())))
    }
}
