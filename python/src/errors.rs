//! The exceptions of `maglev_gym._core` and the one conversion of every error of the bindings
//! into them: `ConfigError` (a `ValueError` with `field`, `value`, `allowed`),
//! `MemoryLimitError` (both a `ConfigError` and a `MemoryError`), `ValueError` for bad
//! actions and arguments.

use maglev_env::rl::{self, VectorError};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pyo3::create_exception!(
    maglev_gym,
    ConfigError,
    PyValueError,
    "An invalid option or configuration: `field`, the `value` given, what is `allowed`."
);

/// Every error of the bindings, converted into a Python exception in one place.
pub enum Error {
    Config(maglev_env::ConfigError),
    /// A configuration whose estimated memory exceeds the bound: `MemoryLimitError`, both a
    /// `ConfigError` and a `MemoryError`.
    Memory(maglev_env::ConfigError),
    Action(rl::ActionError),
    Py(PyErr),
}

pub type Result<T> = std::result::Result<T, Error>;

/// A `ValueError` with `message`.
pub fn value_error(message: String) -> Error {
    Error::Py(PyValueError::new_err(message))
}

impl From<maglev_env::ConfigError> for Error {
    fn from(e: maglev_env::ConfigError) -> Self {
        Error::Config(e)
    }
}

impl From<rl::Error> for Error {
    fn from(e: rl::Error) -> Self {
        match e {
            rl::Error::Config(e) => Error::Config(e),
            rl::Error::Action(e) => Error::Action(e),
        }
    }
}

impl From<VectorError> for Error {
    fn from(e: VectorError) -> Self {
        match e {
            VectorError::Env(e) => e.into(),
            VectorError::Replay { index } => value_error(format!(
                "environment {index}: the replayed episode does not reproduce the pickled \
                 observation and statistics (pickled by another version of maglev_gym?)"
            )),
            e => value_error(e.to_string()),
        }
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Py(e)
    }
}

impl From<numpy::AsSliceError> for Error {
    fn from(e: numpy::AsSliceError) -> Self {
        Error::Py(e.into())
    }
}

impl From<pythonize::PythonizeError> for Error {
    fn from(e: pythonize::PythonizeError) -> Self {
        Error::Py(e.into())
    }
}

/// `e` as the Python exception `err` with the attributes `field`, `value` and `allowed`.
fn with_fields(py: Python<'_>, err: PyErr, e: maglev_env::ConfigError) -> PyErr {
    let value = err.value(py);
    let set = [
        ("field", e.field),
        ("value", e.value),
        ("allowed", e.allowed),
    ]
    .into_iter()
    .try_for_each(|(k, v)| value.setattr(k, v));
    set.err().unwrap_or(err)
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Config(e) => {
                Python::attach(|py| with_fields(py, ConfigError::new_err(e.to_string()), e))
            }
            Error::Memory(e) => Python::attach(|py| {
                let message = e.to_string();
                let err = py
                    .import("maglev_gym._core")
                    .and_then(|m| m.getattr("MemoryLimitError"))
                    .and_then(|t| t.call1((message.clone(),)))
                    .map(PyErr::from_value)
                    .unwrap_or_else(|_| PyMemoryError::new_err(message));
                with_fields(py, err, e)
            }),
            Error::Action(e) => PyValueError::new_err(e.to_string()),
            Error::Py(e) => e,
        }
    }
}

/// Add `ConfigError` and `MemoryLimitError` to the module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    // A configuration too large for the memory bound is both a ConfigError (a ValueError with
    // field, value, allowed) and a MemoryError.
    let bases = (py.get_type::<ConfigError>(), py.get_type::<PyMemoryError>());
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "maglev_gym._core")?;
    namespace.set_item(
        "__doc__",
        "The estimated memory of the environments exceeds the bound (MAGLEV_GYM_MAX_MEMORY, \
         default 8 GiB): a ConfigError (field 'memory') and a MemoryError.",
    )?;
    let memory_error =
        py.import("builtins")?
            .getattr("type")?
            .call1(("MemoryLimitError", bases, namespace))?;
    m.add("MemoryLimitError", memory_error)
}
