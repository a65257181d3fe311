//! The module functions: one passage (`simulate`), a batch of passages (`simulate_batch`, on
//! `maglev_env::batch` through `maglev_env::study`), the resolved configuration (`params`) and
//! the gains of a `gains` action and the action of a gain vector (`action_of_gains`).

use crate::convert::{configure, from_py, to_py};
use crate::errors::{value_error, Result};
use maglev_env::control::gains;
use maglev_env::params::Overrides;
use maglev_env::ControlLaw;
use maglev_env::{rl, study};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Run the configuration (preset + overrides) to the end with constant gains, as
/// `trainer simulate --json` does; returns the summary as a dict.
#[pyfunction]
#[pyo3(signature = (preset = "resonance", overrides = None))]
pub fn simulate<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> Result<Bound<'py, PyAny>> {
    let p = configure(preset, overrides)?;
    let summary = py.detach(|| maglev_env::simulate(&p))?;
    to_py(py, &summary)
}

/// Run a batch of passages of `preset`, passage `i` with the overrides `overrides[i]` (flat or
/// nested keys), each to the end with constant gains: one dict per passage, the columns of
/// `maglev_env::study::StudyRow`, in order. Every passage is configured first (a bad one
/// raises ConfigError before anything runs), then they run with the GIL released, in
/// parallel over the rayon pool when `parallel` (rows are the same either way); passages on
/// the same PSD realisation share its profile (`maglev_env::batch`).
#[pyfunction]
#[pyo3(signature = (preset, overrides, parallel = true))]
pub fn simulate_batch<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: &Bound<'py, PyAny>,
    parallel: bool,
) -> Result<Bound<'py, PyAny>> {
    let batch: Vec<Overrides> = from_py(overrides, "overrides")?;
    let params = study::configure(preset, &batch)?;
    let rows = py.detach(|| study::run(&params, parallel))?;
    to_py(py, &rows)
}

/// The resolved configuration (preset + overrides) as a nested dict.
#[pyfunction]
#[pyo3(signature = (preset = "resonance", overrides = None))]
pub fn params<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> Result<Bound<'py, PyAny>> {
    to_py(py, &configure(preset, overrides)?)
}

/// (Ki, zeta) of a `gains` action.
#[pyfunction]
pub fn gains_from_action(a0: f64, a1: f64) -> Result<(f64, f64)> {
    if !(a0.is_finite() && a1.is_finite()) {
        let msg = format!("action ({a0}, {a1}) is not finite: both components must be numbers");
        return Err(value_error(msg));
    }
    Ok(rl::gains_from_action(a0, a1))
}

/// The `gains` action in [-1, 1]^n of the gain vector `values` of `law` (`paper`,
/// `gap-feedback`, `ems`, `lqr`; the units of `maglev_env::control::gains`): each value clipped
/// to its box, then mapped as the env maps an action back (the inverse of
/// `GainComponent::from_unit`). A wrong length or a non-finite value is a `ConfigError`.
#[pyfunction]
pub fn action_of_gains(law: &Bound<'_, PyAny>, values: Vec<f64>) -> Result<Vec<f64>> {
    let law: ControlLaw = from_py(law, "law")?;
    let vector = gains::gain_vector(law);
    if values.len() != vector.len() || !values.iter().all(|v| v.is_finite()) {
        let names: Vec<&str> = vector.iter().map(|c| c.name).collect();
        return Err(maglev_env::ConfigError::new(
            "values",
            format!("{values:?}"),
            format!("{} finite numbers ({})", vector.len(), names.join(", ")),
        )
        .into());
    }
    Ok(vector
        .iter()
        .zip(&values)
        .map(|(c, &v)| c.to_unit(v))
        .collect())
}
