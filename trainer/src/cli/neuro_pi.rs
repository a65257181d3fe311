//! `trainer neuro-pi`: the Figs. 13-16 evaluation of every method, written under `results/`.

use super::{CliError, ConfigArgs};
use crate::baseline::DatabaseBaseline;
use crate::cli::train::ModelKind;
use crate::database::parse_range;
use crate::neuro_pi::{cases, evaluate, methods, reference_check, NamedModel};
use crate::nn::data::{ok_rows, read_database};
use crate::nn::load_gain_model;
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `trainer neuro-pi`.
#[derive(Debug, Clone, Args)]
pub struct NeuroPiArgs {
    /// Base configuration (the database's).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Prescribed accelerations a_rst (m/s^2), comma separated.
    #[arg(
        long = "a-rst",
        value_delimiter = ',',
        default_value = "0.05,0.10,0.15,0.20"
    )]
    pub a_rst: Vec<f64>,
    /// A model folder to evaluate (repeatable); default: every model under --artifacts.
    #[arg(long = "model")]
    pub models: Vec<PathBuf>,
    /// Folder holding bpn/, mlp/, surrogate/.
    #[arg(long, default_value = "artifacts")]
    pub artifacts: PathBuf,
    /// The learning database (for the baseline and the constant-PI gains).
    #[arg(long, default_value = "results/database.csv")]
    pub database: PathBuf,
    /// Output folder for neuro_pi.csv, fig13_check.csv and the table.
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// Training-condition speeds (km/h).
    #[arg(long, default_value = "100:600:10")]
    pub speeds: String,
    /// Off-grid speeds of the unseen condition (km/h).
    #[arg(long, default_value = "105,255,355,365,595")]
    pub unseen_speeds: String,
    /// Speeds of the unseen PSD-guideway condition (km/h).
    #[arg(long, default_value = "100:600:50")]
    pub psd_speeds: String,
    /// Irregularity seeds of the unseen condition (never used by the database).
    #[arg(long, value_delimiter = ',', default_value = "1001,1002")]
    pub psd_seeds: Vec<u64>,
    /// Av (m rad) of the unseen PSD guideway; the printed 1.5e-7 loses levitation with the
    /// gap-feedback defaults (docs/model.md), so the default is 100x lower.
    #[arg(long, default_value_t = 1.5e-9)]
    pub psd_av: f64,
    /// More rows to put beside the methods (repeatable), e.g. an RL policy's table from
    /// `python -m maglev_gym.experiments evaluate`: columns method, a_rst, speed_kmh, kp, ki,
    /// a_v_max, a_g_max, status; counted as the training condition. Every `<results>/rl/*.csv`
    /// is added too.
    #[arg(long = "extra")]
    pub extra: Vec<PathBuf>,
}

/// A row of an external evaluation table (the RL experiments' CSV).
#[derive(Debug, serde::Deserialize)]
struct ExtraRow {
    method: String,
    a_rst: f64,
    speed_kmh: f64,
    kp: f64,
    ki: f64,
    a_v_max: f64,
    a_g_max: f64,
    status: String,
}

/// The `--extra` tables and `<results>/rl/*.csv`, as neuro-PI rows of the training condition.
fn extra_rows(args: &NeuroPiArgs) -> Result<Vec<crate::neuro_pi::NeuroPiRow>, CliError> {
    let mut files = args.extra.clone();
    if let Ok(dir) = std::fs::read_dir(args.results.join("rl")) {
        let mut found: Vec<PathBuf> = dir
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        found.sort();
        files.extend(found);
    }
    let mut rows = Vec::new();
    for file in files {
        let bad = |e: &dyn std::fmt::Display| {
            CliError::Input(format!("invalid input: --extra {}: {e}", file.display()))
        };
        let mut reader = csv::Reader::from_path(&file).map_err(|e| bad(&e))?;
        for row in reader.deserialize::<ExtraRow>() {
            let r = row.map_err(|e| bad(&e))?;
            rows.push(crate::neuro_pi::NeuroPiRow {
                method: r.method,
                condition: "training".into(),
                a_rst: r.a_rst,
                speed_kmh: r.speed_kmh,
                kp: r.kp,
                ki: r.ki,
                a_v_max: r.a_v_max,
                a_g_max: r.a_g_max,
                status: r.status,
                seed: None,
            });
        }
        eprintln!("neuro-pi: added rows of {}", file.display());
    }
    Ok(rows)
}

