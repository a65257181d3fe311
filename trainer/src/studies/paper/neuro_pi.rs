//! The neuro-PI evaluation (`trainer neuro-pi`, step 3 of `trainer reproduce`; Section 5.4,
//! Figs. 13-16) of every method, the constant box and the Fig. 13-14 check, written into the
//! study's folder (`results/paper/`).

use super::evaluation::baseline::DatabaseBaseline;
use super::evaluation::benchmark;
use super::evaluation::best_constant;
use super::evaluation::neuro_pi::{
    evaluate, methods, reference_check, Method, NamedModel, DATABASE_BASELINE,
};
use super::files::{CONSTANT_BOX_FILE, DIR, EXTRA_DIR, FIG13_CHECK_FILE, NEURO_PI_FILE};
use super::nn::artifact::CONFIG_FILE;
use super::nn::data::{ok_rows, read_database};
use super::nn::{load_gain_model, KpRule};
use super::Context;
use crate::results::{self, ModelKind};
use crate::study::{self, StudyError};
use maglev_env::benchmark::{Conditions, NeuroPiRow};
use maglev_env::Params;
use std::path::PathBuf;
use std::time::Instant;

/// What the evaluation runs on: the configuration, the cases, the methods and the folders.
#[derive(Debug, Clone)]
pub struct NeuroPi {
    /// Base configuration (the database's).
    pub base: Params,
    /// Prescribed accelerations a_rst (m/s^2), each finite and > 0.
    pub a_rst: Vec<f64>,
    /// The model folders to evaluate; empty: every model under `artifacts`.
    pub models: Vec<PathBuf>,
    /// The learning database (for the baseline and the constant-PI gains).
    pub database: PathBuf,
    /// The results folder (the tables are written into its `paper/`; `rl/*.csv` is read
    /// there).
    pub results: PathBuf,
    /// The models folder.
    pub artifacts: PathBuf,
    /// Training-condition speeds (km/h).
    pub speeds: Vec<f64>,
    /// Off-grid speeds of the unseen condition (km/h).
    pub unseen_speeds: Vec<f64>,
    /// Speeds of the irregular condition (PSD guideways, km/h).
    pub psd_speeds: Vec<f64>,
    /// Irregularity seeds of the irregular condition (never used by the database).
    pub psd_seeds: Vec<u64>,
    /// Av (m rad) of the irregular condition's PSD guideway, finite and >= 0.
    pub psd_av: f64,
    /// Car-body-acceleration weights q_a of the model-based reference rows.
    pub lqr_weights: Vec<f64>,
    /// More rows to put beside the methods (tables of the neuro-PI header).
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
fn extra_rows(args: &NeuroPi) -> Result<Vec<NeuroPiRow>, StudyError> {
    let mut files = args.extra.clone();
    if let Ok(dir) = std::fs::read_dir(args.results.join(EXTRA_DIR)) {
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

fn load_models(args: &NeuroPi) -> Result<Vec<NamedModel>, StudyError> {
    let dirs: Vec<PathBuf> = if args.models.is_empty() {
        ModelKind::ALL
            .iter()
            .map(|k| args.artifacts.join(k.name()))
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

/// Run the evaluation and write `neuro_pi.csv`, `constant_box.csv` and `fig13_check.csv`
/// into `<results>/paper/`.
pub fn run(args: &NeuroPi) -> Result<(), StudyError> {
    let base = &args.base;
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
        training_speeds: args.speeds.clone(),
        unseen_speeds: args.unseen_speeds.clone(),
        psd_speeds: args.psd_speeds.clone(),
        psd_seeds: args.psd_seeds.clone(),
        psd_av: args.psd_av,
    }
    .cases(base);
    let mut table = evaluate(base, &cases, &methods, &args.a_rst)?;
    // The strongest simple baseline: the best pair of the action box per condition and a_rst.
    let box_rows = best_constant::run_box(base, &cases)?;
    let dir = study::folder(&args.results, DIR);
    results::write_csv(&dir.join(CONSTANT_BOX_FILE), &box_rows)?;
    let best = best_constant::best_constant(&box_rows, &args.a_rst);
    let at = table
        .iter()
        .position(|r| r.method == DATABASE_BASELINE)
        .unwrap_or(table.len());
    table.splice(at..at, best);
    let extra = extra_rows(args)?;
    let n_extra = extra.len();
    table.extend(extra);
    let out = dir.join(NEURO_PI_FILE);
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
        let check = reference_check(&smooth, &args.speeds, bpn.as_ref())?;
        results::write_csv(&dir.join(FIG13_CHECK_FILE), &check)?;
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
