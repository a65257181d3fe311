//! Python values to and from Rust: serde through `pythonize` / `depythonize` (a type error
//! names the field by its path), and copies of the numpy buffers.

use crate::errors::{Error, Result};
use maglev_env::params::{self, Overrides};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pythonize::{pythonize, Depythonizer};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// `obj` as a `T`; a type error names the field by its path and shows the value given.
pub fn from_py<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, what: &str) -> Result<T> {
    let mut de = Depythonizer::from_object(obj);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { what.to_string() } else { path };
        let value = match e.path().iter().next() {
            Some(serde_path_to_error::Segment::Map { key }) => obj.get_item(key).ok(),
            _ => None,
        };
        let value = value
            .unwrap_or_else(|| obj.clone())
            .repr()
            .map_or_else(|_| "?".to_string(), |r| r.to_string());
        Error::Config(maglev_env::ConfigError::new(
            field,
            value,
            e.into_inner().to_string(),
        ))
    })
}

/// `value` as a Python value (dicts, lists, numbers, strings, None).
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> Result<Bound<'py, PyAny>> {
    Ok(pythonize(py, value)?)
}

/// The configuration `preset` with `overrides` (flat or nested keys of the TOML file).
pub fn configure(
    preset: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> Result<maglev_env::Params> {
    let config: Option<Overrides> = match overrides {
        Some(d) => Some(from_py(d.as_any(), "overrides")?),
        None => None,
    };
    Ok(params::configure(preset, config.as_ref())?)
}

/// A copy of the (num_envs, width) array `a`.
pub fn copy2<T: numpy::Element + Copy>(py: Python<'_>, a: &Py<PyArray2<T>>) -> Py<PyArray2<T>> {
    PyArray2::from_array(py, &a.bind(py).readonly().as_array()).unbind()
}

/// A copy of the (num_envs,) array `a`.
pub fn copy1<T: numpy::Element + Copy>(py: Python<'_>, a: &Py<PyArray1<T>>) -> Py<PyArray1<T>> {
    PyArray1::from_array(py, &a.bind(py).readonly().as_array()).unbind()
}
