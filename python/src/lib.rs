//! Python bindings of `maglev_env`: the private module `maglev_gym._core`.
//!
//! - [`simulate`] / [`params`]: one run of the core, the resolved configuration;
//! - [`Core`]: a batch of environments (one for `MaglevEnv`, many for `MaglevVectorEnv`) that
//!   resets and steps in Rust, writing into caller-owned numpy buffers, with the GIL released
//!   and, for more than one environment, in parallel over the rayon pool.

mod core;

use crate::core::{ActionMode, EnvConfig, EnvCore, Weights, KI_RANGE, STATS, ZETA_RANGE};
use maglev_env::{ConfigError, Params};
use numpy::{
    PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use rayon::prelude::*;
use std::sync::Arc;

fn value_error(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Optional keys that `None` resets to "derived".
const NULLABLE: &[&str] = &["control.kp", "vehicle.p0", "solver.t_end"];

/// A Python value as a TOML literal for `section.key=value`.
fn toml_literal(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            "true"
        } else {
            "false"
        }
        .to_string());
    }
    if v.is_instance_of::<PyString>() {
        let s: String = v.extract()?;
        return Ok(serde_json::to_string(&s).unwrap_or_else(|_| format!("{s:?}")));
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(i.to_string());
        }
        return Err(PyValueError::new_err(format!(
            "invalid configuration: {key} = {v}: an integer that fits in 64 bits"
        )));
    }
    if v.is_instance_of::<PyFloat>() || v.hasattr("__float__")? && !v.hasattr("__index__")? {
        if let Ok(x) = v.extract::<f64>() {
            return Ok(if x.is_nan() {
                "nan".to_string()
            } else if x.is_infinite() {
                if x > 0.0 { "inf" } else { "-inf" }.to_string()
            } else {
                format!("{x:?}")
            });
        }
    }
    if v.hasattr("__index__")? {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(i.to_string());
        }
    }
    Err(PyValueError::new_err(format!(
        "invalid configuration: {key} = {}: a number, a string or a bool",
        v.repr().map(|r| r.to_string()).unwrap_or_default()
    )))
}

/// Flatten `{"train.count": 6}` or `{"train": {"count": 6}}` into `section.key=value` strings;
/// also returns the optional keys set to `None`.
fn flatten_overrides(
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Vec<String>, Vec<String>)> {
    let mut sets = Vec::new();
    let mut nulls = Vec::new();
    let Some(d) = overrides else {
        return Ok((sets, nulls));
    };
    let mut push = |key: String, v: &Bound<'_, PyAny>| -> PyResult<()> {
        if v.is_none() {
            if NULLABLE.contains(&key.as_str()) {
                nulls.push(key);
                return Ok(());
            }
            return Err(PyValueError::new_err(format!(
                "invalid configuration: {key} = None: only {} may be None (derived)",
                NULLABLE.join(", ")
            )));
        }
        let lit = toml_literal(&key, v)?;
        sets.push(format!("{key}={lit}"));
        Ok(())
    };
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "invalid configuration: key {}: keys must be strings like \"train.count\"",
                k.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        if let Ok(inner) = v.downcast::<PyDict>() {
            if key.contains('.') {
                return Err(PyValueError::new_err(format!(
                    "invalid configuration: {key}: a nested table must be named by a section"
                )));
            }
            for (k2, v2) in inner.iter() {
                let k2: String = k2.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "invalid configuration: [{key}]: keys must be strings"
                    ))
                })?;
                if v2.downcast::<PyDict>().is_ok() {
                    return Err(PyValueError::new_err(format!(
                        "invalid configuration: {key}.{k2}: tables nest one level only"
                    )));
                }
                push(format!("{key}.{k2}"), &v2)?;
            }
        } else {
            if !key.contains('.') {
                return Err(PyValueError::new_err(format!(
                    "invalid configuration: {key}: expected \"section.key\" or a section table \
                     (e.g. {{\"train.count\": 6}} or {{\"train\": {{\"count\": 6}}}})"
                )));
            }
            push(key, &v)?;
        }
    }
    Ok((sets, nulls))
}

