//! `trainer neuro-pi`: the arguments of the Figs. 13-16 evaluation of every method, checked
//! and handed to [`crate::studies::paper::neuro_pi::run`], which writes under `results/`.

use super::{CliError, ConfigArgs, Context, Folders};
use crate::results;
use crate::studies::paper::neuro_pi::{self, NeuroPi};
use clap::Args;
use maglev_env::benchmark::{
    parse_range, A_RST, LQR_BODY_WEIGHTS, PAPER_SPEEDS, PSD_AV, PSD_SEEDS, PSD_SPEEDS,
    UNSEEN_SPEEDS,
};
use std::path::PathBuf;

/// Arguments of `trainer neuro-pi`.
#[derive(Debug, Clone, Args)]
pub struct NeuroPiArgs {
    /// Base configuration (the database's).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Prescribed accelerations a_rst (m/s^2), comma separated.
    #[arg(long = "a-rst", value_delimiter = ',', default_values_t = A_RST)]
    pub a_rst: Vec<f64>,
    /// A model folder to evaluate (repeatable); default: every model under --artifacts.
    #[arg(long = "model")]
    pub models: Vec<PathBuf>,
    /// The learning database (for the baseline and the constant-PI gains).
    #[arg(long, default_value_os_t = results::default_database())]
    pub database: PathBuf,
    /// The results folder (neuro_pi.csv and fig13_check.csv are written into its paper/) and
    /// the models folder.
    #[command(flatten)]
    pub folders: Folders,
    /// Training-condition speeds (km/h).
    #[arg(long, default_value = PAPER_SPEEDS)]
    pub speeds: String,
    /// Off-grid speeds of the unseen condition (km/h).
    #[arg(long, default_value = UNSEEN_SPEEDS)]
    pub unseen_speeds: String,
    /// Speeds of the irregular condition (PSD guideways, km/h).
    #[arg(long, default_value = PSD_SPEEDS)]
    pub psd_speeds: String,
    /// Irregularity seeds of the irregular condition (never used by the database).
    #[arg(long, value_delimiter = ',', default_values_t = PSD_SEEDS)]
    pub psd_seeds: Vec<u64>,
    /// Av (m rad) of the irregular condition's PSD guideway; default the paper's printed value.
    #[arg(long, default_value_t = PSD_AV)]
    pub psd_av: f64,
    /// Car-body-acceleration weights q_a of the model-based reference rows
    /// (`control.law=lqr`, one method `lqr-qa<q_a>` each); empty for none.
    #[arg(long = "lqr-weights", value_delimiter = ',', default_values_t = LQR_BODY_WEIGHTS)]
    pub lqr_weights: Vec<f64>,
    /// More rows to put beside the methods (repeatable), e.g. an RL policy's table from
    /// `python -m maglev_gym.experiments evaluate`: columns method, a_rst, speed_kmh, kp, ki,
    /// a_v_max, a_g_max, status (and optionally condition, training by default). Every `<results>/rl/*.csv`
    /// is added too.
    #[arg(long = "extra")]
    pub extra: Vec<PathBuf>,
}

/// Entry point of `trainer neuro-pi`.
pub fn run(args: &NeuroPiArgs) -> Result<(), CliError> {
    if let Some(bad) = args.a_rst.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
        return Err(CliError::Input(format!(
            "invalid argument: --a-rst {bad}: finite numbers > 0 (m/s^2)"
        )));
    }
    if !(args.psd_av.is_finite() && args.psd_av >= 0.0) {
        return Err(CliError::Input(format!(
            "invalid argument: --psd-av {}: a finite number >= 0",
            args.psd_av
        )));
    }
    let range = |flag: &str, s: &str| parse_range(s).input(|| flag);
    let speeds = range("--speeds", &args.speeds)?;
    let unseen = range("--unseen-speeds", &args.unseen_speeds)?;
    let psd_speeds = range("--psd-speeds", &args.psd_speeds)?;
    let base = args.config.load()?;
    neuro_pi::run(&NeuroPi {
        base,
        a_rst: args.a_rst.clone(),
        models: args.models.clone(),
        database: args.database.clone(),
        results: args.folders.results.clone(),
        artifacts: args.folders.artifacts.clone(),
        speeds,
        unseen_speeds: unseen,
        psd_speeds,
        psd_seeds: args.psd_seeds.clone(),
        psd_av: args.psd_av,
        lqr_weights: args.lqr_weights.clone(),
        extra: args.extra.clone(),
    })?;
    Ok(())
}
