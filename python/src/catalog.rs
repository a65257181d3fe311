//! The study's lists and defaults as constants of `maglev_gym._core`, read from
//! [`maglev_env::benchmark`] and the row types, so that the Python package copies none of
//! them: the benchmark's cases and a_rst, the default a_rst, the header of `neuro_pi.csv` and
//! the result columns of a study, and the evaluation cases (`evaluation_cases`).

use maglev_env::benchmark::{self, Condition, Conditions, Effort, NeuroPiRow};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// The evaluation cases of the trainer's neuro-PI benchmark on `conditions` (names of
/// `CASES`), one dict per guideway (`maglev_env::benchmark::Conditions::guideways`):
/// `condition`, `speeds` (km/h), `seed` (None: smooth), `av_scale` and `config` (its overrides).
#[pyfunction]
fn evaluation_cases<'py>(
    py: Python<'py>,
    conditions: &Bound<'py, PyAny>,
) -> crate::errors::Result<Bound<'py, PyAny>> {
    let conditions: Vec<Condition> = crate::convert::from_py(conditions, "conditions")?;
    let all = Conditions::default();
    let out: Vec<_> = conditions
        .into_iter()
        .flat_map(|c| all.guideways(c))
        .collect();
    crate::convert::to_py(py, &out)
}

/// Add the catalogue's constants to the module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let tuple = |items: &[f64]| PyTuple::new(py, items.iter().copied());
    let conditions = Conditions::default();
    m.add("DEFAULT_A_RST", benchmark::DEFAULT_A_RST)?;
    m.add("EVALUATION_A_RST", tuple(&benchmark::A_RST)?)?;
    m.add("TRAINING_SPEEDS", tuple(&conditions.training_speeds)?)?;
    m.add("UNSEEN_SPEEDS", tuple(&conditions.unseen_speeds)?)?;
    m.add("PSD_SPEEDS", tuple(&conditions.psd_speeds)?)?;
    m.add(
        "PSD_SEEDS",
        PyTuple::new(py, conditions.psd_seeds.iter().copied())?,
    )?;
    m.add("PSD_AV", conditions.psd_av)?;
    m.add(
        "CONDITIONS",
        PyTuple::new(py, Condition::ALL.iter().map(|c| c.as_str()))?,
    )?;
    m.add("AV_SCALE_LEVELS", tuple(&benchmark::AV_SCALE_LEVELS)?)?;
    m.add(
        "GRADED_DATABASE_SEEDS",
        PyTuple::new(py, benchmark::GRADED_DATABASE_SEEDS.iter().copied())?,
    )?;
    m.add(
        "GRADED_SEEDS",
        PyTuple::new(py, benchmark::GRADED_SEEDS.iter().copied())?,
    )?;
    m.add("LINE_SPANS", benchmark::LINE_SPANS)?;
    m.add("LINE_QUALITY_CHANGE", benchmark::LINE_QUALITY_CHANGE)?;
    m.add("LINE_WINDOW_M", benchmark::LINE_WINDOW_M)?;
    m.add("LINE_COMPONENTS", benchmark::LINE_COMPONENTS)?;
    m.add("LINE_SPEEDS", tuple(&benchmark::LINE_SPEEDS)?)?;
    for (name, seeds) in [
        ("LINE_TUNING_SEEDS", &benchmark::LINE_TUNING_SEEDS[..]),
        ("LINE_HOLDOUT_SEEDS", &benchmark::LINE_HOLDOUT_SEEDS[..]),
        (
            "LINE_CONFIRMATION_SEEDS",
            &benchmark::LINE_CONFIRMATION_SEEDS[..],
        ),
    ] {
        m.add(name, PyTuple::new(py, seeds.iter().copied())?)?;
    }
    let cases = PyDict::new(py);
    // `graded` (the track graded by av_scale over AV_SCALE_LEVELS on the hold-out seeds) is a
    // case of its own, not among the default CONDITIONS.
    for c in Condition::ALL.into_iter().chain([Condition::Graded]) {
        let speeds = tuple(conditions.speeds(c))?;
        let seeds = PyTuple::new(py, conditions.seeds(c))?;
        cases.set_item(c.as_str(), (speeds, seeds))?;
    }
    m.add("CASES", cases)?;
    m.add(
        "NEURO_PI_COLUMNS",
        PyTuple::new(py, NeuroPiRow::columns().iter().copied())?,
    )?;
    m.add(
        "EXTERNAL_COLUMNS",
        PyTuple::new(py, NeuroPiRow::external_columns())?,
    )?;
    m.add(
        "EFFORT_COLUMNS",
        PyTuple::new(py, Effort::columns().iter().copied())?,
    )?;
    m.add_function(wrap_pyfunction!(evaluation_cases, m)?)?;
    m.add(
        "STUDY_COLUMNS",
        PyTuple::new(py, maglev_env::study::columns().collect::<Vec<_>>())?,
    )?;
    Ok(())
}
