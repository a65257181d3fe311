//! Python bindings of `maglev_env`: the private module `maglev_gym._core`. Marshalling only:
//! the environment is `maglev_env::rl`; Python values cross by `pythonize` / `depythonize`;
//! a [`Core`] owns its numpy buffers and steps with the GIL released, in parallel over the
//! rayon pool for more than one environment.

mod catalog;

use maglev_env::rl::{
    self, Env, EnvOptions, EpisodeStart, MemoryEstimate, Overrides, Record, Recorded, STATS,
};
use maglev_env::study;
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use pythonize::{pythonize, Depythonizer};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;

pyo3::create_exception!(
    maglev_gym,
    ConfigError,
    PyValueError,
    "An invalid option or configuration: `field`, the `value` given, what is `allowed`."
);

/// The environment variable that bounds the memory of a `Core` (bytes, or with K, M, G, T).
const MEMORY_VARIABLE: &str = "MAGLEV_GYM_MAX_MEMORY";

/// Every error of the bindings, converted into a Python exception in one place.
enum Error {
    Config(maglev_env::ConfigError),
    /// A configuration whose estimated memory exceeds the bound: `MemoryLimitError`, both a
    /// `ConfigError` and a `MemoryError`.
    Memory(maglev_env::ConfigError),
    Action(rl::ActionError),
    Py(PyErr),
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

type Result<T> = std::result::Result<T, Error>;

/// One environment's row of the buffers, with its index.
type Row<'a> = (
    usize,
    (
        (
            ((&'a mut Recorded, &'a mut [f32]), &'a mut [f64]),
            &'a mut f64,
        ),
        &'a mut bool,
    ),
);

/// `obj` as a `T`; a type error names the field by its path and shows the value given.
fn from_py<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, what: &str) -> Result<T> {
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

fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> Result<Bound<'py, PyAny>> {
    Ok(pythonize(py, value)?)
}

/// The configuration `preset` with `overrides` (flat or nested keys of the TOML file).
fn configure(preset: &str, overrides: Option<&Bound<'_, PyDict>>) -> Result<maglev_env::Params> {
    let config: Option<Overrides> = match overrides {
        Some(d) => Some(from_py(d.as_any(), "overrides")?),
        None => None,
    };
    Ok(rl::configure(preset, config.as_ref())?)
}

/// Run the configuration (preset + overrides) to the end with constant gains, as
/// `trainer simulate --json` does; returns the summary as a dict.
#[pyfunction]
#[pyo3(signature = (preset = "resonance", overrides = None))]
fn simulate<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> Result<Bound<'py, PyAny>> {
    let p = configure(preset, overrides)?;
    let summary = py.detach(|| maglev_env::simulate(&p))?;
    to_py(py, &summary)
}

/// Run a batch of passages of `preset`, passage `i` with the overrides `overrides[i]` (flat or
/// nested keys), each to the end with constant gains: one dict per passage, the fields of
/// `maglev_env::study::StudyRow`, in order. Every passage is configured first (a bad one
/// raises ConfigError before anything runs), then they run with the GIL released, in
/// parallel over the rayon pool when `parallel` (rows are the same either way); passages on
/// the same PSD realisation share its profile (`maglev_env::study::profiles`).
#[pyfunction]
#[pyo3(signature = (preset, overrides, parallel = true))]
fn simulate_batch<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: &Bound<'py, PyAny>,
    parallel: bool,
) -> Result<Bound<'py, PyAny>> {
    let batch: Vec<Overrides> = from_py(overrides, "overrides")?;
    let params = batch
        .iter()
        .enumerate()
        .map(|(i, o)| study::configure(preset, o, i))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let rows = py.detach(|| {
        let profiles = study::profiles(&params);
        if parallel {
            params
                .par_iter()
                .zip(profiles.par_iter())
                .map(|(p, profile)| study::run_on(p, profile))
                .collect::<std::result::Result<Vec<_>, _>>()
        } else {
            let jobs = params.iter().zip(&profiles);
            jobs.map(|(p, profile)| study::run_on(p, profile)).collect()
        }
    })?;
    to_py(py, &rows)
}

