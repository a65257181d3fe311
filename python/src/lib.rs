//! Python bindings of `maglev_env`: the private module `maglev_gym._core`. Marshalling only:
//! the environments are `maglev_env::rl` (a `Core` wraps its `VectorEnv`), batches of
//! passages `maglev_env::batch`; Python values cross by `pythonize` / `depythonize`.
//!
//! - [`errors`]: the exceptions and the one conversion of every error into them;
//! - [`catalog`]: the study's cases, defaults and column lists, read by the package;
//! - [`convert`]: Python values to and from Rust;
//! - [`outcome`]: the gap band, feasibility and the chooser of constants;
//! - [`simulate`]: the module functions (`simulate`, `simulate_batch`, `params`, ...);
//! - [`vector`]: the class `Core`.

mod catalog;
mod convert;
mod errors;
mod outcome;
mod simulate;
mod vector;

use convert::to_py;
use maglev_env::rl::{self, EnvOptions};
use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    catalog::register(m)?;
    outcome::register(m)?;
    // The PI laws' gain vector (Ki, zeta) as the ranges of their `gains` action.
    let [ki, zeta] = maglev_env::control::gains::PI_GAINS;
    m.add("KI_RANGE", (ki.low, ki.high))?;
    m.add("ZETA_RANGE", (zeta.low, zeta.high))?;
    m.add("PRESETS", maglev_env::params::PRESETS.to_vec())?;
    m.add("STAT_NAMES", rl::stat_names())?;
    m.add("STATUS_NAMES", rl::status_names())?;
    m.add("OPTIONS", to_py(py, &EnvOptions::default())?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::params, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::gains_from_action, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::action_of_gains, m)?)?;
    m.add_class::<vector::Core>()?;
    Ok(())
}