fn load_models(args: &NeuroPiArgs) -> Result<Vec<NamedModel>, CliError> {
    let dirs: Vec<PathBuf> = if args.models.is_empty() {
        ModelKind::ALL
            .iter()
            .map(|k| args.artifacts.join(k.name()))
            .filter(|d| d.join("config.json").exists())
            .collect()
    } else {
        args.models.clone()
    };
    dirs.iter()
        .map(|d| {
            let m = load_gain_model(d).map_err(|e| CliError::Input(e.to_string()))?;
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
    let range =
        |flag: &str, s: &str| parse_range(s).map_err(|e| CliError::Input(format!("{flag} {e}")));
    let speeds = range("--speeds", &args.speeds)?;
    let unseen = range("--unseen-speeds", &args.unseen_speeds)?;
    let psd_speeds = range("--psd-speeds", &args.psd_speeds)?;
    let base = args.config.load()?;
    let rows = ok_rows(&read_database(&args.database).map_err(|e| CliError::Input(e.to_string()))?);
    let baseline =
        DatabaseBaseline::from_rows(&rows).map_err(|e| CliError::Input(e.to_string()))?;
    let kis = (baseline.kis()[0], baseline.kis()[baseline.kis().len() - 1]);
    let zeta = super::train::database_zeta(&args.database);
    let models = load_models(args)?;
    let methods = methods(&base, kis, zeta, &baseline, &models);
    let start = Instant::now();
    let cases = cases(
        &base,
        &speeds,
        &unseen,
        &psd_speeds,
        &args.psd_seeds,
        args.psd_av,
    );
    let mut table = evaluate(&cases, &methods, &args.a_rst)?;
    table.extend(extra_rows(args)?);
    write_csv(&args.results.join("neuro_pi.csv"), &table)?;
    eprintln!(
        "neuro-pi: {} methods x {} a_rst x {} cases = {} runs in {:.1} s -> {}",
        methods.len(),
        args.a_rst.len(),
        cases.len(),
        table.len(),
        start.elapsed().as_secs_f64(),
        args.results.join("neuro_pi.csv").display()
    );
    if let Some((_, bpn)) = models.iter().find(|(n, _)| n == "bpn") {
        let mut smooth = base.clone();
        smooth.irregularity.kind = maglev_env::IrregularityKind::None;
        let check = reference_check(&smooth, &speeds, bpn.as_ref())?;
        write_csv(&args.results.join("fig13_check.csv"), &check)?;
    }
    print!("{}", summary_table(&table));
    Ok(())
}

/// Write rows as CSV atomically.
pub fn write_csv<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<(), CliError> {
    crate::io::write_atomically(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        for r in rows {
            csv.serialize(r).map_err(std::io::Error::other)?;
        }
        csv.flush()
    })
    .map_err(|e| CliError::Runtime(format!("cannot write {}: {e}", path.display())))
}

/// A compact Markdown table: per method and a_rst on the training condition, the share of
/// speeds meeting a_rst and the worst a_v,max / a_rst.
pub fn summary_table(rows: &[crate::neuro_pi::NeuroPiRow]) -> String {
    let mut keys: Vec<(String, u64)> = Vec::new();
    for r in rows.iter().filter(|r| r.condition == "training") {
        let k = (r.method.clone(), r.a_rst.to_bits());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut out = String::from("| method | a_rst (m/s^2) | speeds meeting a_rst | worst a_v,max/a_rst | mean Ki |\n|---|---|---|---|---|\n");
    for (method, bits) in keys {
        let sel: Vec<_> = rows
            .iter()
            .filter(|r| {
                r.condition == "training" && r.method == method && r.a_rst.to_bits() == bits
            })
            .collect();
        let a_rst = f64::from_bits(bits);
        let met = sel
            .iter()
            .filter(|r| r.status == "ok" && r.a_v_max <= a_rst)
            .count();
        let worst = sel.iter().map(|r| r.a_v_max / a_rst).fold(0.0, f64::max);
        let ki = sel.iter().map(|r| r.ki).sum::<f64>() / sel.len().max(1) as f64;
        out.push_str(&format!(
            "| {method} | {a_rst:.2} | {met}/{} | {worst:.2} | {ki:.2} |\n",
            sel.len()
        ));
    }
    out
}
