//! The learning database of Section 5.3: a grid of speeds x integral gains, one closed-loop
//! passage per point, on the batch runner ([`maglev_env::batch`]), written atomically.

use crate::results::{self, meta_path, DatabaseRow};
use crate::study::StudyError;
use maglev_env::benchmark::{parse_range, PAPER_KIS, PAPER_SPEEDS, ZETA};
use maglev_env::params::kp_from_zeta;
use maglev_env::{ConfigError, IrregularityKind, Params};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// A grid of speeds (km/h) and integral gains Ki, with Kp = 2 zeta sqrt(Gamma0 Ki).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Speeds v (km/h).
    pub speeds: Vec<f64>,
    /// Integral gains Ki (V m/A/s).
    pub kis: Vec<f64>,
    /// Equivalent damping ratio zeta of the Kp rule.
    pub zeta: f64,
}

impl Grid {
    /// The paper's grid: 100..600 km/h step 10 (51) x Ki 0.25..10 step 0.25 (40), zeta = 0.4.
    pub fn paper() -> Grid {
        Grid {
            speeds: parse_range(PAPER_SPEEDS).unwrap_or_default(),
            kis: parse_range(PAPER_KIS).unwrap_or_default(),
            zeta: ZETA,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.speeds.len() * self.kis.len()
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The configuration of one closed-loop passage of `base` at `speed_kmh` with constant gains
/// (kp, ki).
pub fn point_params(base: &Params, speed_kmh: f64, kp: f64, ki: f64) -> Params {
    let mut p = base.clone();
    p.train.speed_kmh = speed_kmh;
    p.control.ki = ki;
    p.control.kp = Some(kp);
    p
}

/// Run every grid point (in parallel) for each seed (`None`: the smooth guideway of `base`).
/// Rows come in grid order (seed, speed, Ki); failures are rows with their status.
pub fn run_grid(
    base: &Params,
    grid: &Grid,
    seeds: &[Option<u64>],
) -> Result<Vec<DatabaseRow>, ConfigError> {
    base.validate()?;
    let gamma0 = base.gamma0_inductance();
    let mut points = Vec::with_capacity(grid.len() * seeds.len().max(1));
    let mut params = Vec::with_capacity(points.capacity());
    for seed in seeds {
        let mut p = base.clone();
        if let Some(seed) = seed {
            p.irregularity.kind = IrregularityKind::Psd;
            p.irregularity.seed = *seed;
        }
        for &v in &grid.speeds {
            for &ki in &grid.kis {
                let kp = kp_from_zeta(grid.zeta, gamma0, ki);
                points.push((v, ki, kp));
                params.push(point_params(&p, v, kp, ki));
            }
        }
    }
    let summaries = crate::study::run_batch(&params, "database");
    let rows = points.iter().zip(summaries).map(|(&(v, ki, kp), summary)| {
        let summary = summary?;
        Ok(DatabaseRow {
            speed_kmh: v,
            a_v_max: summary.a_v_max,
            a_g_max: summary.a_g_max,
            kp,
            ki,
            status: summary.status,
        })
    });
    rows.collect()
}

/// What a database was built from, saved beside it as `<file>.meta.json`; `trainer reproduce`
/// reuses a database only when this matches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatabaseMeta {
    /// The base configuration (speed and gains are overridden per point).
    pub params: Params,
    /// The grid.
    pub grid: Grid,
    /// Irregularity seeds (`None`: smooth guideway).
    pub seeds: Vec<Option<u64>>,
}

impl DatabaseMeta {
    /// Run every passage of this grid on every seed, write the rows to `out` and this metadata
    /// beside it (`<out>.meta.json`).
    pub fn build(&self, out: &Path) -> Result<(), StudyError> {
        let start = Instant::now();
        let rows = run_grid(&self.params, &self.grid, &self.seeds)?;
        let seconds = start.elapsed().as_secs_f64();
        results::write_csv(out, &rows)?;
        results::write_json(&meta_path(out), self)?;
        let failed = rows.iter().filter(|r| !r.is_ok()).count();
        eprintln!(
            "database: {} runs in {seconds:.2} s ({:.2} ms/run on {} threads), {failed} not ok -> {}",
            rows.len(),
            1e3 * seconds * rayon::current_num_threads() as f64 / rows.len().max(1) as f64,
            rayon::current_num_threads(),
            out.display()
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_grid() {
        let paper = Grid::paper();
        assert_eq!(
            (paper.speeds.len(), paper.kis.len(), paper.len()),
            (51, 40, 2040)
        );
    }

    #[test]
    fn tiny_grid_runs_in_order() {
        let grid = Grid {
            speeds: vec![200.0, 360.0],
            kis: vec![0.5, 5.0],
            zeta: 0.4,
        };
        let rows = run_grid(&Params::resonance(), &grid, &[None]).unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!((rows[1].speed_kmh, rows[1].ki), (200.0, 5.0));
        assert!(rows.iter().all(DatabaseRow::is_ok));
        // Larger gains, smaller car-body acceleration at resonance: under `ems` Ki sets the
        // levitation bandwidth (docs/model.md 5.3).
        assert!(rows[3].a_v_max < rows[2].a_v_max);
    }
}
