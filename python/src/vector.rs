//! The class `Core`: a `maglev_env::rl::VectorEnv` with its numpy buffers. Marshalling only:
//! the arrays cross as slices, every call on the environments runs in the core with the GIL
//! released; copies clone the Rust state, pickles keep each episode's replay record.

use crate::convert::{copy1, copy2, from_py, to_py};
use crate::errors::{value_error, Error, Result};
use maglev_env::rl::{
    self, check_num_envs, Buffers, Env, EnvOptions, EpisodeStart, MemoryEstimate, Record, Starts,
    VectorEnv, VectorError, N_DRAWS, STATS,
};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyList, PyTuple};

/// The environment variable that bounds the memory of a `Core` (bytes, or with K, M, G, T).
const MEMORY_VARIABLE: &str = "MAGLEV_GYM_MAX_MEMORY";

/// A pickled record: the start (speed km/h, PSD seed, a_rst, av_scale: the first draw, the
/// seed, the other draws, see [`pickled_start`]) and the actions.
type PickledRecord<'py> = (Option<Bound<'py, PyTuple>>, PyReadonlyArray1<'py, f32>);

/// A start as a pickled record holds it: the first draw (the speed), the PSD seed, then the
/// other draws (a_rst, av_scale): the tuple of format 3.
fn pickled_start<'py>(py: Python<'py>, start: &EpisodeStart) -> Result<Bound<'py, PyTuple>> {
    let (first, rest) = start.draws.split_first().expect("at least one draw");
    let mut items = vec![
        PyFloat::new(py, *first).into_any(),
        PyInt::new(py, start.seed).into_any(),
    ];
    items.extend(rest.iter().map(|&x| PyFloat::new(py, x).into_any()));
    Ok(PyTuple::new(py, items)?)
}

/// The start of a pickled record ([`pickled_start`]'s tuple), or `None` if malformed.
fn unpickled_start(tuple: &Bound<'_, PyTuple>) -> Option<EpisodeStart> {
    if tuple.len() != N_DRAWS + 1 {
        return None;
    }
    let mut draws = [0.0; N_DRAWS];
    for (j, d) in draws.iter_mut().enumerate() {
        *d = tuple
            .get_item(if j == 0 { 0 } else { j + 1 })
            .ok()?
            .extract()
            .ok()?;
    }
    let seed = tuple.get_item(1).ok()?.extract().ok()?;
    Some(EpisodeStart { seed, draws })
}

/// The starts of `num_envs` environments: `seeds` (num_envs) and `draws` (num_envs x N_DRAWS,
/// as `spec["draws"]`), checked for shape.
fn starts<'a>(
    num_envs: usize,
    seeds: &'a PyReadonlyArray1<'_, u64>,
    draws: &'a PyReadonlyArray2<'_, f64>,
) -> Result<Starts<'a>> {
    let want = [num_envs, N_DRAWS];
    if draws.shape() != want {
        let got = draws.shape();
        return Err(value_error(format!(
            "draws have shape {got:?}, expected {want:?} (one row per environment, a column per spec[\"draws\"] entry)"
        )));
    }
    Ok(Starts {
        seeds: seeds.as_slice()?,
        draws: draws.as_slice()?,
    })
}

/// Version of the pickled state of a Core (3: the record start has av_scale).
const STATE_FORMAT: u32 = 3;

