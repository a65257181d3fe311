//! How a passage is judged, from `maglev_env::outcome`, so that Python computes none of it:
//! the gap band `GAP_BAND`, `is_feasible` and the one feasibility-first chooser of constant
//! settings, `choose_constant`.

use crate::convert::{from_py, to_py};
use crate::errors::Result;
use maglev_env::outcome::{self, GAP_BAND};
use maglev_env::Status;
use pyo3::prelude::*;

/// Whether a passage that ended `status` (`"ok"`, `"levitation_lost"`, `"not_converged"`)
/// with gaps from `gap_min_ratio` to `gap_max_ratio` (fractions of h0; None: not recorded)
/// is feasible: status ok and every gap inside `GAP_BAND`.
#[pyfunction]
#[pyo3(signature = (status, gap_min_ratio, gap_max_ratio))]
pub fn is_feasible(
    status: &Bound<'_, PyAny>,
    gap_min_ratio: Option<f64>,
    gap_max_ratio: Option<f64>,
) -> Result<bool> {
    let status: Status = from_py(status, "status")?;
    Ok(outcome::is_feasible(
        status,
        gap_min_ratio.unwrap_or(f64::NAN),
        gap_max_ratio.unwrap_or(f64::NAN),
    ))
}

/// The feasibility-first choice among constant settings: `outcomes[j]` lists setting j's
/// (feasible, a_v_max) pairs on the tuning cases. The setting with the fewest infeasible
/// cases, then the least mean a_v,max, then the lowest index, as a dict (`index`,
/// `infeasible`, `mean_a_v_max`, `feasible_settings`); None when no setting has an outcome.
#[pyfunction]
pub fn choose_constant<'py>(
    py: Python<'py>,
    outcomes: &Bound<'py, PyAny>,
) -> Result<Bound<'py, PyAny>> {
    let outcomes: Vec<Vec<(bool, f64)>> = from_py(outcomes, "outcomes")?;
    to_py(
        py,
        &outcome::choose_constant(outcomes.into_iter().enumerate()),
    )
}

/// Add `GAP_BAND` and the functions to the module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GAP_BAND", (GAP_BAND.lower, GAP_BAND.upper))?;
    m.add_function(wrap_pyfunction!(is_feasible, m)?)?;
    m.add_function(wrap_pyfunction!(choose_constant, m)?)?;
    Ok(())
}
