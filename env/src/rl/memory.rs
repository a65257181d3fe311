//! The memory a batch of environments needs, estimated from the options before anything is
//! allocated, so that a binding can refuse a configuration that would exhaust the machine
//! (and let the allocator abort the process) with a clear error instead.
//!
//! Every option passes its own range check, but the product can still be too large: 65536
//! environments of 1000 vehicles need about 51 GB (47 GiB: 0.53 MB of simulation state and
//! 0.2 MB of replay record for the 250 s passage per environment; the issue that asked for this
//! guard saw the allocator abort the process under a memory limit). The estimate counts what grows with the configuration: per
//! sub-environment the simulation state and scratch (about (45 + 2 M) f64 per vehicle for M
//! modes), the episode's own model with its irregularity table when it has one (a PSD
//! realisation, or a speed drawn per episode), the replay record reserved for a whole passage
//! ([`super::snapshot`]) and the rows of the bindings' buffers; shared, the environment and its
//! base model, plus one model per worker thread being rebuilt during a reset. It is within
//! about 25 % above what the Rust side allocates (`tests/tests/memory.rs` measures it with a
//! counting allocator), so that a configuration under the bound does fit.

use super::env::Env;
use super::options::EnvOptions;
use super::snapshot::Recorded;
use super::stats::STATS;
use crate::irregularity::Profile;
use crate::params::{
    ConfigError, GuidewayParams, IrregularityKind, Params, PreviewSource, Support,
};
use crate::simulation::{Model, Simulation};
use serde::Serialize;
use std::mem::size_of;

/// The default bound of [`MemoryEstimate::check`]: 8 GiB.
pub const DEFAULT_LIMIT: u64 = 8 << 30;

/// Heap blocks of one episode (simulation vectors, voltages, record), each with the
/// allocator's bookkeeping of at most this many bytes.
const BLOCKS_PER_EPISODE: u64 = 40;
const BLOCK_OVERHEAD: u64 = 16;

/// What a batch of `num_envs` environments needs (bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MemoryEstimate {
    /// Number of sub-environments.
    pub num_envs: usize,
    /// One sub-environment's recorded episode: simulation, its own model (when it has one),
    /// replay record.
    pub episode: u64,
    /// One sub-environment's rows of the observation, statistics, reward and flag buffers
    /// (and the copy of its observation row that a step returns).
    pub buffers: u64,
    /// Shared by all: the environment, its base model, and one model per worker thread being
    /// rebuilt during resets.
    pub shared: u64,
}

impl MemoryEstimate {
    /// The estimate for `num_envs` environments with `options` (validated as [`Env::new`]
    /// does, without building anything).
    pub fn new(options: &EnvOptions, num_envs: usize) -> Result<MemoryEstimate, ConfigError> {
        let base = options.params()?;
        let (lo, hi) = options.draws(&base)?[super::SPEED_KMH.index].range;
        let at = |speed_kmh: f64| {
            let mut p = base.clone();
            p.train.speed_kmh = speed_kmh;
            p
        };
        let (slow, fast) = (at(lo), at(hi));
        let substeps = options.substeps(base.solver.dt)?;
        options.validate_reward()?;
        let count = base.train.count as u64;
        let modes = (base.guideway.modes * base.guideway.spans) as u64;
        // The preview memory (`docs/model.md` 5.13): (rho', rho'') per vehicle over the grid,
        // the horizon (`map`) or the spacing at the lowest speed (`train`), and its weights.
        let preview_points = match base.control.preview {
            PreviewSource::None => 0,
            PreviewSource::Map => (base.control.preview_horizon / base.solver.dt) as u64 + 2,
            PreviewSource::Train => (base.train.spacing / slow.speed() / base.solver.dt) as u64 + 2,
        };
        let model = model_bytes(&slow).max(model_bytes(&fast)) + 8 * preview_points;
        let psd = base.irregularity.kind == IrregularityKind::Psd;
        let own_model = psd || hi > lo;
        let act_dim = match options.action_mode {
            super::ActionMode::Gains => 2,
            super::ActionMode::Voltage => count,
        };
        let steps = slow.steps().max(fast.steps()).div_ceil(substeps) as u64;
        let simulation = size_of::<Simulation>() as u64
            // Per vehicle: 54 words of state, workspace and observers (2 of them the sensed
            // rail of the roughness index, 2 the preview's feed-forward rate, 1 the gap guard's
            // flux reference, 2 the span under it now and before, 2 the settlement there), 3
            // per mode of shapes, slopes and curvatures.
            + 8 * ((54 + 3 * modes) * count + 10 * modes)
            + 4 * count
            + 16 * preview_points * count;
        let episode = size_of::<Recorded>() as u64
            + simulation
            + 8 * count
            + 4 * steps * act_dim
            + if own_model { model } else { 0 }
            + BLOCKS_PER_EPISODE * BLOCK_OVERHEAD;
        let obs = 4 * (4 + 4 * count);
        let buffers = 2 * obs + 8 * STATS as u64 + 8 + 1 + 64;
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
        let shared = size_of::<Env>() as u64 + model * (1 + threads) + 2 * episode;
        Ok(MemoryEstimate {
            num_envs,
            episode,
            buffers,
            shared,
        })
    }