/// A batch of environments stepping in Rust, with its buffers: `obs` (num_envs, obs_dim)
/// float32, `stats` (num_envs, len(STAT_NAMES)) float64, `rewards` float64 and `terminated`
/// bool (num_envs), written by `reset*` and `step*`.
///
/// `copy.deepcopy` clones the Rust state; pickling keeps the options and each episode's replay
/// record (`maglev_env::rl::Record`: its start and the actions since) and replays them on
/// unpickling, bit for bit (checked against the pickled observations and statistics).
#[pyclass(module = "maglev_gym._core")]
pub struct Core {
    vector: VectorEnv,
    obs: Py<PyArray2<f32>>,
    stats: Py<PyArray2<f64>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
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

impl Core {
    /// Run `f` on the environments and the buffers, the GIL released.
    fn with_buffers(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut VectorEnv, &mut Buffers<'_>) -> std::result::Result<(), VectorError> + Send,
    ) -> Result<()> {
        let mut obs = self.obs.bind(py).readwrite();
        let mut stats = self.stats.bind(py).readwrite();
        let mut rewards = self.rewards.bind(py).readwrite();
        let mut terminated = self.terminated.bind(py).readwrite();
        let mut buffers = Buffers {
            obs: obs.as_slice_mut()?,
            stats: stats.as_slice_mut()?,
            rewards: rewards.as_slice_mut()?,
            terminated: terminated.as_slice_mut()?,
        };
        let vector = &mut self.vector;
        Ok(py.detach(|| f(vector, &mut buffers))?)
    }
}

#[pymethods]
impl Core {
    /// `num_envs` environments with the options `options` (a dict; see `OPTIONS`).
    #[new]
    fn new(py: Python<'_>, num_envs: i64, options: &Bound<'_, PyDict>) -> Result<Core> {
        let n = check_num_envs(num_envs)?;
        let options = from_py::<EnvOptions>(options.as_any(), "options")?;
        let (limit, setting) = memory_limit()?;
        MemoryEstimate::new(&options, n)?
            .check(limit, &setting)
            .map_err(Error::Memory)?;
        let vector = VectorEnv::new(Env::new(options)?, n)?;
        let d = vector.env().spec().observation.len();
        Ok(Core {
            vector,
            obs: PyArray2::zeros(py, [n, d], false).unbind(),
            stats: PyArray2::zeros(py, [n, STATS], false).unbind(),
            rewards: PyArray1::zeros(py, n, false).unbind(),
            terminated: PyArray1::zeros(py, n, false).unbind(),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.vector.num_envs()
    }
    /// What the environment is (dict: observation names and bounds, act_dim, `draws` (each
    /// draw's name, unit, bounds, range and levels), speed_range...).
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.vector.env().spec())
    }
    /// The options in force (dict, every option).
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.vector.env().options())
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

    /// Reset environment 0 with the PSD seed `seed` and the draws `draws` (a value per
    /// `spec["draws"]` entry: speed km/h, a_rst m/s^2, av_scale); writes row 0.
    fn reset1(&mut self, py: Python<'_>, seed: u64, draws: Vec<f64>) -> Result<()> {
        if draws.len() != N_DRAWS {
            return Err(value_error(format!(
                "draws has {} values, expected {N_DRAWS} (one per spec[\"draws\"] entry)",
                draws.len()
            )));
        }
        let seeds = [seed];
        let starts = Starts {
            seeds: &seeds,
            draws: &draws,
        };
        self.with_buffers(py, |v, b| v.reset(&[true], &starts, b))
    }

    /// Step environment 0 with `action` (float32, act_dim); writes row 0 and returns
    /// (reward, terminated).
    fn step1(&mut self, py: Python<'_>, action: PyReadonlyArray1<'_, f32>) -> Result<(f64, bool)> {
        let action = action.as_slice()?;
        let d = self.vector.env().spec().observation.len();
        let (mut obs, mut stats) = (
            self.obs.bind(py).readwrite(),
            self.stats.bind(py).readwrite(),
        );
        let (o, s) = (
            &mut obs.as_slice_mut()?[..d],
            &mut stats.as_slice_mut()?[..STATS],
        );
        let vector = &mut self.vector;
        let step = py.detach(|| vector.step_env(0, action, o, s))?;
        Ok((step.reward, step.terminated))
    }

    /// Reset the environments where `mask` is true with their PSD seed (`seeds`, num_envs)
    /// and draws (`draws`, num_envs x len(spec["draws"])); the others are left untouched.
    fn reset(
        &mut self,
        py: Python<'_>,
        mask: PyReadonlyArray1<'_, bool>,
        seeds: PyReadonlyArray1<'_, u64>,
        draws: PyReadonlyArray2<'_, f64>,
    ) -> Result<()> {
        let starts = starts(self.vector.num_envs(), &seeds, &draws)?;
        let mask = mask.as_slice()?;
        self.with_buffers(py, |v, b| v.reset(mask, &starts, b))
    }

