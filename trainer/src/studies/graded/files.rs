//! The graded study's file names, all in one place: its folder inside the results folder and
//! the files `trainer graded` writes there.

/// The study's folder inside the results folder (`results/graded/`).
pub const DIR: &str = "graded";
/// The graded database's file, beside `database.csv`.
pub const DATABASE_FILE: &str = "graded_database.csv";
/// The hold-out table's file (every setting on every hold-out case).
pub const HOLDOUT_FILE: &str = "graded_holdout.csv";
/// The hold-out table with the gap guard under every setting (`control.guard = band`).
pub const HOLDOUT_GUARD_FILE: &str = "graded_holdout_guard.csv";
/// Every method's choices without and with the gap guard.
pub const GUARD_FILE: &str = "graded_guard.csv";
/// Every learned chooser without and with the risk filter.
pub const RISK_FILE: &str = "graded_risk.csv";
/// Every hold-out (case, setting) pair: the excursion, the surrogate's prediction, safe or not.
pub const RISK_PAIRS_FILE: &str = "graded_risk_pairs.csv";
/// The risk margin per set of database seeds and its hold-out coverage.
pub const MARGINS_FILE: &str = "graded_margins.json";
/// The benchmark rows (the `neuro_pi.csv` header, condition `graded`).
pub const ROWS_FILE: &str = "graded.csv";
/// The per-level summary.
pub const LEVELS_FILE: &str = "graded_levels.csv";
/// The goals.
pub const GOALS_FILE: &str = "graded_goals.csv";
/// The section (included in `REPORT.md` by the report step).
pub const SECTION_FILE: &str = "graded.md";
/// Figure: mean a_v,max per level and method.
pub const LEVELS_FIGURE: &str = "fig20_graded_levels.png";
/// Figure: a_v,max against the smallest gap margin, per level.
pub const FRONTIER_FIGURE: &str = "fig21_graded_frontier.png";
/// The choosers' folder inside the models folder (one folder per chooser).
pub const ARTIFACTS_DIR: &str = "graded";
