//! Training a gain model (`trainer bpn | mlp | surrogate`, step 2 of `trainer reproduce`) on
//! the learning database: score it on the paper's protocol and the honest one, and save
//! weights, config and metrics, and the model's per-pattern predictions on both protocols'
//! test patterns (its rows of the Fig. 12 predictions file).

use super::files::EVALUATION_FILE;
use super::nn::artifact::{Architecture, Trained};
use super::nn::bpn::{BpnArchitecture, BpnConfig};
use super::nn::data::{ok_rows, read_database};
use super::nn::metrics::{run_protocol_predicting, Protocol};
use super::nn::mlp::{MlpArchitecture, MlpConfig};
use super::nn::surrogate::{SurrogateArchitecture, SurrogateConfig};
use super::nn::{GainModel, KpRule, NnError};
use super::Context;
use crate::results::{self, DatabaseRow, Evaluation, ModelKind, PredictionRow};
use crate::study::StudyError;
use std::path::{Path, PathBuf};

/// What a training runs on: the database, the model's folder, the epochs and seed, and the
/// predictions file.
#[derive(Debug, Clone)]
pub struct Training {
    /// The learning database (from `trainer database`).
    pub database: PathBuf,
    /// The model's folder (written whole, through a staging folder beside it).
    pub out: PathBuf,
    /// Learning cycles (`None`: 1000 for the BPN, 200 for the MLP and the surrogate).
    pub epochs: Option<usize>,
    /// Seed of the initial weights, the noise and the shuffling.
    pub seed: u64,
    /// The per-pattern predictions on the test patterns (Fig. 12): this model's rows are
    /// replaced, the other models' kept.
    pub predictions: PathBuf,
}

/// The hyper-parameters of a trained model: each model's defaults with the training's seed
/// and epochs, and the database's Kp rule.
pub trait TrainConfig: Architecture {
    /// The configuration for `args` and the database's Kp `rule`.
    fn train_config(args: &Training, rule: KpRule) -> Self::Config;
}

impl TrainConfig for BpnArchitecture {
    fn train_config(args: &Training, _rule: KpRule) -> BpnConfig {
        let c = BpnConfig::new().with_seed(args.seed);
        match args.epochs {
            Some(e) => c.with_epochs(e),
            None => c,
        }
    }
}

impl TrainConfig for MlpArchitecture {
    fn train_config(args: &Training, _rule: KpRule) -> MlpConfig {
        let c = MlpConfig::new().with_seed(args.seed);
        match args.epochs {
            Some(e) => c.with_epochs(e),
            None => c,
        }
    }
}

impl TrainConfig for SurrogateArchitecture {
    fn train_config(args: &Training, rule: KpRule) -> SurrogateConfig {
        SurrogateConfig::new()
            .with_forward(MlpArchitecture::train_config(args, rule))
            .with_kp_rule(rule)
    }
}

/// Train `kind`: both protocols, then the final model on every `ok` row; save it with its
/// `evaluation.json`. Returns the model folder.
pub fn train(kind: ModelKind, args: &Training) -> Result<PathBuf, StudyError> {
    match kind {
        ModelKind::Bpn => train_as::<BpnArchitecture>(args),
        ModelKind::Mlp => train_as::<MlpArchitecture>(args),
        ModelKind::Surrogate => train_as::<SurrogateArchitecture>(args),
    }
}

