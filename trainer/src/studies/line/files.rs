//! The line study's file names, all in one place: its folder inside the results folder and the
//! files `trainer line` writes there.

/// The study's folder inside the results folder (`results/line`, `trainer line --out`).
pub const DIR: &str = "line";
/// The default output folder of `trainer line` (`results/` + [`DIR`]).
pub const DEFAULT_OUT: &str = "results/line";
/// Every settlement passage: law x gap x speed x seed, settled and not.
pub const SETTLEMENT_FILE: &str = "settlement.csv";
/// The section (included in `REPORT.md` by the report step).
pub const SECTION_FILE: &str = "line.md";
/// The settlement figure.
pub const SETTLEMENT_FIGURE: &str = "settlement.png";
/// Every passage of the schedule part: database, tuning, hold-out and confirmation lines.
pub const SCHEDULE_FILE: &str = "schedule.csv";
/// The schedule figure.
pub const SCHEDULE_FIGURE: &str = "schedule.png";
/// The folder of the RL benchmark on the line (`results/rl`, `python -m maglev_gym.experiments
/// line`).
pub const RL_DIR: &str = "rl";
/// Its section (written by the Python benchmark, pasted into `REPORT.md`).
pub const RL_SECTION_FILE: &str = "line.md";
