//! `trainer neuro-pi`: the Figs. 13-16 evaluation of every method, written under `results/`.

use super::{CliError, ConfigArgs, Context, Folders};
use crate::results::{self, ModelKind};
use crate::studies::paper::evaluation::baseline::DatabaseBaseline;
use crate::studies::paper::evaluation::benchmark;
use crate::studies::paper::evaluation::best_constant;
use crate::studies::paper::evaluation::neuro_pi::{
    evaluate, methods, reference_check, Method, NamedModel, DATABASE_BASELINE,
};
use crate::studies::paper::files::{CONSTANT_BOX_FILE, EXTRA_DIR, FIG13_CHECK_FILE, NEURO_PI_FILE};
use crate::studies::paper::nn::artifact::CONFIG_FILE;
use crate::studies::paper::nn::data::{ok_rows, read_database};
use crate::studies::paper::nn::{load_gain_model, KpRule};
use clap::Args;
use maglev_env::benchmark::{
    parse_range, Conditions, NeuroPiRow, A_RST, LQR_BODY_WEIGHTS, PAPER_SPEEDS, PSD_AV, PSD_SEEDS,
    PSD_SPEEDS, UNSEEN_SPEEDS,
};
use std::path::PathBuf;
use std::time::Instant;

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
    /// The results folder (neuro_pi.csv and fig13_check.csv are written there) and the models
    /// folder.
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

/// The model-based reference at car-body-acceleration weight `q_a`: `lqr-qa<q_a>`.
pub fn lqr_method(q_a: f64) -> (String, Method<'static>) {
    (
        format!("lqr-qa{q_a:e}"),
        Method::Configured(vec![
            "control.law=lqr".into(),
            format!("control.lqr_body_weight={q_a:e}"),
        ]),
    )
}

/// The training seed of a table named `<method>-seed<N>.csv` (one trained policy of several).
pub fn train_seed_of(file: &std::path::Path) -> Option<u64> {
    let stem = file.file_stem()?.to_str()?;
    let (_, n) = stem.rsplit_once("-seed")?;
    n.parse().ok()
}

/// The `--extra` tables and `<results>/rl/*.csv`, as neuro-PI rows (condition `training` where
/// the column is missing; the training seed from a `<method>-seed<N>.csv` file name).
fn extra_rows(args: &NeuroPiArgs) -> Result<Vec<NeuroPiRow>, CliError> {
    let mut files = args.extra.clone();
    if let Ok(dir) = std::fs::read_dir(args.folders.results.join(EXTRA_DIR)) {
        let mut found: Vec<PathBuf> = dir
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        found.sort();
        files.extend(found);
    }
    let mut rows = Vec::new();
    for file in files {
        let extra: Vec<NeuroPiRow> = results::read_csv(&file).input(|| "invalid input: --extra")?;
        let seed = train_seed_of(&file);
        rows.extend(extra.into_iter().map(|r| NeuroPiRow {
            train_seed: r.train_seed.or(seed),
            ..r
        }));
        eprintln!("neuro-pi: added rows of {}", file.display());
    }
    Ok(rows)
}

fn load_models(args: &NeuroPiArgs) -> Result<Vec<NamedModel>, CliError> {
    let dirs: Vec<PathBuf> = if args.models.is_empty() {
        ModelKind::ALL
            .iter()
            .map(|k| args.folders.artifacts.join(k.name()))
            .filter(|d| d.join(CONFIG_FILE).exists())
            .collect()
    } else {
        args.models.clone()
    };
    dirs.iter()
        .map(|d| {
            let m = load_gain_model(d).input(|| "invalid input: model")?;
            Ok((m.name().to_string(), m))
        })
        .collect()
}

/// Run the evaluation and write `neuro_pi.csv` and `fig13_check.csv` into `results`.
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
    let rows = ok_rows(&read_database(&args.database)?);
    let baseline = DatabaseBaseline::from_rows(&rows)?;
    let kis = (baseline.kis()[0], baseline.kis()[baseline.kis().len() - 1]);
    // The database's zeta with this configuration's Gamma0.
    let rule = KpRule {
        zeta: KpRule::of_database(&args.database).zeta,
        gamma0: base.gamma0_inductance(),
    };
    let models = load_models(args)?;
    let mut methods = methods(rule, kis, &baseline, &models);
    methods.extend(args.lqr_weights.iter().map(|&w| lqr_method(w)));
    let start = Instant::now();
    let cases = Conditions {
        training_speeds: speeds.clone(),
        unseen_speeds: unseen,
        psd_speeds,
        psd_seeds: args.psd_seeds.clone(),
        psd_av: args.psd_av,
    }
    .cases(&base);
    let mut table = evaluate(&base, &cases, &methods, &args.a_rst)?;
    // The strongest simple baseline: the best pair of the action box per condition and a_rst.
    let box_rows = best_constant::run_box(&base, &cases)?;
    results::write_csv(&args.folders.results.join(CONSTANT_BOX_FILE), &box_rows)?;
    let best = best_constant::best_constant(&box_rows, &args.a_rst);
    let at = table
        .iter()
        .position(|r| r.method == DATABASE_BASELINE)
        .unwrap_or(table.len());
    table.splice(at..at, best);
    let extra = extra_rows(args)?;
    let n_extra = extra.len();
    table.extend(extra);
    let out = args.folders.results.join(NEURO_PI_FILE);
    results::write_csv(&out, &table)?;
    eprintln!(
        "neuro-pi: {} methods and the best constant of {} box pairs x {} a_rst x {} cases: {} \
         rows ({} from external tables) in {:.1} s -> {}",
        methods.len(),
        best_constant::box_pairs().len(),
        args.a_rst.len(),
        cases.len(),
        table.len(),
        n_extra,
        start.elapsed().as_secs_f64(),
        out.display()
    );
    if let Some((_, bpn)) = models.iter().find(|(n, _)| n == ModelKind::Bpn.name()) {
        let mut smooth = base.clone();
        smooth.irregularity.kind = maglev_env::IrregularityKind::None;
        let check = reference_check(&smooth, &speeds, bpn.as_ref())?;
        results::write_csv(&args.folders.results.join(FIG13_CHECK_FILE), &check)?;
    }
    print!("{}", benchmark::training_table(&table));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::train_seed_of;
    use std::path::Path;

    #[test]
    fn the_training_seed_comes_from_the_file_name() {
        assert_eq!(
            train_seed_of(Path::new("rl/rl-ppo-gains-seed2.csv")),
            Some(2)
        );
        assert_eq!(
            train_seed_of(Path::new("rl-sac-voltage-seed10.csv")),
            Some(10)
        );
        assert_eq!(train_seed_of(Path::new("rl/policy.csv")), None);
        assert_eq!(train_seed_of(Path::new("rl/x-seedy.csv")), None);
    }
}
