//! The study's benchmark as plain data (Sections 5.2-5.4): the paper's learning grid, the
//! prescribed accelerations a_rst, the reference constant PI, the three guideway conditions
//! with their speeds and seeds ([`Conditions`]), and the row of `results/paper/neuro_pi.csv`
//! ([`NeuroPiRow`]). Each default is written here once: the trainer's command line takes its
//! defaults from these constants and the Python package reads them from `maglev_gym._core`.

mod cases;
mod grid;
mod row;

pub use cases::{Case, Condition, Conditions};
pub use grid::parse_range;
pub use row::{lenient_f64, nan, Effort, NeuroPiRow};

/// Speeds of the paper's grid, `start:stop:step` (km/h): 100..600 step 10 (51 speeds), the
/// speeds of the `training` condition.
pub const PAPER_SPEEDS: &str = "100:600:10";
/// Integral gains of the paper's grid, `start:stop:step` (V m/A/s): 0.25..10 step 0.25 (40).
pub const PAPER_KIS: &str = "0.25:10:0.25";
/// Equivalent damping ratio zeta of the Kp rule `Kp = 2 zeta sqrt(Gamma0 Ki)` (Section 5.3).
pub const ZETA: f64 = 0.4;

/// The default prescribed (restricted) acceleration a_rst (m/s²): the RL environment's
/// episodes and the headline column of the summary tables.
pub const DEFAULT_A_RST: f64 = 0.10;
/// The prescribed (restricted) accelerations a_rst of the benchmark (m/s²).
pub const A_RST: [f64; 4] = [0.05, DEFAULT_A_RST, 0.15, 0.20];
/// The a_rst of Figs. 15-16 (m/s²).
pub const FIGURE_A_RST: [f64; 2] = [0.05, DEFAULT_A_RST];

/// The constant PI of Section 5.2 whose response feeds the networks (Kp V m/A, Ki V m/A/s).
pub const REFERENCE_GAINS: (f64, f64) = (0.24, 2.28);
/// The low constant PI of Section 5.2's resonance histories (Kp V m/A, Ki V m/A/s).
pub const LOW_GAINS: (f64, f64) = (0.12, 0.56);

/// Off-grid speeds of the `unseen` condition on the smooth guideway (km/h).
pub const UNSEEN_SPEEDS: &str = "105,255,355,365,595";
/// Speeds of the `irregular` condition (PSD guideways, km/h).
pub const PSD_SPEEDS: &str = "100:600:50";
/// Irregularity seeds of the `irregular` condition (never used by the database).
pub const PSD_SEEDS: [u64; 2] = [1001, 1002];
/// Av (m rad) of the `irregular` condition: the paper's printed value (Eq. 26), which the
/// default `ems` law survives at every speed of the grid (docs/model.md 5.7).
pub const PSD_AV: f64 = crate::params::PAPER_AV;

/// The track-quality levels of the `graded` condition: factors on the paper's Av
/// (`irregularity.av_scale`, Eq. 26), from the smooth rail (0) to the printed Av (1).
pub const AV_SCALE_LEVELS: [f64; 6] = [0.0, 0.01, 0.03, 0.1, 0.3, 1.0];

/// Speeds of the `graded` condition (km/h): 100..600 step 50.
pub const GRADED_SPEEDS: &str = PSD_SPEEDS;
/// Irregularity seeds of the graded database (the models and the level schedule are chosen
/// on these).
pub const GRADED_DATABASE_SEEDS: [u64; 4] = [1, 2, 3, 4];
/// Hold-out irregularity seeds of the `graded` condition (never used by any database).
pub const GRADED_SEEDS: [u64; 2] = [1001, 1002];

/// Irregularity seeds of a PSD database.
pub const DATABASE_SEEDS: [u64; 1] = [1];

/// The line of spans of changing quality (`MaglevLine-v0`, `trainer line`'s schedule part,
/// `docs/studies.md` 5): its spans (600 m of the preset's 30 m spans).
pub const LINE_SPANS: usize = 20;
/// The line's probability of a change of level at a pier (`irregularity.quality_change`).
pub const LINE_QUALITY_CHANGE: f64 = 0.5;
/// The line's roughness window W (m, `control.roughness_window`): the last span run.
pub const LINE_WINDOW_M: f64 = 30.0;
/// The line's rail components (`irregularity.components`): the spectral rail's period, 1034 m,
/// exceeds the line (512 components: 517 m, `docs/model.md` 6.1).
pub const LINE_COMPONENTS: usize = 1024;
/// The speeds of the line's evaluations (km/h).
pub const LINE_SPEEDS: [f64; 6] = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0];
/// The seeds of the line database's uniform lines.
pub const LINE_DATABASE_SEEDS: [u64; 2] = [1, 2];
/// The seeds of the tuning lines (the best constant and the choice of law are made on them).
pub const LINE_TUNING_SEEDS: [u64; 4] = [1, 2, 3, 4];
/// The hold-out lines (never tuned on).
pub const LINE_HOLDOUT_SEEDS: [u64; 4] = [1001, 1002, 1003, 1004];
/// The confirmation lines (never tuned on).
pub const LINE_CONFIRMATION_SEEDS: [u64; 4] = [2001, 2002, 2003, 2004];

/// Car-body-acceleration weights q_a of the model-based reference (`control.law = lqr`,
/// `control.lqr_body_weight`, docs/model.md 5.9) swept by the benchmark to trace the
/// a_v,max-versus-energy frontier.
pub const LQR_BODY_WEIGHTS: [f64; 6] = [1e5, 1e6, 1e7, 1e8, 1e9, 1e10];