    /// Bytes of one sub-environment.
    pub fn per_env(&self) -> u64 {
        self.episode + self.buffers
    }

    /// Bytes of the whole batch.
    pub fn total(&self) -> u64 {
        (self.num_envs as u64)
            .saturating_mul(self.per_env())
            .saturating_add(self.shared)
    }

    /// An error (field `memory`, the estimate, the bound and what lowers it) when the batch
    /// needs more than `limit` bytes; `setting` names where the bound comes from.
    pub fn check(&self, limit: u64, setting: &str) -> Result<(), ConfigError> {
        if self.total() <= limit {
            return Ok(());
        }
        Err(ConfigError::new(
            "memory",
            format!(
                "an estimated {} for num_envs = {} x {} per environment",
                bytes(self.total()),
                self.num_envs,
                bytes(self.per_env()),
            ),
            format!(
                "at most {} ({setting}): fewer environments, vehicles (train.count), modes \
                 (guideway.modes) or a shorter irregularity table, or raise the bound",
                bytes(limit)
            ),
        ))
    }
}

/// A model built from `p`: its constants and, for a PSD guideway, the tabulated profile
/// (24 bytes per sample, a sample every 1/16.7 of the shortest wavelength over the track,
/// the run-in's approach included).
fn model_bytes(p: &Params) -> u64 {
    let modes = (p.guideway.modes * p.guideway.spans) as u64;
    let samples = if p.irregularity.kind == IrregularityKind::Psd {
        let (from, to) = Model::track_range(p);
        let dx = Profile::grid_spacing(&p.irregularity);
        // Saturating float-to-int conversion: an absurd table stays absurd, never wraps.
        ((to - from) / dx).ceil() as u64 + 2
    } else {
        0
    };
    (size_of::<Model>() + size_of::<Profile>()) as u64
        + 8 * 3 * modes
        + ritz_bytes(&p.guideway)
        + samples.saturating_mul(24)
        + 4 * BLOCK_OVERHEAD
}

/// The modes of a unit that are not sines (`docs/model.md` 2.2): the Ritz vectors (basis x
/// modes), the basis wavenumbers and the mid-span shapes of every span of the unit.
fn ritz_bytes(g: &GuidewayParams) -> u64 {
    let (modes, spans) = (g.modes as u64, g.spans as u64);
    match g.support {
        Support::Simple => 0,
        Support::Continuous => {
            let (unit, basis) = (modes * spans, 2 * modes * spans);
            8 * (basis * unit + basis + 2 * unit * spans)
        }
        Support::Elastic => {
            let basis = 2 * modes + 2;
            8 * (basis * modes + basis + 2 * modes)
        }
    }
}

/// `n` bytes in the largest binary unit that keeps it >= 1 (e.g. "37.2 GiB").
pub fn bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut x = n as f64;
    let mut unit = 0;
    while x >= 1024.0 && unit + 1 < UNITS.len() {
        x /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{n} B")
    } else {
        format!("{x:.1} {}", UNITS[unit])
    }
}

