//! The paper study's file names, all in one place: the files `trainer reproduce` (and its steps
//! `trainer database`, `bpn`/`mlp`/`surrogate`, `neuro-pi`, `report`) writes and reads.
//!
//! Unlike the other studies (`results/graded/`, `results/rough/`), the paper's results stay at
//! the top of the results folder (`results/database.csv`, `results/neuro_pi.csv`, ...), not in
//! `results/paper/`: the README, the documents and the Python experiments
//! (`python/maglev_gym/experiments/`) read them there. The results and models folders
//! themselves, the metadata suffix and the report's file are every study's
//! ([`crate::results`]).

/// The learning database (Section 5.3, 2040 runs) inside the results folder.
pub const DATABASE_FILE: &str = "database.csv";
/// The neuro-PI table inside the results folder.
pub const NEURO_PI_FILE: &str = "neuro_pi.csv";
/// Every pair of the constant-PI box on every neuro-PI case inside the results folder
/// (`super::evaluation::best_constant`; `a_rst` empty: one passage serves every `a_rst`).
pub const CONSTANT_BOX_FILE: &str = "constant_box.csv";
/// The Fig. 13-14 check inside the results folder.
pub const FIG13_CHECK_FILE: &str = "fig13_check.csv";
/// The per-pattern predictions of every gain model on its protocols' test patterns (Fig. 12)
/// inside the results folder, written by the training commands.
pub const FIG12_PREDICTIONS_FILE: &str = "fig12_predictions.csv";
/// The lever of the PI gains at the resonant speed inside the results folder.
pub const GAIN_LEVER_FILE: &str = "gain_lever.csv";
/// The folder of the Section 5.2 time histories inside the results folder.
pub const HISTORIES_DIR: &str = "histories";
/// The folder of external (RL) tables inside the results folder; every `*.csv` there is
/// merged into the neuro-PI benchmark (committed input, written by the Python experiments).
pub const EXTRA_DIR: &str = "rl";
/// A model's protocol scores inside its folder of the models folder
/// (`artifacts/<model>/evaluation.json`).
pub const EVALUATION_FILE: &str = "evaluation.json";