fn train_as<A: TrainConfig + 'static>(args: &Training) -> Result<PathBuf, StudyError>
where
    Trained<A>: GainModel,
{
    if args.epochs == Some(0) {
        return Err(StudyError::Input(
            "invalid argument: --epochs = 0: an integer >= 1".into(),
        ));
    }
    let name = A::KIND.name();
    let rows = ok_rows(&read_database(&args.database)?);
    let config = A::train_config(args, KpRule::of_database(&args.database));
    let fit = |r: &[DatabaseRow]| Trained::<A>::train(&config, r);
    let mut protocols = Vec::new();
    let mut predictions = Vec::new();
    for protocol in [Protocol::paper(), Protocol::honest()] {
        let run = run_protocol_predicting(&rows, &protocol, |r| {
            fit(r).map(|m| Box::new(m) as Box<dyn GainModel>)
        })?;
        predictions.extend(run.prediction_rows(A::KIND));
        let report = run.report;
        eprintln!(
            "{name} {:>6} protocol: rho_Kp = {:.4}, rho_Ki = {:.4} on {} test rows ({} train, {:.2} s)",
            report.protocol.as_str(),
            report.rho_kp,
            report.rho_ki,
            report.n_test,
            report.n_train,
            report.train_seconds
        );
        protocols.push(report);
    }
    let model = fit(&rows)?;
    let out = args.out.clone();
    let evaluation = Evaluation {
        model: A::KIND,
        database: args.database.display().to_string(),
        protocols,
    };
    save_folder(&out, |staging| {
        model.save(staging)?;
        Ok(results::write_json(
            &staging.join(EVALUATION_FILE),
            &evaluation,
        )?)
    })?;
    update_predictions(&args.predictions, A::KIND, predictions)?;
    eprintln!(
        "{name} saved to {}, its test-pattern predictions to {}",
        out.display(),
        args.predictions.display()
    );
    Ok(out)
}

/// Replace the rows of model `kind` in the predictions file `path` by `rows` (the other
/// models' rows are kept; a missing file is created), ordered by model, then protocol, then
/// test pattern.
pub fn update_predictions(
    path: &Path,
    kind: ModelKind,
    rows: Vec<PredictionRow>,
) -> Result<(), StudyError> {
    let mut all: Vec<PredictionRow> = results::read_csv_optional(path)?
        .unwrap_or_default()
        .into_iter()
        .filter(|r: &PredictionRow| r.model != kind)
        .collect();
    all.extend(rows);
    let rank = |m: ModelKind| ModelKind::ALL.iter().position(|k| *k == m);
    all.sort_by_key(|r| (rank(r.model), r.protocol));
    results::write_csv(path, &all).runtime(|| format!("cannot write {}", path.display()))
}

