//! The gap-guard study's file names, all in one place: its folder inside the results folder
//! and the files `trainer guard` writes there.

/// The study's folder inside the results folder (`results/guard`, `trainer guard --out`).
pub const DIR: &str = "guard";
/// The default output folder of `trainer guard` (`results/` + [`DIR`]).
pub const DEFAULT_OUT: &str = "results/guard";
/// Every setting of the gain box on every case, without and with the guard.
pub const ROWS_FILE: &str = "guard.csv";
/// The rough study's chosen settings on its hold-out cases, without and with the guard.
pub const ROUGH_FILE: &str = "guard_rough.csv";
/// The goals.
pub const GOALS_FILE: &str = "guard_goals.json";
/// The section (included in `REPORT.md` by the report step).
pub const SECTION_FILE: &str = "guard.md";
/// The figure.
pub const FIGURE_FILE: &str = "guard.png";