/// Resolve preset + overrides into validated Params.
fn resolve(preset: &str, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Params> {
    let (sets, nulls) = flatten_overrides(overrides)?;
    let mut p = Params::load(preset, None, &sets).map_err(value_error)?;
    for key in &nulls {
        match key.as_str() {
            "control.kp" => p.control.kp = None,
            "vehicle.p0" => p.vehicle.p0 = None,
            "solver.t_end" => p.solver.t_end = None,
            _ => {}
        }
    }
    p.validate().map_err(value_error)?;
    Ok(p)
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// Run the configuration (preset + overrides) to the end with constant gains, as
/// `trainer simulate --json` does; returns the summary as a dict.
#[pyfunction]
#[pyo3(signature = (preset = "resonance", overrides = None))]
fn simulate<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = resolve(preset, overrides)?;
    let summary = py
        .allow_threads(|| maglev_env::simulate(&p))
        .map_err(value_error)?;
    let text = serde_json::to_string(&summary)
        .map_err(|e| PyValueError::new_err(format!("summary serialisation: {e}")))?;
    json_to_py(py, &text)
}

/// The resolved configuration (preset + overrides) as a nested dict.
#[pyfunction]
#[pyo3(signature = (preset = "resonance", overrides = None))]
fn params<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let p = resolve(preset, overrides)?;
    let text = serde_json::to_string(&p)
        .map_err(|e| PyValueError::new_err(format!("params serialisation: {e}")))?;
    json_to_py(py, &text)
}

/// (Ki, zeta) of a `gains` action.
#[pyfunction]
fn gains_from_action(a0: f64, a1: f64) -> (f64, f64) {
    core::gains_from_action(a0, a1)
}

/// A batch of environments stepping in Rust.
#[pyclass(module = "maglev_gym._core")]
struct Core {
    cfg: Arc<EnvConfig>,
    envs: Vec<EnvCore>,
}

fn check_len(name: &str, got: usize, want: usize) -> PyResult<()> {
    if got != want {
        return Err(PyValueError::new_err(format!(
            "{name} has {got} elements, expected {want}"
        )));
    }
    Ok(())
}

impl Core {
    fn check_index(&self, i: usize) -> PyResult<&EnvCore> {
        self.envs.get(i).ok_or_else(|| {
            PyValueError::new_err(format!(
                "environment index {i} out of range (num_envs = {})",
                self.envs.len()
            ))
        })
    }
}

