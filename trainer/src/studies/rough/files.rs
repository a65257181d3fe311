//! The rough-track study's file names, all in one place: its folder inside the results folder
//! and the files `trainer rough` writes there.

/// The study's folder inside the results folder (`results/rough`, `trainer rough --out`).
pub const DIR: &str = "rough";
/// The default output folder of `trainer rough` (`results/` + [`DIR`]).
pub const DEFAULT_OUT: &str = "results/rough";
/// The tuning rows (every setting on every tuning case).
pub const TUNING_FILE: &str = "rough_tuning.csv";
/// The hold-out rows of the chosen settings.
pub const HOLDOUT_FILE: &str = "rough.csv";
/// The bound of every hold-out case.
pub const BOUND_FILE: &str = "rough_bound.csv";
/// The goals.
pub const GOALS_FILE: &str = "rough_goals.json";
/// The section (included in `REPORT.md` by the report step).
pub const SECTION_FILE: &str = "rough.md";
/// The figure.
pub const FIGURE_FILE: &str = "rough.png";
