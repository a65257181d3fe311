//! The supervised database baseline: no network, just the learning database.
//!
//! For a speed `v` and a prescribed acceleration `a_rst`, `a_v_max` is interpolated linearly
//! in speed between the two neighbouring grid speeds, separately for each grid `Ki`; the answer
//! is the smallest `Ki` whose interpolated `a_v_max <= a_rst` (or the largest `Ki`, with
//! `met = false`, when none is), with its database `Kp`. On a grid speed the interpolation
//! reproduces the database exactly; speeds outside the grid are clamped to its ends.

use crate::results::DatabaseRow;
use crate::studies::paper::nn::data::{ok_rows, NnError};
use crate::studies::paper::nn::{GainChoice, GainModel};

/// The `a_v_max(v, Ki)` table of the `ok` rows of a learning database.
#[derive(Debug, Clone, PartialEq)]
pub struct DatabaseBaseline {
    speeds: Vec<f64>,
    kis: Vec<f64>,
    /// `a_v[i][j]`: `a_v_max` at `speeds[i]`, `kis[j]` (`None` where no `ok` row exists).
    a_v: Vec<Vec<Option<f64>>>,
    /// `kp[i][j]`: the database `Kp` at `speeds[i]`, `kis[j]`.
    kp: Vec<Vec<Option<f64>>>,
    /// The database `Kp` of the largest `Ki` (mean over its `ok` rows): the fallback when no
    /// gain is available at a speed.
    kp_of_largest_ki: f64,
}

fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The index of `x` in the sorted `values` it was taken from.
fn index_of(values: &[f64], x: f64) -> usize {
    values.partition_point(|v| v.total_cmp(&x).is_lt())
}

impl DatabaseBaseline {
    /// Build the table from the `ok` rows of `rows` (duplicate grid points are averaged).
    pub fn from_rows(rows: &[DatabaseRow]) -> Result<Self, NnError> {
        let ok = ok_rows(rows);
        if ok.is_empty() {
            return Err(NnError::InvalidInput(format!(
                "baseline needs rows with status `ok`, got none of {}",
                rows.len()
            )));
        }
        let speeds = distinct(ok.iter().map(|r| r.speed_kmh));
        let kis = distinct(ok.iter().map(|r| r.ki));
        let mut a_v_sum = vec![vec![(0.0, 0usize); kis.len()]; speeds.len()];
        let mut kp_sum = a_v_sum.clone();
        for r in &ok {
            let (i, j) = (index_of(&speeds, r.speed_kmh), index_of(&kis, r.ki));
            a_v_sum[i][j].0 += r.a_v_max;
            a_v_sum[i][j].1 += 1;
            kp_sum[i][j].0 += r.kp;
            kp_sum[i][j].1 += 1;
        }
        let mean = |table: Vec<Vec<(f64, usize)>>| -> Vec<Vec<Option<f64>>> {
            table
                .into_iter()
                .map(|row| {
                    row.into_iter()
                        .map(|(s, n)| (n > 0).then(|| s / n as f64))
                        .collect()
                })
                .collect()
        };
        let ki_max = kis[kis.len() - 1];
        let largest: Vec<f64> = ok.iter().filter(|r| r.ki == ki_max).map(|r| r.kp).collect();
        Ok(Self {
            kp_of_largest_ki: largest.iter().sum::<f64>() / largest.len() as f64,
            speeds,
            kis,
            a_v: mean(a_v_sum),
            kp: mean(kp_sum),
        })
    }

    /// The grid speeds (km/h), ascending.
    pub fn speeds(&self) -> &[f64] {
        &self.speeds
    }

    /// The grid integral gains, ascending.
    pub fn kis(&self) -> &[f64] {
        &self.kis
    }

    /// `a_v_max` at `speed_kmh` for the `j`-th grid `Ki`, interpolated linearly in speed
    /// (clamped to the grid); `None` where a needed grid point has no `ok` row.
    pub fn interpolated_a_v(&self, speed_kmh: f64, j: usize) -> Option<f64> {
        self.interpolate(&self.a_v, speed_kmh, j)
    }

    /// The database `Kp` at `speed_kmh` for the `j`-th grid `Ki`, interpolated like
    /// [`DatabaseBaseline::interpolated_a_v`].
    pub fn interpolated_kp(&self, speed_kmh: f64, j: usize) -> Option<f64> {
        self.interpolate(&self.kp, speed_kmh, j)
    }

    fn interpolate(&self, table: &[Vec<Option<f64>>], speed_kmh: f64, j: usize) -> Option<f64> {
        let s = &self.speeds;
        let v = speed_kmh.clamp(s[0], s[s.len() - 1]);
        // first index with speed >= v
        let hi = s.partition_point(|&x| x < v);
        if s[hi] == v {
            return table[hi][j];
        }
        let lo = hi - 1;
        let w = (v - s[lo]) / (s[hi] - s[lo]);
        Some((1.0 - w) * table[lo][j]? + w * table[hi][j]?)
    }