#[pymethods]
impl Core {
    #[new]
    #[pyo3(signature = (
        num_envs, preset = "resonance", overrides = None, *, speed_range = None,
        psd = false, control_period = 0.01, action_mode = "gains", voltage_limit = 5.0,
        a_rst = 0.1, w_acc = 1.0, w_exceed = 1.0, w_effort = 0.1, cost_cap = 10.0,
        loss_penalty = 100.0
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        preset: &str,
        overrides: Option<&Bound<'_, PyDict>>,
        speed_range: Option<(f64, f64)>,
        psd: bool,
        control_period: f64,
        action_mode: &str,
        voltage_limit: f64,
        a_rst: f64,
        w_acc: f64,
        w_exceed: f64,
        w_effort: f64,
        cost_cap: f64,
        loss_penalty: f64,
    ) -> PyResult<Core> {
        if !(1..=65536).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs = {num_envs}: an integer in [1, 65536]"
            )));
        }
        let base = resolve(preset, overrides)?;
        let mode = ActionMode::parse(action_mode).map_err(value_error)?;
        let weights = Weights {
            acc: w_acc,
            exceed: w_exceed,
            effort: w_effort,
            cost_cap,
            loss_penalty,
        };
        let cfg = EnvConfig::new(
            base,
            speed_range,
            psd,
            control_period,
            mode,
            voltage_limit,
            a_rst,
            weights,
        )
        .map_err(value_error)?;
        let cfg = Arc::new(cfg);
        let first = EnvCore::new(Arc::clone(&cfg)).map_err(value_error)?;
        let envs = vec![first; num_envs];
        Ok(Core { cfg, envs })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.cfg.obs_dim()
    }
    #[getter]
    fn act_dim(&self) -> usize {
        self.cfg.act_dim()
    }
    #[getter]
    fn count(&self) -> usize {
        self.cfg.count
    }
    #[getter]
    fn substeps(&self) -> usize {
        self.cfg.substeps
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.cfg.base.solver.dt
    }
    #[getter]
    fn speed_range(&self) -> (f64, f64) {
        self.cfg.speed_range
    }
    #[getter]
    fn psd(&self) -> bool {
        self.cfg.psd
    }
    #[getter]
    fn action_mode(&self) -> &'static str {
        match self.cfg.mode {
            ActionMode::Gains => "gains",
            ActionMode::Voltage => "voltage",
        }
    }
    #[getter]
    fn voltage_limit(&self) -> f64 {
        self.cfg.voltage_limit
    }
    #[getter]
    fn a_rst(&self) -> f64 {
        self.cfg.a_rst
    }
    #[getter]
    fn law(&self) -> &'static str {
        self.cfg.base.control.law.name()
    }
    #[getter]
    fn span_length(&self) -> f64 {
        self.cfg.base.guideway.length
    }
    #[getter]
    fn h0(&self) -> f64 {
        self.cfg.base.vehicle.h0
    }
    #[getter]
    fn u_ref(&self) -> f64 {
        self.cfg.u_ref
    }
    #[getter]
    fn obs_names(&self) -> Vec<String> {
        self.cfg.obs_names()
    }

    /// Observation bounds (low, high) as float32 arrays.
    fn obs_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>) {
        let (lo, hi) = self.cfg.bounds();
        (PyArray1::from_vec(py, lo), PyArray1::from_vec(py, hi))
    }

    /// Longest episode in environment steps over the speed range (an upper bound).
    fn max_episode_steps(&self) -> usize {
        let mut p = self.cfg.base.clone();
        p.train.speed_kmh = self.cfg.speed_range.0;
        p.steps().div_ceil(self.cfg.substeps)
    }

    /// The resolved configuration of environment `i`'s current episode (dict).
    fn episode_params<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        let e = self.check_index(i)?;
        let text = serde_json::to_string(e.params())
            .map_err(|e| PyValueError::new_err(format!("params serialisation: {e}")))?;
        json_to_py(py, &text)
    }

    /// Reset environment 0: speed (km/h) and PSD seed; writes obs and stats.
    fn reset1(
        &mut self,
        speed_kmh: f64,
        seed: u64,
        mut obs: PyReadwriteArray1<'_, f32>,
        mut stats: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let d = self.cfg.obs_dim();
        let obs = obs.as_slice_mut()?;
        let stats = stats.as_slice_mut()?;
        check_len("obs", obs.len(), d)?;
        check_len("stats", stats.len(), STATS)?;
        let env = &mut self.envs[0];
        env.reset(speed_kmh, seed).map_err(value_error)?;
        env.write_obs(obs);
        env.write_stats(stats);
        Ok(())
    }

    /// Step environment 0 with `action` (float32, act_dim); writes obs and stats, returns
    /// (reward, terminated).
    fn step1(
        &mut self,
        action: PyReadonlyArray1<'_, f32>,
        mut obs: PyReadwriteArray1<'_, f32>,
        mut stats: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<(f64, bool)> {
        let action = action.as_slice()?;
        check_len("action", action.len(), self.cfg.act_dim())?;
        EnvCore::check_action(action).map_err(PyValueError::new_err)?;
        let obs = obs.as_slice_mut()?;
        let stats = stats.as_slice_mut()?;
        check_len("obs", obs.len(), self.cfg.obs_dim())?;
        check_len("stats", stats.len(), STATS)?;
        let env = &mut self.envs[0];
        let out = env.step(action).map_err(value_error)?;
        env.write_obs(obs);
        env.write_stats(stats);
        Ok((out.reward, out.terminated))
    }

    /// Reset the environments where `mask` is true with their speed and seed; writes their
    /// obs rows and stats rows (the others are left untouched).
    fn reset(
        &mut self,
        py: Python<'_>,
        mask: PyReadonlyArray1<'_, bool>,
        speeds: PyReadonlyArray1<'_, f64>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut stats: PyReadwriteArray2<'_, f64>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let d = self.cfg.obs_dim();
        let (mask, speeds, seeds) = (mask.as_slice()?, speeds.as_slice()?, seeds.as_slice()?);
        check_len("mask", mask.len(), n)?;
        check_len("speeds", speeds.len(), n)?;
        check_len("seeds", seeds.len(), n)?;
        check_len("obs", obs.len(), n * d)?;
        check_len("stats", stats.len(), n * STATS)?;
        let obs = obs.as_slice_mut()?;
        let stats = stats.as_slice_mut()?;
        let envs = &mut self.envs;
        type Item<'a> = (((&'a mut EnvCore, &'a mut [f32]), &'a mut [f64]), usize);
        let run = |(((env, o), s), i): Item<'_>| {
            if !mask[i] {
                return Ok(());
            }
            env.reset(speeds[i], seeds[i])?;
            env.write_obs(o);
            env.write_stats(s);
            Ok(())
        };
        let result: Result<(), ConfigError> = py.allow_threads(|| {
            if n == 1 {
                envs.iter_mut()
                    .zip(obs.chunks_mut(d))
                    .zip(stats.chunks_mut(STATS))
                    .zip(0..n)
                    .try_for_each(run)
            } else {
                envs.par_iter_mut()
                    .zip(obs.par_chunks_mut(d))
                    .zip(stats.par_chunks_mut(STATS))
                    .zip(0..n)
                    .try_for_each(run)
            }
        });
        result.map_err(value_error)
    }

    /// Step every environment: those with `reset_mask` true are reset (speed, seed) instead
    /// of stepped (reward 0, not terminated); writes obs, rewards, terminations and stats.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        reset_mask: PyReadonlyArray1<'_, bool>,
        speeds: PyReadonlyArray1<'_, f64>,
        seeds: PyReadonlyArray1<'_, u64>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut stats: PyReadwriteArray2<'_, f64>,
    ) -> PyResult<()> {
        let n = self.envs.len();
        let d = self.cfg.obs_dim();
        let a = self.cfg.act_dim();
        if actions.shape() != [n, a] {
            return Err(PyValueError::new_err(format!(
                "actions have shape {:?}, expected ({n}, {a})",
                actions.shape()
            )));
        }
        let actions = actions.as_slice()?;
        let (mask, speeds, seeds) = (
            reset_mask.as_slice()?,
            speeds.as_slice()?,
            seeds.as_slice()?,
        );
        check_len("reset_mask", mask.len(), n)?;
        check_len("speeds", speeds.len(), n)?;
        check_len("seeds", seeds.len(), n)?;
        check_len("obs", obs.len(), n * d)?;
        check_len("rewards", rewards.len(), n)?;
        check_len("terminated", terminated.len(), n)?;
        check_len("stats", stats.len(), n * STATS)?;
        for (i, row) in actions.chunks(a).enumerate() {
            if !mask[i] {
                EnvCore::check_action(row)
                    .map_err(|m| PyValueError::new_err(format!("environment {i}: {m}")))?;
            }
        }
        let obs = obs.as_slice_mut()?;
        let rewards = rewards.as_slice_mut()?;
        let terminated = terminated.as_slice_mut()?;
        let stats = stats.as_slice_mut()?;
        let envs = &mut self.envs;
        type Item<'a> = (
            (
                (
                    ((&'a mut EnvCore, &'a mut [f32]), &'a mut [f64]),
                    &'a mut f64,
                ),
                &'a mut bool,
            ),
            usize,
        );
        let run = |(((((env, o), s), r), t), i): Item<'_>| -> Result<(), ConfigError> {
            if mask[i] {
                env.reset(speeds[i], seeds[i])?;
                *r = 0.0;
                *t = false;
            } else {
                let out = env.step(&actions[i * a..(i + 1) * a])?;
                *r = out.reward;
                *t = out.terminated;
            }
            env.write_obs(o);
            env.write_stats(s);
            Ok(())
        };
        let result: Result<(), ConfigError> = py.allow_threads(|| {
            if n == 1 {
                envs.iter_mut()
                    .zip(obs.chunks_mut(d))
                    .zip(stats.chunks_mut(STATS))
                    .zip(rewards.iter_mut())
                    .zip(terminated.iter_mut())
                    .zip(0..n)
                    .try_for_each(run)
            } else {
                envs.par_iter_mut()
                    .zip(obs.par_chunks_mut(d))
                    .zip(stats.par_chunks_mut(STATS))
                    .zip(rewards.par_iter_mut())
                    .zip(terminated.par_iter_mut())
                    .zip(0..n)
                    .try_for_each(run)
            }
        });
        result.map_err(value_error)
    }

    /// Summary of environment `i`'s episode so far (dict, as `simulate` returns).
    fn summary<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyAny>> {
        let e = self.check_index(i)?;
        let text = serde_json::to_string(&e.simulation().summary())
            .map_err(|e| PyValueError::new_err(format!("summary serialisation: {e}")))?;
        json_to_py(py, &text)
    }

    /// Coil voltages V_k (V) of environment `i`.
    fn voltages<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, self.check_index(i)?.voltages()))
    }

    /// What a side view needs, for environment `i`: sample positions x (m) along the span,
    /// the deflection u_d(x) there (m, positive downward), each vehicle's position (m), gap (m)
    /// and on-span flag.
    #[allow(clippy::type_complexity)]
    fn render_data<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        points: usize,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let e = self.check_index(i)?;
        let sim = e.simulation();
        let m = sim.model();
        let length = m.guideway.length;
        let points = points.max(2);
        let xs: Vec<f64> = (0..points)
            .map(|j| length * j as f64 / (points - 1) as f64)
            .collect();
        let u: Vec<f64> = xs.iter().map(|&x| sim.deflection_at(x)).collect();
        let t = sim.time();
        let pos: Vec<f64> = (0..m.count).map(|k| m.position(k, t)).collect();
        let maglev = self.cfg.maglev;
        let gaps: Vec<f64> = (0..m.count)
            .map(|k| if maglev { sim.gap(k) } else { m.vehicle.h0 })
            .collect();
        let on: Vec<bool> = (0..m.count).map(|k| sim.on_span(k)).collect();
        Ok((
            PyArray1::from_vec(py, xs),
            PyArray1::from_vec(py, u),
            PyArray1::from_vec(py, pos),
            PyArray1::from_vec(py, gaps),
            PyArray1::from_vec(py, on),
        ))
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("KI_RANGE", KI_RANGE)?;
    m.add("ZETA_RANGE", ZETA_RANGE)?;
    m.add("STATS", STATS)?;
    m.add(
        "PRESETS",
        maglev_env::params::PRESETS
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>(),
    )?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(params, m)?)?;
    m.add_function(wrap_pyfunction!(gains_from_action, m)?)?;
    m.add_class::<Core>()?;
    Ok(())
}