/// The resolved configuration (preset + overrides) as a nested dict.
#[pyfunction]
#[pyo3(signature = (preset = "resonance", overrides = None))]
fn params<'py>(
    py: Python<'py>,
    preset: &str,
    overrides: Option<&Bound<'py, PyDict>>,
) -> Result<Bound<'py, PyAny>> {
    to_py(py, &configure(preset, overrides)?)
}

/// (Ki, zeta) of a `gains` action.
#[pyfunction]
fn gains_from_action(a0: f64, a1: f64) -> PyResult<(f64, f64)> {
    if !(a0.is_finite() && a1.is_finite()) {
        let msg = format!("action ({a0}, {a1}) is not finite: both components must be numbers");
        return Err(PyValueError::new_err(msg));
    }
    Ok(rl::gains_from_action(a0, a1))
}

/// A batch of environments stepping in Rust, with its buffers: `obs` (num_envs, obs_dim)
/// float32, `stats` (num_envs, len(STAT_NAMES)) float64, `rewards` float64 and `terminated`
/// bool (num_envs), written by `reset*` and `step*`.
///
/// `copy.deepcopy` clones the Rust state; pickling keeps the options and each episode's replay
/// record (`maglev_env::rl::Record`: its start and the actions since) and replays them on
/// unpickling, bit for bit (checked against the pickled observations and statistics).
#[pyclass(module = "maglev_gym._core")]
struct Core {
    env: Env,
    episodes: Vec<Recorded>,
    obs: Py<PyArray2<f32>>,
    stats: Py<PyArray2<f64>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
}

fn check_len(name: &str, got: usize, want: usize) -> Result<()> {
    if got != want {
        return Err(
            PyValueError::new_err(format!("{name} has {got} elements, expected {want}")).into(),
        );
    }
    Ok(())
}

/// Step `ep` with `action`, or reset it at `start` without one, then write its observation
/// `o` and statistics `s`; returns the step.
fn advance(
    env: &Env,
    ep: &mut Recorded,
    action: Option<&[f32]>,
    start: EpisodeStart,
    o: &mut [f32],
    s: &mut [f64],
) -> std::result::Result<Option<rl::Step>, rl::Error> {
    let step = match action {
        Some(action) => Some(ep.step(env, action)?),
        None => {
            ep.reset(env, start)?;
            None
        }
    };
    env.observation(ep.episode(), o);
    env.stats(ep.episode(), s);
    Ok(step)
}

/// The bound of a Core's memory: `MAGLEV_GYM_MAX_MEMORY` when set, else
/// [`rl::memory::DEFAULT_LIMIT`]; with the words that say where it comes from.
fn memory_limit() -> Result<(u64, String)> {
    match std::env::var(MEMORY_VARIABLE) {
        Ok(text) => Ok((
            rl::memory::parse_bytes(MEMORY_VARIABLE, &text)?,
            format!("set by {MEMORY_VARIABLE}"),
        )),
        Err(_) => Ok((
            rl::memory::DEFAULT_LIMIT,
            format!("the default; set {MEMORY_VARIABLE}, e.g. to 32G, to change it"),
        )),
    }
}

/// A copy of the (num_envs, width) array `a`.
fn copy2<T: numpy::Element + Copy>(py: Python<'_>, a: &Py<PyArray2<T>>) -> Py<PyArray2<T>> {
    PyArray2::from_array(py, &a.bind(py).readonly().as_array()).unbind()
}

/// A copy of the (num_envs,) array `a`.
fn copy1<T: numpy::Element + Copy>(py: Python<'_>, a: &Py<PyArray1<T>>) -> Py<PyArray1<T>> {
    PyArray1::from_array(py, &a.bind(py).readonly().as_array()).unbind()
}

/// Version of the pickled state of a Core.
const STATE_FORMAT: u32 = 2;