    /// The smallest grid `Ki` whose interpolated `a_v_max` at `speed_kmh` is `<= a_rst`, with
    /// its database `Kp` (interpolated in speed the same way); the largest available `Ki` with
    /// `met = false` if none is.
    pub fn choose(&self, speed_kmh: f64, a_rst: f64) -> GainChoice {
        let mut largest = None;
        for j in 0..self.kis.len() {
            if let (Some(a), Some(kp)) = (
                self.interpolated_a_v(speed_kmh, j),
                self.interpolated_kp(speed_kmh, j),
            ) {
                if a <= a_rst {
                    return GainChoice {
                        kp,
                        ki: self.kis[j],
                        met: true,
                    };
                }
                largest = Some((kp, self.kis[j]));
            }
        }
        let (kp, ki) = largest.unwrap_or((self.kp_of_largest_ki, self.kis[self.kis.len() - 1]));
        GainChoice { kp, ki, met: false }
    }
}

impl GainModel for DatabaseBaseline {
    fn name(&self) -> &str {
        "baseline"
    }

    /// `a_v` is the prescribed acceleration `a_rst`; `a_g` is not used.
    fn predict_gains(&self, speed_kmh: f64, a_v: f64, _a_g: f64) -> (f64, f64) {
        let c = self.choose(speed_kmh, a_v);
        (c.kp, c.ki)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::paper::nn::{grid, synthetic_a_v, synthetic_database};

    fn baseline() -> (DatabaseBaseline, Vec<DatabaseRow>) {
        let (speeds, kis) = grid(10.0, 0.25);
        let rows = synthetic_database(&speeds, &kis);
        (DatabaseBaseline::from_rows(&rows).unwrap(), rows)
    }

    #[test]
    fn exact_on_grid_points() {
        let (b, rows) = baseline();
        for r in &rows {
            let j = b.kis().iter().position(|&k| k == r.ki).unwrap();
            assert_eq!(b.interpolated_a_v(r.speed_kmh, j), Some(r.a_v_max));
            let c = b.choose(r.speed_kmh, r.a_v_max);
            assert!(c.met);
            assert_eq!((c.ki, c.kp), (r.ki, r.kp), "{r:?}");
        }
    }

    #[test]
    fn interpolates_linearly_between_speeds() {
        let (b, _) = baseline();
        let j = 3;
        let mid = b.interpolated_a_v(355.0, j).unwrap();
        let expect = 0.5 * (synthetic_a_v(350.0, b.kis()[j]) + synthetic_a_v(360.0, b.kis()[j]));
        assert!((mid - expect).abs() < 1e-12);
        // clamped outside the grid
        assert_eq!(b.interpolated_a_v(50.0, j), b.interpolated_a_v(100.0, j));
    }

    #[test]
    fn monotone_in_the_prescribed_acceleration() {
        let (b, _) = baseline();
        for v in [100.0, 237.0, 355.0, 360.0, 600.0] {
            let mut last = f64::INFINITY;
            for k in 1..400 {
                let a_rst = 0.005 * k as f64;
                let c = b.choose(v, a_rst);
                assert!(c.ki <= last, "v={v} a_rst={a_rst}");
                last = c.ki;
            }
        }
        let c = b.choose(360.0, 1e-6);
        assert_eq!((c.ki, c.met), (10.0, false));
        let c = b.choose(360.0, 10.0);
        assert_eq!((c.ki, c.met), (0.25, true));
    }

    #[test]
    fn failed_rows_are_skipped() {
        let (_, mut rows) = baseline();
        rows[0].status = maglev_env::Status::LevitationLost;
        let b = DatabaseBaseline::from_rows(&rows).unwrap();
        assert_eq!(b.interpolated_a_v(rows[0].speed_kmh, 0), None);
        assert_eq!(b.interpolated_a_v(105.0, 0), None);
        assert!(DatabaseBaseline::from_rows(&rows[..0]).is_err());
    }

    #[test]
    fn without_any_gain_at_a_speed_the_largest_ki_and_its_database_kp_are_returned() {
        // 100 km/h has only Ki = 1, 200 km/h only Ki = 2: at 150 km/h no Ki interpolates.
        let row = |v: f64, ki: f64, kp: f64| DatabaseRow {
            speed_kmh: v,
            a_v_max: 0.1,
            a_g_max: 0.5,
            kp,
            ki,
            status: maglev_env::Status::Ok,
        };
        let b = DatabaseBaseline::from_rows(&[row(100.0, 1.0, 0.1), row(200.0, 2.0, 0.3)]).unwrap();
        let c = b.choose(150.0, 1.0);
        assert_eq!((c.kp, c.ki, c.met), (0.3, 2.0, false));
    }
}