/// A memory size as the bindings' setting gives it: bytes, or a number with the binary unit
/// `K`, `M`, `G` or `T` (`KiB`, `MB`... are read the same, as powers of 1024).
pub fn parse_bytes(field: &str, text: &str) -> Result<u64, ConfigError> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: u64 = match unit.trim().to_ascii_uppercase().as_str() {
        "" | "B" => 1,
        "K" | "KB" | "KIB" => 1 << 10,
        "M" | "MB" | "MIB" => 1 << 20,
        "G" | "GB" | "GIB" => 1 << 30,
        "T" | "TB" | "TIB" => 1 << 40,
        _ => 0,
    };
    match number.parse::<f64>() {
        Ok(x) if scale > 0 && x.is_finite() && x * scale as f64 >= 1.0 => {
            Ok((x * scale as f64).min(u64::MAX as f64) as u64)
        }
        _ => Err(ConfigError::new(
            field,
            format!("{text:?}"),
            "a memory size >= 1 byte: bytes, or a number with K, M, G or T (powers of 1024), \
             e.g. \"16G\"",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Override, Overrides};

    fn options(count: i64) -> EnvOptions {
        EnvOptions {
            config: Some(Overrides(vec![(
                "train.count".into(),
                Override::Value(Some(toml::Value::Integer(count))),
            )])),
            ..EnvOptions::default()
        }
    }

    #[test]
    fn the_issue_example_is_refused_with_the_estimate() {
        let e = MemoryEstimate::new(&options(1000), 65536).unwrap();
        // 65536 x 1000 vehicles x (54 + 2 x 16) words = 45.1 GB of simulation state alone.
        assert!(e.total() > 40_000_000_000, "{e:?}");
        assert!(e.total() < 70_000_000_000, "{e:?}");
        let err = e.check(DEFAULT_LIMIT, "the default").unwrap_err();
        assert_eq!(err.field, "memory");
        assert!(err.value.contains("num_envs = 65536"), "{}", err.value);
        assert!(err.value.contains("GiB"), "{}", err.value);
        assert!(err.allowed.contains("at most 8.0 GiB (the default)"));
        // The default environment (12 vehicles) fits many times over.
        let small = MemoryEstimate::new(&EnvOptions::default(), 64).unwrap();
        assert!(small.check(DEFAULT_LIMIT, "default").is_ok());
        assert!(small.total() < 10 << 20, "{small:?}");
    }

    #[test]
    fn an_absurd_irregularity_table_is_counted() {
        let mut o = options(2);
        o.irregularity = Some(IrregularityKind::Psd);
        o.config.as_mut().unwrap().0.extend([
            (
                "solver.t_end".into(),
                Override::Value(Some(toml::Value::Float(1e5))),
            ),
            (
                "solver.dt".into(),
                Override::Value(Some(toml::Value::Float(0.01))),
            ),
            (
                "irregularity.omega_max".into(),
                Override::Value(Some(toml::Value::Float(1000.0))),
            ),
        ]);
        let e = MemoryEstimate::new(&o, 1).unwrap();
        // 1e7 m of track at dx = 2 pi / 1000 / 16 m: 2.5e10 samples of 24 bytes.
        assert!(e.total() > 500_000_000_000, "{e:?}");
        assert!(e.check(DEFAULT_LIMIT, "d").is_err());
    }

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_bytes("m", "1024").unwrap(), 1024);
        assert_eq!(parse_bytes("m", "16G").unwrap(), 16 << 30);
        assert_eq!(parse_bytes("m", " 1.5 GiB ").unwrap(), 3 << 29);
        assert_eq!(parse_bytes("m", "2t").unwrap(), 2 << 40);
        for bad in ["", "G", "-1", "0", "12 parsecs", "nan", "1e3"] {
            assert_eq!(parse_bytes("m", bad).unwrap_err().field, "m", "{bad}");
        }
        assert_eq!(bytes(512), "512 B");
        assert_eq!(bytes(3 << 29), "1.5 GiB");
    }
}