/// Fill a fresh sibling folder of `out` with `fill`, then swap it in: a crash never leaves half
/// a model.
fn save_folder(
    out: &Path,
    fill: impl FnOnce(&Path) -> Result<(), NnError>,
) -> Result<(), StudyError> {
    let staging = out.with_extension("staging");
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging).runtime(|| format!("cannot create {}", staging.display()))?;
    fill(&staging).map_err(|e| StudyError::Runtime(e.to_string()))?;
    let _ = std::fs::remove_dir_all(out);
    std::fs::rename(&staging, out).runtime(|| format!("cannot move model to {}", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::defaults::TRAIN_SEED;
    use crate::report::figures::predictions;
    use crate::results::ProtocolName;
    use crate::studies::paper::files::FIG12_PREDICTIONS_FILE;
    use crate::studies::paper::nn::bpn::Bpn;
    use crate::studies::paper::nn::data::write_database;
    use crate::studies::paper::nn::metrics::{inputs, split};
    use crate::studies::paper::nn::{grid, synthetic_database};

    fn row(model: ModelKind, ki_pred: f64) -> PredictionRow {
        PredictionRow {
            model,
            protocol: ProtocolName::Paper,
            speed_kmh: 100.0,
            a_v_max: 0.1,
            a_g_max: 0.5,
            kp_target: 0.1,
            ki_target: 1.0,
            kp_pred: 0.1,
            ki_pred,
        }
    }

    /// `trainer bpn` on a small database writes, beside its metrics, one row per test pattern
    /// of each protocol, in split order, holding the pattern's inputs and target gains and
    /// the gains predicted by the model trained on the protocol's training rows, bit for bit
    /// (the paper protocol trains on every row, so its rows are also the saved model's
    /// predictions); the Eq. 27 rho and the RMSE of the rows are the saved metrics, the other
    /// models' rows are kept, and Fig. 12 draws every series.
    #[test]
    fn training_writes_the_test_pattern_predictions_and_fig12_draws_them() {
        let tmp = tempfile::tempdir().unwrap();
        let (speeds, kis) = grid(50.0, 1.0);
        let database = tmp.path().join("results").join("database.csv");
        write_database(&database, &synthetic_database(&speeds, &kis)).unwrap();
        let args = Training {
            database: database.clone(),
            out: tmp.path().join("artifacts").join("bpn"),
            epochs: Some(30),
            seed: TRAIN_SEED,
            predictions: tmp.path().join("results").join(FIG12_PREDICTIONS_FILE),
        };
        // Stale rows: the BPN's are replaced, the MLP's kept.
        update_predictions(
            &args.predictions,
            ModelKind::Mlp,
            vec![row(ModelKind::Mlp, 1.5)],
        )
        .unwrap();
        update_predictions(
            &args.predictions,
            ModelKind::Bpn,
            vec![row(ModelKind::Bpn, 9.0)],
        )
        .unwrap();
        let out = train(ModelKind::Bpn, &args).unwrap();

        let written: Vec<PredictionRow> = results::read_csv(&args.predictions).unwrap();
        let evaluation: Evaluation = results::read_json(&out.join(EVALUATION_FILE)).unwrap();
        let rows = ok_rows(&read_database(&database).unwrap());
        let config = BpnArchitecture::train_config(&args, KpRule::of_database(&database));
        let saved = Bpn::load(&out).unwrap();
        let bits = |x: [f64; 5]| x.map(f64::to_bits);
        let mut n_bpn = 0;
        for (protocol, report) in [Protocol::paper(), Protocol::honest()]
            .iter()
            .zip(&evaluation.protocols)
        {
            assert_eq!(report.protocol, protocol.name());
            let split = split(&rows, protocol);
            let mine: Vec<&PredictionRow> = written
                .iter()
                .filter(|r| r.model == ModelKind::Bpn && r.protocol == protocol.name())
                .collect();
            assert_eq!(mine.len(), split.test.len(), "{protocol:?}");
            assert_eq!(mine.len(), report.n_test, "{protocol:?}");
            n_bpn += mine.len();
            let model = Bpn::train(&config, &split.train).unwrap();
            let want = model.predict_batch(&inputs(&split.test));
            for ((r, t), w) in mine.iter().zip(&split.test).zip(&want) {
                assert_eq!(
                    bits([r.speed_kmh, r.a_v_max, r.a_g_max, r.kp_target, r.ki_target]),
                    bits([t.speed_kmh, t.a_v_max, t.a_g_max, t.kp, t.ki])
                );
                assert_eq!(
                    (r.kp_pred.to_bits(), r.ki_pred.to_bits()),
                    (w.0.to_bits(), w.1.to_bits()),
                    "{protocol:?}: {r:?} vs {w:?}"
                );
            }
            if protocol.name() == ProtocolName::Paper {
                assert_eq!(saved.predict_batch(&inputs(&split.test)), want);
            }
            assert_eq!(
                predictions::gain_scores(&mine, 0),
                (report.rho_kp, report.rmse_kp)
            );
            assert_eq!(
                predictions::gain_scores(&mine, 1),
                (report.rho_ki, report.rmse_ki)
            );
        }
        assert!(n_bpn > rows.len(), "both protocols' test patterns");
        assert_eq!(written.len(), n_bpn + 1);
        assert_eq!(written.last(), Some(&row(ModelKind::Mlp, 1.5)));

        let fig = predictions::figure(&written);
        assert_eq!(fig.panels.len(), 4);
        crate::plots::check_series_drawn(&fig).unwrap();
        let png = tmp.path().join("results").join(predictions::FILE);
        crate::plots::render::render_png(&png, &fig).unwrap();
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    }
}