impl Core {
    fn episode(&self, i: usize) -> Result<&rl::Episode> {
        let n = self.episodes.len();
        self.episodes.get(i).map(Recorded::episode).ok_or_else(|| {
            PyValueError::new_err(format!(
                "environment index {i} out of range (num_envs = {n})"
            ))
            .into()
        })
    }

    /// Reset (where `reset` is true) or step each environment, writing its rows.
    fn run(
        &mut self,
        py: Python<'_>,
        actions: Option<&[f32]>,
        reset: &[bool],
        speeds: &[f64],
        seeds: &[u64],
        a_rsts: &[f64],
    ) -> Result<()> {
        let n = self.episodes.len();
        let (d, a) = (self.env.spec().observation.len(), self.env.spec().act_dim);
        check_len("reset mask", reset.len(), n)?;
        check_len("speeds", speeds.len(), n)?;
        check_len("seeds", seeds.len(), n)?;
        check_len("a_rsts", a_rsts.len(), n)?;
        if let Some(actions) = actions {
            check_len("actions", actions.len(), n * a)?;
            for (i, row) in actions.chunks(a).enumerate().filter(|(i, _)| !reset[*i]) {
                rl::action::check_action(row, a)
                    .map_err(|e| PyValueError::new_err(format!("environment {i}: {e}")))?;
            }
        }
        let mut obs = self.obs.bind(py).readwrite();
        let mut stats = self.stats.bind(py).readwrite();
        let mut rewards = self.rewards.bind(py).readwrite();
        let mut terminated = self.terminated.bind(py).readwrite();
        let (obs, stats) = (obs.as_slice_mut()?, stats.as_slice_mut()?);
        let (rewards, terminated) = (rewards.as_slice_mut()?, terminated.as_slice_mut()?);
        let env = &self.env;
        let run = |(i, ((((ep, o), s), r), t)): Row<'_>| -> std::result::Result<(), rl::Error> {
            let action = match actions {
                Some(actions) if !reset[i] => Some(&actions[i * a..(i + 1) * a]),
                None if !reset[i] => return Ok(()),
                _ => None,
            };
            let start = EpisodeStart {
                speed_kmh: speeds[i],
                seed: seeds[i],
                a_rst: a_rsts[i],
            };
            match advance(env, ep, action, start, o, s)? {
                Some(step) => (*r, *t) = (step.reward, step.terminated),
                // A reset step (next-step autoreset) reports reward 0, not terminated; a
                // plain reset leaves the last step's reward and termination.
                None if actions.is_some() => (*r, *t) = (0.0, false),
                None => {}
            }
            Ok(())
        };
        let episodes = &mut self.episodes;
        py.detach(|| {
            if n == 1 {
                let rows = episodes
                    .iter_mut()
                    .zip(obs.chunks_mut(d))
                    .zip(stats.chunks_mut(STATS));
                rows.zip(rewards.iter_mut())
                    .zip(terminated.iter_mut())
                    .enumerate()
                    .try_for_each(run)
            } else {
                let rows = episodes.par_iter_mut().zip(obs.par_chunks_mut(d));
                let rows = rows
                    .zip(stats.par_chunks_mut(STATS))
                    .zip(rewards.par_iter_mut());
                // One contiguous chunk of environments per worker thread, not a task per env.
                let chunk = n.div_ceil(rayon::current_num_threads().max(1));
                rows.zip(terminated.par_iter_mut())
                    .enumerate()
                    .with_min_len(chunk)
                    .try_for_each(run)
            }
        })?;
        Ok(())
    }
}