    /// Step every environment with its row of `actions`; those with `reset_mask` true are
    /// reset at their start (`seeds`, `draws` as for `reset`) instead (reward 0, not
    /// terminated).
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        reset_mask: PyReadonlyArray1<'_, bool>,
        seeds: PyReadonlyArray1<'_, u64>,
        draws: PyReadonlyArray2<'_, f64>,
    ) -> Result<()> {
        let want = [self.vector.num_envs(), self.vector.env().spec().act_dim];
        if actions.shape() != want {
            let got = actions.shape();
            return Err(value_error(format!(
                "actions have shape {got:?}, expected {want:?}"
            )));
        }
        let starts = starts(self.vector.num_envs(), &seeds, &draws)?;
        let (actions, mask) = (actions.as_slice()?, reset_mask.as_slice()?);
        self.with_buffers(py, |v, b| v.step(actions, mask, &starts, b))
    }

    /// Summary of environment `i`'s episode so far (dict, as `simulate` returns).
    fn summary<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.vector.episode(i)?.simulation().summary())
    }

    /// The resolved configuration of environment `i`'s current episode (dict).
    fn episode_params<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.vector.episode(i)?.params())
    }

    /// Coil voltages V_k (V) of environment `i`.
    fn voltages<'py>(&self, py: Python<'py>, i: usize) -> Result<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, self.vector.episode(i)?.voltages()))
    }

    /// Side view of environment `i` sampled at `points` positions (dict: x, deflection,
    /// position, gap, on_span).
    fn side_view<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        points: usize,
    ) -> Result<Bound<'py, PyAny>> {
        let episode = self.vector.episode(i)?;
        to_py(py, &self.vector.env().side_view(episode, points))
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
            vector: self.vector.clone(),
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
        Ok((
            self.vector.num_envs(),
            to_py(py, self.vector.env().options())?,
        ))
    }

    /// The pickled state: a dict of the format version, each episode's replay record
    /// (start (speed, seed, a_rst, av_scale) or None, the actions as float32 array) and
    /// copies of the buffers.
    fn __getstate__<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let records = self
            .vector
            .records()
            .map(|r| {
                let start = r.start.as_ref().map(|s| pickled_start(py, s)).transpose()?;
                Ok((start, PyArray1::from_slice(py, &r.actions)))
            })
            .collect::<Result<Vec<_>>>()?;
        let state = PyDict::new(py);
        state.set_item("format", STATE_FORMAT)?;
        state.set_item("records", PyList::new(py, records)?)?;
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
        let bad = |what: &str| value_error(format!("not a pickled maglev_gym Core state: {what}"));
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
        let n = self.vector.num_envs();
        let list = item("records")?;
        let list = list.cast::<PyList>().map_err(|_| bad("records"))?;
        if list.len() != n {
            return Err(bad(&format!("{} records for {n} environments", list.len())));
        }
        let record = |entry: Bound<'_, PyAny>| -> Result<Record> {
            let entry = entry.cast_into::<PyTuple>().map_err(|_| bad("a record"))?;
            let (start, actions): PickledRecord<'_> =
                entry.extract().map_err(|_| bad("a record"))?;
            let start = match start {
                None => None,
                Some(t) => Some(unpickled_start(&t).ok_or_else(|| bad("a record start"))?),
            };
            let actions = actions.as_slice()?.to_vec();
            Ok(Record { start, actions })
        };
        let records = list.iter().map(record).collect::<Result<Vec<_>>>()?;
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
        let d = self.vector.env().spec().observation.len();
        if obs.shape() != [n, d] || stats.shape() != [n, STATS] {
            return Err(bad("buffer shapes"));
        }
        if rewards.shape() != [n] || terminated.shape() != [n] {
            return Err(bad("buffer shapes"));
        }
        let (want_obs, want_stats) = (obs.readonly(), stats.readonly());
        let (want_obs, want_stats) = (want_obs.as_slice()?, want_stats.as_slice()?);
        let vector = &mut self.vector;
        py.detach(|| vector.restore(&records, want_obs, want_stats))?;
        self.obs = copy2(py, &obs.clone().unbind());
        self.stats = copy2(py, &stats.clone().unbind());
        self.rewards = copy1(py, &rewards.clone().unbind());
        self.terminated = copy1(py, &terminated.clone().unbind());
        Ok(())
    }
}
