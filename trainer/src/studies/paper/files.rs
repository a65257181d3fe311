//! The paper study's file names, all in one place: the files `trainer reproduce` (and its steps
//! `trainer database`, `bpn`/`mlp`/`surrogate`, `neuro-pi`, `report`) writes and reads.
//!
//! Like the other studies (`results/graded/`, `results/rough/`), the paper's results are in
//! its folder [`DIR`] of the results folder (`results/paper/database.csv`,
//! `results/paper/neuro_pi.csv`, ..., the figures). The results and models folders themselves,
//! the metadata suffix, the report's file (`results/REPORT.md`, every study's report) and the
//! RL tables ([`EXTRA_DIR`], `results/rl/`) are every study's ([`crate::results`]).

use maglev_env::benchmark::Condition;

/// The study's folder inside the results folder (`results/paper/`).
pub const DIR: &str = "paper";

/// The learning database (Section 5.3, 2040 runs) inside the study's folder.
pub const DATABASE_FILE: &str = "database.csv";
/// The neuro-PI table inside the study's folder.
pub const NEURO_PI_FILE: &str = "neuro_pi.csv";
/// Every pair of the constant-PI box on every neuro-PI case inside the study's folder
/// (`super::evaluation::best_constant`; `a_rst` empty: one passage serves every `a_rst`).
pub const CONSTANT_BOX_FILE: &str = "constant_box.csv";
/// The Fig. 13-14 check inside the study's folder.
pub const FIG13_CHECK_FILE: &str = "fig13_check.csv";
/// The per-pattern predictions of every gain model on its protocols' test patterns (Fig. 12)
/// inside the study's folder, written by the training commands.
pub const FIG12_PREDICTIONS_FILE: &str = "fig12_predictions.csv";
/// The lever of the PI gains at the resonant speed inside the study's folder.
pub const GAIN_LEVER_FILE: &str = "gain_lever.csv";
/// The folder of the Section 5.2 time histories inside the study's folder.
pub const HISTORIES_DIR: &str = "histories";
/// The folder of external (RL) tables inside the results folder itself (not the study's);
/// every `*.csv` there is
/// merged into the neuro-PI benchmark (committed input, written by the Python experiments).
pub const EXTRA_DIR: &str = "rl";
/// A model's protocol scores inside its folder of the models folder
/// (`artifacts/<model>/evaluation.json`).
pub const EVALUATION_FILE: &str = "evaluation.json";

/// Figs. 8-9: the mid-span and the vehicle acceleration at resonance (from `histories/`).
pub const HISTORY_FIGURES: [&str; 2] = [
    "fig08_mid_span_acceleration.png",
    "fig09_vehicle_acceleration.png",
];
/// Figs. 10-11: the learning database, a_g,max and a_v,max.
pub const DATABASE_FIGURES: [&str; 2] = ["fig10_database_a_g.png", "fig11_database_a_v.png"];
/// Fig. 12: the models' predicted against target gains (from [`FIG12_PREDICTIONS_FILE`]).
pub const PREDICTIONS_FIGURE: &str = "fig12_predicted_vs_target.png";
/// Figs. 13-14: the reference check (from [`FIG13_CHECK_FILE`]).
pub const CHECK_FIGURES: [&str; 2] = ["fig13_gains_vs_speed.png", "fig14_a_v_check.png"];
/// Figs. 15-16: every method's gains and a_v,max against speed.
pub const METHODS_FIGURES: [&str; 2] = ["fig15_gains_vs_speed.png", "fig16_a_v_vs_speed.png"];
/// Fig. 17: every method's a_v,max against a_rst, per condition.
pub const A_RST_FIGURE: &str = "fig17_a_v_vs_a_rst.png";
/// The gain lever's figure (from [`GAIN_LEVER_FILE`]).
pub const GAIN_LEVER_FIGURE: &str = "fig_gain_lever.png";

/// Fig. 18 of `condition`: the Pareto front of the methods on that condition.
pub fn pareto_figure(condition: Condition) -> &'static str {
    match condition {
        Condition::Training => "fig18_pareto_training.png",
        Condition::Unseen => "fig18_pareto_unseen.png",
        Condition::Irregular => "fig18_pareto_irregular.png",
        Condition::Graded => "fig18_pareto_graded.png",
    }
}