#[pymethods]
impl Core {
    /// `num_envs` environments with the options `options` (a dict; see `OPTIONS`).
    #[new]
    fn new(py: Python<'_>, num_envs: i64, options: &Bound<'_, PyDict>) -> Result<Core> {
        if !(1..=65536).contains(&num_envs) {
            return Err(maglev_env::ConfigError::new(
                "num_envs",
                num_envs,
                "an integer in [1, 65536]",
            )
            .into());
        }
        let n = num_envs as usize;
        let options = from_py::<EnvOptions>(options.as_any(), "options")?;
        let (limit, setting) = memory_limit()?;
        MemoryEstimate::new(&options, n)?
            .check(limit, &setting)
            .map_err(Error::Memory)?;
        let env = Env::new(options)?;
        let d = env.spec().observation.len();
        Ok(Core {
            episodes: vec![Recorded::new(&env); n],
            env,
            obs: PyArray2::zeros(py, [n, d], false).unbind(),
            stats: PyArray2::zeros(py, [n, STATS], false).unbind(),
            rewards: PyArray1::zeros(py, n, false).unbind(),
            terminated: PyArray1::zeros(py, n, false).unbind(),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.episodes.len()
    }
    /// What the environment is (dict: observation names and bounds, act_dim, speed_range...).
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.env.spec())
    }
    /// The options in force (dict, every option).
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.env.options())
    }
    #[getter]
    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        self.obs.bind(py).clone()
    }
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.stats.bind(py).clone()
    }
    #[getter]
    fn rewards<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.rewards.bind(py).clone()
    }
    #[getter]
    fn terminated<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.terminated.bind(py).clone()
    }

    /// Reset environment 0 at `speed_kmh` with the PSD seed `seed` and the prescribed
    /// acceleration `a_rst` (m/s^2); writes row 0.
    fn reset1(&mut self, py: Python<'_>, speed_kmh: f64, seed: u64, a_rst: f64) -> Result<()> {
        self.run(py, None, &[true], &[speed_kmh], &[seed], &[a_rst])
    }

    /// Step environment 0 with `action` (float32, act_dim); writes row 0 and returns
    /// (reward, terminated).
    fn step1(&mut self, py: Python<'_>, action: PyReadonlyArray1<'_, f32>) -> Result<(f64, bool)> {
        let action = action.as_slice()?;
        let (mut obs, mut stats) = (
            self.obs.bind(py).readwrite(),
            self.stats.bind(py).readwrite(),
        );
        let (o, s) = (obs.as_slice_mut()?, stats.as_slice_mut()?);
        let (env, ep) = (&self.env, &mut self.episodes[0]);
        let unused = EpisodeStart {
            speed_kmh: 0.0,
            seed: 0,
            a_rst: 0.0,
        };
        let step = py.detach(|| advance(env, ep, Some(action), unused, o, s))?;
        Ok(step.map_or((0.0, true), |s| (s.reward, s.terminated)))
    }

    /// Reset the environments where `mask` is true with their speed, seed and a_rst (the
    /// others are left untouched).
    fn reset(
        &mut self,
        py: Python<'_>,
        mask: PyReadonlyArray1<'_, bool>,
        speeds: PyReadonlyArray1<'_, f64>,
        seeds: PyReadonlyArray1<'_, u64>,
        a_rsts: PyReadonlyArray1<'_, f64>,
    ) -> Result<()> {
        self.run(
            py,
            None,
            mask.as_slice()?,
            speeds.as_slice()?,
            seeds.as_slice()?,
            a_rsts.as_slice()?,
        )
    }

    /// Step every environment with its row of `actions`; those with `reset_mask` true are
    /// reset (speed, seed, a_rst) instead (reward 0, not terminated).
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        reset_mask: PyReadonlyArray1<'_, bool>,
        speeds: PyReadonlyArray1<'_, f64>,
        seeds: PyReadonlyArray1<'_, u64>,
        a_rsts: PyReadonlyArray1<'_, f64>,
    ) -> Result<()> {
        let want = [self.episodes.len(), self.env.spec().act_dim];
        if actions.shape() != want {
            let got = actions.shape();
            let msg = format!("actions have shape {got:?}, expected {want:?}");
            return Err(PyValueError::new_err(msg).into());
        }
        let (mask, speeds, seeds, a_rsts) = (
            reset_mask.as_slice()?,
            speeds.as_slice()?,
            seeds.as_slice()?,
            a_rsts.as_slice()?,
        );
        self.run(py, Some(actions.as_slice()?), mask, speeds, seeds, a_rsts)
    }

    /// Summary of environment `i`'s episode so far (dict, as `simulate` returns).
    fn summary<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.episode(i)?.simulation().summary())
    }

    /// The resolved configuration of environment `i`'s current episode (dict).
    fn episode_params<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.episode(i)?.params())
    }

    /// Coil voltages V_k (V) of environment `i`.
    fn voltages<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, self.episode(i)?.voltages()))
    }

    /// Side view of environment `i` sampled at `points` positions (dict: x, deflection,
    /// position, gap, on_span).
    fn side_view<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        points: usize,
    ) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.env.side_view(self.episode(i)?, points))
    }

    /// The memory estimate of `num_envs` environments with `options` (dict: num_envs,
    /// episode, buffers, shared, total in bytes, and `limit`, the bound in force), computed
    /// without building anything.
    #[staticmethod]
    fn memory_estimate<'py>(
        py: Python<'py>,
        num_envs: usize,
        options: &Bound<'py, PyDict>,
    ) -> Result<Bound<'py, PyAny>> {
        let options = from_py::<EnvOptions>(options.as_any(), "options")?;
        let e = MemoryEstimate::new(&options, num_envs)?;
        let out = PyDict::new(py);
        out.set_item("num_envs", e.num_envs)?;
        out.set_item("episode", e.episode)?;
        out.set_item("buffers", e.buffers)?;
        out.set_item("shared", e.shared)?;
        out.set_item("total", e.total())?;
        out.set_item("limit", memory_limit()?.0)?;
        Ok(out.into_any())
    }

    /// A copy sharing nothing: the Rust state cloned, the buffers copied.
    fn __copy__(&self, py: Python<'_>) -> Core {
        Core {
            env: self.env.clone(),
            episodes: self.episodes.clone(),
            obs: copy2(py, &self.obs),
            stats: copy2(py, &self.stats),
            rewards: copy1(py, &self.rewards),
            terminated: copy1(py, &self.terminated),
        }
    }

    fn __deepcopy__(&self, py: Python<'_>, _memo: &Bound<'_, PyAny>) -> Core {
        self.__copy__(py)
    }

    /// The arguments of `Core(num_envs, options)` that rebuild the environments (pickle).
    fn __getnewargs__<'py>(&self, py: Python<'py>) -> Result<(usize, Bound<'py, PyAny>)> {
        Ok((self.episodes.len(), to_py(py, self.env.options())?))
    }

    /// The pickled state: a dict of the format version, each episode's replay record
    /// (start (speed, seed, a_rst) or None, the actions as float32 array) and copies of the buffers.
    fn __getstate__<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let records = PyList::empty(py);
        for r in &self.episodes {
            let record = r.record();
            let actions = PyArray1::from_slice(py, &record.actions);
            records.append((record.start, actions))?;
        }
        let state = PyDict::new(py);
        state.set_item("format", STATE_FORMAT)?;
        state.set_item("records", records)?;
        state.set_item("obs", copy2(py, &self.obs))?;
        state.set_item("stats", copy2(py, &self.stats))?;
        state.set_item("rewards", copy1(py, &self.rewards))?;
        state.set_item("terminated", copy1(py, &self.terminated))?;
        Ok(state)
    }

    /// Restore a pickled state: replay each record (in parallel, GIL released), check that
    /// the replayed episodes give the pickled observations and statistics bit for bit, and
    /// restore the buffers.
    fn __setstate__(&mut self, py: Python<'_>, state: &Bound<'_, PyDict>) -> Result<()> {
        let bad = |what: &str| -> Error {
            PyValueError::new_err(format!("not a pickled maglev_gym Core state: {what}")).into()
        };
        let item = |key: &str| -> Result<Bound<'_, PyAny>> {
            state
                .get_item(key)?
                .ok_or_else(|| bad(&format!("no {key:?}")))
        };
        let format: u32 = item("format")?.extract().map_err(|_| bad("format"))?;
        if format != STATE_FORMAT {
            return Err(bad(&format!(
                "format {format}, this build reads {STATE_FORMAT}"
            )));
        }
        let n = self.episodes.len();
        let list = item("records")?;
        let list = list.cast::<PyList>().map_err(|_| bad("records"))?;
        if list.len() != n {
            return Err(bad(&format!("{} records for {n} environments", list.len())));
        }
        let mut records = Vec::with_capacity(n);
        for entry in list.iter() {
            let entry = entry.cast_into::<PyTuple>().map_err(|_| bad("a record"))?;
            let (start, actions): (Option<(f64, u64, f64)>, PyReadonlyArray1<'_, f32>) =
                entry.extract().map_err(|_| bad("a record"))?;
            let actions = actions.as_slice()?.to_vec();
            records.push(Record { start, actions });
        }
        let obs = item("obs")?;
        let obs = obs.cast::<PyArray2<f32>>().map_err(|_| bad("obs"))?;
        let stats = item("stats")?;
        let stats = stats.cast::<PyArray2<f64>>().map_err(|_| bad("stats"))?;
        let rewards = item("rewards")?;
        let rewards = rewards
            .cast::<PyArray1<f64>>()
            .map_err(|_| bad("rewards"))?;
        let terminated = item("terminated")?;
        let terminated = terminated
            .cast::<PyArray1<bool>>()
            .map_err(|_| bad("terminated"))?;
        let d = self.env.spec().observation.len();
        if obs.shape() != [n, d] || stats.shape() != [n, STATS] {
            return Err(bad("buffer shapes"));
        }
        if rewards.shape() != [n] || terminated.shape() != [n] {
            return Err(bad("buffer shapes"));
        }
        let env = &self.env;
        let episodes = py.detach(|| {
            records
                .par_iter()
                .map(|r| Recorded::replay(env, r))
                .collect::<std::result::Result<Vec<_>, _>>()
        })?;
        let (want_obs, want_stats) = (obs.readonly(), stats.readonly());
        let (want_obs, want_stats) = (want_obs.as_slice()?, want_stats.as_slice()?);
        let (mut o, mut s) = (vec![0.0f32; d], vec![0.0f64; STATS]);
        for (i, (ep, r)) in episodes.iter().zip(&records).enumerate() {
            if r.start.is_none() && r.actions.is_empty() {
                continue; // never reset nor stepped: its rows were never written
            }
            env.observation(ep.episode(), &mut o);
            env.stats(ep.episode(), &mut s);
            let same_obs = o
                .iter()
                .zip(&want_obs[i * d..(i + 1) * d])
                .all(|(a, b)| a.to_bits() == b.to_bits());
            let same_stats = s
                .iter()
                .zip(&want_stats[i * STATS..(i + 1) * STATS])
                .all(|(a, b)| a.to_bits() == b.to_bits());
            if !(same_obs && same_stats) {
                let msg = format!(
                    "environment {i}: the replayed episode does not reproduce the pickled \
                     observation and statistics (pickled by another version of maglev_gym?)"
                );
                return Err(PyValueError::new_err(msg).into());
            }
        }
        self.episodes = episodes;
        self.obs = copy2(py, &obs.clone().unbind());
        self.stats = copy2(py, &stats.clone().unbind());
        self.rewards = copy1(py, &rewards.clone().unbind());
        self.terminated = copy1(py, &terminated.clone().unbind());
        Ok(())
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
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
    m.add("MemoryLimitError", memory_error)?;
    m.add("KI_RANGE", rl::KI_RANGE)?;
    m.add("ZETA_RANGE", rl::ZETA_RANGE)?;
    m.add("PRESETS", maglev_env::params::PRESETS.to_vec())?;
    m.add("STAT_NAMES", rl::stat_names())?;
    m.add("STATUS_NAMES", rl::status_names())?;
    m.add("OPTIONS", pythonize(py, &EnvOptions::default())?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(params, m)?)?;
    m.add_function(wrap_pyfunction!(gains_from_action, m)?)?;
    m.add_class::<Core>()?;
    catalog::register(m)?;
    Ok(())
}
